"""Compiled neighbour-set kernels: metric, topological and visual (exact occlusion).

Conventions shared by every kernel:

- ``pos`` ``[B, M, 2]`` float64, px: positions of the *nodes* of trial ``b``. The first ``n_src``
  nodes are the agents (they perceive); the others are perceivable bodies that are not swarm
  members (the follow task's leader).
- ``head`` ``[B, M]`` float64, rad: node headings (only the agents' are read).
- ``occ`` ``[B, K, 3]`` float64: extra occluding disks (x, y, radius): obstacles, the predator.
- The result is a batch of CSR graphs: ``indptr [B, n_src + 1]`` int64 and ``indices [B, cap]``
  int32, row ``i`` listing the nodes ``j`` in N_i (a link i -> j). A kernel returns ``nnz [B]``;
  when some ``nnz[b] > cap`` the indices were truncated and the caller must grow ``cap`` and call
  again (:func:`swarmcomm.comm.base.run_batch_kernel` does this).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from swarmcomm.kernels.rng import LINK, uniform

_EPS = 1e-9


# ----------------------------------------------------------------------------- uniform grid
@njit(cache=True)
def _grid(pos, n, cs):
    """Bucket ``n`` points into square cells of side >= ``cs``; returns the grid description."""
    xmin = pos[0, 0]
    ymin = pos[0, 1]
    xmax = xmin
    ymax = ymin
    for i in range(1, n):
        x = pos[i, 0]
        y = pos[i, 1]
        xmin = min(xmin, x)
        xmax = max(xmax, x)
        ymin = min(ymin, y)
        ymax = max(ymax, y)
    span = max(xmax - xmin, ymax - ymin)
    # Bound the cell count by ~4n so that sparse swarms cost no more than dense ones.
    cs = max(cs, span / (2.0 * math.sqrt(n) + 1.0), 1e-6)
    nx = int((xmax - xmin) / cs) + 1
    ny = int((ymax - ymin) / cs) + 1
    cell = np.empty(n, np.int64)
    start = np.zeros(nx * ny + 1, np.int64)
    for i in range(n):
        cx = min(int((pos[i, 0] - xmin) / cs), nx - 1)
        cy = min(int((pos[i, 1] - ymin) / cs), ny - 1)
        c = cy * nx + cx
        cell[i] = c
        start[c + 1] += 1
    for c in range(nx * ny):
        start[c + 1] += start[c]
    order = np.empty(n, np.int64)
    fill = start[:-1].copy()
    for i in range(n):  # stable: nodes inside a cell stay in index order
        c = cell[i]
        order[fill[c]] = i
        fill[c] += 1
    return cs, xmin, ymin, nx, ny, cell, start, order


# ----------------------------------------------------------------------------- metric
@njit(cache=True)
def metric_trial(pos, n_src, n, d_met, indptr, indices):
    """N_i = every other node within distance d_met (inclusive) of agent i."""
    cs, xmin, ymin, nx, ny, cell, start, order = _grid(pos, n, d_met)
    reach = int(math.ceil(d_met / cs))
    r2 = d_met * d_met
    cap = indices.shape[0]
    nnz = 0
    indptr[0] = 0
    for i in range(n_src):
        c = cell[i]
        cx = c % nx
        cy = c // nx
        xi = pos[i, 0]
        yi = pos[i, 1]
        for gy in range(max(cy - reach, 0), min(cy + reach, ny - 1) + 1):
            for gx in range(max(cx - reach, 0), min(cx + reach, nx - 1) + 1):
                g = gy * nx + gx
                for s in range(start[g], start[g + 1]):
                    j = order[s]
                    if j == i:
                        continue
                    dx = pos[j, 0] - xi
                    dy = pos[j, 1] - yi
                    if dx * dx + dy * dy <= r2:
                        if nnz < cap:
                            indices[nnz] = j
                        nnz += 1
        indptr[i + 1] = nnz
    return nnz


# ----------------------------------------------------------------------------- topological
@njit(cache=True)
def topological_trial(pos, n_src, n, n_top, indptr, indices):
    """N_i = the n_top nearest other nodes (all of them when fewer); ties by index."""
    k = min(n_top, n - 1)
    indptr[0] = 0
    cap = indices.shape[0]
    nnz = 0
    if k <= 0:
        for i in range(n_src):
            indptr[i + 1] = 0
        return 0
    # Cells that hold about k nodes when the swarm fills its bounding box.
    xmin = pos[:n, 0].min()
    xmax = pos[:n, 0].max()
    ymin = pos[:n, 1].min()
    ymax = pos[:n, 1].max()
    area = max((xmax - xmin) * (ymax - ymin), 1e-6)
    cs0 = math.sqrt(area * k / n) * 0.6
    cs, xmin, ymin, nx, ny, cell, start, order = _grid(pos, n, cs0)
    best_d = np.empty(k, np.float64)
    best_j = np.empty(k, np.int64)
    rmax = max(nx, ny)
    # Coordinates in cell order: the scans below read memory sequentially.
    xs = np.empty(n)
    ys = np.empty(n)
    for s in range(n):
        xs[s] = pos[order[s], 0]
        ys[s] = pos[order[s], 1]
    for i in range(n_src):
        c = cell[i]
        cx = c % nx
        cy = c // nx
        xi = pos[i, 0]
        yi = pos[i, 1]
        count = 0
        for r in range(rmax + 1):
            for gy in range(cy - r, cy + r + 1):
                if gy < 0 or gy >= ny:
                    continue
                edge = gy == cy - r or gy == cy + r
                step = 1 if edge else 2 * r
                gx = cx - r
                while gx <= cx + r:
                    if 0 <= gx < nx:
                        g = gy * nx + gx
                        for s in range(start[g], start[g + 1]):
                            dx = xs[s] - xi
                            dy = ys[s] - yi
                            d2 = dx * dx + dy * dy
                            if count == k and d2 > best_d[k - 1]:
                                continue
                            j = order[s]
                            if j == i:
                                continue
                            # Sorted insertion into the top-k list, ties by smaller index
                            # (written inline: a call passing arrays costs refcounting).
                            if count == k:
                                if d2 > best_d[k - 1] or (d2 == best_d[k - 1]
                                                          and j > best_j[k - 1]):
                                    continue
                                q = k - 1
                            else:
                                q = count
                                count += 1
                            while q > 0 and (best_d[q - 1] > d2 or (best_d[q - 1] == d2
                                                                    and best_j[q - 1] > j)):
                                best_d[q] = best_d[q - 1]
                                best_j[q] = best_j[q - 1]
                                q -= 1
                            best_d[q] = d2
                            best_j[q] = j
                    if step == 0:
                        break
                    gx += step
            if count == k:
                # Nodes in ring r + 1 are at least r * cs away.
                bound = r * cs * (1.0 - _EPS)
                if best_d[k - 1] < bound * bound:
                    break
        for q in range(count):
            if nnz < cap:
                indices[nnz] = best_j[q]
            nnz += 1
        indptr[i + 1] = nnz
    return nnz


# ----------------------------------------------------------------------------- visual
@njit(cache=True, inline="always")
def _pseudo_angle(dx, dy):
    """Monotone stand-in for atan2 in [0, 4) (the 'diamond angle'); no trigonometry."""
    if dy >= 0.0:
        if dx >= 0.0:
            return dy / (dx + dy)
        return 1.0 - dx / (-dx + dy)
    if dx < 0.0:
        return 2.0 - dy / (-dx - dy)
    return 3.0 + dx / (dx - dy)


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


@njit(cache=True)
def visual_trial(pos, head, n_src, n, occ, n_occ, body_r, d_vis, phi, nbins, indptr, indices):
    """N_i = nodes within d_vis, outside the blind spot, with an unoccluded line of sight.

    Exact for the centre-to-centre segment: j is hidden from i when some other disk (another
    node's body of radius ``body_r`` or a row of ``occ``) has its centre strictly closer to the
    segment p_i-p_j than its radius. Occluders are bucketed by angular interval (pseudo-angle
    bins widened by one bin for rounding), then every candidate occluder of j's bin that could
    reach the segment is checked exactly with :func:`segment_blocked`.
    """
    m = n + n_occ
    ox = np.empty(m)
    oy = np.empty(m)
    orad = np.empty(m)
    for k in range(n):
        ox[k] = pos[k, 0]
        oy[k] = pos[k, 1]
        orad[k] = body_r
    for k in range(n_occ):
        ox[n + k] = occ[k, 0]
        oy[n + k] = occ[k, 1]
        orad[n + k] = occ[k, 2]
    dist = np.empty(m)
    blo = np.empty(m, np.int64)
    bhi = np.empty(m, np.int64)
    bin_start = np.empty(nbins + 1, np.int64)
    bin_fill = np.empty(nbins, np.int64)
    members = np.empty(4 * m + 16, np.int64)
    always = np.empty(m, np.int64)
    full_view = phi >= math.pi
    cphi = math.cos(phi)
    dv2 = d_vis * d_vis
    scale = nbins / 4.0
    cap = indices.shape[0]
    nnz = 0
    indptr[0] = 0
    for i in range(n_src):
        xi = pos[i, 0]
        yi = pos[i, 1]
        hx = math.cos(head[i])
        hy = math.sin(head[i])
        # Pass 1: each occluder's distance and bin range.
        n_always = 0
        for b in range(nbins + 1):
            bin_start[b] = 0
        for k in range(m):
            dx = ox[k] - xi
            dy = oy[k] - yi
            d = math.sqrt(dx * dx + dy * dy)
            dist[k] = d
            blo[k] = -1
            if k == i:
                continue
            r = orad[k]
            if d <= r * (1.0 + _EPS) + _EPS:
                always[n_always] = k
                n_always += 1
                continue
            c = math.sqrt(d * d - r * r) / d
            s = r / d
            a_lo = _pseudo_angle(dx * c + dy * s, dy * c - dx * s)
            a_hi = _pseudo_angle(dx * c - dy * s, dy * c + dx * s)
            lo = int(a_lo * scale) - 1
            hi = int(a_hi * scale) + 1
            if hi < lo:
                hi += nbins
            if lo < 0:  # keep bin indices non-negative (b % nbins below)
                lo += nbins
                hi += nbins
            if hi - lo >= nbins:
                lo = 0
                hi = nbins - 1
            blo[k] = lo
            bhi[k] = hi
            for b in range(lo, hi + 1):
                bin_start[(b % nbins) + 1] += 1
        for b in range(nbins):
            bin_start[b + 1] += bin_start[b]
        total = bin_start[nbins]
        if total > members.shape[0]:
            members = np.empty(2 * total, np.int64)
        for b in range(nbins):
            bin_fill[b] = bin_start[b]
        for k in range(m):
            if blo[k] < 0:
                continue
            for b in range(blo[k], bhi[k] + 1):
                bb = b % nbins
                members[bin_fill[bb]] = k
                bin_fill[bb] += 1
        # Pass 2: candidates.
        for j in range(n):
            if j == i:
                continue
            dx = pos[j, 0] - xi
            dy = pos[j, 1] - yi
            d2 = dx * dx + dy * dy
            if d2 > dv2:
                continue
            dij = dist[j]
            if not full_view and hx * dx + hy * dy < dij * cphi - _EPS * dij:
                continue
            xj = pos[j, 0]
            yj = pos[j, 1]
            hidden = False
            for q in range(n_always):
                k = always[q]
                if k != j and segment_blocked(xi, yi, xj, yj, ox[k], oy[k], orad[k]):
                    hidden = True
                    break
            if not hidden and d2 > 0.0:
                bj = min(int(_pseudo_angle(dx, dy) * scale), nbins - 1)
                lim = dij + _EPS * (dij + 1.0)
                for s in range(bin_start[bj], bin_start[bj + 1]):
                    k = members[s]
                    if k == j or dist[k] - orad[k] > lim:
                        continue
                    if segment_blocked(xi, yi, xj, yj, ox[k], oy[k], orad[k]):
                        hidden = True
                        break
            if not hidden:
                if nnz < cap:
                    indices[nnz] = j
                nnz += 1
        indptr[i + 1] = nnz
    return nnz


# ----------------------------------------------------------------------------- batch drivers
@njit(cache=True)
def metric_batch(pos, n_src, d_met, indptr, indices, nnz):
    for b in range(pos.shape[0]):
        nnz[b] = metric_trial(pos[b], n_src, pos.shape[1], d_met, indptr[b], indices[b])


@njit(cache=True)
def topological_batch(pos, n_src, n_top, indptr, indices, nnz):
    for b in range(pos.shape[0]):
        nnz[b] = topological_trial(pos[b], n_src, pos.shape[1], n_top, indptr[b], indices[b])


@njit(cache=True)
def visual_batch(pos, head, n_src, occ, body_r, d_vis, phi, indptr, indices, nnz):
    n = pos.shape[1]
    nbins = 16
    while nbins < n and nbins < 256:
        nbins *= 2
    for b in range(pos.shape[0]):
        nnz[b] = visual_trial(pos[b], head[b], n_src, n, occ[b], occ.shape[1], body_r, d_vis,
                              phi, nbins, indptr[b], indices[b])


@njit(cache=True)
def drop_links(indptr, indices, keys, t, p_drop):
    """Drop each link independently with probability p_drop (counter-based, per iteration).

    Compacts the CSR rows in place; returns nothing.
    """
    n_src = indptr.shape[1] - 1
    for b in range(indptr.shape[0]):
        w = 0
        start = indptr[b, 0]
        for i in range(n_src):
            end = indptr[b, i + 1]
            for s in range(start, end):
                j = indices[b, s]
                if uniform(keys[b], LINK, t, i, j) >= p_drop:
                    indices[b, w] = j
                    w += 1
            start = end
            indptr[b, i + 1] = w
