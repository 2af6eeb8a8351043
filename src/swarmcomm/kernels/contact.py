"""Rigid bodies: compiled contact resolution after the synchronous move.

Agents are disks of radius ``body_r``. After every agent has moved (and the task entities with
them), overlaps are removed by repeated *sweeps* (docs/model.md section 2):

1. a cell grid over the bodies lists the candidate pairs ``i < j`` whose centres are closer
   than ``2 body_r + skin``. The list stays valid, and is reused, until some agent has moved by
   more than ``skin / 2`` since it was built: no other pair can overlap before then;
2. the sweeps repeat until one finds nothing to do (no overlap deeper than ``tol`` with another
   body, a solid or a wall: the state is then free of such overlaps) or ``max_sweeps`` sweeps
   have run; the deepest overlap left is then measured and returned;
3. the candidate pairs are visited in lexicographic order (Gauss-Seidel): a pair that overlaps
   *now* by more than ``tol`` is moved apart along its centre line, each body by half the
   overlap plus half the :data:`SLACK` (a coincident pair along a fixed direction derived from
   its indices);
4. every agent that overlaps a solid disk that does not yield (obstacles, the leader, the
   predator) by more than ``tol`` is projected out of it along the line from the disk's centre,
   and every agent is clamped inside the walls.

The result depends only on the positions, never on the grid (the grid only finds the candidate
pairs, all of them), so it is checked exactly against a plain-Python reference. When nothing
touches, a call costs one grid pass and one sweep per trial.

Fast path (equal bit for bit to the plain one, ``tests/reference/contact_plain.py``): the list
of step 1 is not rebuilt from a grid each time. A wider *superset* (pairs closer than
``2 body_r +`` :data:`WIDE` ``body_r``, in lexicographic order) is built from the grid once and
filtered by the exact test whenever step 1 asks for a new list; it holds every pair the exact
list can need while no agent has moved more than ``(WIDE - SKIN) body_r / 2`` since it was
built, else it is rebuilt. It is kept from one iteration's contact step to the next
(:class:`ContactCache`), since agents move a few pixels per iteration. Likewise each agent
keeps the solid disks within ``reach +`` :data:`WIDE` ``body_r`` of it when the call starts,
and tests only those while it stays within ``WIDE body_r / 2`` of that place (all of them
otherwise): a skipped disk provably cannot overlap it. The sweeps then visit the same pairs and
disks in the same order with the same arithmetic. The scalar parameters travel as one
:class:`ContactParams`, built once per batch.

Measured alternatives (issue 23, packed metric clusters at N = 200, about 35 sweeps and 5,100
pair projections per call): other pair orders (by x, alternating, by depth, outward from each
cluster's centre, or coloured into matchings so that a sweep's projections overlap in the
processor) need as many sweeps, and the colouring costs what its faster sweeps save;
over-relaxing each projection by 1.15 to 1.9 saves 10 to 40 % of the sweeps but pushes some
agents 5 to 9 px in one step (2.5 px at most without it) and spreads the cluster; projecting
onto the minimal-displacement solution with accumulated (clamped) pushes, and Jacobi sweeps,
need more sweeps; skipping pairs neither of whose agents moved since the previous sweep (exact)
skips too few to pay for the test; a skin of 1.0 saves a third of the list rebuilds, about 4 %
of the time.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from swarmcomm.kernels.neighbors import _grid

__all__ = ["resolve_batch", "resolve_trial", "ContactCache", "ContactParams", "contact_params",
           "pair_direction", "SKIN", "SLACK"]

#: Extra candidate distance, as a fraction of the body radius: pairs that come into contact
#: during a sweep (because a neighbour pushed them) are resolved in the same sweep.
SKIN = 0.5

#: Separation slack, as a fraction of the body radius: an overlapping pair is moved apart to
#: 2 body_r + SLACK body_r and an agent is pushed out of a solid disk of radius R to
#: R + body_r + SLACK body_r, so that the small overlaps its neighbours then cause are absorbed.
#: In a packed cluster of 200 it halves the sweeps needed (about 38 instead of 100 at 0.001);
#: the gap it leaves, 0.15 px for 3 px bodies, is invisible and far below every zone radius.
SLACK = 0.05

#: Skin of the superset pair list and of the per-agent solid lists, as a fraction of the body
#: radius (the fast path's only parameter; results do not depend on it).
WIDE = 4.0


class ContactParams(NamedTuple):
    """The contact step's parameters (docs/model.md section 2), built once per batch.

    ``width``, ``height`` (the arena), ``body_r`` (the body radius) and ``tol`` (the overlap
    depth accepted as contact) in px; ``max_sweeps`` caps the sweeps of one call. Build it with
    :func:`contact_params`, which fixes every field's type (a float given as an int would
    otherwise compile a second kernel).
    """

    width: float
    height: float
    body_r: float
    max_sweeps: int
    tol: float


def contact_params(width: float, height: float, body_r: float, max_sweeps: int,
                   tol: float) -> ContactParams:
    """The :class:`ContactParams` of these values (every field a float but ``max_sweeps``)."""
    return ContactParams(float(width), float(height), float(body_r), int(max_sweeps),
                         float(tol))


_GOLDEN = 0.6180339887498949
_SILVER = 0.4142135623730950


@njit(cache=True, inline="always")
def pair_direction(i, j):
    """Unit vector along which a coincident pair (or an agent at a solid's centre) separates.

    A fixed function of the indices, so the result is reproducible and unbiased in direction.
    """
    a = 2.0 * math.pi * ((i * _GOLDEN + j * _SILVER) % 1.0)
    return math.cos(a), math.sin(a)


@njit(cache=True)
def _pair_overlap(pos, pi_, pj_, count, d_min):
    """Deepest overlap of the candidate pairs, px."""
    deepest = 0.0
    for q in range(count):
        dx = pos[pj_[q], 0] - pos[pi_[q], 0]
        dy = pos[pj_[q], 1] - pos[pi_[q], 1]
        d2 = dx * dx + dy * dy
        if d2 < d_min * d_min:
            deepest = max(deepest, d_min - math.sqrt(d2))
    return deepest


@njit(cache=True)
def _moved_beyond(pos, ref, limit):
    """Whether some agent has moved farther than ``limit`` from ``ref``."""
    lim2 = limit * limit
    for i in range(pos.shape[0]):
        dx = pos[i, 0] - ref[i, 0]
        dy = pos[i, 1] - ref[i, 1]
        if dx * dx + dy * dy > lim2:
            return True
    return False


@njit(cache=True)
def _solid_overlap(pos, solids, width, height, body_r):
    """Deepest overlap of any agent with a wall or a solid disk (radius > 0), px."""
    deepest = 0.0
    for i in range(pos.shape[0]):
        x = pos[i, 0]
        y = pos[i, 1]
        deepest = max(deepest, body_r - x, x - (width - body_r), body_r - y,
                      y - (height - body_r))
        for k in range(solids.shape[0]):
            if solids[k, 2] <= 0.0:
                continue
            dx = x - solids[k, 0]
            dy = y - solids[k, 1]
            reach = solids[k, 2] + body_r
            d2 = dx * dx + dy * dy
            if d2 < reach * reach:
                deepest = max(deepest, reach - math.sqrt(d2))
    return deepest


@njit(cache=True)
def _superset(pos, reach, sptr, sidx):
    """Pairs i < j closer than ``reach``, as rows: ``sidx[sptr[i]:sptr[i + 1]]`` holds i's
    partners j in increasing order. Returns the number of pairs (``sidx`` is truncated when
    that exceeds its length: grow it and call again).

    The partners are found in increasing j (each j looks back at the nodes i < j of its 3 x 3
    cell block), so a stable counting sort by i leaves every row sorted.
    """
    n = pos.shape[0]
    _, _, _, nx, ny, cell, start, order = _grid(pos, n, reach, 16.0)
    xs = np.empty(n)
    ys = np.empty(n)
    for s in range(n):
        xs[s] = pos[order[s], 0]
        ys[s] = pos[order[s], 1]
    lim2 = reach * reach
    cap = sidx.shape[0]
    first = np.empty(cap, np.int64)  # the i of each pair, in order of discovery
    second = np.empty(cap, np.int64)
    rows = np.zeros(n + 1, np.int64)
    count = 0
    for j in range(n):
        cx = cell[j] % nx
        cy = cell[j] // nx
        xj = pos[j, 0]
        yj = pos[j, 1]
        for gy in range(max(cy - 1, 0), min(cy + 1, ny - 1) + 1):
            for g in range(gy * nx + max(cx - 1, 0), gy * nx + min(cx + 1, nx - 1) + 1):
                for s in range(start[g], start[g + 1]):
                    i = order[s]
                    if i >= j:  # a cell lists its nodes in increasing index
                        break
                    dx = xj - xs[s]
                    dy = yj - ys[s]
                    if dx * dx + dy * dy >= lim2:
                        continue
                    if count < cap:
                        first[count] = i
                        second[count] = j
                        rows[i + 1] += 1
                    count += 1
    if count > cap:
        return count
    for i in range(n):
        rows[i + 1] += rows[i]
    sptr[:] = rows
    for q in range(count):
        i = first[q]
        sidx[rows[i]] = second[q]
        rows[i] += 1
    return count


@njit(cache=True)
def _filter(pos, sptr, sidx, lim, pi_, pj_):
    """The exact candidate list (pairs closer than ``lim``, lexicographic) from the superset."""
    lim2 = lim * lim
    count = 0
    for i in range(pos.shape[0]):
        xi = pos[i, 0]
        yi = pos[i, 1]
        for s in range(sptr[i], sptr[i + 1]):
            j = sidx[s]
            dx = pos[j, 0] - xi
            dy = pos[j, 1] - yi
            if dx * dx + dy * dy < lim2:
                pi_[count] = i
                pj_[count] = j
                count += 1
    return count


@njit(cache=True)
def _near_solids(pos, solids, body_r, wide, kptr, kidx):
    """Per agent, the solid disks (radius > 0) within ``reach + wide`` of it, in order."""
    count = 0
    kptr[0] = 0
    for i in range(pos.shape[0]):
        for k in range(solids.shape[0]):
            if solids[k, 2] <= 0.0:
                continue
            dx = pos[i, 0] - solids[k, 0]
            dy = pos[i, 1] - solids[k, 1]
            reach = solids[k, 2] + body_r + wide
            if dx * dx + dy * dy < reach * reach:
                kidx[count] = k
                count += 1
        kptr[i + 1] = count


@njit(cache=True, inline="always")
def _push_out(x, y, solids, k, i, n, body_r, slack, tol):
    """Project (x, y) out of solid k when it overlaps deeper than tol; -> (x, y, moved)."""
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
        return solids[k, 0] + ux * (reach + slack), solids[k, 1] + uy * (reach + slack), True
    return x, y, False


@njit(cache=True)
def resolve_trial(pos, solids, width, height, body_r, max_sweeps, tol):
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
    n = pos.shape[0]
    prm = ContactParams(float(width), float(height), float(body_r), int(max_sweeps),
                        float(tol))
    ref0 = np.empty((n, 2))
    sptr = np.empty(n + 1, np.int64)
    sidx = np.empty(16 * n, np.int64)
    left, _, _ = _resolve(pos, solids, prm, ref0, sptr, sidx, False)
    return left


@njit(cache=True)
def _resolve(pos, solids, prm, ref0, sptr, sidx, valid):
    """:func:`resolve_trial` with the superset kept between calls.

    ``prm`` is a :class:`ContactParams`. ``ref0`` [N, 2], ``sptr`` [N + 1] and ``sidx`` [cap]
    hold the superset of an earlier call (``valid``) and where the agents were when it was
    built; it is reused while no agent has moved more than ``(WIDE - SKIN) body_r / 2`` from
    there, whatever happened in between, and rebuilt into them otherwise. Returns (deepest
    overlap left, whether ``ref0``, ``sptr`` and ``sidx`` now hold a valid superset, the
    superset size it needed: larger than ``cap`` when it did not fit and was built in scratch
    space instead).
    """
    n = pos.shape[0]
    if n == 0:
        return 0.0, False, 0
    width = prm.width
    height = prm.height
    body_r = prm.body_r
    max_sweeps = prm.max_sweeps
    tol = prm.tol
    d_min = 2.0 * body_r
    skin = SKIN * body_r
    slack = SLACK * body_r
    wide = WIDE * body_r
    sup = d_min + 1.001 * wide  # a margin over rounding for the validity bound below
    lo_x = body_r
    hi_x = width - body_r
    lo_y = body_r
    hi_y = height - body_r
    n_k = solids.shape[0]
    keep = 0.5 * (wide - skin)
    # The superset of the candidate pairs (kept from the last call while it holds).
    n_sup = sptr[n] if valid else 0
    if not valid or _moved_beyond(pos, ref0, keep):
        n_sup = _superset(pos, sup, sptr, sidx)
        ref0[:] = pos
        if n_sup > sidx.shape[0]:
            valid = False
            sidx = np.empty(2 * n_sup, np.int64)
            n_sup = _superset(pos, sup, sptr, sidx)
        else:
            valid = True
    need = n_sup
    # Each agent's nearby solids, listed where the agents are now (solids may have moved).
    refk = pos.copy()
    kptr = np.empty(n + 1, np.int64)
    kidx = np.empty(max(n * n_k, 1), np.int64)
    _near_solids(pos, solids, body_r, wide, kptr, kidx)
    ks_lim2 = (0.5 * wide) * (0.5 * wide)
    pi_ = np.empty(max(n_sup, 1), np.int64)
    pj_ = np.empty(max(n_sup, 1), np.int64)
    ref = pos.copy()
    count = _filter(pos, sptr, sidx, d_min + skin, pi_, pj_)
    touch2 = (d_min - tol) * (d_min - tol)
    sweep = 0
    while True:
        if _moved_beyond(pos, ref, 0.5 * skin):
            if _moved_beyond(pos, ref0, keep):
                n_sup = _superset(pos, sup, sptr, sidx)
                if n_sup > sidx.shape[0]:
                    valid = False
                    sidx = np.empty(2 * n_sup, np.int64)
                    n_sup = _superset(pos, sup, sptr, sidx)
                need = max(need, n_sup)
                if n_sup > pi_.shape[0]:
                    pi_ = np.empty(n_sup, np.int64)
                    pj_ = np.empty(n_sup, np.int64)
                ref0[:] = pos
            if _moved_beyond(pos, refk, 0.5 * wide):
                refk[:] = pos
                _near_solids(pos, solids, body_r, wide, kptr, kidx)
            count = _filter(pos, sptr, sidx, d_min + skin, pi_, pj_)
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
            if n_k > 0:
                # The agent's nearby solids while it stays near where they were listed (a
                # disk not listed is then farther than reach + wide / 2); all of them else.
                k = 0
                s = kptr[i]
                while True:
                    ex = x - refk[i, 0]
                    ey = y - refk[i, 1]
                    if ex * ex + ey * ey >= ks_lim2:
                        break
                    if s >= kptr[i + 1]:
                        k = n_k
                        break
                    k = kidx[s]
                    s += 1
                    x, y, hit = _push_out(x, y, solids, k, i, n, body_r, slack, tol)
                    moved = moved or hit
                    k += 1
                for kk in range(k, n_k):
                    if solids[kk, 2] <= 0.0:
                        continue
                    x, y, hit = _push_out(x, y, solids, kk, i, n, body_r, slack, tol)
                    moved = moved or hit
            if x < lo_x or x > hi_x or y < lo_y or y > hi_y:
                x = min(max(x, lo_x), hi_x)
                y = min(max(y, lo_y), hi_y)
                moved = True
            pos[i, 0] = x
            pos[i, 1] = y
        if not moved:  # a sweep that found nothing to do: every overlap is within tol
            break
    left = max(_pair_overlap(pos, pi_, pj_, count, d_min),
               _solid_overlap(pos, solids, width, height, body_r))
    return left, valid, need


class ContactCache:
    """Each trial's superset pair list, kept from one contact step to the next.

    Agents move at most a few pixels per iteration, so a superset built at one step usually
    holds at the next (:func:`_resolve` checks, and rebuilds it when not). The results do not
    depend on the cache: a fresh one gives the same positions, bit for bit.

    Attributes
    ----------
    ref0 : [B, N, 2] float64
        Where the agents were when each trial's superset was built, px.
    sptr : [B, N + 1] int64; sidx : [B, cap] int64
        The supersets (rows of partners j > i, increasing).
    valid : [B] bool
        Whether the trial's superset has been built (and fits).
    need : [B] int64
        The size each trial's superset needed at the last step (``sidx`` grows to fit).
    """

    def __init__(self, n_b: int, n: int) -> None:
        self.ref0 = np.zeros((n_b, n, 2))
        self.sptr = np.zeros((n_b, n + 1), np.int64)
        self.sidx = np.zeros((n_b, 16 * max(n, 1)), np.int64)
        self.valid = np.zeros(n_b, np.bool_)
        self.need = np.zeros(n_b, np.int64)

    def grow(self, need: int | None = None) -> None:
        """Make room for the largest superset of the last step, ``need`` pairs (by default
        ``need.max()``), invalidating every trial's superset when it grows."""
        need = int(self.need.max()) if need is None else need
        if need > self.sidx.shape[1]:
            self.sidx = np.zeros((self.sidx.shape[0], 2 * need), np.int64)
            self.valid[:] = False


@njit(cache=True)
def _resolve_batch(pos, solids, prm, deepest, ref0, sptr, sidx, valid, need):
    """:func:`_resolve` for every trial; -> the largest superset size needed."""
    most = 0
    for b in range(pos.shape[0]):
        left, valid[b], need[b] = _resolve(pos[b], solids[b], prm, ref0[b], sptr[b], sidx[b],
                                           valid[b])
        deepest[b] = max(deepest[b], left)
        most = max(most, need[b])
    return most


def resolve_batch(pos: np.ndarray, solids: np.ndarray, width: float, height: float,
                  body_r: float, max_sweeps: int, tol: float, deepest: np.ndarray,
                  cache: ContactCache | None = None) -> None:
    """:func:`resolve_trial` for every trial of a batch.

    Parameters
    ----------
    pos : [B, N, 2] float64, px
        Agent positions after the move (updated in place).
    solids : [B, K, 3] float64
        Each trial's disks that do not yield (x, y, radius; radius 0: absent), px.
    width, height, body_r : float, px
    max_sweeps : int
        Cap on the sweeps of each trial.
    tol : float, px
        Overlap depth accepted as contact.
    deepest : [B] float64, px
        Receives the running maximum of the overlap left (the metric OVL).
    cache : ContactCache, optional
        Keeps each trial's superset for the next call (a trial's results do not depend on
        it); none means a fresh one.
    """
    if cache is None:
        cache = ContactCache(pos.shape[0], pos.shape[1])
    prm = contact_params(width, height, body_r, max_sweeps, tol)
    most = _resolve_batch(pos, solids, prm, deepest, cache.ref0, cache.sptr, cache.sidx,
                          cache.valid, cache.need)
    if most > cache.sidx.shape[1]:
        cache.grow(most)
