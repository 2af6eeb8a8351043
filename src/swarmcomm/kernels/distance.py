"""Compiled pairwise distances of point sets (the dispersion metric's mean pairwise distance)."""

from __future__ import annotations

import math

from numba import njit

__all__ = ["condensed_distances"]


@njit(cache=True)
def condensed_distances(p, out):
    """Euclidean distances of every pair i < j, in row-major pair order.

    Parameters
    ----------
    p : [N, 2] float64
        Points, px.
    out : [N (N - 1) / 2] float64
        Receives ``|p_i - p_j|`` for (0, 1), (0, 2), ..., (1, 2), ...: the condensed order of
        ``scipy.spatial.distance.pdist``, with the same float operations (difference, squares
        summed in coordinate order, square root), so the two agree bit for bit.
    """
    n = p.shape[0]
    q = 0
    for i in range(n):
        xi = p[i, 0]
        yi = p[i, 1]
        for j in range(i + 1, n):
            dx = xi - p[j, 0]
            dy = yi - p[j, 1]
            out[q] = math.sqrt(dx * dx + dy * dy)
            q += 1
