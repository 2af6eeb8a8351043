"""Drawing primitives shared by the pictures: agent triangles, link polylines, task glyphs.

:mod:`swarmcomm.render` (frames of a trial, the figure of tasks) and
:mod:`swarmcomm.figure_models` (the figure of communication models) draw with these, so an agent
or a link looks the same in every picture. Coordinates are arena pixels (px) throughout.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from swarmcomm import glyphs

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.axes import Axes
    from matplotlib.lines import Line2D

    from swarmcomm.simulate import Frame

__all__ = ["triangles", "polyline", "draw_glyphs", "obstacles", "pair_segments",
           "TRIANGLE"]

#: The agent's triangle in units of its drawn size, heading along +x: the tip 1 ahead, the
#: back corners 0.7 behind and 0.6 to either side (also the legend's agent marker).
TRIANGLE = ((1.0, 0.0), (-0.7, 0.6), (-0.7, -0.6))


def triangles(pos: np.ndarray, head: np.ndarray, size: float) -> np.ndarray:
    """Triangle vertices pointing along each heading.

    Parameters
    ----------
    pos : ndarray [N, 2], px
    head : ndarray [N], rad
    size : float
        Tip distance from the centre, px.

    Returns
    -------
    ndarray [N, 3, 2], px: tip, then the two back corners (:data:`TRIANGLE`).
    """
    h = np.column_stack([np.cos(head), np.sin(head)])
    p = np.column_stack([-h[:, 1], h[:, 0]])
    (ta, _), (ba, bp), _ = TRIANGLE
    tip = pos + ta * size * h
    back = pos + ba * size * h
    return np.stack([tip, back + bp * size * p, back - bp * size * p], axis=1)


def polyline(segments: np.ndarray, **style: Any) -> Line2D:
    """One Line2D drawing segments [E, 2, 2] px (separated by NaN): far faster than a
    LineCollection for thousands of links."""
    from matplotlib.lines import Line2D

    segments = np.asarray(segments, float).reshape(-1, 2, 2)
    gap = np.full((len(segments), 1, 2), np.nan)
    xy = np.concatenate([segments, gap], axis=1).reshape(-1, 2)
    return Line2D(xy[:, 0], xy[:, 1], solid_capstyle="butt", **style)


def pair_segments(pos: np.ndarray, pairs: np.ndarray) -> np.ndarray:
    """Segments [E, 2, 2] px joining the nodes of ``pairs`` [E, 2] (indices into ``pos``
    [M, 2] px)."""
    pairs = np.asarray(pairs, np.int64).reshape(-1, 2)
    return np.stack([pos[pairs[:, 0]], pos[pairs[:, 1]]], axis=1).reshape(-1, 2, 2)


def obstacles(frame: Frame) -> np.ndarray:
    """The frame's obstacles [K, 3] (x, y, radius px; drawn as grey disks): its ``obstacles``,
    else its occluders; a task's other occluders (the predator) it draws itself."""
    occ = frame.obstacles if frame.obstacles is not None else frame.occluders
    occ = np.asarray(occ, float).reshape(-1, 3)
    return occ[occ[:, 2] > 0]


def draw_glyphs(ax: Axes, shapes: Sequence[glyphs.Glyph], size: float) -> None:
    """Draw a task's disks, rings and markers, each at its own z-order (tints colour the
    agents: the caller's).

    Parameters
    ----------
    ax
        The axes.
    shapes
        The task's glyphs (:mod:`swarmcomm.glyphs`).
    size
        The agents' drawn size, px: a disk is at least ``min_size`` times it.
    """
    from matplotlib.collections import PatchCollection
    from matplotlib.patches import Circle

    for g in shapes:
        if isinstance(g, glyphs.Tint):
            continue
        xy = np.asarray(g.xy, float).reshape(-1, 2)
        if not len(xy):
            continue
        if isinstance(g, glyphs.Disk):
            r = max(float(g.radius), g.min_size * size)
            ax.add_collection(PatchCollection([Circle(p, r) for p in xy], fc=g.face, ec=g.edge,
                                              lw=g.lw, alpha=g.alpha, zorder=g.z))
        elif isinstance(g, glyphs.Ring):
            ax.add_collection(PatchCollection([Circle(p, float(g.radius)) for p in xy],
                                              fc="none", ec=g.colour, lw=g.lw, alpha=g.alpha,
                                              ls="--" if g.dashed else "-", zorder=g.z))
        elif isinstance(g, glyphs.Marker):
            ax.plot(xy[:, 0], xy[:, 1], marker=g.marker, color=g.colour, ms=g.size,
                    mec=g.edge, mew=g.edge_width, zorder=g.z, linestyle="none")
