"""Rendering: PNG snapshots of every task, GIF / MP4 animations, the figure of tasks."""

from __future__ import annotations

import math
import sys
from dataclasses import replace

import matplotlib
import numpy as np
import pytest
from PIL import Image

from swarmcomm import figure_tasks as ft
from swarmcomm import glyphs
from swarmcomm import render as rd
from swarmcomm.config import ConfigError
from swarmcomm.configure import make_config
from swarmcomm.legend import (
    AGENT_LABEL,
    LINK_LABEL,
    OBSTACLE_LABEL,
    agent_colours,
    frame_entries,
    perceivers,
)
from swarmcomm.render import draw_frame, ffmpeg_path, figure_tasks, frames_for, render, view_of
from swarmcomm.simulate import Frame, simulate
from swarmcomm.tasks.base import get_task, names

SIZE = 400

#: task -> (model, steps, iteration shown, zoom, colour of its entities in the picture)
CASES = {
    "targets": ("metric", 60, 60, False, rd._NOT_FOUND),
    "goal": ("visual", 60, 40, True, rd._GOAL),
    "rally": ("topological", 60, 40, True, rd._RALLY),
    "disperse": ("metric", 60, 30, False, rd._OBSTACLE),
    "avoid": ("metric", 60, 40, True, rd._PREDATOR),
    "follow": ("visual", 60, 40, True, rd._LEADER),
    "flock": ("topological", 60, 60, True, None),
}


def _rgb(hex_colour: str) -> np.ndarray:
    return np.array(matplotlib.colors.to_rgb(hex_colour)) * 255


def _pixels(path) -> np.ndarray:
    with Image.open(path) as im:
        return np.asarray(im.convert("RGB"), float)


def _count_near(px: np.ndarray, hex_colour: str, tol: float = 25.0) -> int:
    return int((np.linalg.norm(px - _rgb(hex_colour), axis=-1) < tol).sum())


def _assert_nontrivial(px: np.ndarray) -> None:
    assert px.std() > 10, "the picture is (nearly) blank"
    colours = np.unique(px.reshape(-1, 3).astype(np.uint8), axis=0)
    assert len(colours) > 20, f"only {len(colours)} distinct colours"


def _entity_pixels(frame: Frame, cfg, colour: str, view) -> int:
    """Pixels of ``colour`` that the task's entities add: the frame drawn with, less without,
    its task dict and occluders (the same view)."""
    counts = []
    for f in (frame, replace(frame, task={}, occluders=np.zeros((0, 3)),
                             obstacles=np.zeros((0, 3)))):
        fig, ax = _axes(SIZE)
        draw_frame(ax, f, cfg, view=view, title="")
        fig.canvas.draw()
        counts.append(_count_near(np.asarray(fig.canvas.buffer_rgba())[..., :3].astype(float),
                                  colour))
    return counts[0] - counts[1]


@pytest.mark.parametrize("task", sorted(CASES))
def test_png_of_every_task(task, tmp_path):
    model, steps, at, zoom, colour = CASES[task]
    r = simulate(task, model=model, seed=2, N=30, steps=steps,
                 record=frames_for(steps, at=at, path="x.png"))
    assert [f.t for f in r.frames] == [at]
    out = render(r, tmp_path / f"{task}.png", at=at, size=SIZE, zoom=zoom)
    assert out == tmp_path / f"{task}.png" and out.exists()
    with Image.open(out) as im:
        assert im.format == "PNG" and im.size == (SIZE, SIZE)
    px = _pixels(out)
    _assert_nontrivial(px)
    agents = sum(_count_near(px, c) for c in (rd._AGENT, rd._INFORMED, rd._SEES))
    assert agents > 100, "agents not visible"
    if colour is not None:
        view = view_of(r.frames, r.config) if zoom else None
        added = _entity_pixels(r.frames[0], r.config, colour, view)
        assert added > 30, f"{task}: its entities ({colour}) are not visible ({added} px)"


def test_png_defaults_to_the_last_recorded_frame_and_whole_arena(tmp_path):
    r = simulate("goal", model="metric", seed=1, N=20, steps=30, record=[10, 30])
    out = render(r, tmp_path / "last.png", size=300)
    with Image.open(out) as im:
        assert im.size == (300, 300)
    _assert_nontrivial(_pixels(out))


def test_gif_has_every_recorded_frame(tmp_path):
    steps = 40
    rec = frames_for(steps, max_frames=8, path="x.gif")
    assert rec[0] == 0 and rec[-1] == steps and len(rec) == 8
    r = simulate("avoid", model="visual", seed=3, N=25, steps=steps, record=rec)
    out = render(r, tmp_path / "a.gif", fps=10, size=SIZE)
    with Image.open(out) as im:
        assert im.format == "GIF" and im.size == (SIZE, SIZE)
        assert im.n_frames == len(rec) > 1
        im.seek(im.n_frames - 1)
        _assert_nontrivial(np.asarray(im.convert("RGB"), float))
    # ``at`` ends the animation there
    out = render(r, tmp_path / "b.gif", at=rec[3], size=200)
    with Image.open(out) as im:
        assert im.n_frames == 4


def _has_ffmpeg() -> bool:
    try:
        ffmpeg_path()
    except ConfigError:
        return False
    return True


@pytest.mark.skipif(not _has_ffmpeg(), reason="neither ffmpeg nor imageio-ffmpeg installed")
def test_mp4_with_ffmpeg(tmp_path):
    r = simulate("flock", seed=1, N=15, steps=20, record=frames_for(20, max_frames=5))
    out = render(r, tmp_path / "f.mp4", size=200, fps=5)
    assert out.exists() and out.stat().st_size > 1000


def test_mp4_without_ffmpeg_is_a_clear_error(tmp_path, monkeypatch, capsys):
    r = simulate("flock", seed=1, N=10, steps=10, record=[0, 10])
    monkeypatch.setattr(rd.shutil, "which", lambda name: None)
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)  # the optional package absent
    with pytest.raises(ConfigError, match="ffmpeg"):
        render(r, tmp_path / "f.mp4")
    assert not (tmp_path / "f.mp4").exists()
    # The command refuses before it simulates anything.
    from swarmcomm.cli import main

    assert main(["simulate", "--steps", "100000", "--render", str(tmp_path / "g.mp4")]) == 2
    assert "ffmpeg" in capsys.readouterr().err


def test_unrecorded_iteration_unknown_suffix_and_no_frames(tmp_path):
    r = simulate("flock", seed=1, N=10, steps=20, record=[0, 20])
    with pytest.raises(ConfigError, match="iteration 7 was not recorded"):
        render(r, tmp_path / "x.png", at=7)
    with pytest.raises(ConfigError, match="not recorded"):
        render(r, tmp_path / "x.gif", at=7)
    with pytest.raises(ConfigError, match="suffix"):
        render(r, tmp_path / "x.jpg")
    with pytest.raises(ConfigError, match="fps"):
        render(r, tmp_path / "x.gif", fps=0)
    bare = simulate("flock", seed=1, N=10, steps=5)
    with pytest.raises(ConfigError, match="no frames"):
        render(bare, tmp_path / "x.png")
    assert list(tmp_path.iterdir()) == []


def test_frames_for():
    assert frames_for(200, path="a.png") == [200]
    assert frames_for(200, at=50, path="a.PNG") == [50]
    assert frames_for(200, at=50, animate=False) == [50]
    gif = frames_for(1000, path="a.gif")
    assert len(gif) == 100 and gif[0] == 0 and gif[-1] == 1000 and gif == sorted(set(gif))
    assert frames_for(5, path="a.gif") == [0, 1, 2, 3, 4, 5]
    assert frames_for(300, at=120, max_frames=5, path="a.mp4") == [0, 30, 60, 90, 120]
    # no suffix given: the animation's list, which also holds the snapshot's iteration
    assert 50 in frames_for(200, at=50) and frames_for(200)[-1] == 200
    for bad in ({"at": 201}, {"at": -1}, {"path": "a.jpg"}, {"max_frames": 1}):
        with pytest.raises(ConfigError):
            frames_for(200, **bad)


def test_figure_tasks_sheet(tmp_path):
    out = figure_tasks(tmp_path / "sheet.png", models=("metric", "visual"),
                       tasks=("targets", "avoid"), N=20, steps=80, panel=200)
    with Image.open(out) as im:
        _assert_sheet_size(im.size, panel=200, cols=2, rows=2)
    _assert_nontrivial(_pixels(out))
    with pytest.raises(ConfigError):
        figure_tasks(tmp_path / "sheet.gif")


def _assert_sheet_size(size, *, panel: int, cols: int, rows: int) -> None:
    """``panel * cols`` wide, ``(panel + strip) * rows`` high: a legend strip below each row
    of 20 to 80 px (one to three lines of labels)."""
    w, h = size
    assert w == panel * cols
    strip, rest = divmod(h - panel * rows, rows)
    assert rest == 0 and 20 <= strip <= 80, size


def test_figure_tasks_defaults(tmp_path):
    (tmp_path / "fig").mkdir()  # outputs never create their folder (swarmcomm.files)
    out = figure_tasks(tmp_path / "fig" / "tasks.png")
    with Image.open(out) as im:
        _assert_sheet_size(im.size, panel=400, cols=3, rows=6)  # the study's six tasks
    px = _pixels(out)
    _assert_nontrivial(px)
    for colour in (rd._NOT_FOUND, rd._GOAL, rd._RALLY, rd._PREDATOR, rd._LEADER, rd._AGENT):
        assert _count_near(px, colour) > 30


# ---------------------------------------------------------------- draw_frame on synthetic frames


def _axes(px: int = 400):
    fig = rd._figure(px)
    return fig, fig.add_axes((0.05, 0.05, 0.9, 0.9))


def test_triangles_point_along_the_heading():
    cfg = make_config("flock", N=3)
    pos = np.array([[100.0, 100.0], [500.0, 500.0], [900.0, 200.0]])
    head = np.array([0.0, math.pi / 2, -3 * math.pi / 4])
    frame = Frame(t=0, pos=pos, head=head, edges=np.array([[0, 1], [1, 0], [2, 1]]),
                  bodies=None, occluders=np.zeros((0, 3)))
    fig, ax = _axes()
    draw_frame(ax, frame, cfg)
    polys = [c for c in ax.collections if type(c).__name__ == "PolyCollection"]
    assert len(polys) == 1
    tris = np.array([p.vertices[:3] for p in polys[0].get_paths()])
    assert tris.shape == (3, 3, 2)
    for k in range(3):
        centre = tris[k].mean(axis=0)
        v = tris[k, 0] - pos[k]  # the tip is ahead of the agent
        assert np.allclose(v / np.linalg.norm(v), [math.cos(head[k]), math.sin(head[k])])
        assert np.linalg.norm(centre - pos[k]) < np.linalg.norm(v)
    # (0, 1) and (1, 0) are one link: two line segments in all
    xy = ax.lines[0].get_xydata()
    assert np.isfinite(xy).all(axis=1).sum() == 4
    assert ax.get_xlim() == (0.0, 1000.0) and ax.get_ylim() == (0.0, 1000.0)


def test_predator_is_not_drawn_as_an_obstacle_and_leader_links_highlight():
    cfg = make_config("avoid", N=2)
    frame = Frame(t=5, pos=np.array([[400.0, 400.0], [410.0, 400.0]]), head=np.zeros(2),
                  edges=np.zeros((0, 2), int), bodies=None,
                  occluders=np.array([[450.0, 400.0, 3.0], [200.0, 200.0, 30.0]]),
                  task={"predator": np.array([450.0, 400.0]), "body": 3.0, "present": True},
                  obstacles=np.array([[200.0, 200.0, 30.0]]))
    obs = rd._obstacles(frame)
    assert obs.tolist() == [[200.0, 200.0, 30.0]]
    fig, ax = _axes()
    draw_frame(ax, frame, cfg)
    patches = [c for c in ax.collections if type(c).__name__ == "PatchCollection"]
    grey = [c for c in patches if len(c.get_facecolor()) and np.allclose(
        c.get_facecolor()[0][:3], matplotlib.colors.to_rgb(rd._OBSTACLE))]
    assert len(grey) == 1 and len(grey[0].get_paths()) == 1  # the one obstacle
    red = [c for c in patches if len(c.get_facecolor()) and np.allclose(
        c.get_facecolor()[0][:3], matplotlib.colors.to_rgb(rd._PREDATOR))]
    assert len(red) == 1 and len(red[0].get_paths()) == 1  # the predator, once
    box = red[0].get_paths()[0].get_extents()
    assert np.allclose([box.x0 + box.x1, box.y0 + box.y1], [900.0, 800.0], atol=1.0)
    # follow: agents with the leader (node N) in N_i are the highlighted ones
    leader = np.array([[420.0, 400.0]])
    frame = Frame(t=5, pos=np.array([[400.0, 400.0], [410.0, 400.0], [800.0, 800.0]]),
                  head=np.zeros(3), edges=np.array([[1, 3], [0, 1], [1, 0]]), bodies=leader,
                  occluders=np.zeros((0, 3)),
                  task={"leader": leader[0], "body": 3.0, "sees": np.zeros(3, bool)})
    assert perceivers(frame).tolist() == [False, True, False]
    assert "see leader 1/3" in rd._status(frame, make_config("follow", N=3))
    fig, ax = _axes()
    draw_frame(ax, frame, make_config("follow", N=3), title="x")
    assert ax.get_title() == "x"
    colours = [c for c in ax.collections if type(c).__name__ == "PolyCollection"][0]
    face = colours.get_facecolors()
    assert np.allclose(face[1][:3], matplotlib.colors.to_rgb(rd._SEES))
    assert np.allclose(face[0][:3], matplotlib.colors.to_rgb(rd._AGENT))


def test_view_of_is_square_holds_the_swarm_and_goal_and_stays_inside():
    cfg = make_config("goal", N=3)
    frame = Frame(t=0, pos=np.array([[100.0, 120.0], [130.0, 100.0], [160.0, 140.0]]),
                  head=np.zeros(3), edges=np.zeros((0, 2), int), bodies=None,
                  occluders=np.zeros((0, 3)),
                  task={"goal": np.array([400.0, 300.0]), "goal_radius": 50.0,
                        "informed": np.zeros(3, bool)})
    x0, x1, y0, y1 = view_of(frame, cfg)
    assert math.isclose(x1 - x0, y1 - y0)
    assert x0 >= 0 and y0 >= 0 and x1 <= 1000 and y1 <= 1000
    assert x0 <= 100 and x1 >= 450 and y0 <= 100 and y1 >= 350
    assert x1 - x0 < 1000
    # a view wider than the arena is the arena
    spread = Frame(t=0, pos=np.array([[1.0, 1.0], [999.0, 999.0]]), head=np.zeros(2),
                   edges=np.zeros((0, 2), int), bodies=None, occluders=np.zeros((0, 3)))
    assert view_of(spread, cfg) == (0.0, 1000.0, 0.0, 1000.0)


def test_render_leaves_the_matplotlib_backend_alone(tmp_path):
    before = matplotlib.get_backend()
    r = simulate("flock", seed=1, N=10, steps=10, record=[10])
    render(r, tmp_path / "x.png", size=200)
    assert matplotlib.get_backend() == before


def test_figure_tasks_cli_options_and_formats(tmp_path, capsys):
    from PIL import Image

    from swarmcomm.cli import main

    out = tmp_path / "sheet.png"
    assert main(["figure", "tasks", "--tasks", "avoid", "--models", "metric,visual", "--N", "20",
                 "--at", "20", "--format", "png,svg", "--dpi", "50", "--out", str(out)]) == 0
    w, h = Image.open(out).size  # 2 x 1 panels of 400 px at 100 -> 50 dpi, and the legend
    assert w == 400 and 200 + 10 <= h <= 200 + 40
    assert out.with_suffix(".svg").stat().st_size > 0
    assert main(["figure", "tasks", "--tasks", "nosuch", "--out", str(out)]) == 2
    assert main(["figure", "tasks", "--format", "bmp", "--out", str(out)]) == 2


# ---------------------------------------------------------------- legends


def _shown(g, n: int) -> bool:
    if isinstance(g, glyphs.Tint):
        return bool(np.asarray(g.mask, bool)[:n].any())
    return len(np.asarray(g.xy, float).reshape(-1, 2)) > 0


def _colours_of(g) -> set[str]:
    """The colours a glyph puts on screen (hex, lower case; "none" left out)."""
    if isinstance(g, glyphs.Disk):
        cs = {g.face, g.edge}
    elif isinstance(g, glyphs.Marker):
        cs = {g.colour, g.edge}
    else:
        cs = {g.colour}
    return {matplotlib.colors.to_hex(c) for c in cs if c != "none"}


def _proxy_colours(proxies) -> set[str]:
    out = set()
    for p in proxies:
        if isinstance(p, matplotlib.lines.Line2D):
            cs = [p.get_color(), p.get_markerfacecolor(), p.get_markeredgecolor()]
        else:
            cs = [p.get_facecolor(), p.get_edgecolor()]
        out |= {matplotlib.colors.to_hex(c) for c in cs
                if not (isinstance(c, str) and c == "none")
                and matplotlib.colors.to_rgba(c)[3] > 0}
    return out


#: task -> model of its legend test (visual: the follow task's leader is seen and linked)
LEGEND_MODELS = {"follow": "visual", "avoid": "metric", "targets": "topological"}


@pytest.mark.parametrize("task", names())
def test_every_glyph_on_screen_has_its_label_in_the_legend(task):
    spec = get_task(task)
    steps = 60
    r = simulate(task, model=LEGEND_MODELS.get(task, "visual"), seed=2, N=30, steps=steps,
                 record=[spec.sheet_at(make_config(task, N=30, steps=steps), steps)])
    frame, cfg = r.frames[0], r.config
    fig, ax = _axes()
    draw_frame(ax, frame, cfg, legend=True)
    leg = ax.get_legend()
    texts = [t.get_text() for t in leg.get_texts()]
    assert len(texts) == len(set(texts)), "a label twice"
    entries = frame_entries(frame, cfg)
    assert list(entries) == texts
    n = len(frame.pos)
    shapes = spec.glyphs(frame.task, cfg)
    expected = set()
    for g in shapes:
        if not _shown(g, n):
            continue
        assert g.label, f"{task}: a {type(g).__name__} of {_colours_of(g)} has no label"
        assert g.label in texts
        expected.add(g.label)
        if not isinstance(g, glyphs.Tint):  # drawn as it is drawn: same colours
            assert _colours_of(g) <= _proxy_colours(entries[g.label].proxies), g.label
    # every agent colour on screen: the agents, the task's tints, those seeing the leader
    tints = {g.colour: g.label for g in shapes if isinstance(g, glyphs.Tint)}
    for colour in set(agent_colours(frame, shapes).tolist()):
        label = {glyphs.AGENT: AGENT_LABEL, glyphs.SEES: "has the leader in N_i"}.get(
            colour, tints.get(colour))
        assert label in texts, f"{task}: agents of {colour} unnamed"
        assert matplotlib.colors.to_hex(colour) in _proxy_colours(entries[label].proxies)
        expected.add(label)
    edges = np.asarray(frame.edges).reshape(-1, 2)
    if (edges[:, 1] < n).any():
        expected.add(LINK_LABEL)
    if (edges[:, 1] >= n).any():
        expected.add("link to the leader")
    if len(rd._obstacles(frame)):
        expected.add(OBSTACLE_LABEL)
    assert set(texts) == expected  # nothing unnamed, nothing named that is not shown
    # outside the arena, to its right
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    assert leg.get_window_extent(renderer).x0 >= ax.get_window_extent(renderer).x1


def test_legend_labels_of_the_study_tasks():
    """Each task names what it draws (the labels a reader of the figure sees)."""
    want = {"targets": {"target found", "target not found"}, "goal": {"goal area",
            "informed agent"}, "rally": {"rally area", "informed agent"},
            "disperse": {"dispersion centre"}, "avoid": {"predator", "predator's reach (r_a)"},
            "follow": {"leader"}}
    for task, labels in want.items():
        cfg = make_config(task, N=10)
        r = simulate(task, seed=1, N=10, steps=5, record=[5])
        snap = dict(r.frames[0].task)
        if task == "targets":  # one found, one not
            snap["found"] = np.arange(len(snap["found"])) % 2 == 0
        if "informed" in snap:
            snap["informed"] = np.ones(10, bool)
        got = {g.label for g in get_task(task).glyphs(snap, cfg)}
        assert got == labels, task
    assert get_task("follow").body_name == "leader"


def _capture(monkeypatch, module, name):
    """Record the figures passed to / made by ``module.name``."""
    figs = []
    original = getattr(module, name)

    def spy(*args, **kwargs):
        out = original(*args, **kwargs)
        figs.append(out if name == "_figure" else args[0])
        return out

    monkeypatch.setattr(module, name, spy)
    return figs


def _clear_of_axes(fig, leg) -> None:
    """The legend inside the figure and clear of every axes (its title and ticks included)."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    box = leg.get_window_extent(renderer)
    assert box.x0 >= 0 and box.x1 <= fig.bbox.width and box.y0 >= 0
    for ax in fig.axes:
        other = ax.get_tightbbox(renderer)
        assert box.y1 <= other.y0 or box.y0 >= other.y1, "the legend overlaps a panel"


def test_render_draws_the_legend_below_the_arena(monkeypatch, tmp_path):
    figs = _capture(monkeypatch, rd, "_figure")
    r = simulate("follow", model="visual", seed=2, N=30, steps=40, record=[0, 20, 40])
    render(r, tmp_path / "f.png", size=SIZE)
    render(r, tmp_path / "f.gif", size=SIZE)
    for fig in figs:
        assert len(fig.legends) == 1
        _clear_of_axes(fig, fig.legends[0])
        texts = [t.get_text() for t in fig.legends[0].get_texts()]
        assert texts[0] == AGENT_LABEL and "leader" in texts
    # the animation's legend is the union over its frames: at least the snapshot's
    png, gif = ([t.get_text() for t in f.legends[0].get_texts()] for f in figs)
    assert set(png) <= set(gif)


def test_figure_tasks_has_a_legend_below_each_row(monkeypatch, tmp_path):
    figs = _capture(monkeypatch, ft, "write_figure")
    figure_tasks(tmp_path / "s.png", tasks=("avoid", "goal"), models=("metric", "visual"),
                 N=20, steps=60, panel=200)
    (fig,) = figs
    assert len(fig.legends) == 2 and len(fig.axes) == 4
    rows = [[t.get_text() for t in leg.get_texts()] for leg in fig.legends]
    assert {"predator", "predator's reach (r_a)"} <= set(rows[0])
    assert "goal area" in rows[1] and OBSTACLE_LABEL in rows[1]
    for leg in fig.legends:
        _clear_of_axes(fig, leg)
    # each legend sits below its own row, above the next
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    y = [leg.get_window_extent(renderer).y0 for leg in fig.legends]
    tops = [fig.axes[k].get_window_extent(renderer).y0 for k in (0, 2)]
    assert tops[1] < y[0] < tops[0] and y[1] < tops[1]
