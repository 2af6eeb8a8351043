"""The contact resolution as it was before its fast path (commit 52390b6): the oracle that
:func:`swarmcomm.kernels.contact.resolve_trial` must equal bit for bit.

Every sweep's candidate pairs come from a fresh cell grid, and every agent is tested against
every solid disk in every sweep.

The kernel's constants (SKIN, SLACK) are read at every call and passed in, not compiled in as
globals: numba's cache keys a compiled function on its own file only, so a constant changed in
``swarmcomm.kernels.contact`` would otherwise leave a stale oracle in this file's cache.
"""

import math

import numpy as np
from numba import njit

from swarmcomm.kernels import contact
from swarmcomm.kernels.contact import (
    _moved_beyond,
    _pair_overlap,
    _solid_overlap,
    pair_direction,
)
from swarmcomm.kernels.neighbors import _grid


@njit(cache=True)
def _candidates(pos, d_min, skin, pi_, pj_):
    """Candidate pairs (i < j, |p_i - p_j| < d_min + skin) in lexicographic order.

    Fills ``pi_``, ``pj_`` and returns the number of pairs; when that exceeds their length,
    the lists are truncated and the caller must grow them and call again.
    """
    n = pos.shape[0]
    # The neighbour kernels' grid: cells of side >= d_min + skin (larger for a sparse swarm,
    # never more than about 4 N cells), so the 3 x 3 block around a body holds every candidate.
    _, _, _, nx, ny, cell, start, order = _grid(pos, n, d_min + skin)
    lim2 = (d_min + skin) * (d_min + skin)
    cap = pi_.shape[0]
    count = 0
    for i in range(n):
        cx = cell[i] % nx
        cy = cell[i] // nx
        first = count
        for gy in range(max(cy - 1, 0), min(cy + 1, ny - 1) + 1):
            for gx in range(max(cx - 1, 0), min(cx + 1, nx - 1) + 1):
                g = gy * nx + gx
                for s in range(start[g], start[g + 1]):
                    j = order[s]
                    if j <= i:
                        continue
                    dx = pos[j, 0] - pos[i, 0]
                    dy = pos[j, 1] - pos[i, 1]
                    d2 = dx * dx + dy * dy
                    if d2 >= lim2:
                        continue
                    if count < cap:
                        # Insertion keeps row i sorted by j (the cells give j in no fixed order).
                        q = count
                        while q > first and pj_[q - 1] > j:
                            pj_[q] = pj_[q - 1]
                            q -= 1
                        pj_[q] = j
                        pi_[count] = i
                    count += 1
    return count


def resolve_trial_plain(pos: np.ndarray, solids: np.ndarray, width: float, height: float,
                        body_r: float, max_sweeps: int, tol: float) -> float:
    """Remove the overlaps of one trial, in place.

    Parameters
    ----------
    pos : [N, 2] float64, px
        Agent positions after the move (updated in place).
    solids : [K, 3] float64
        Disks (x, y, radius) that do not yield: obstacles, leader, predator. Radius 0 means
        absent (a predator that has left the arena).
    width, height, body_r : float, px
    max_sweeps : int
        Cap on the number of sweeps.
    tol : float, px
        Overlap depth accepted as contact.

    Returns
    -------
    float
        The deepest overlap left (px): at most ``tol`` unless the cap was reached.
    """
    return _resolve_plain(pos, solids, float(width), float(height), float(body_r),
                          int(max_sweeps), float(tol), contact.SKIN * body_r,
                          contact.SLACK * body_r)


@njit(cache=True)
def _resolve_plain(pos, solids, width, height, body_r, max_sweeps, tol, skin, slack):
    """:func:`resolve_trial_plain` with the kernel's skin and slack (px) passed in."""
    n = pos.shape[0]
    if n == 0:
        return 0.0
    d_min = 2.0 * body_r
    lo_x = body_r
    hi_x = width - body_r
    lo_y = body_r
    hi_y = height - body_r
    pi_ = np.empty(8 * n, np.int64)
    pj_ = np.empty(8 * n, np.int64)
    ref = pos.copy()
    count = _candidates(pos, d_min, skin, pi_, pj_)
    touch2 = (d_min - tol) * (d_min - tol)
    sweep = 0
    while True:
        if count > pi_.shape[0] or _moved_beyond(pos, ref, 0.5 * skin):
            if count > pi_.shape[0]:
                pi_ = np.empty(2 * count, np.int64)
                pj_ = np.empty(2 * count, np.int64)
            count = _candidates(pos, d_min, skin, pi_, pj_)
            ref[:] = pos
            continue
        if sweep >= max_sweeps:
            break
        sweep += 1
        moved = False
        for q in range(count):
            i = pi_[q]
            j = pj_[q]
            dx = pos[j, 0] - pos[i, 0]
            dy = pos[j, 1] - pos[i, 1]
            d2 = dx * dx + dy * dy
            if d2 >= touch2:  # no overlap deeper than tol: contact
                continue
            d = math.sqrt(d2)
            if d > 0.0:
                ux = dx / d
                uy = dy / d
            else:
                ux, uy = pair_direction(i, j)
            half = 0.5 * (d_min + slack - d)
            pos[i, 0] -= half * ux
            pos[i, 1] -= half * uy
            pos[j, 0] += half * ux
            pos[j, 1] += half * uy
            moved = True
        for i in range(n):
            x = pos[i, 0]
            y = pos[i, 1]
            for k in range(solids.shape[0]):
                if solids[k, 2] <= 0.0:
                    continue
                dx = x - solids[k, 0]
                dy = y - solids[k, 1]
                reach = solids[k, 2] + body_r
                d2 = dx * dx + dy * dy
                if d2 < (reach - tol) * (reach - tol):
                    d = math.sqrt(d2)
                    if d > 0.0:
                        ux = dx / d
                        uy = dy / d
                    else:
                        ux, uy = pair_direction(i, n + k)
                    x = solids[k, 0] + ux * (reach + slack)
                    y = solids[k, 1] + uy * (reach + slack)
                    moved = True
            if x < lo_x or x > hi_x or y < lo_y or y > hi_y:
                x = min(max(x, lo_x), hi_x)
                y = min(max(y, lo_y), hi_y)
                moved = True
            pos[i, 0] = x
            pos[i, 1] = y
        if not moved:  # a sweep that found nothing to do: every overlap is within tol
            break
    return max(_pair_overlap(pos, pi_, pj_, count, d_min),
               _solid_overlap(pos, solids, width, height, body_r))
