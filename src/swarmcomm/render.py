"""Rendering trials: PNG snapshots, GIF / MP4 animations and the figure of tasks.

One concern: drawing a trial; what a task draws is declared by the task
(:mod:`swarmcomm.glyphs`), named in the legend by :mod:`swarmcomm.legend`, and drawn with the
primitives of :mod:`swarmcomm.drawing`.

Everything draws on a :class:`matplotlib.figure.Figure` with its own Agg canvas (never pyplot),
so rendering neither needs a display nor changes the backend or state of other matplotlib users.

- :func:`draw_frame` draws one recorded :class:`~swarmcomm.simulate.Frame` on an axes: agents as
  oriented triangles, links, obstacles, targets, the goal / rally point, informed agents, the
  predator or the leader, the arena walls.
- :func:`render` writes a trial's recorded frames by the file's suffix: ``.png`` (one frame),
  ``.gif`` (Pillow) or ``.mp4`` (ffmpeg, where it is installed).
- :func:`frames_for` says which iterations to record for a render.
- :func:`figure_tasks` (in :mod:`swarmcomm.figure_tasks`, importable from here) writes a
  sheet like the study's figure of tasks: one row per task, one column per communication
  model, every panel at the same iteration.

Examples
--------
>>> from swarmcomm.simulate import simulate
>>> from swarmcomm.render import frames_for, render
>>> r = simulate("goal", model="visual", seed=1, N=30, steps=100,
...              record=frames_for(100, at=60))
>>> render(r, "/tmp/goal.png", at=60)  # doctest: +SKIP
"""

from __future__ import annotations

import math
import shutil
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from swarmcomm import glyphs
from swarmcomm import legend as legend_mod
from swarmcomm.config import ConfigError, TrialConfig
from swarmcomm.drawing import draw_glyphs, pair_segments, polyline, triangles
from swarmcomm.drawing import obstacles as _obstacles
from swarmcomm.files import atomic_file
from swarmcomm.tasks.base import get_task

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.axes import Axes

    from swarmcomm.simulate import Frame, TrialResult

__all__ = ["draw_frame", "render", "frames_for", "view_of", "SUFFIXES"]

#: File suffixes :func:`render` writes.
SUFFIXES = (".png", ".gif", ".mp4")

# Colours: the palette of swarmcomm.glyphs (one place), under the names the drawing uses.
_AGENT = glyphs.AGENT
_INFORMED = glyphs.INFORMED
_SEES = glyphs.SEES
_LINK = glyphs.LINK
_LEADER_LINK = glyphs.LEADER_LINK
_OBSTACLE = glyphs.OBSTACLE
_FOUND = glyphs.FOUND
_NOT_FOUND = glyphs.NOT_FOUND
_GOAL = glyphs.GOAL
_RALLY = glyphs.RALLY
_PREDATOR = glyphs.PREDATOR
_LEADER = glyphs.LEADER

#: Triangle tip distance: at least this multiple of the body radius (1.2: about true size) ...
_BODY_SCALE = 1.2
#: ... and at least this many screen pixels (so agents stay visible in a whole-arena view).
_MIN_PX = 4.5


# --------------------------------------------------------------------------------------------
# one frame


def _bounds(config: TrialConfig) -> tuple[float, float, float, float]:
    return 0.0, float(config.arena.width), 0.0, float(config.arena.height)


def _task_glyphs(frame: Frame, config: TrialConfig) -> list[glyphs.Glyph]:
    return get_task(config.task).glyphs(frame.task, config) if frame.task else []


def _links(frame: Frame, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Line segments of the graph: (agent-agent, one per unordered pair; agent-leader)."""
    edges = np.asarray(frame.edges, np.int64).reshape(-1, 2)
    if not len(edges):
        return np.zeros((0, 2, 2)), np.zeros((0, 2, 2))
    nodes = frame.pos if frame.bodies is None else np.vstack([frame.pos, frame.bodies])
    inner = edges[edges[:, 1] < n]
    if len(inner):
        lo, hi = inner.min(axis=1), inner.max(axis=1)
        keys = np.unique(lo * (n + 1) + hi)
        inner = np.column_stack([keys // (n + 1), keys % (n + 1)])
    outer = edges[(edges[:, 1] >= n) & (edges[:, 1] < len(nodes))]
    return pair_segments(nodes, inner), pair_segments(nodes, outer)


def view_of(frames: Frame | Sequence[Frame], config: TrialConfig, *, pad: float = 0.15,
            min_extent: float | None = None) -> tuple[float, float, float, float]:
    """A square region of interest ``(x0, x1, y0, y1)``: the swarm's bounding box over the
    frames plus the task's point entities (goal / rally point, predator, leader, centre),
    padded by ``pad`` of its extent (at least 2 r_a), at least ``min_extent`` wide (default
    a fifth of the arena), at most the arena, and kept inside the arena where it fits."""
    frames = [frames] if not isinstance(frames, Sequence) else list(frames)
    if not frames:
        raise ConfigError("view_of needs at least one frame")
    pts = []
    for f in frames:
        pts.append(np.asarray(f.pos, float).reshape(-1, 2))
        pts.append(glyphs.view_points(_task_glyphs(f, config)))
    allp = np.vstack(pts)
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    x0, x1, y0, y1 = _bounds(config)
    arena = max(x1 - x0, y1 - y0)
    ext = float(max(hi - lo))
    ext = ext + 2 * max(pad * ext, 2 * config.zones.r_a)
    ext = min(max(ext, arena / 5 if min_extent is None else min_extent), arena)
    c = (lo + hi) / 2
    out = []
    for ci, a0, a1 in ((c[0], x0, x1), (c[1], y0, y1)):
        if ext >= a1 - a0:  # wider than the arena on this axis: centre the arena
            ci = (a0 + a1) / 2
        v0, v1 = ci - ext / 2, ci + ext / 2
        if ext < a1 - a0:  # shift inside the arena
            shift = max(a0 - v0, 0.0) - max(v1 - a1, 0.0)
            v0, v1 = v0 + shift, v1 + shift
        out += [v0, v1]
    return out[0], out[1], out[2], out[3]


def _status(frame: Frame, config: TrialConfig) -> str:
    """The task's short note for the title (targets found, agents informed ...)."""
    return get_task(config.task).status(frame.task, frame) if frame.task else ""


def draw_frame(ax: Axes, frame: Frame, config: TrialConfig, *, links: bool = True,
               title: str | None = None,
               view: tuple[float, float, float, float] | None = None,
               ticks: bool = True, legend: bool = False) -> Axes:
    """Draw one recorded iteration on a matplotlib axes.

    Parameters
    ----------
    ax
        The axes to draw on (cleared by the caller for animations).
    frame
        A :class:`~swarmcomm.simulate.Frame` of the trial.
    config
        The trial's configuration (arena, body radius, model, task).
    links
        Draw the neighbour links (one thin line per linked pair; links to the leader in its
        colour).
    title
        Axes title; default ``"<task> · <model> · t=<t>"`` and the task's state.
    view
        Region to show ``(x0, x1, y0, y1)``; default the whole arena. Marker sizes follow it.
    ticks
        Show the coordinate ticks.
    legend
        Draw the frame's legend (:func:`swarmcomm.legend.frame_entries`: every label of what
        it shows) outside the axes, to its right; pictures that place it themselves
        (:func:`render`, the figure of tasks) leave this False.

    Returns
    -------
    The axes.

    Agents are triangles pointing along their heading (blue; informed agents orange, agents
    that perceive the leader magenta), obstacles grey disks, targets green when found and
    hollow red when not, the goal (yellow) or rally point (teal) a disk of its radius, the
    predator a red disk with an ``x`` and a dashed ring of r_a (the reach of its push), the
    leader a gold star, the disperse centre a ``+``, the arena walls a black rectangle.
    """
    from matplotlib.collections import PatchCollection, PolyCollection
    from matplotlib.patches import Circle, Rectangle

    x0, x1, y0, y1 = _bounds(config)
    vx0, vx1, vy0, vy1 = (x0, x1, y0, y1) if view is None else view
    extent = max(vx1 - vx0, vy1 - vy0)
    body = float(config.swarm.body_radius)
    box = ax.get_position().transformed(ax.figure.transFigure)  # the axes' box, pixels
    px = max(min(box.width, box.height), 50.0)
    size = max(_BODY_SCALE * body, _MIN_PX * extent / px)
    pos = np.asarray(frame.pos, float).reshape(-1, 2)
    head = np.asarray(frame.head, float).reshape(-1)
    n = len(pos)

    ax.set_facecolor("white")
    ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, lw=1.2, ec="black",
                           zorder=0.5))

    shapes = _task_glyphs(frame, config)
    draw_glyphs(ax, shapes, size)

    # obstacles
    obs = _obstacles(frame)
    if len(obs):
        ax.add_collection(PatchCollection(
            [Circle(o[:2], o[2]) for o in obs], fc=_OBSTACLE, ec="#6e6e6e", lw=0.8, zorder=2))

    # links
    if links:
        inner, outer = _links(frame, n)
        # dense graphs (visual, large N) get fainter lines so the agents stay readable
        dense = len(inner) / (3.0 * max(n, 1))
        lw = 0.5 if dense <= 1 else 0.35
        alpha = 0.45 if dense <= 1 else max(0.12, 0.45 / math.sqrt(dense))
        # one path per colour (NaN-separated segments): far faster than a LineCollection
        if len(inner):
            ax.add_line(polyline(inner, color=_LINK, lw=lw, alpha=alpha, zorder=4))
        if len(outer):
            ax.add_line(polyline(outer, color=_LEADER_LINK, lw=0.7, alpha=0.6, zorder=4))

    # agents: the task's tints (informed ...), then those that perceive the leader
    if n:
        colours = legend_mod.agent_colours(frame, shapes)
        ax.add_collection(PolyCollection(triangles(pos, head, size), facecolors=list(colours),
                                         edgecolors="black", linewidths=0.25, zorder=5))
    if legend:
        legend_mod.add_legend(ax, legend_mod.frame_entries(frame, config, links=links,
                                                           shapes=shapes),
                              loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)

    ax.set_xlim(vx0, vx1)
    ax.set_ylim(vy0, vy1)
    ax.set_aspect("equal", adjustable="box")
    if ticks:
        ax.tick_params(labelsize=7, length=2)
    else:
        ax.set_xticks([])
        ax.set_yticks([])
    if title is None:
        note = _status(frame, config)
        title = f"{config.task} · {config.comm.model} · t={frame.t}" + (f" · {note}" if note
                                                                         else "")
    if title:
        ax.set_title(title, fontsize=9)
    return ax


# --------------------------------------------------------------------------------------------
# files


def ffmpeg_path() -> str:
    """The ffmpeg executable for ``.mp4``: ``ffmpeg`` on PATH, else the one the optional
    ``imageio-ffmpeg`` package ships (``pip install "swarmcomm[mp4]"``); :class:`ConfigError`
    when there is neither."""
    found = shutil.which("ffmpeg")
    if found is None:
        try:
            import imageio_ffmpeg

            found = imageio_ffmpeg.get_ffmpeg_exe()
        except (ImportError, RuntimeError):
            found = None
    if found is None:
        raise ConfigError("rendering .mp4 needs ffmpeg: install it on PATH or "
                          "`pip install \"swarmcomm[mp4]\"`, or render to .gif")
    return found


def frames_for(steps: int, *, at: int | None = None, max_frames: int = 100,
               path: str | Path | None = None, animate: bool | None = None) -> list[int]:
    """The iterations to record (``simulate(..., record=...)``) for a render.

    A snapshot (``path`` ending in ``.png``, or ``animate=False``) needs ``[at]``, or
    ``[steps]`` when ``at`` is None. An animation (``path`` ending in ``.gif`` / ``.mp4``, or
    ``animate=True``) needs up to ``max_frames`` evenly spaced iterations from 0 to ``at``
    (default ``steps``), both included. When neither ``path`` nor ``animate`` says which, the
    animation's list is returned: it contains ``at`` (or ``steps``), so :func:`render` can
    write either kind from it.

    >>> frames_for(200, at=50, path="x.png")
    [50]
    >>> frames_for(200, path="x.png")
    [200]
    >>> frames_for(10, max_frames=4)
    [0, 3, 7, 10]
    """
    steps = int(steps)
    if steps < 0:
        raise ConfigError(f"steps must be >= 0, got {steps}")
    if at is not None and not 0 <= int(at) <= steps:
        raise ConfigError(f"at must be in [0, steps={steps}], got {at}")
    if path is not None:
        suffix = Path(path).suffix.lower()
        if suffix not in SUFFIXES:
            raise ConfigError(f"cannot render to {Path(path).name!r}: the suffix must be one "
                              f"of {', '.join(SUFFIXES)}")
        if animate is None:
            animate = suffix != ".png"
        if suffix == ".mp4":
            ffmpeg_path()  # refuse before the trial is simulated
    end = steps if at is None else int(at)
    if animate is False:
        return [end]
    if max_frames < 2:
        raise ConfigError(f"max_frames must be >= 2 for an animation, got {max_frames}")
    count = min(int(max_frames), end + 1)
    return sorted({int(round(x)) for x in np.linspace(0, end, count)})


def _figure(px: int, dpi: int = 100):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(px / dpi, px / dpi), dpi=dpi, facecolor="white")
    FigureCanvasAgg(fig)
    return fig


def _find(frames: list[Frame], at: int) -> Frame:
    for f in frames:
        if f.t == at:
            return f
    ts = [f.t for f in frames]
    shown = ts if len(ts) <= 12 else ts[:5] + ["..."] + ts[-5:]
    raise ConfigError(f"iteration {at} was not recorded (recorded: {shown}); "
                      f"simulate(..., record=frames_for(steps, at={at}))")


def _canvas_image(fig):
    from PIL import Image

    fig.canvas.draw()
    rgba = np.asarray(fig.canvas.buffer_rgba())
    return Image.fromarray(rgba[..., :3].copy())


def render(result: TrialResult, path: str | Path, *, at: int | None = None, fps: float = 20,
           size: int = 800, links: bool = True, zoom: bool = False) -> Path:
    """Write a trial's recorded frames to ``path``, by its suffix.

    Parameters
    ----------
    result
        A trial simulated with ``record=frames_for(steps, ...)``.
    path
        ``.png``: the frame of iteration ``at`` (default the last recorded); ``.gif``: an
        animation of every recorded frame (up to ``at`` when given), written with Pillow;
        ``.mp4``: the same through ffmpeg (only where ``ffmpeg`` is on PATH).
    at
        Iteration shown (png) or last iteration of the animation; it must have been recorded.
    fps
        Frames per second of an animation.
    size
        Image width and height, pixels.
    links
        Draw the neighbour links.
    zoom
        Show the region of interest (:func:`view_of` over the frames shown) instead of the
        whole arena.

    Returns
    -------
    The path written.

    Raises
    ------
    ConfigError
        Unknown suffix, nothing or not that iteration recorded, ffmpeg missing for ``.mp4``.

    The legend below the arena names everything the frames show (one legend for an
    animation: the union over its frames).
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in SUFFIXES:
        raise ConfigError(f"cannot render to {path.name!r}: the suffix must be one of "
                          f"{', '.join(SUFFIXES)}")
    if not fps > 0:
        raise ConfigError(f"fps must be > 0, got {fps}")
    size = int(size)
    if size < 64:
        raise ConfigError(f"size must be >= 64 px, got {size}")
    frames = sorted(result.frames, key=lambda f: f.t)
    if not frames:
        raise ConfigError("the trial recorded no frames: simulate(..., "
                          "record=frames_for(steps, ...)) before rendering")
    ffmpeg = ffmpeg_path() if suffix == ".mp4" else None
    if suffix == ".png":
        shown = [frames[-1] if at is None else _find(frames, int(at))]
    else:
        if at is not None:
            _find(frames, int(at))
            frames = [f for f in frames if f.t <= int(at)]
        shown = frames
    cfg = result.config
    view = view_of(shown, cfg) if zoom else None
    fig = _figure(size)
    # the legend of everything the frames show, in a strip below the arena (never over it)
    entries = legend_mod.merge(*(legend_mod.frame_entries(f, cfg, links=links) for f in shown))
    leg = legend_mod.add_legend(fig, entries, width=0.96 * size, loc="lower center",
                                bbox_to_anchor=(0.5, 0.005), frameon=False)
    top = leg.get_window_extent(fig.canvas.get_renderer()).y1 if leg else 0.0
    bottom = max((top + (20 if suffix == ".png" else 6)) / size, 0.05)  # room for the ticks
    side = 0.93 - bottom
    ax = fig.add_axes((0.07 + (0.88 - side) / 2, bottom, side, side))

    drawn: list[Any] = []

    def draw(f: Frame) -> None:
        # remove the previous frame's artists rather than ax.clear(): the axes, its ticks and
        # labels are built once (a 2x speed-up for animations)
        for artist in drawn:
            artist.remove()
        before = set(map(id, ax.get_children()))
        draw_frame(ax, f, cfg, links=links, view=view, ticks=suffix == ".png")
        drawn[:] = [a for a in ax.get_children() if id(a) not in before]

    with atomic_file(path) as tmp:  # a killed render leaves no fragment
        if suffix == ".png":
            draw(shown[0])
            fig.savefig(tmp, dpi=fig.dpi, facecolor="white")
        elif suffix == ".gif":
            from PIL import Image

            images = []
            for f in shown:
                draw(f)
                images.append(_canvas_image(fig).quantize(
                    colors=128, method=Image.Quantize.FASTOCTREE, dither=Image.Dither.NONE))
            images[0].save(tmp, save_all=True, append_images=images[1:],
                           duration=max(int(round(1000 / fps)), 20), loop=0, disposal=1)
        else:
            import matplotlib
            from matplotlib.animation import FFMpegWriter

            with matplotlib.rc_context({"animation.ffmpeg_path": ffmpeg}):
                writer = FFMpegWriter(fps=fps, codec="h264", extra_args=["-pix_fmt", "yuv420p"])
                with writer.saving(fig, str(tmp), dpi=fig.dpi):
                    for f in shown:
                        draw(f)
                        writer.grab_frame(facecolor="white")
    return path


# --------------------------------------------------------------------------------------------
# the figure of tasks: swarmcomm.figure_tasks (imported here on first use)


def __getattr__(name: str) -> Any:
    if name == "figure_tasks":
        from swarmcomm.figure_tasks import figure_tasks

        return figure_tasks
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
