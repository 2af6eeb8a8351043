"""The legend of a picture: one entry per label of what the frame shows, drawn as it is drawn.

A task names its glyphs (``label`` of :mod:`swarmcomm.glyphs`); the styles that
:mod:`swarmcomm.render` draws itself (agents, their tints, links, obstacles) are named here.
:func:`frame_entries` collects the labels of what one frame puts on screen, in drawing order
and deduplicated (glyphs of one label share one entry, overlaid as in the picture: the goal's
tinted disk, outline and star); :func:`merge` unites the entries of several frames (a row of
the figure of tasks, an animation); :func:`add_legend` draws them on an axes or a figure with
matplotlib proxy artists of the same colour, marker and shape, in as many columns as fit a
width. The picture's vocabulary is that of docs/model.md (N_i: the nodes agent i perceives).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from swarmcomm import glyphs
from swarmcomm.drawing import TRIANGLE, obstacles
from swarmcomm.tasks.base import get_task

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.artist import Artist
    from matplotlib.legend import Legend

    from swarmcomm.config import TrialConfig
    from swarmcomm.simulate import Frame

__all__ = ["AGENT_LABEL", "LINK_LABEL", "OBSTACLE_LABEL", "Entry", "Entries", "AGENTS",
           "GLYPHS", "LINKS", "OBSTACLES", "perceivers",
           "agent_colours", "frame_entries", "merge", "add_legend", "agent_proxy",
           "line_proxy", "disk_proxy"]

#: Labels of the styles render.py draws itself.
AGENT_LABEL = "agent (points along its heading)"
LINK_LABEL = "link: j in N_i"
OBSTACLE_LABEL = "obstacle"

#: Rank of an entry's kind: agents, then the task's glyphs, links, obstacles (a legend's order).
AGENTS, GLYPHS, LINKS, OBSTACLES = range(4)


@dataclass(frozen=True)
class Entry:
    """One legend entry: its kind's rank (:data:`AGENTS` ... :data:`OBSTACLES`) and the proxy
    artist(s) that draw it (several: overlaid in one handle, as in the picture)."""

    rank: int
    proxies: tuple[Any, ...]


#: label -> its entry.
Entries = dict[str, Entry]


def perceivers(frame: Frame) -> np.ndarray | None:
    """Agents that perceive a non-member body (the leader) in this frame's graph.

    Returns
    -------
    ndarray [N] bool, or None when the frame has no such body.
    """
    if frame.bodies is None or not len(frame.bodies):
        return None
    n = len(frame.pos)
    edges = np.asarray(frame.edges, np.int64).reshape(-1, 2)
    sees = np.zeros(n, bool)
    sees[edges[edges[:, 1] >= n, 0]] = True
    return sees


def agent_colours(frame: Frame, shapes: list[glyphs.Glyph]) -> np.ndarray:
    """Each agent's colour: :data:`~swarmcomm.glyphs.AGENT`, then the task's tints in order
    (informed ...), then :data:`~swarmcomm.glyphs.SEES` for those that perceive the
    non-member body.

    Returns
    -------
    ndarray [N] of str (matplotlib colours).
    """
    n = len(np.asarray(frame.pos).reshape(-1, 2))
    colours = np.full(n, glyphs.AGENT, dtype=object)
    for g in shapes:
        if isinstance(g, glyphs.Tint):
            colours[np.asarray(g.mask, bool).reshape(-1)[:n]] = g.colour
    sees = perceivers(frame)
    if sees is not None:
        colours[sees] = glyphs.SEES
    return colours


def agent_proxy(colour: str) -> Artist:
    """The legend's agent: the drawn triangle (:data:`~swarmcomm.drawing.TRIANGLE`)."""
    from matplotlib.lines import Line2D

    return Line2D([], [], marker=list(TRIANGLE), ms=8, mfc=colour, mec="black", mew=0.4,
                  ls="none")


def line_proxy(colour: str, *, lw: float = 1.0, alpha: float = 1.0, ls: str = "-") -> Artist:
    """The legend's link or line of sight: a short line."""
    from matplotlib.lines import Line2D

    return Line2D([], [], color=colour, lw=lw, alpha=alpha, ls=ls)


def disk_proxy(face: str, edge: str = "none", *, lw: float = 0.8, alpha: float = 1.0,
               ls: str = "-") -> Artist:
    """The legend's disk or ring: a circle filling the handle's height."""
    from matplotlib.patches import Circle

    return Circle((0.0, 0.0), 1.0, fc=face, ec=edge, lw=lw, alpha=alpha, ls=ls)


def _glyph_proxy(g: glyphs.Glyph) -> Artist:
    from matplotlib.lines import Line2D

    if isinstance(g, glyphs.Disk):
        return disk_proxy(g.face, g.edge, lw=g.lw, alpha=g.alpha)
    if isinstance(g, glyphs.Ring):
        return disk_proxy("none", g.colour, lw=g.lw, alpha=g.alpha,
                          ls="--" if g.dashed else "-")
    if isinstance(g, glyphs.Marker):
        return Line2D([], [], marker=g.marker, color=g.colour, ms=min(g.size, 9.0),
                      mec=g.edge, mew=g.edge_width, ls="none")
    return agent_proxy(g.colour)


def _shown(g: glyphs.Glyph, n: int) -> bool:
    if isinstance(g, glyphs.Tint):
        return bool(np.asarray(g.mask, bool).reshape(-1)[:n].any())
    return len(np.asarray(g.xy, float).reshape(-1, 2)) > 0


def frame_entries(frame: Frame, config: TrialConfig, *, links: bool = True,
                  shapes: list[glyphs.Glyph] | None = None) -> Entries:
    """The legend entries of what :func:`swarmcomm.render.draw_frame` puts on screen.

    Parameters
    ----------
    frame
        A recorded :class:`~swarmcomm.simulate.Frame`.
    config
        The trial's configuration (its task names the glyphs and the non-member body).
    links
        Whether the links are drawn.
    shapes
        The task's glyphs of this frame, when the caller has them (default: asked of the task).

    Returns
    -------
    Entries
        label -> entry, in order: the agents' colours present, the task's labelled glyphs
        present, the links, the links to the non-member body, the obstacles.
    """
    task = get_task(config.task)
    if shapes is None:
        shapes = task.glyphs(frame.task, config) if frame.task else []
    n = len(np.asarray(frame.pos).reshape(-1, 2))
    body = getattr(task, "body_name", "body")
    names = {glyphs.AGENT: AGENT_LABEL, glyphs.SEES: f"has the {body} in N_i"}
    for g in shapes:
        if isinstance(g, glyphs.Tint) and g.label:
            names[g.colour] = g.label
    out: Entries = {}
    present = set(agent_colours(frame, shapes).tolist())
    for colour in dict.fromkeys([glyphs.AGENT] + [g.colour for g in shapes
                                                   if isinstance(g, glyphs.Tint)]
                                + [glyphs.SEES]):
        if colour in present and names.get(colour):
            out.setdefault(names[colour], Entry(AGENTS, (agent_proxy(colour),)))
    drawn = sorted((g for g in shapes if not isinstance(g, glyphs.Tint) and g.label
                    and _shown(g, n)), key=lambda g: g.z)
    for g in drawn:
        had = out.get(g.label, Entry(GLYPHS, ())).proxies
        out[g.label] = Entry(GLYPHS, had + (_glyph_proxy(g),))
    edges = np.asarray(frame.edges, np.int64).reshape(-1, 2)
    n_bodies = 0 if frame.bodies is None else len(frame.bodies)
    if links and (edges[:, 1] < n).any():
        out[LINK_LABEL] = Entry(LINKS, (line_proxy(glyphs.LINK, alpha=0.8),))
    if links and ((edges[:, 1] >= n) & (edges[:, 1] < n + n_bodies)).any():
        out[f"link to the {body}"] = Entry(LINKS, (line_proxy(glyphs.LEADER_LINK, alpha=0.8),))
    if len(obstacles(frame)):
        out[OBSTACLE_LABEL] = Entry(OBSTACLES, (disk_proxy(glyphs.OBSTACLE, "#6e6e6e"),))
    return out


def merge(*entries: Entries) -> Entries:
    """The union of several frames' entries, deduplicated by label (the first entry wins),
    ordered by kind (agents, glyphs, links, obstacles) and then as first seen."""
    out: Entries = {}
    for e in entries:
        for label, entry in e.items():
            out.setdefault(label, entry)
    return dict(sorted(out.items(), key=lambda item: item[1].rank))


def _circle(legend, orig_handle, xdescent, ydescent, width, height, fontsize):
    from matplotlib.patches import Circle

    return Circle((width / 2 - xdescent, height / 2 - ydescent), min(width, height) / 2)


def _handler_map() -> dict:
    from matplotlib.legend_handler import HandlerPatch, HandlerTuple
    from matplotlib.patches import Circle

    return {tuple: HandlerTuple(ndivide=1, pad=0.0), Circle: HandlerPatch(patch_func=_circle)}


def add_legend(parent: Any, entries: Entries, *, width: float | None = None,
               fontsize: float = 8.0, **style: Any) -> Legend | None:
    """Draw ``entries`` as a legend of ``parent`` (an Axes or a Figure).

    Parameters
    ----------
    parent
        :class:`~matplotlib.axes.Axes` or :class:`~matplotlib.figure.Figure`.
    entries
        label -> entry (:func:`frame_entries`, :func:`merge`), drawn in that order.
    width
        Widest the legend may be, display pixels: it takes as many columns as fit (balanced
        over its rows); None: one row.
    fontsize
        Label size, pt.
    **style
        Passed to ``parent.legend`` (``loc``, ``bbox_to_anchor``, ``frameon`` ...).

    Returns
    -------
    The legend, None when there are no entries.
    """
    if not entries:
        return None
    labels = list(entries)
    handles = [e.proxies[0] if len(e.proxies) == 1 else tuple(e.proxies)
               for e in entries.values()]
    fig = getattr(parent, "figure", None) or parent
    style = {"handlelength": 1.6, "handleheight": 1.2, "handletextpad": 0.5,
             "columnspacing": 1.4, "borderpad": 0.4, "framealpha": 0.9, **style}
    ncol = len(labels)
    while True:
        leg = parent.legend(handles, labels, ncol=ncol, fontsize=fontsize,
                            handler_map=_handler_map(), **style)
        if width is None or ncol == 1:
            return leg
        wide = leg.get_window_extent(fig.canvas.get_renderer()).width
        if wide <= width:
            return leg
        leg.remove()
        fit = max(1, min(ncol - 1, int(ncol * width / wide)))
        rows = math.ceil(len(labels) / fit)
        ncol = min(fit, math.ceil(len(labels) / rows))
