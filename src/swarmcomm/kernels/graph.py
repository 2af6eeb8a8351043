"""Compiled graph metrics on CSR neighbour graphs (agents only; non-member nodes ignored).

Two exact formulations of the per-iteration metrics (weak components, mean clustering
coefficient, isolated fraction, mean degree):

- :func:`graph_metrics_lists`: an undirected CSR graph, breadth-first search and a stamp array
  or bitset rows for the triangles (the general path, any swarm size);
- :func:`graph_metrics_bits`: the undirected adjacency as bitset rows (``ceil(n / 64)`` words
  each) built straight from the directed CSR; components by a breadth-first search over words
  (n x words operations), triangles by popcounts of row intersections, each unordered linked
  pair once. Integer counts are identical, and the clustering sum runs over the agents in the
  same order with the same float operations, so the results are equal bit for bit; it is the
  fast path up to :data:`BITSET_MAX_N` agents.

:func:`graph_metrics_batch` chooses between them.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from swarmcomm.kernels.bits import ctz as _ctz
from swarmcomm.kernels.bits import popcount as _popcount


@njit(cache=True)
def components(uptr, uidx, n):
    """Number of connected components of an undirected CSR graph (breadth-first search)."""
    seen = np.zeros(n, np.bool_)
    queue = np.empty(max(n, 1), np.int64)
    comps = 0
    for root in range(n):
        if seen[root]:
            continue
        comps += 1
        seen[root] = True
        queue[0] = root
        head = 0
        tail = 1
        while head < tail:
            u = queue[head]
            head += 1
            for s in range(uptr[u], uptr[u + 1]):
                v = uidx[s]
                if not seen[v]:
                    seen[v] = True
                    queue[tail] = v
                    tail += 1
    return comps


@njit(cache=True)
def weak_components(indptr, indices, n):
    """Number of weakly connected components of the directed graph on nodes 0..n-1."""
    uptr, uidx = undirected(indptr, indices, n)
    return components(uptr, uidx, n)


@njit(cache=True)
def undirected(indptr, indices, n):
    """Undirected simple graph (i ~ j if i -> j or j -> i) on nodes 0..n-1, as CSR."""
    deg = np.zeros(n + 1, np.int64)
    for i in range(n):
        for s in range(indptr[i], indptr[i + 1]):
            j = indices[s]
            if j < n and j != i:
                deg[i + 1] += 1
                deg[j + 1] += 1
    for i in range(n):
        deg[i + 1] += deg[i]
    raw = np.empty(deg[n], np.int64)
    fill = deg[:-1].copy()
    for i in range(n):
        for s in range(indptr[i], indptr[i + 1]):
            j = indices[s]
            if j < n and j != i:
                raw[fill[i]] = j
                fill[i] += 1
                raw[fill[j]] = i
                fill[j] += 1
    # Deduplicate each row with a stamp array (mutual links appear twice).
    stamp = np.full(n, -1, np.int64)
    uptr = np.zeros(n + 1, np.int64)
    uidx = np.empty(deg[n], np.int64)
    w = 0
    for i in range(n):
        for s in range(deg[i], deg[i + 1]):
            j = raw[s]
            if stamp[j] != i:
                stamp[j] = i
                uidx[w] = j
                w += 1
        uptr[i + 1] = w
    return uptr, uidx[:w]


@njit(cache=True)
def clustering(uptr, uidx, n):
    """Mean local clustering coefficient of an undirected CSR graph (degree < 2 counts 0).

    Counts the links among each node's neighbours either with a stamp array (cost: sum of
    squared degrees) or with bitset rows and popcounts (cost: links x n / 64), whichever is
    cheaper for the graph at hand: dense swarms under the metric model favour bitsets.
    """
    if n == 0:
        return 0.0
    words = (n + 63) // 64
    cost_stamp = 0
    for u in range(n):
        k = uptr[u + 1] - uptr[u]
        cost_stamp += k * k
    total = 0.0
    if cost_stamp <= (uptr[n] + n) * words:
        stamp = np.full(n, -1, np.int64)
        for i in range(n):
            k = uptr[i + 1] - uptr[i]
            if k < 2:
                continue
            for s in range(uptr[i], uptr[i + 1]):
                stamp[uidx[s]] = i
            links = 0
            for s in range(uptr[i], uptr[i + 1]):
                u = uidx[s]
                for q in range(uptr[u], uptr[u + 1]):
                    if stamp[uidx[q]] == i:
                        links += 1
            total += links / (k * (k - 1.0))  # each neighbour pair was counted twice
    else:
        bits = np.zeros((n, words), np.uint64)
        for i in range(n):
            for s in range(uptr[i], uptr[i + 1]):
                j = uidx[s]
                bits[i, j >> 6] |= np.uint64(1) << np.uint64(j & 63)
        for i in range(n):
            k = uptr[i + 1] - uptr[i]
            if k < 2:
                continue
            links = 0
            for s in range(uptr[i], uptr[i + 1]):
                u = uidx[s]
                for w in range(words):
                    links += _popcount(bits[i, w] & bits[u, w])
            total += links / (k * (k - 1.0))
    return total / n


#: Largest swarm for which :func:`graph_metrics_batch` uses bitset rows (8 words per row).
BITSET_MAX_N = 512


@njit(cache=True)
def _isolated_and_degree(ip, n, out):
    """out[2]: fraction of agents with an empty N_i; out[3]: links per agent."""
    iso = 0
    for i in range(n):
        if ip[i + 1] == ip[i]:
            iso += 1
    out[2] = iso / n
    out[3] = ip[n] / n


@njit(cache=True)
def graph_metrics_bits(ip, ix, n, bits, out):
    """Graph metrics of one directed CSR graph with bitset rows.

    Parameters
    ----------
    ip : [n + 1] int64; ix : [nnz] int32
        The neighbour graph (rows are the n agents; indices >= n are non-member nodes).
    bits : [n, words] uint64
        Scratch, words >= ceil(n / 64) (overwritten).
    out : [4] float64
        Receives weak components, mean clustering coefficient, isolated fraction, mean degree.
    """
    words = (n + 63) // 64
    for i in range(n):
        for w in range(words):
            bits[i, w] = 0
    one = np.uint64(1)
    for i in range(n):
        for s in range(ip[i], ip[i + 1]):
            j = ix[s]
            if j < n and j != i:
                bits[i, j >> 6] |= one << np.uint64(j & 63)
                bits[j, i >> 6] |= one << np.uint64(i & 63)
    # Weak components: breadth-first search, a frontier word at a time.
    seen = np.zeros(words, np.uint64)
    queue = np.empty(max(n, 1), np.int64)
    comps = 0
    for root in range(n):
        if seen[root >> 6] & (one << np.uint64(root & 63)):
            continue
        comps += 1
        seen[root >> 6] |= one << np.uint64(root & 63)
        queue[0] = root
        head = 0
        tail = 1
        while head < tail:
            u = queue[head]
            head += 1
            for w in range(words):
                new = bits[u, w] & ~seen[w]
                if new:
                    seen[w] |= new
                    while new:
                        queue[tail] = (w << 6) + _ctz(new)
                        tail += 1
                        new &= new - one
    # Clustering: links among i's neighbours = sum over neighbours u of |N(i) & N(u)|; the
    # term is symmetric in (i, u), so each linked pair is intersected once.
    links = np.zeros(n, np.int64)
    deg = np.zeros(n, np.int64)
    for i in range(n):
        k = 0
        for w in range(words):
            k += _popcount(bits[i, w])
        deg[i] = k
    for i in range(n):
        if deg[i] < 2:
            continue
        for w in range(i >> 6, words):
            row = bits[i, w]
            if w == i >> 6:  # only neighbours u > i
                row &= ~((one << np.uint64((i & 63) + 1)) - one) if (i & 63) < 63 else np.uint64(0)
            while row:
                u = (w << 6) + _ctz(row)
                row &= row - one
                if deg[u] < 2:
                    continue
                c = 0
                for v in range(words):
                    c += _popcount(bits[i, v] & bits[u, v])
                links[i] += c
                links[u] += c
    total = 0.0
    for i in range(n):
        k = deg[i]
        if k < 2:
            continue
        total += links[i] / (k * (k - 1.0))  # each neighbour pair was counted twice
    out[0] = comps
    out[1] = total / n if n > 0 else 0.0
    _isolated_and_degree(ip, n, out)


@njit(cache=True)
def graph_metrics_lists(ip, ix, n, out):
    """Graph metrics of one directed CSR graph through an undirected CSR copy (any n).

    Same parameters and results as :func:`graph_metrics_bits`.
    """
    uptr, uidx = undirected(ip, ix, n)
    out[0] = components(uptr, uidx, n)
    out[1] = clustering(uptr, uidx, n)
    _isolated_and_degree(ip, n, out)


@njit(cache=True)
def graph_metrics_batch(indptr, indices, n, out):
    """Per-trial graph metrics of a batch.

    Parameters
    ----------
    indptr : [B, n + 1]; indices : [B, cap]
        The neighbour graphs (rows are the n agents).
    out : [B, 4] float64
        Receives, per trial: weak components, mean clustering coefficient, fraction of agents
        with an empty N_i, mean out-degree (links per agent, non-member nodes included).
    """
    if n <= BITSET_MAX_N:
        bits = np.empty((max(n, 1), (n + 63) // 64 + 1), np.uint64)
        for b in range(indptr.shape[0]):
            graph_metrics_bits(indptr[b], indices[b], n, bits, out[b])
    else:
        for b in range(indptr.shape[0]):
            graph_metrics_lists(indptr[b], indices[b], n, out[b])
