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
from typing import NamedTuple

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
def _cell_sorted(pos, n, order):
    """Node coordinates and indices in cell order (slot s holds node ``order[s]``), and the
    slot of each node.

    Returns
    -------
    xs, ys : ndarray [n] float64, px
    js : ndarray [n] int32
        Node index of each slot.
    slot : ndarray [n] int64
        Slot of each node (the inverse of ``order``).
    """
    xs = np.empty(n)
    ys = np.empty(n)
    js = np.empty(n, np.int32)
    slot = np.empty(n, np.int64)
    for s in range(n):
        j = order[s]
        xs[s] = pos[j, 0]
        ys[s] = pos[j, 1]
        js[s] = j
        slot[j] = s
    return xs, ys, js, slot


@njit(cache=True, inline="always")
def _within_run(xs, ys, js, a, b, xi, yi, r2, mask, indices, w):
    """Append to ``indices`` from position ``w`` the nodes of slots [a, b) within sqrt(r2) of
    (xi, yi), in slot order; returns the new end. ``a``, ``b`` and ``w`` are uint64 (no
    negative-index wrap in the loops), ``indices`` has room for ``b - a`` more links.

    Two loops: the squared distances against r2 into ``mask`` [>= b - a] uint8 (a loop the
    compiler vectorises), then a branchless compaction (a link is written at ``w`` every time
    and kept by advancing ``w``), since about half the candidates are links in a packed
    cluster and a branch on each would be mispredicted often.
    """
    m = b - a
    for q in range(m):
        dx = xs[a + q] - xi
        dy = ys[a + q] - yi
        mask[q] = np.uint8(dx * dx + dy * dy <= r2)
    for q in range(m):
        indices[w] = js[a + q]
        w += np.uint64(mask[q])
    return w


@njit(cache=True)
def metric_trial(pos, n_src, n, d_met, indptr, indices):
    """N_i = every other node within distance d_met (inclusive) of agent i (docs/model.md
    section 3.1).

    Parameters
    ----------
    pos : ndarray [M >= n, 2] float64, px
        Node positions; the first ``n_src`` nodes are the agents (the rows).
    n_src, n : int
        Agents, and nodes searched (agents first).
    d_met : float, px
        The range (inf: every node).
    indptr : ndarray [n_src + 1] int64; indices : ndarray [cap] int32
        The CSR rows, written; links beyond ``cap`` are counted, not written.

    Returns
    -------
    int
        The links of the graph (> cap: call again with a larger ``indices``).

    Row i lists its links in the cell order of :func:`_grid` (cells of side >= d_met, row by
    row, then node index within a cell), the order the rule sums them in. The nodes are
    copied in that order (:func:`_cell_sorted`), so that the three cells of a grid row of
    agent i's 3 x 3 block are one contiguous run of slots, scanned in the order the row lists
    them; the squared distance is the model's formula, (p_j - p_i)^2 summed over x and y.
    """
    cs, xmin, ymin, nx, ny, cell, start, order = _grid(pos, n, min(d_met, 1e300))
    ratio = d_met / cs  # an infinite range reaches every cell
    reach = nx + ny if ratio > nx + ny else int(math.ceil(ratio))
    r2 = d_met * d_met
    cap = indices.shape[0]
    xs, ys, js, slot = _cell_sorted(pos, n, order)
    mask = np.empty(n, np.uint8)
    nnz = 0
    indptr[0] = 0
    for i in range(n_src):
        c = cell[i]
        cx = c % nx
        cy = c // nx
        xi = pos[i, 0]
        yi = pos[i, 1]
        si = slot[i]
        gx0 = max(cx - reach, 0)
        gx1 = min(cx + reach, nx - 1)
        for gy in range(max(cy - reach, 0), min(cy + reach, ny - 1) + 1):
            a = start[gy * nx + gx0]
            b = start[gy * nx + gx1 + 1]
            if nnz + (b - a) <= cap:
                w = np.uint64(nnz)
                if gy == cy:  # skip agent i's own slot
                    w = _within_run(xs, ys, js, np.uint64(a), np.uint64(si), xi, yi, r2, mask,
                                    indices, w)
                    w = _within_run(xs, ys, js, np.uint64(si + 1), np.uint64(b), xi, yi, r2,
                                    mask, indices, w)
                else:
                    w = _within_run(xs, ys, js, np.uint64(a), np.uint64(b), xi, yi, r2, mask,
                                    indices, w)
                nnz = np.int64(w)
            else:  # near the end of the buffer: count what does not fit
                for s in range(a, b):
                    dx = xs[s] - xi
                    dy = ys[s] - yi
                    if dx * dx + dy * dy <= r2 and s != si:
                        if nnz < cap:
                            indices[nnz] = js[s]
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


class CellGrid(NamedTuple):
    """A uniform grid over the nodes with the nodes copied in cell order (a typed bundle:
    numba passes it as one tuple)."""

    cs: float  #: cell side, px
    xmin: float  #: origin, px
    ymin: float
    nx: int  #: cells per row
    ny: int  #: rows
    cell: np.ndarray  #: [n] int64, cell of each node (row-major)
    start: np.ndarray  #: [nx ny + 1] int64, first slot of each cell
    xs: np.ndarray  #: [n] float64 px, x of the node in each slot
    ys: np.ndarray  #: [n] float64 px
    js: np.ndarray  #: [n] int32, node in each slot
    slot: np.ndarray  #: [n] int64, slot of each node


@njit(cache=True)
def _topo_grid(pos, n):
    """The topological kernels' grid, fitted to where the swarm is, not to its bounding box.

    A first grid sized for a uniform fill of the box counts its occupied cells, and the cells
    are rescaled so that the occupied ones hold about _TOPO_OCCUPANCY nodes (a clustered swarm
    would otherwise put dozens of nodes in each cell).

    Returns
    -------
    CellGrid
        :func:`_grid`'s description and the nodes in cell order (:func:`_cell_sorted`).
    """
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
    xs, ys, js, slot = _cell_sorted(pos, n, order)
    return CellGrid(cs, xmin, ymin, nx, ny, cell, start, xs, ys, js, slot)


@njit(cache=True, inline="always")
def _topo_ring(i, xi, yi, k, grid, best_d, best_j):
    """The k nearest other nodes of node i at (xi, yi) by ring search, into the sorted lists
    ``best_d``, ``best_j`` (by (squared distance, index)); returns how many were found.

    The 3 x 3 block of cells around the agent first, each of its grid rows one contiguous run
    of slots (its own row first); farther rings are scanned only while the k-th distance found
    is not below the distance to the next ring, (r * cs)**2 (1 - 1e-9). ``grid``: the
    :class:`CellGrid` of :func:`_topo_grid`.
    """
    cs, nx, ny, cell, start, xs, ys, js = (grid.cs, grid.nx, grid.ny, grid.cell, grid.start,
                                           grid.xs, grid.ys, grid.js)
    c = cell[i]
    cx = c % nx
    cy = c // nx
    rmax = max(nx, ny)
    count = 0
    r = _TOPO_BLOCK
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
    return count


@njit(cache=True)
def topological_trial(pos, n_src, n, n_top, indptr, indices):
    """N_i = the n_top nearest other nodes (all of them when fewer); ties by index
    (docs/model.md section 3.2). Rows list their links nearest first.

    Ring search over the grid of :func:`_topo_grid` (:func:`_topo_ring`). Same parameters
    and result as :func:`metric_trial`, with ``n_top`` (int) for the range.
    """
    k = min(n_top, n - 1)
    indptr[0] = 0
    cap = indices.shape[0]
    nnz = 0
    if k <= 0:
        for i in range(n_src):
            indptr[i + 1] = 0
        return 0
    grid = _topo_grid(pos, n)
    best_d = np.empty(k, np.float64)
    best_j = np.empty(k, np.int64)
    for i in range(n_src):
        count = _topo_ring(i, pos[i, 0], pos[i, 1], k, grid, best_d, best_j)
        for q in range(count):
            if nnz < cap:
                indices[nnz] = best_j[q]
            nnz += 1
        indptr[i + 1] = nnz
    return nnz


@njit(cache=True, inline="always")
def _insert_sorted(d2, j, count, best_d, best_j):
    """Insert (d2, j) into the lists sorted by (d2, j) holding ``count`` entries."""
    q = count
    while q > 0 and (best_d[q - 1] > d2 or (best_d[q - 1] == d2 and best_j[q - 1] > j)):
        best_d[q] = best_d[q - 1]
        best_j[q] = best_j[q - 1]
        q -= 1
    best_d[q] = d2
    best_j[q] = j


@njit(cache=True)
def topological_trial_hinted(pos, n_src, n, n_top, hint, indptr, indices):
    """:func:`topological_trial`, started from last iteration's neighbours.

    Parameters
    ----------
    hint : ndarray [n_src, min(n_top, n - 1)] int32
        Row i: k other nodes, normally agent i's neighbours of the last call (any k distinct
        nodes other than i are valid; a row with -1 or another invalid entry is ignored).
        Overwritten with this call's rows; ignored (and left) when its width is not k. A hint
        never changes the result, only its cost.
    pos, n_src, n, n_top, indptr, indices
        As :func:`topological_trial`, which gives the same result.

    The farthest of the k hint nodes, at distance D now, bounds the k-th distance: the
    neighbours are among the nodes within D. Those nodes are the cells that the square of
    half-side D (1 + 1e-9) (plus a rounding margin) around the agent covers, one contiguous run of slots per grid row,
    filtered without branches; the hint nodes, sorted first (they are nearly in order: agents
    move little in an iteration), are joined by the few others found within D. With no valid
    hint the row comes from the ring search.
    """
    k = min(n_top, n - 1)
    indptr[0] = 0
    cap = indices.shape[0]
    nnz = 0
    if k <= 0:
        for i in range(n_src):
            indptr[i + 1] = 0
        return 0
    grid = _topo_grid(pos, n)
    cs, xmin, ymin, nx, ny, start = grid.cs, grid.xmin, grid.ymin, grid.nx, grid.ny, grid.start
    xs, ys, js, slot = grid.xs, grid.ys, grid.js, grid.slot
    best_d = np.empty(n + 1, np.float64)
    best_j = np.empty(n + 1, np.int64)
    cand_d = np.empty(n + 1, np.float64)
    cand_j = np.empty(n + 1, np.int32)
    stamp = np.full(n, -1, np.int64)
    usable = hint.shape[1] == k
    for i in range(n_src):
        xi = pos[i, 0]
        yi = pos[i, 1]
        ok = usable
        if ok:
            for q in range(k):
                j = np.int64(hint[i, q])
                if j < 0 or j >= n or j == i or stamp[j] == i:  # k distinct other nodes
                    ok = False
                    break
                stamp[j] = i
                s_ = np.uint64(slot[j])
                dx = xs[s_] - xi
                dy = ys[s_] - yi
                _insert_sorted(dx * dx + dy * dy, j, q, best_d, best_j)
        if ok:
            d2max = best_d[k - 1]
            # a margin for the rounding of the cell coordinates (the filter is exact)
            reach = (math.sqrt(d2max) * (1.0 + 1e-9)
                     + 1e-9 * (abs(xi) + abs(yi) + abs(xmin) + abs(ymin)) + 1e-300)
            gx0 = int((xi - reach - xmin) / cs) if xi - reach > xmin else 0
            gx1 = min(int((xi + reach - xmin) / cs), nx - 1)
            gy0 = int((yi - reach - ymin) / cs) if yi - reach > ymin else 0
            gy1 = min(int((yi + reach - ymin) / cs), ny - 1)
            f = np.uint64(0)
            for gy in range(gy0, gy1 + 1):
                row = gy * nx
                for s in range(np.uint64(start[row + gx0]), np.uint64(start[row + gx1 + 1])):
                    dx = xs[s] - xi
                    dy = ys[s] - yi
                    d2 = dx * dx + dy * dy
                    cand_d[f] = d2
                    cand_j[f] = js[s]
                    f += np.uint64(d2 <= d2max)
            count = k
            for q in range(f):
                j = np.int64(cand_j[q])
                if stamp[j] != i and j != i:  # nearer than a hint node: rare
                    _insert_sorted(cand_d[q], j, count, best_d, best_j)
                    count += 1
        else:
            count = _topo_ring(i, xi, yi, k, grid, best_d, best_j)
        for q in range(k):
            if usable:
                hint[i, q] = best_j[q]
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
def topological_batch_hinted(pos, n_src, n_top, hint, indptr, indices, nnz):
    """:func:`topological_batch` with a hint per trial, ``hint [B, n_src, k]`` int32
    (:func:`topological_trial_hinted`; -1 everywhere at first)."""
    for b in range(pos.shape[0]):
        nnz[b] = topological_trial_hinted(pos[b], n_src, pos.shape[1], n_top, hint[b],
                                          indptr[b], indices[b])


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
