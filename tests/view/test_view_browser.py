"""The viewer in a real headless browser (Debian's Chromium driven by Playwright): it plays,
reruns on a slider, highlights a clicked agent's N_i (checked against neighbor_graph), draws,
and the self-contained file works with the network off."""

from __future__ import annotations

import contextlib
import io
import json

import numpy as np

import swarmcomm
from swarmcomm.configure import make_config
from swarmcomm.view.links import occluded_lines
from swarmcomm.view.page import write_html
from swarmcomm.view.record import record_trial

from .conftest import open_viewer

try:
    from playwright.sync_api import TimeoutError as PlaywrightTimeout
except ImportError:  # the browser tests are skipped then (conftest)
    PlaywrightTimeout = Exception

READY = "window.viewer && viewer.trial && viewer.state.draws > 0"


def ready(page, url):
    page.goto(url)
    page.wait_for_function(READY, timeout=60_000)


def click_agent(page, i: int, expected: list[int]) -> None:
    """Click agent ``i`` and wait until the page shows ``expected`` as its N_i (or 30 s: the
    caller's assertions then show what it shows). ``selected`` is set by the click and the
    highlight by the next draw, so waiting on ``selected`` alone may read the empty highlight
    from before the click (a race seen under load)."""
    x, y = page.evaluate(f"viewer.toClient(viewer.trial.x(viewer.state.frame, {i}), "
                         f"viewer.trial.y(viewer.state.frame, {i}))")
    page.mouse.click(x, y)
    page.wait_for_function(f"viewer.state.selected === {i} && viewer.state.highlighted !== "
                           "null && viewer.state.draws > 0", timeout=30_000)
    want = json.dumps(json.dumps(list(map(int, expected)), separators=(",", ":")))
    with contextlib.suppress(PlaywrightTimeout):
        page.wait_for_function(f"JSON.stringify(viewer.state.highlighted) === {want}",
                               timeout=30_000)


def page_state(page) -> dict:
    return page.evaluate("({frame: viewer.state.frame, run: viewer.state.run, "
                         "selected: viewer.state.selected, highlighted: viewer.state.highlighted, "
                         "occluded: viewer.state.occluded, focus: viewer.state.focus, "
                         "attr: document.getElementById('canvas').dataset.highlighted})")


def graph_row(rec, k: int, i: int, model: str) -> list[int]:
    cfg = rec.cfg
    A = swarmcomm.neighbor_graph(model, rec.nodes[k], rec.nodes_head[k], obstacles=rec.occ[k],
                                 body_radius=cfg.swarm.body_radius, d_met=cfg.d_met,
                                 n_top=cfg.comm.n_top, d_vis=cfg.d_vis, phi=cfg.comm.phi)
    return sorted(A[[i]].indices.tolist())


def page_occluded(rec, k: int, i: int) -> list[int]:
    """The occluded lines of sight from the state as the page holds it (float32)."""
    nodes = rec.nodes[k].astype(np.float32).astype(np.float64)
    head = rec.nodes_head[k].astype(np.float32).astype(np.float64)
    occ = rec.occ[k].astype(np.float32).astype(np.float64)
    return occluded_lines(nodes, head, occ, i, body_radius=rec.cfg.swarm.body_radius,
                          d_vis=rec.cfg.d_vis, phi=rec.cfg.comm.phi).tolist()


def test_page_plays_and_reruns_on_a_slider(live_server, browser):
    ctx, page = open_viewer(browser)
    try:
        ready(page, live_server.url)
        assert page.evaluate("viewer.state.n") == 60
        assert page.evaluate("document.getElementById('canvas').dataset.agents") == "60"
        page.click("#play")
        page.wait_for_function("viewer.state.frame >= 5", timeout=30_000)
        page.click("#play")  # pause
        trials = page.evaluate("viewer.state.trials")
        # 100 rapid slider moves: the page debounces and aborts, the server supersedes
        page.evaluate("""async () => {
          const s = document.getElementById('p-N');
          for (let v = 30; v < 130; v++) {
            s.value = v; s.dispatchEvent(new Event('input', {bubbles: true}));
            await new Promise((r) => setTimeout(r, 3));
          }
        }""")
        page.wait_for_function("viewer.state.n === 129 && !viewer.state.running",
                               timeout=60_000)
        page.wait_for_function("document.getElementById('canvas').dataset.agents === '129'")
        st = page.evaluate("viewer.state")
        assert st["trials"] == trials + 1 and st["requests"] <= 5 and st["error"] == ""
        assert page.evaluate("viewer.trial.json.N") == 129
        # a value the configuration refuses: a message, and the last trial stays
        page.evaluate("""() => { const s = document.getElementById('p-r_r');
          s.value = 30; s.dispatchEvent(new Event('input', {bubbles: true})); }""")
        page.wait_for_function("viewer.state.error !== ''", timeout=30_000)
        assert "r_o must be greater than r_r" in page.inner_text("#error")
        assert page.evaluate("viewer.state.n") == 129
        assert all("status of 400" in e for e in page.errors), page.errors  # the refused run
        # back to a valid r_r, and another task: its own glyphs and trial length
        page.evaluate("""() => { const s = document.getElementById('p-r_r');
          s.value = 10; s.dispatchEvent(new Event('input', {bubbles: true})); }""")
        page.select_option("#task", "goal")
        page.wait_for_function("viewer.trial.json.task === 'goal' && !viewer.state.running",
                               timeout=60_000)
        assert page.evaluate("viewer.state.error") == ""
        assert page.evaluate("viewer.trial.json.steps") == 80  # the command line's --steps
        assert "goal area" in page.inner_text("#legend")
    finally:
        ctx.close()


def test_clicked_agent_shows_its_neighbour_set(live_server, browser):
    ctx, page = open_viewer(browser)
    try:
        ready(page, live_server.url)
        k = 40
        page.evaluate(f"viewer.setFrame({k})")
        run = page.evaluate("viewer.state.run")
        rec = live_server.runner.recording(run)
        assert rec is not None and rec.cfg.comm.model == "visual" and rec.t[k] == k
        # an agent with both neighbours and occluded lines of sight, so neither check is empty
        i = next(i for i in range(rec.n) if graph_row(rec, k, i, "visual")
                 and page_occluded(rec, k, i))
        click_agent(page, i, graph_row(rec, k, i, "visual"))
        st = page_state(page)
        assert st["frame"] == k and st["selected"] == i and st["focus"] == "visual"
        assert st["highlighted"] == graph_row(rec, k, i, "visual")
        assert st["attr"] == ",".join(map(str, st["highlighted"]))
        assert st["occluded"] == page_occluded(rec, k, i)
        assert not set(st["occluded"]) & set(st["highlighted"])
        # another model's N_i of the same state, computed by the server on demand
        page.select_option("#focus", "topological")
        want = graph_row(rec, k, i, "topological")
        row = json.dumps(json.dumps(want, separators=(",", ":")))
        # the wait names the row itself: a length alone was met by the visual row of the same
        # length still shown before the next draw (a race seen under load in CI)
        with contextlib.suppress(PlaywrightTimeout):
            page.wait_for_function("viewer.state.focus === 'topological' && JSON.stringify("
                                   f"viewer.state.highlighted) === {row}",
                                   timeout=30_000)
        assert page_state(page)["highlighted"] == want
        # a click far from every agent (a corner of the view) clears the selection
        box = page.locator("#canvas").bounding_box()
        page.mouse.click(box["x"] + 4, box["y"] + 4)
        page.wait_for_function("viewer.state.selected === -1")
        assert page.errors == []
    finally:
        ctx.close()


def _agent_pixels(png: bytes) -> tuple[int, int]:
    from PIL import Image

    img = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).reshape(-1, 3).astype(int)
    colours = len(np.unique(img[:, 0] * 65536 + img[:, 1] * 256 + img[:, 2]))
    agent = np.array([0x1F, 0x4E, 0x9C])
    return colours, int((np.abs(img - agent).sum(axis=1) < 40).sum())


def _differ(a: bytes, b: bytes) -> int:
    from PIL import Image

    x, y = (np.asarray(Image.open(io.BytesIO(p)).convert("RGB")).astype(int) for p in (a, b))
    return int((np.abs(x - y).sum(axis=2) > 0).sum())


def test_screenshot_shows_the_swarm(live_server, browser):
    ctx, page = open_viewer(browser)
    try:
        ready(page, live_server.url)
        canvas = page.locator("#canvas")
        png = canvas.screenshot()
        colours, agent_px = _agent_pixels(png)
        assert colours > 30  # arena, walls, links, agents, antialiasing: not a blank canvas
        assert agent_px > 60 * 5  # each of the 60 agents covers pixels of the agent colour
        # the links are drawn either way: stroked, or rasterised as for dense graphs
        page.evaluate("SC.RASTER_PAIRS = 0; viewer.setFrame(viewer.state.frame)")
        page.wait_for_timeout(100)
        raster = canvas.screenshot()
        page.click("#links-visual")  # hide them
        page.wait_for_timeout(100)
        bare = canvas.screenshot()
        for drawn in (png, raster):
            assert _differ(drawn, bare) > 500
    finally:
        ctx.close()


def test_self_contained_file_works_offline(browser, tmp_path):
    cfg = make_config("follow", model="visual", N=40, steps=60)
    rec = record_trial(cfg, 5)
    path = write_html(rec, tmp_path / "follow.html")
    ctx, page = open_viewer(browser, offline=True)
    asked = []

    def route(r):
        if r.request.url.startswith("file:"):
            r.continue_()
        else:
            asked.append(r.request.url)
            r.abort()

    ctx.route("**/*", route)
    page.on("request", lambda r: None if r.url.startswith(("file:", "data:"))
            else asked.append(r.url))
    try:
        ready(page, path.as_uri())
        assert page.evaluate("viewer.state.mode") == "file"
        page.click("#play")
        page.wait_for_function("viewer.state.frame >= 5", timeout=30_000)
        page.click("#play")
        # paused before the frame is read: a frame drawn between the click and the read would
        # move the agents away from where the click aims (a race seen under load)
        page.wait_for_function("!viewer.state.playing", timeout=30_000)
        k = page.evaluate("viewer.state.frame")
        i = next(i for i in range(rec.n) if graph_row(rec, k, i, "visual"))
        click_agent(page, i, graph_row(rec, k, i, "visual"))
        st = page_state(page)
        assert st["highlighted"] == graph_row(rec, k, i, "visual")  # the leader is node 40
        assert st["occluded"] == page_occluded(rec, k, i)
        assert page.is_disabled("#p-N")  # no server: the sliders cannot rerun
        colours, agent_px = _agent_pixels(page.locator("#canvas").screenshot())
        assert colours > 30 and agent_px > 40 * 5
        assert asked == [] and page.errors == []
    finally:
        ctx.close()
