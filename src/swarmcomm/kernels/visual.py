"""Compiled visual neighbour sets: range, blind spot and exact line-of-sight occlusion.

Same array conventions as :mod:`swarmcomm.kernels.neighbors` (nodes, occluders, batches of CSR
graphs). :func:`visual_trial` computes the rule of docs/model.md section 3.3; that section
("How the kernel decides it") argues why the result is exact.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from swarmcomm.kernels.bits import ctz
from swarmcomm.kernels.cover import (
    COVER_BINS,
    blind_cover,
    cover_disk,
    hidden_in_bin,
    tangent_angles,
)
from swarmcomm.kernels.neighbors import _EPS, _grid
from swarmcomm.kernels.visual_gather import block_counts, gather_nodes, look, look_all

__all__ = ["visual_batch", "visual_trial", "segment_blocked", "witness_shape"]


# Angular bins: 64, one bit each of a uint64 mask (64 measured fastest from N = 100 to 1000
# against 128 to 1024); distance shells: _VIS_SHELLS over the diagonal of the disks' bounding
# box.
_VIS_BINS = 64
_VIS_SHELLS = 128

# Grid of the gathering step: cells of side 4 body radii, at most about this many per node.
_GRID_CELLS = 1.0

#: Nodes from which a viewer gathers what its cover leaves open (step 0) instead of looking
#: at every disk: below, one vectorised pass over all disks is cheaper (measured on swarm
#: states of benchmarks/kernels_micro.py: both cost the same at about 1000 nodes, the
#: gathering a quarter of the pass at 5000).
GATHER_MIN = 1500


@njit(cache=True, inline="always")
def segment_blocked(px, py, qx, qy, cx, cy, r):
    """True when the disk (cx, cy, r) comes strictly closer than r to the segment p-q."""
    vx = qx - px
    vy = qy - py
    wx = cx - px
    wy = cy - py
    l2 = vx * vx + vy * vy
    t = 0.0
    if l2 > 0.0:
        t = (wx * vx + wy * vy) / l2
        t = min(max(t, 0.0), 1.0)
    ex = px + t * vx - cx
    ey = py + t * vy - cy
    return ex * ex + ey * ey < r * r


@njit(cache=True, error_model="numpy")
def _tangent_bins(dx, dy, r, scale):
    """Bins [lo, hi] (not wrapped) of the pseudo-angles of the disk (dx, dy, r) seen from the
    origin: between its two tangent directions (exact up to rounding), widened by 1e-9; the
    whole circle when the origin is (almost) inside the disk."""
    d = math.sqrt(dx * dx + dy * dy)
    s = r / d
    if not s < 0.999999:
        return 0, int(4.0 * scale) + 1
    a_lo, a_hi = tangent_angles(dx, dy, s, math.sqrt(1.0 - s * s))
    return int(math.floor((a_lo - 1e-9) * scale)), int(math.floor((a_hi + 1e-9) * scale))


@njit(cache=True, error_model="numpy")
def _intervals(order, n_occ, ang, wid, ox, oy, orad, xi, yi, nb, lo_a, hi_a):
    """Bins [lo, hi] (not wrapped; the whole circle as [0, nb - 1]) of the occluders
    ``order[:n_occ]``, per position p in that order.

    ``ang`` and ``wid`` are the pseudo-angle of the centre and the conservative half-width, in
    bins; a width >= 1e8 asks for the exact tangent interval (a disk close to the viewer).
    """
    for p in range(n_occ):
        k = order[p]
        if wid[k] < 1e8:
            lo = int(math.floor(ang[k] - wid[k]))
            hi = int(math.floor(ang[k] + wid[k]))
        else:
            lo, hi = _tangent_bins(ox[k] - xi, oy[k] - yi, orad[k], nb / 4.0)
        if hi - lo >= nb:
            lo = 0
            hi = nb - 1
        lo_a[p] = lo
        hi_a[p] = hi


@njit(cache=True, inline="always")
def _bin_mask(lo, hi):
    """The bins {b mod 64 : lo <= b <= hi} as a 64-bit mask (hi - lo < 64)."""
    span = hi - lo + 1
    if span >= 64:
        return ~np.uint64(0)
    base = (np.uint64(1) << np.uint64(span)) - np.uint64(1)
    r = np.uint64(lo & 63)
    if r == 0:
        return base
    return (base << r) | (base >> (np.uint64(64) - r))


@njit(cache=True, error_model="numpy")
def _nearest_per_bin(order, n_occ, lo_a, hi_a, near):
    """``near[b]``: the first occluder (nearest first) whose interval touches bin b, -1 if none.

    Stops as soon as every bin has one."""
    for b in range(64):
        near[b] = -1
    filled = np.uint64(0)
    full = ~np.uint64(0)
    for p in range(n_occ):
        if filled == full:
            break
        new = _bin_mask(lo_a[p], hi_a[p]) & ~filled
        filled |= new
        while new:
            near[ctz(new)] = order[p]
            new &= new - np.uint64(1)


@njit(cache=True, error_model="numpy")
def _lazy_lists(order, n_occ, lo_a, hi_a, needed, ent_k, ent_n, head):
    """The list of every bin in the mask ``needed``: the occluders whose interval touches it,
    nearest first (entered farthest first). Returns the number of entries, or -1 when
    ``ent_k`` is too small (nothing usable then)."""
    for b in range(64):
        head[b] = -1
    n_ent = 0
    cap = ent_k.shape[0]
    for p in range(n_occ - 1, -1, -1):
        hit = _bin_mask(lo_a[p], hi_a[p]) & needed
        k = order[p]
        while hit:
            if n_ent >= cap:
                return -1
            bb = ctz(hit)
            hit &= hit - np.uint64(1)
            ent_k[n_ent] = k
            ent_n[n_ent] = head[bb]
            head[bb] = n_ent
            n_ent += 1
    return n_ent


@njit(cache=True, error_model="numpy")
def visual_trial(pos, head, n_src, n, occ, n_occ, body_r, d_vis, phi, wit, indptr, indices,
                 gather_min=GATHER_MIN):
    """N_i = nodes within d_vis, outside the blind spot, with an unoccluded line of sight.

    Parameters
    ----------
    pos : ndarray [n, 2] float64, px
        Nodes, the ``n_src`` viewers first; each is a disk of radius ``body_r`` (px).
    head : ndarray [n] float64, rad
        Headings (the viewers' are read).
    n_src, n : int
        Viewers (the graph's rows) and nodes.
    occ : ndarray [n_occ, 3] float64, px
        Further occluding disks (x, y, radius), never neighbours.
    d_vis, phi : float
        Range (px) and view half-angle (rad), docs/model.md section 3.3.
    wit : ndarray [n_src, n + n_occ] int32, or any other shape for none
        Witnesses kept from call to call (the disk that last hid j from i); they only save work.
    indptr : ndarray [n_src + 1] int64; indices : ndarray [cap] int32
        The CSR rows, written (``indices`` while they fit).
    gather_min : int
        Nodes from which viewers gather (:data:`GATHER_MIN`).

    Returns
    -------
    int
        Links (more than ``cap`` means ``indices`` was too small).

    Steps per viewer: 0 gather (large swarms), 1 look at every disk, 2 counting sort by
    shell, 3 bin intervals and nearest occluder per bin, 4 pass 1 (that nearest disk),
    witnesses, 5 pass 2 (bin lists, exactly). Invariants, argued in docs/model.md section 3.3
    ("How the kernel decides it"): the range, view and blocking tests are the reference's float
    formulas; a disk is skipped only when it provably cannot block, a candidate dropped only
    when some disk is found to block it or the cover proves it hidden (bounds widened for
    rounding); every disk that blocks i-j and does not contain p_i is in j's bin list, within
    d_j's shell. So the rows are the brute-force ones, in index order, whatever ``wit`` holds.
    """
    nb = _VIS_BINS  # the bins are the bits of a uint64 mask
    m = n + n_occ
    indptr[0] = 0
    if n == 0:
        for i in range(n_src):
            indptr[i + 1] = 0
        return 0
    # Disks: the nodes, then the rows of occ; row m is a sentinel of radius 0 (blocks nothing).
    ox = np.zeros(m + 1)
    oy = np.zeros(m + 1)
    orad = np.zeros(m + 1)
    for k in range(n):
        ox[k] = pos[k, 0]
        oy[k] = pos[k, 1]
        orad[k] = abs(body_r)
    for k in range(n_occ):
        ox[n + k] = occ[k, 0]
        oy[n + k] = occ[k, 1]
        orad[n + k] = abs(occ[k, 2])
    isnode = np.zeros(m)
    isnode[:n] = 1.0
    rr2 = np.empty(m)  # squared distance up to which a disk counts as containing the viewer
    for k in range(m):
        rr = orad[k] * (1.0 + _EPS) + _EPS
        rr2[k] = rr * rr
    nsh = _VIS_SHELLS
    if m > 0:
        reach = math.sqrt((ox[:m].max() - ox[:m].min()) ** 2 + (oy[:m].max() - oy[:m].min()) ** 2)
    else:
        reach = 0.0
    inv_sh = nsh / (reach + 1e-9)
    # The grid of the nodes (all of radius body_r), for swarms large enough to gather.
    br = abs(body_r)
    gather = n >= gather_min
    cs, gx_min, gy_min, gnx, gny, cell, start, gorder = _grid(pos, n if gather else 1,
                                                               max(4.0 * br, 1e-6), _GRID_CELLS)
    bcount = block_counts(start, gnx, gny)
    ring_buf = np.empty((8 * max(gnx, gny) + 8, 2), np.int64)
    # Scratch, allocated once per trial.
    d2a = np.empty(m)
    da = np.empty(m)
    ea = np.empty(m)  # near-edge distance d - r
    ang = np.empty(m)  # pseudo-angle of the centre, in bins
    wid = np.empty(m)  # conservative half-width, in bins (1e9: use the tangents)
    fla = np.empty(m)  # 1: candidate
    sha = np.empty(m)  # shell; nsh: contains the viewer; nsh + 1: harmless
    shell = np.empty(m, np.int64)
    order = np.empty(m, np.int64)
    hist = np.empty(nsh + 2, np.int64)
    always = np.empty(m, np.int64)
    cand = np.empty(m, np.int64)
    unres = np.empty(m, np.int64)
    gath = np.arange(m)  # the gathered disks (all of them without gathering)
    ent_k = np.empty(8 * m + 64, np.int64)
    ent_n = np.empty(8 * m + 64, np.int64)
    lhead = np.empty(64, np.int64)
    near = np.empty(64, np.int64)
    lo_a = np.empty(m, np.int64)
    hi_a = np.empty(m, np.int64)
    cover = np.empty(COVER_BINS)
    part = np.empty((4, COVER_BINS))
    csc = cover.shape[0] / 4.0
    full_view = phi >= math.pi
    cphi = math.cos(phi)
    dv2 = d_vis * d_vis
    scl = nb / 4.0
    mask = nb - 1
    lim_vis = d_vis + _EPS * (d_vis + 1.0)
    cap = indices.shape[0]
    use_wit = wit.shape[0] == n_src and wit.shape[1] == m
    nnz = 0
    indptr[0] = 0
    for i in range(n_src):
        xi = pos[i, 0]
        yi = pos[i, 1]
        hx = math.cos(head[i])
        hy = math.sin(head[i])
        if not gather:
            # A small swarm: every disk is looked at (one pass that the compiler vectorises).
            look_all(m, xi, yi, hx, hy, ox, oy, orad, isnode, rr2, full_view, cphi, dv2,
                     lim_vis, inv_sh, nsh, scl, d2a, da, ea, ang, wid, fla, sha)
            fla[i] = 0.0
            sha[i] = nsh + 1.0
            n_g = m
        else:
            # 0. Gather: the occluders, then the nodes block ring by block ring, lowering the
            # cover.
            left = blind_cover(hx, hy, phi, cover, part)
            n_g = 0
            for k in range(n, m):
                dx, dy, d, inside = look(k, xi, yi, hx, hy, ox, oy, orad, isnode, rr2,
                                         full_view, cphi, dv2, lim_vis, inv_sh, nsh, scl, d2a,
                                         da, ea, ang, wid, fla, sha)
                gath[n_g] = k
                n_g += 1
                if not inside:
                    left = cover_disk(dx, dy, d, orad[k], cover, part, left)
            n_g, left = gather_nodes(i, xi, yi, hx, hy, ox, oy, orad, isnode, rr2, full_view,
                                     cphi, dv2, lim_vis, inv_sh, nsh, scl, d2a, da, ea, ang,
                                     wid, fla, sha, cs, gx_min, gy_min, gnx, gny, cell, start,
                                     gorder, bcount, br, cover, part, left, gath, n_g, ring_buf)
            # Candidates covered nearer than themselves are hidden.
            for p in range(n_g):
                k = gath[p]
                if fla[k] != 0.0:
                    if hidden_in_bin(ang[k] * (csc / scl), da[k], cover, part):
                        fla[k] = 0.0
        # 2. Counting sort of the occluders by shell (branch-free), and the candidates.
        for s_ in range(nsh + 2):
            hist[s_] = 0
        n_cand = 0
        for p in range(n_g):
            k = gath[p]
            s_ = int(sha[k])
            shell[k] = s_
            hist[s_] += 1
            cand[n_cand] = k
            n_cand += 1 if fla[k] != 0.0 else 0
        acc = 0
        for s_ in range(nsh + 2):
            c = hist[s_]
            hist[s_] = acc
            acc += c
        for p in range(n_g):
            k = gath[p]
            s_ = shell[k]
            order[hist[s_]] = k
            hist[s_] += 1
        n_occ_rel = hist[nsh - 1]
        n_always = hist[nsh] - n_occ_rel
        for p in range(n_always):
            always[p] = order[n_occ_rel + p]
        if gather:  # the candidates in index order (the graph's row order)
            cand[:n_cand].sort()
        # 3. Angular intervals, and the nearest occluder of each bin.
        _intervals(order, n_occ_rel, ang, wid, ox, oy, orad, xi, yi, nb, lo_a, hi_a)
        _nearest_per_bin(order, n_occ_rel, lo_a, hi_a, near)
        # 4. Candidates, pass 1: the nearest disk of the bin.
        n_un = 0
        for p in range(n_cand):
            j = cand[p]
            k = near[min(int(ang[j]), mask)]
            k = m if k < 0 or k == j else k
            hid = segment_blocked(xi, yi, ox[j], oy[j], ox[k], oy[k], orad[k])
            unres[n_un] = j
            n_un += 0 if hid else 1
        # Witnesses: the disk that hid the candidate last time often still does.
        if use_wit:
            n_left = 0
            for p in range(n_un):
                j = unres[p]
                w = wit[i, j]
                hid = False
                if 0 <= w < m and w != j and w != i:
                    hid = segment_blocked(xi, yi, ox[j], oy[j], ox[w], oy[w], orad[w])
                unres[n_left] = j
                n_left += 0 if hid else 1
            n_un = n_left
        # The bin lists, only for the bins of unresolved candidates.
        needed = np.uint64(0)
        for p in range(n_un):
            needed |= np.uint64(1) << np.uint64(min(int(ang[unres[p]]), mask))
        n_ent = _lazy_lists(order, n_occ_rel, lo_a, hi_a, needed, ent_k, ent_n, lhead)
        while n_ent < 0:
            grown = 2 * ent_k.shape[0]
            ent_k = np.empty(grown, np.int64)
            ent_n = np.empty(grown, np.int64)
            n_ent = _lazy_lists(order, n_occ_rel, lo_a, hi_a, needed, ent_k, ent_n, lhead)
        # 5. Pass 2: the rest, exactly.
        for p in range(n_un):
            j = unres[p]
            xj = ox[j]
            yj = oy[j]
            hidden = False
            for q in range(n_always):
                k = always[q]
                if k != j and segment_blocked(xi, yi, xj, yj, ox[k], oy[k], orad[k]):
                    hidden = True
                    if use_wit:
                        wit[i, j] = k
                    break
            if not hidden and d2a[j] > 0.0:
                dj = da[j]
                lim = dj + _EPS * (dj + 1.0)
                slim = int(lim * inv_sh) + 1
                e = lhead[min(int(ang[j]), mask)]
                while e >= 0:
                    k = ent_k[e]
                    e = ent_n[e]
                    if shell[k] > slim:
                        break
                    if k == j or ea[k] > lim:
                        continue
                    if segment_blocked(xi, yi, xj, yj, ox[k], oy[k], orad[k]):
                        hidden = True
                        if use_wit:
                            wit[i, j] = k
                        break
            if not hidden:
                if nnz < cap:
                    indices[nnz] = j
                nnz += 1
        indptr[i + 1] = nnz
    return nnz


@njit(cache=True)
def visual_batch(pos, head, n_src, occ, body_r, d_vis, phi, wit, indptr, indices, nnz,
                 gather_min=GATHER_MIN):
    """:func:`visual_trial` for every trial of a batch.

    ``wit`` [B, n_src, N + K] int32 keeps each trial's witnesses from one call to the next
    (:func:`witness_shape`; a [B, 0, 0] array uses none); ``gather_min``: see :data:`GATHER_MIN`.
    The graphs depend on neither."""
    n = pos.shape[1]
    for b in range(pos.shape[0]):
        nnz[b] = visual_trial(pos[b], head[b], n_src, n, occ[b], occ.shape[1], body_r, d_vis,
                              phi, wit[b], indptr[b], indices[b], gather_min)


#: Largest witness table kept per batch, entries (int32): 64 MiB.
WITNESS_MAX = 1 << 24


def witness_shape(batch: int, n_src: int, n_disks: int) -> tuple[int, int, int]:
    """Shape of a batch's witness table: [B, n_src, n_disks], or [B, 0, 0] (none) beyond
    :data:`WITNESS_MAX` entries."""
    if batch * n_src * n_disks <= WITNESS_MAX:
        return batch, n_src, n_disks
    return batch, 0, 0
