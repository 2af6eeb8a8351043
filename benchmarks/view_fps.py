"""Frames per second of ``swarmcomm view`` in headless Chromium (Debian's /usr/bin/chromium).

A trial of N agents is served (the links come from the server in chunks as the page plays)
or written as a self-contained file, opened in headless Chromium driven by Playwright, and
played at "every refresh" (one frame per requestAnimationFrame tick) for a few seconds. It
reports the display rate (requestAnimationFrame ticks per second, counted by the page), the
frames drawn per second, and the mean time the page spends drawing one frame, with the
trial model's links shown (and optionally every model's). Software rendering (--disable-gpu),
as on a machine without a GPU.

    python benchmarks/view_fps.py --N 1000 --model visual
    python benchmarks/view_fps.py --N 1000 --model metric --mode server --all-links
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import threading
import time
from pathlib import Path

ARGS = ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]

COUNT = """() => new Promise((done) => {
  let ticks = 0; const draws0 = viewer.state.draws; const t0 = performance.now();
  function f(now) {
    ticks++;
    if (now - t0 < %d) requestAnimationFrame(f);
    else done({ticks: ticks, draws: viewer.state.draws - draws0, ms: now - t0,
               drawMs: viewer.state.drawMs, pairs: viewer.state.pairs,
               agents: viewer.state.drawn});
  }
  requestAnimationFrame(f);
})"""


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--N", type=int, default=1000)
    ap.add_argument("--model", default="visual")
    ap.add_argument("--task", default="flock")
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--mode", choices=["file", "server"], default="file")
    ap.add_argument("--seconds", type=float, default=5.0)
    ap.add_argument("--all-links", action="store_true", help="show every model's links")
    ap.add_argument("--no-links", action="store_true", help="hide the trial model's links")
    ap.add_argument("--select", action="store_true", help="click an agent: its N_i and "
                    "occluded lines of sight are recomputed every frame")
    ap.add_argument("--size", default="1280x800", help="viewport, px")
    ap.add_argument("--raster-pairs", type=float, default=None, help="links in view above "
                    "which the page rasterises them itself (SC.RASTER_PAIRS; inf: never)")
    ap.add_argument("--screenshot", default=None, help="write a PNG of the page at the end")
    a = ap.parse_args()
    from playwright.sync_api import sync_playwright

    from swarmcomm.configure import make_config
    from swarmcomm.view.record import record_trial

    w, h = (int(x) for x in a.size.split("x"))
    server = None
    t = time.perf_counter()
    if a.mode == "file":
        from swarmcomm.view.page import write_html

        rec = record_trial(make_config(a.task, model=a.model, N=a.N, steps=a.steps), 1)
        url = write_html(rec, Path(tempfile.mkdtemp()) / "trial.html").as_uri()
    else:
        import uvicorn

        from swarmcomm.view.server import bind, create_app

        app = create_app({"task": a.task, "model": a.model, "N": a.N, "steps": a.steps})
        sock = bind("127.0.0.1", 0)
        url = f"http://127.0.0.1:{sock.getsockname()[1]}/"
        server = uvicorn.Server(uvicorn.Config(app, log_level="warning"))
        threading.Thread(target=server.run, kwargs={"sockets": [sock]}, daemon=True).start()
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path="/usr/bin/chromium", headless=True,
                                     args=ARGS)
        page = browser.new_page(viewport={"width": w, "height": h})
        page.goto(url)
        page.wait_for_function("window.viewer && viewer.trial", timeout=600_000)
        print(f"{a.mode}: {a.task}, {a.model}, N = {a.N}, {a.steps} steps: ready in "
              f"{time.perf_counter() - t:.1f} s (trial and page)")
        if a.all_links:
            for m in page.evaluate("viewer.trial.json.models"):
                page.evaluate("(m) => { const c = document.getElementById('links-' + m); "
                              "if (!c.checked && !c.disabled) c.click(); }", m)
        if a.no_links:
            page.evaluate("document.getElementById('links-' + viewer.trial.json.model).click()")
        if a.select:
            page.evaluate("viewer.select(0)")
        if a.raster_pairs is not None:
            page.evaluate(f"SC.RASTER_PAIRS = {a.raster_pairs if a.raster_pairs < 1e18 else 1e18}")
        page.select_option("#speed", "0")
        page.evaluate("viewer.play()")
        page.wait_for_timeout(1500)  # links of the first chunks arrive
        r = page.evaluate(COUNT % int(a.seconds * 1000))
        s = r["ms"] / 1000
        print(f"  {r['ticks'] / s:.1f} display frames/s, {r['draws'] / s:.1f} frames drawn/s, "
              f"{r['drawMs']:.1f} ms per drawn frame ({r['agents']} agents, {r['pairs']} links "
              f"drawn in the last frame), viewport {w}x{h}")
        if a.screenshot:
            page.screenshot(path=a.screenshot)
        browser.close()
    if server is not None:
        server.should_exit = True
    return 0


if __name__ == "__main__":
    sys.exit(main())
