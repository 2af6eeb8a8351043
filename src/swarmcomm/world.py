"""The arena and random placement of obstacles, task entities and agents.

Every draw comes from the ``numpy.random.Generator`` of the trial (see
:func:`swarmcomm.kernels.rng.trial_generator`); candidates are drawn in vectorised blocks and
accepted in order by a compiled kernel, so placement is deterministic and costs no Python loop
per agent.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from swarmcomm.config import ConfigError

__all__ = ["place_disks", "place_in_disk", "far_point"]


@njit(cache=True)
def _accept(cands, radius, placed, n_placed, keep, gap, n_want):
    """Accept candidates in order that keep ``gap`` clear of every placed disk and keep-out.

    ``placed`` [P, 2] holds disks of radius ``radius``; ``keep`` [K, 3] rows (x, y, r).
    Returns the new number of placed disks.
    """
    for c in range(cands.shape[0]):
        if n_placed >= n_want:
            break
        x = cands[c, 0]
        y = cands[c, 1]
        ok = True
        for k in range(keep.shape[0]):
            dx = x - keep[k, 0]
            dy = y - keep[k, 1]
            lim = keep[k, 2] + radius + gap
            if dx * dx + dy * dy < lim * lim:
                ok = False
                break
        if ok:
            lim = 2.0 * radius + gap
            for q in range(n_placed):
                dx = x - placed[q, 0]
                dy = y - placed[q, 1]
                if dx * dx + dy * dy < lim * lim:
                    ok = False
                    break
        if ok:
            placed[n_placed, 0] = x
            placed[n_placed, 1] = y
            n_placed += 1
    return n_placed


def _place(gen: np.random.Generator, n: int, radius: float, draw, keep: np.ndarray, gap: float,
           what: str, tries: int = 200) -> np.ndarray:
    placed = np.zeros((n, 2))
    count = 0
    keep = np.ascontiguousarray(keep, np.float64).reshape(-1, 3)
    for _ in range(tries):
        if count >= n:
            break
        count = _accept(draw(gen, max(64, 2 * (n - count))), radius, placed, count, keep, gap, n)
    if count < n:
        raise ConfigError(f"could not place {n} {what} without overlap; lower the count or "
                          f"enlarge the arena", field=what)
    return placed


def place_disks(gen: np.random.Generator, n: int, radius: float, width: float, height: float,
                keep: np.ndarray, gap: float, wall_gap: float, what: str = "obstacles") -> np.ndarray:
    """``n`` disks of ``radius`` (px), uniform in the arena, not overlapping each other or ``keep``.

    Returns
    -------
    ndarray [n, 3]
        Rows of (x, y, radius).
    """
    if n == 0:
        return np.zeros((0, 3))
    lo = radius + wall_gap

    def draw(g, m):
        return np.column_stack([g.uniform(lo, width - lo, m), g.uniform(lo, height - lo, m)])

    if width - 2 * lo <= 0 or height - 2 * lo <= 0:
        raise ConfigError(f"{what} of radius {radius} do not fit in the arena", field=what)
    xy = _place(gen, n, radius, draw, keep, gap, what)
    return np.column_stack([xy, np.full(n, radius)])


def place_in_disk(gen: np.random.Generator, n: int, center: tuple[float, float], radius: float,
                  body_radius: float, keep: np.ndarray) -> np.ndarray:
    """``n`` agent positions uniform in a disk, bodies not overlapping, clear of ``keep``.

    Returns
    -------
    ndarray [n, 2], px
    """
    cx, cy = center

    def draw(g, m):
        r = radius * np.sqrt(g.uniform(0.0, 1.0, m))
        a = g.uniform(0.0, 2 * math.pi, m)
        return np.column_stack([cx + r * np.cos(a), cy + r * np.sin(a)])

    return _place(gen, n, body_radius, draw, keep, 0.0, "agents")


def far_point(gen: np.random.Generator, width: float, height: float, origin: tuple[float, float],
              min_dist: float, margin: float) -> tuple[float, float]:
    """A uniform point of the arena (``margin`` from the walls) at least ``min_dist`` from origin."""
    for _ in range(1000):
        x = gen.uniform(margin, width - margin)
        y = gen.uniform(margin, height - margin)
        if math.hypot(x - origin[0], y - origin[1]) >= min_dist:
            return float(x), float(y)
    raise ConfigError("no point far enough from the start fits in the arena", field="width")
