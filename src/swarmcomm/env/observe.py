"""What each agent observes: its own state and up to K members of N_i (docs/model.md section 11).

One compiled kernel fills the own-state and neighbour part of every agent's observation over
a whole batch, from the same CSR graph the step uses (:class:`swarmcomm.comm.base.Graph`):

- own state (:data:`OWN`): x / width, y / height, cos h_i, sin h_i;
- K slots of :data:`SLOT` values, one per listed member j of N_i (agents only: the task's
  bodies, such as the leader, belong to the task's observation): the offset p_j - p_i over
  ``scale`` px, in the agent's frame (x along h_i) or the world frame, cos and sin of
  h_j - h_i, and a mask of 1. Empty slots are all zero (mask 0).

When |N_i| > K, the K nearest members are listed. Members are ordered by distance, nearest
first, ties by index; their indices are returned beside the observation ([B, N, K], -1 when
empty).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["OWN", "SLOT", "observe_agents", "to_frame"]

#: Values of the own state and of one neighbour slot.
OWN = 4
SLOT = 5


@njit(cache=True)
def observe_agents(pos, head, indptr, indices, n, k, ego, inv_scale, width, height, out,
                   members):
    """Own state and the K nearest members of N_i of every agent of every trial.

    Parameters
    ----------
    pos : [B, N, 2] px; head : [B, N] rad
        The agents' state.
    indptr : [B, N + 1]; indices : [B, cap]
        N_i (CSR); nodes ``>= n`` (task bodies) are skipped.
    n, k : int
        Agents, slots.
    ego : bool
        Offsets in the agent's frame (x along its heading) rather than the world's.
    inv_scale : float
        1 / the length scale of offsets, 1 / px.
    width, height : float
        The arena, px (own position normalised by it).
    out : [B, N, D] float32
        Receives values 0 .. OWN + SLOT k - 1 of each row (the rest untouched).
    members : [B, N, k] int64
        Receives the listed members, nearest first (-1 for an empty slot).
    """
    n_b = pos.shape[0]
    dist = np.empty(k)
    who = np.empty(k, np.int64)
    for b in range(n_b):
        ip = indptr[b]
        ix = indices[b]
        for i in range(n):
            xi = pos[b, i, 0]
            yi = pos[b, i, 1]
            c = math.cos(head[b, i])
            s = math.sin(head[b, i])
            o = out[b, i]
            o[0] = xi / width
            o[1] = yi / height
            o[2] = c
            o[3] = s
            if k == 0:
                continue
            # The k nearest members: insertion into a sorted buffer of (distance^2, index).
            m = 0
            for q in range(ip[i], ip[i + 1]):
                j = ix[q]
                if j >= n:
                    continue
                ex = pos[b, j, 0] - xi
                ey = pos[b, j, 1] - yi
                d2 = ex * ex + ey * ey
                if m == k and (d2 > dist[m - 1] or (d2 == dist[m - 1] and j > who[m - 1])):
                    continue
                r = m if m < k else k - 1
                while r > 0 and (dist[r - 1] > d2 or (dist[r - 1] == d2 and who[r - 1] > j)):
                    dist[r] = dist[r - 1]
                    who[r] = who[r - 1]
                    r -= 1
                dist[r] = d2
                who[r] = j
                if m < k:
                    m += 1
            for r in range(k):
                base = OWN + SLOT * r
                if r >= m:
                    members[b, i, r] = -1
                    for v in range(SLOT):
                        o[base + v] = 0.0
                    continue
                j = who[r]
                members[b, i, r] = j
                ex = (pos[b, j, 0] - xi) * inv_scale
                ey = (pos[b, j, 1] - yi) * inv_scale
                if ego:
                    o[base] = ex * c + ey * s
                    o[base + 1] = ey * c - ex * s
                else:
                    o[base] = ex
                    o[base + 1] = ey
                dh = head[b, j] - head[b, i]
                o[base + 2] = math.cos(dh)
                o[base + 3] = math.sin(dh)
                o[base + 4] = 1.0


def to_frame(vec: np.ndarray, head: np.ndarray, ego: bool) -> np.ndarray:
    """Vectors in the agent's frame (x along its heading) or unchanged (world frame).

    vec [B, N, 2]; head [B, N] rad -> [B, N, 2].
    """
    if not ego:
        return vec
    c, s = np.cos(head), np.sin(head)
    x, y = vec[..., 0], vec[..., 1]
    return np.stack([x * c + y * s, y * c - x * s], axis=-1)
