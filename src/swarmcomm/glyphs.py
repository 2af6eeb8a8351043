"""What a task draws: simple shapes in arena coordinates, and the palette they use.

A task returns a list of glyphs from its ``glyphs`` hook (as a VMAS scenario does from
``extra_render``); :mod:`swarmcomm.render` draws them with the agents, links and obstacles, so
render.py knows no task. Sizes are in px; ``min_size`` keeps a glyph visible in a
whole-arena view (a multiple of the agents' drawn size). ``label`` names what a glyph shows in
the picture's legend (:mod:`swarmcomm.legend`): glyphs of one label share one legend entry,
drawn as the glyphs are; a glyph without a label has no entry.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Disk", "Ring", "Marker", "Tint", "Glyph", "AGENT", "INFORMED", "SEES", "LINK",
           "LEADER_LINK", "OBSTACLE", "FOUND", "NOT_FOUND", "GOAL", "RALLY", "PREDATOR",
           "LEADER"]

# The palette: colour-blind-friendly where it matters (informed / plain / sees the leader).
AGENT = "#1f4e9c"
INFORMED = "#f28e00"
SEES = "#c2188b"
LINK = "#5a6b7d"
LEADER_LINK = "#c2188b"
OBSTACLE = "#9e9e9e"
FOUND = "#2e9d3a"
NOT_FOUND = "#d62728"
GOAL = "#f5c518"
RALLY = "#1aa198"
PREDATOR = "#d62728"
LEADER = "#ffc107"


@dataclass(frozen=True)
class Disk:
    """Filled (or hollow, ``face="none"``) disks of one radius at ``xy`` [K, 2] px."""

    xy: np.ndarray
    radius: float
    face: str
    edge: str = "none"
    lw: float = 0.8
    alpha: float = 1.0
    z: float = 3.0
    min_size: float = 0.0
    in_view: bool = False  # keep it inside a zoomed view
    label: str = ""


@dataclass(frozen=True)
class Ring:
    """Circle outlines of one radius at ``xy`` [K, 2] px."""

    xy: np.ndarray
    radius: float
    colour: str
    lw: float = 0.9
    dashed: bool = False
    alpha: float = 1.0
    z: float = 3.0
    in_view: bool = False
    label: str = ""


@dataclass(frozen=True)
class Marker:
    """A matplotlib marker (``*``, ``+``, ``x``, ``o`` ...) at ``xy`` [K, 2] px, ``size`` pt."""

    xy: np.ndarray
    marker: str
    colour: str
    size: float = 10.0
    edge: str = "black"
    edge_width: float = 0.5
    z: float = 3.0
    in_view: bool = False
    label: str = ""


@dataclass(frozen=True)
class Tint:
    """Colour the agents of ``mask`` [N] bool (later tints win)."""

    mask: np.ndarray
    colour: str
    label: str = ""


Glyph = Disk | Ring | Marker | Tint


def view_points(glyphs: list[Glyph]) -> np.ndarray:
    """[K, 2] px: the points a zoomed view must contain (glyphs marked ``in_view``, with their
    radius)."""
    pts = [np.zeros((0, 2))]
    for g in glyphs:
        if isinstance(g, Tint) or not g.in_view:
            continue
        xy = np.asarray(g.xy, float).reshape(-1, 2)
        r = getattr(g, "radius", 0.0)
        pts += [xy - r, xy + r]
    return np.vstack(pts)
