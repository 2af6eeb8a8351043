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


#: Rows of more words than this are counted after a breadth-first relabelling (1024 agents).
RELABEL_WORDS = 16

#: Largest swarm for which :func:`graph_metrics_batch` uses bitset rows (128 words per row,
#: 8 MiB of scratch). Measured against the list path (an undirected copy, then a stamp
#: array): faster up to 1000 agents for every graph, and at 5000 for dense metric clusters
#: (5x), slower at 5000 for sparse graphs (which the batch gives to the list path).
BITSET_MAX_N = 8192


@njit(cache=True)
def _isolated_and_degree(ip, n, out):
    """out[2]: fraction of agents with an empty N_i; out[3]: links per agent."""
    iso = 0
    for i in range(n):
        if ip[i + 1] == ip[i]:
            iso += 1
    out[2] = iso / n
    out[3] = ip[n] / n


#: The masks of the six stages of :func:`_transpose64` (the low half of each 2j-bit group).
_TMASKS = (np.uint64(0x00000000FFFFFFFF), np.uint64(0x0000FFFF0000FFFF),
           np.uint64(0x00FF00FF00FF00FF), np.uint64(0x0F0F0F0F0F0F0F0F),
           np.uint64(0x3333333333333333), np.uint64(0x5555555555555555))


@njit(cache=True)
def _transpose64(a):
    """Transpose a 64 x 64 bit matrix in place: bit c of ``a[r]`` (bit 0 the lowest) and bit r
    of ``a[c]`` trade places.

    Parameters
    ----------
    a : ndarray [64] uint64

    Six stages of block swaps (Hacker's Delight, section 7-3): at stage j = 32, 16, ..., 1 the
    upper j bits of each 2j-bit group of row k trade with the lower j bits of row k + j.
    """
    j = np.uint64(32)
    for stage in range(6):
        m = _TMASKS[stage]
        jj = np.int64(j)
        for blk in range(0, 64, 2 * jj):
            for k in range(blk, blk + jj):
                t = ((a[k] >> j) ^ a[k + jj]) & m
                a[k + jj] ^= t
                a[k] ^= t << j
        j >>= np.uint64(1)


@njit(cache=True)
def _symmetrize(bits, n, words, ta, tb):
    """OR the bit matrix ``bits[:n, :words]`` (row i, bit j: i -> j) with its transpose, in
    64 x 64 blocks; rows past n read as empty. ``ta``, ``tb``: [64] uint64 scratch."""
    z = np.uint64(0)
    for bi in range(words):
        for bj in range(bi, words):  # blocks (bi, bj) and (bj, bi) together: in place
            for r in range(64):
                ri = bi * 64 + r
                rj = bj * 64 + r
                ta[r] = bits[ri, bj] if ri < n else z
                tb[r] = bits[rj, bi] if rj < n else z
            _transpose64(ta)
            if bi != bj:
                _transpose64(tb)
            for r in range(64):
                ri = bi * 64 + r
                rj = bj * 64 + r
                if ri < n:
                    bits[ri, bj] |= tb[r]
                if rj < n:
                    bits[rj, bi] |= ta[r]


@njit(cache=True)
def _undirected_bits(ip, ix, n, bits):
    """The undirected simple graph of a directed CSR graph (i ~ j if i -> j or j -> i; nodes
    >= n and self-links dropped) as bitset rows ``bits[:n, :ceil(n / 64)]``.

    Row i's own bits are gathered in four interleaved scratch rows (link s into row s mod 4),
    so that consecutive links to the same word do not wait on each other's store. The reverse
    links are set one by one in a sparse graph, and by a blockwise transpose of the whole
    matrix in a dense one (cost words^2 64 x 64 transposes instead of one memory update per
    link).
    """
    words = (n + 63) // 64
    uw = np.uint64(words)
    un = np.uint64(n)
    one = np.uint64(1)
    z = np.uint64(0)
    s6 = np.uint64(6)
    for i in range(n):
        for w in range(words):
            bits[i, w] = z
    dense = ip[n] - ip[0] > 280 * words * words
    acc = np.zeros(4 * words, np.uint64)
    for i in range(n):
        ui = np.uint64(i)
        for s in range(np.uint64(ip[i]), np.uint64(ip[i + 1])):
            j = np.uint64(ix[s])
            if j < un:
                acc[(s & np.uint64(3)) * uw + (j >> s6)] |= one << (j & np.uint64(63))
                if not dense:
                    bits[j, ui >> s6] |= one << (ui & np.uint64(63))
        for w in range(uw):
            bits[ui, w] |= acc[w] | acc[uw + w] | acc[2 * uw + w] | acc[3 * uw + w]
            acc[w] = z
            acc[uw + w] = z
            acc[2 * uw + w] = z
            acc[3 * uw + w] = z
    if dense:
        _symmetrize(bits, n, words, np.empty(64, np.uint64), np.empty(64, np.uint64))
    for i in range(n):  # self-links
        bits[i, i >> 6] &= ~(one << np.uint64(i & 63))


@njit(cache=True)
def _bit_components(bits, n, queue):
    """Connected components of the undirected bitset graph ``bits[:n]``: breadth-first
    search, a frontier word at a time (n x words operations). ``queue`` [>= n] int64
    receives the nodes in the order visited (each component contiguous)."""
    words = (n + 63) // 64
    uw = np.uint64(words)
    one = np.uint64(1)
    seen = np.zeros(words, np.uint64)
    comps = 0
    head = 0
    tail = 0
    for root in range(n):
        if seen[root >> 6] & (one << np.uint64(root & 63)):
            continue
        comps += 1
        seen[root >> 6] |= one << np.uint64(root & 63)
        queue[tail] = root
        tail += 1
        while head < tail:
            u = np.uint64(queue[head])
            head += 1
            for w in range(uw):
                new = bits[u, w] & ~seen[w]
                if new:
                    seen[w] |= new
                    while new:
                        queue[tail] = (np.int64(w) << 6) + _ctz(new)
                        tail += 1
                        new &= new - one
    return comps


@njit(cache=True)
def _relabel(bits, n, queue, rel, new):
    """``rel`` = the bitset graph ``bits`` with node ``queue[q]`` renamed q; ``new[i]``
    receives node i's new name. In breadth-first order each component's nodes are
    contiguous, and the neighbours of a node of a spatial graph have nearby names, so that
    its row spans few words."""
    words = (n + 63) // 64
    one = np.uint64(1)
    for q in range(n):
        new[queue[q]] = q
    for i in range(n):
        for w in range(words):
            rel[i, w] = 0
    for i in range(n):
        ni = new[i]
        for w in range(words):
            row = bits[i, w]
            while row:
                j = new[(w << 6) + _ctz(row)]
                row &= row - one
                rel[ni, j >> 6] |= one << np.uint64(j & 63)


@njit(cache=True, inline="always")
def _above(i):
    """Mask of the bits above bit ``i & 63`` of a word (uint64)."""
    one = np.uint64(1)
    return ~((one << np.uint64((i & 63) + 1)) - one) if (i & 63) < 63 else np.uint64(0)


@njit(cache=True)
def _bit_links(bits, n, deg, links, window):
    """``links[i]`` = 2 x the links among the neighbours of i (sum over neighbours u of
    |N(i) & N(u)|); each linked pair i < u is intersected once and counts for both.

    A neighbour u with degree 1 has N(u) = {i}, which N(i) lacks: its term is 0 and needs no
    special case. Up to 4 words a row, row i stays in registers; with ``window`` each pair
    intersects only the words both rows span.
    """
    words = (n + 63) // 64
    uw = np.uint64(words)
    one = np.uint64(1)
    s6 = np.uint64(6)
    if words <= 4:
        b4 = bits
        if bits.shape[1] < 4:
            b4 = np.zeros((n, 4), np.uint64)
        for i in range(n):
            for w in range(words):
                b4[i, w] = bits[i, w]
            for w in range(words, 4):
                b4[i, w] = np.uint64(0)
        for i in range(n):
            if deg[i] < 2:
                continue
            ui = np.uint64(i)
            r0 = b4[ui, 0]
            r1 = b4[ui, 1]
            r2 = b4[ui, 2]
            r3 = b4[ui, 3]
            li = 0
            w0 = np.uint64(i >> 6)
            for w in range(w0, np.uint64(4)):
                row = b4[ui, w] & _above(i) if w == w0 else b4[ui, w]
                while row:
                    u = (w << s6) + np.uint64(_ctz(row))
                    row &= row - one
                    c = (_popcount(r0 & b4[u, 0]) + _popcount(r1 & b4[u, 1])
                         + _popcount(r2 & b4[u, 2]) + _popcount(r3 & b4[u, 3]))
                    li += c
                    links[u] += c
            links[i] += li
    elif not window:
        for i in range(n):
            if deg[i] < 2:
                continue
            ui = np.uint64(i)
            li = 0
            w0 = np.uint64(i >> 6)
            for w in range(w0, uw):
                row = bits[ui, w] & _above(i) if w == w0 else bits[ui, w]
                while row:
                    u = (w << s6) + np.uint64(_ctz(row))
                    row &= row - one
                    c = 0
                    for v in range(uw):
                        c += _popcount(bits[ui, v] & bits[u, v])
                    li += c
                    links[u] += c
            links[i] += li
    else:
        # Only the words that both rows span (few, for a spatial graph after _relabel).
        lo = np.empty(n, np.uint64)
        hi = np.empty(n, np.uint64)
        for i in range(n):
            ui = np.uint64(i)
            w = np.uint64(0)
            while w < uw - one and bits[ui, w] == 0:
                w += one
            lo[i] = w
            w = uw - one
            while w > lo[i] and bits[ui, w] == 0:
                w -= one
            hi[i] = w
        for i in range(n):
            if deg[i] < 2:
                continue
            ui = np.uint64(i)
            li = 0
            w0 = np.uint64(i >> 6)
            for w in range(max(w0, lo[i]), hi[i] + one):
                row = bits[ui, w] & _above(i) if w == w0 else bits[ui, w]
                while row:
                    u = (w << s6) + np.uint64(_ctz(row))
                    row &= row - one
                    c = 0
                    for v in range(max(lo[i], lo[u]), min(hi[i], hi[u]) + one):
                        c += _popcount(bits[ui, v] & bits[u, v])
                    li += c
                    links[u] += c
            links[i] += li


@njit(cache=True)
def graph_metrics_bits(ip, ix, n, bits, out):
    """Graph metrics of one directed CSR graph with bitset rows.

    Parameters
    ----------
    ip : [n + 1] int64; ix : [nnz] int32
        The neighbour graph (rows are the n agents; indices >= n are non-member nodes).
    bits : [n, words] uint64
        Scratch, words >= ceil(n / 64) (overwritten; 4 words or more spare a copy).
    out : [4] float64
        Receives weak components, mean clustering coefficient, isolated fraction, mean degree.
    """
    words = (n + 63) // 64
    _undirected_bits(ip, ix, n, bits)
    queue = np.empty(max(n, 1), np.int64)
    comps = _bit_components(bits, n, queue)
    deg = np.zeros(n, np.int64)
    for i in range(n):
        k = 0
        for w in range(words):
            k += _popcount(bits[i, w])
        deg[i] = k
    links = np.zeros(n, np.int64)
    if words <= RELABEL_WORDS:
        _bit_links(bits, n, deg, links, False)
    else:  # large swarms: count in breadth-first names, over the words rows share
        rel = np.empty((n, words), np.uint64)
        new = np.empty(n, np.int64)
        _relabel(bits, n, queue, rel, new)
        ndeg = np.empty(n, np.int64)
        for i in range(n):
            ndeg[new[i]] = deg[i]
        nlinks = np.zeros(n, np.int64)
        _bit_links(rel, n, ndeg, nlinks, True)
        for i in range(n):
            links[i] = nlinks[new[i]]
    total = 0.0
    for i in range(n):  # in agent order: the same sum as the list path, bit for bit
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
    words = (n + 63) // 64
    bits = np.empty((1, 4), np.uint64)
    for b in range(indptr.shape[0]):
        # Bitset rows cost about n x words word operations whatever the links; a sparse graph
        # of a large swarm is cheaper as lists (measured: 5000 agents, 7 links each).
        links = indptr[b, n] - indptr[b, 0]
        if n <= BITSET_MAX_N and (words <= 4 or 4 * links >= n * words):
            if bits.shape[0] < n:
                bits = np.empty((max(n, 1), max(words, 4)), np.uint64)
            graph_metrics_bits(indptr[b], indices[b], n, bits, out[b])
        else:
            graph_metrics_lists(indptr[b], indices[b], n, out[b])
