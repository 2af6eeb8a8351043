"""Compiled graph metrics on CSR neighbour graphs (agents only; non-member nodes ignored)."""

from __future__ import annotations

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic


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


@intrinsic
def _popcount(typingctx, x):
    """Population count of a uint64 (LLVM ctpop: one POPCNT instruction where the CPU has it)."""
    if not isinstance(x, types.Integer):
        return None
    sig = types.int64(x)

    def codegen(context, builder, signature, args):
        count = builder.ctpop(args[0])
        return builder.zext(count, ir.IntType(64)) if count.type.width < 64 else count

    return sig, codegen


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
    for b in range(indptr.shape[0]):
        ip = indptr[b]
        ix = indices[b]
        uptr, uidx = undirected(ip, ix, n)
        out[b, 0] = components(uptr, uidx, n)
        out[b, 1] = clustering(uptr, uidx, n)
        iso = 0
        for i in range(n):
            if ip[i + 1] == ip[i]:
                iso += 1
        out[b, 2] = iso / n
        out[b, 3] = ip[n] / n
