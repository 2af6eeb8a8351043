"""Compiled neighbour-set kernels: metric and topological (grid searches), link faults.

The visual kernel (exact occlusion) is in :mod:`swarmcomm.kernels.visual`; it follows the same
conventions:

Conventions shared by every kernel:

- ``pos`` ``[B, M, 2]`` float64, px: positions of the *nodes* of trial ``b``. The first ``n_src``
  nodes are the agents (they perceive); the others are perceivable bodies that are not swarm
  members (the follow task's leader).
- ``head`` ``[B, M]`` float64, rad: node headings (only the agents' are read).
- ``occ`` ``[B, K, 3]`` float64: extra occluding disks (x, y, radius): obstacles, the predator.
- The result is a batch of CSR graphs: ``indptr [B, n_src + 1]`` int64 and ``indices [B, cap]``
  int32, row ``i`` listing the nodes ``j`` in N_i (a link i -> j). A kernel returns ``nnz [B]``;
  when some ``nnz[b] > cap`` the indices were truncated and the caller must grow ``cap`` and call
  again (:meth:`swarmcomm.comm.base.Graph.fill` does this).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from swarmcomm.kernels.rng import LINK, uniform

_EPS = 1e-9


# ----------------------------------------------------------------------------- uniform grid
@njit(cache=True)
def _grid(pos, n, cs, max_cells_per_node=4.0):
    """Bucket ``n`` points into square cells of side >= ``cs``, at most about
    ``max_cells_per_node * n`` cells; returns the grid description."""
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
    # Bound the cell count so that sparse swarms cost no more than dense ones.
    cs = max(cs, span / (math.sqrt(max_cells_per_node * n) + 1.0), 1e-6)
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
    cs, xmin, ymin, nx, ny, cell, start, order = _grid(pos, n, min(d_met, 1e300))
    ratio = d_met / cs  # an infinite range reaches every cell
    reach = nx + ny if ratio > nx + ny else int(math.ceil(ratio))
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
# Grid of the topological kernel: about _TOPO_OCCUPANCY nodes per occupied cell, at most about
# _TOPO_MAX_CELLS cells per node, and a first block of (2 _TOPO_BLOCK + 1)**2 cells per agent.
_TOPO_OCCUPANCY = 0.75
_TOPO_MAX_CELLS = 16.0
_TOPO_BLOCK = 1


@njit(cache=True, inline="always")
def _topk_scan(xs, ys, js, s0, s1, xi, yi, i, k, best_d, best_j, count):
    """Offer the nodes of cell-order slots [s0, s1) to the sorted top-k list (by (d2, j));
    returns the new count."""
    for s_ in range(s0, s1):
        dx = xs[s_] - xi
        dy = ys[s_] - yi
        d2 = dx * dx + dy * dy
        if count == k and d2 > best_d[k - 1]:
            continue
        j = js[s_]
        if j == i:
            continue
        if count == k:
            if d2 == best_d[k - 1] and j > best_j[k - 1]:
                continue
            q = k - 1
        else:
            q = count
            count += 1
        while q > 0 and (best_d[q - 1] > d2 or (best_d[q - 1] == d2 and best_j[q - 1] > j)):
            best_d[q] = best_d[q - 1]
            best_j[q] = best_j[q - 1]
            q -= 1
        best_d[q] = d2
        best_j[q] = j
    return count


@njit(cache=True)
def topological_trial(pos, n_src, n, n_top, indptr, indices):
    """N_i = the n_top nearest other nodes (all of them when fewer); ties by index.

    Ring search over a uniform grid. The cell size is fitted to where the swarm is, not to its
    bounding box: a first grid sized for a uniform fill of the box counts its occupied cells,
    and the cells are rescaled so that the occupied ones hold about _TOPO_OCCUPANCY nodes (a
    clustered swarm would otherwise put dozens of nodes in each cell). Node coordinates are
    stored in cell order, so that each row of the 3 x 3 block around the agent is one
    contiguous run (its own row first); farther rings are scanned only while the k-th
    distance found is not below the distance to the next ring, (r * cs)**2 (1 - 1e-9). The
    top-k list is kept sorted by (squared distance, index), the reference's order.
    """
    k = min(n_top, n - 1)
    indptr[0] = 0
    cap = indices.shape[0]
    nnz = 0
    if k <= 0:
        for i in range(n_src):
            indptr[i + 1] = 0
        return 0
    xmin = pos[:n, 0].min()
    xmax = pos[:n, 0].max()
    ymin = pos[:n, 1].min()
    ymax = pos[:n, 1].max()
    area = max((xmax - xmin) * (ymax - ymin), 1e-6)
    target = _TOPO_OCCUPANCY
    cs0 = math.sqrt(area * target / n)
    # Occupied cells of that grid (a clustered swarm fills few of them).
    cs0 = max(cs0, max(xmax - xmin, ymax - ymin) / (math.sqrt(_TOPO_MAX_CELLS * n) + 1.0), 1e-6)
    nx0 = int((xmax - xmin) / cs0) + 1
    ny0 = int((ymax - ymin) / cs0) + 1
    seen = np.zeros(nx0 * ny0, np.bool_)
    occupied = 0
    for i in range(n):
        cx = min(int((pos[i, 0] - xmin) / cs0), nx0 - 1)
        cy = min(int((pos[i, 1] - ymin) / cs0), ny0 - 1)
        c = cy * nx0 + cx
        occupied += 0 if seen[c] else 1
        seen[c] = True
    cs1 = cs0 * math.sqrt(target * occupied / n)
    cs, xmin, ymin, nx, ny, cell, start, order = _grid(pos, n, min(cs1, cs0), _TOPO_MAX_CELLS)
    xs = np.empty(n)
    ys = np.empty(n)
    js = np.empty(n, np.int64)
    for s_ in range(n):
        j = order[s_]
        xs[s_] = pos[j, 0]
        ys[s_] = pos[j, 1]
        js[s_] = j
    best_d = np.empty(k, np.float64)
    best_j = np.empty(k, np.int64)
    rmax = max(nx, ny)
    R0 = _TOPO_BLOCK
    for i in range(n_src):
        c = cell[i]
        cx = c % nx
        cy = c // nx
        xi = pos[i, 0]
        yi = pos[i, 1]
        count = 0
        r = R0
        gx0 = max(cx - r, 0)
        gx1 = min(cx + r, nx - 1)
        # the agent's own row first, then the rows around it, nearest first
        for o in range(2 * r + 1):
            gy = cy + ((o + 1) >> 1) * (1 if o & 1 else -1)
            if 0 <= gy < ny:
                row = gy * nx
                count = _topk_scan(xs, ys, js, start[row + gx0], start[row + gx1 + 1], xi, yi,
                                   i, k, best_d, best_j, count)
        while r < rmax:
            if count == k:
                # Nodes of ring r + 1 are at least r * cs away.
                bound = r * cs * (1.0 - _EPS)
                if best_d[k - 1] < bound * bound:
                    break
            r += 1
            gx0 = max(cx - r, 0)
            gx1 = min(cx + r, nx - 1)
            for gy in (cy - r, cy + r):
                if 0 <= gy < ny:
                    row = gy * nx
                    count = _topk_scan(xs, ys, js, start[row + gx0], start[row + gx1 + 1], xi,
                                       yi, i, k, best_d, best_j, count)
            for gy in range(max(cy - r + 1, 0), min(cy + r - 1, ny - 1) + 1):
                row = gy * nx
                for gx in (cx - r, cx + r):
                    if 0 <= gx < nx:
                        count = _topk_scan(xs, ys, js, start[row + gx], start[row + gx + 1], xi,
                                           yi, i, k, best_d, best_j, count)
        for q in range(count):
            if nnz < cap:
                indices[nnz] = best_j[q]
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
