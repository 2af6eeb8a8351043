"""Compiled hooks of the follow task (docs/model.md section 5.6): the stickiness bookkeeping and
the leader's wander.

Each is one call per iteration for a whole batch, with the numpy hooks' float arithmetic in
the same order (libm's cos, sin and atan2, numpy's clip), so the results are equal to them bit
for bit (``tests/reference/tasks_ref.py``).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

__all__ = ["Stickiness", "Leader", "reaches", "follow_observe", "follow_move", "clip"]


class Stickiness(NamedTuple):
    """The arrays of :class:`swarmcomm.tasks.follow.FollowState` that ``observe`` updates.

    sees, reached, ever : [B, N] bool
        Leader in N_i now; a directed path to it now; a path at least once.
    astk : [B, N] float64; sstk : [B] float64
        Iterations with the leader in N_i, per agent; iterations in which some agent has it.
    """

    sees: np.ndarray
    reached: np.ndarray
    ever: np.ndarray
    astk: np.ndarray
    sstk: np.ndarray


class Leader(NamedTuple):
    """The leader's motion: its state (updated in place) and constants.

    leader : [B, 1, 2] float64 px; lhead : [B, 1] float64 rad; noise : [B, steps] float64 rad
        Position, heading, and the heading steps of every iteration.
    speed, width, height, body : float, px
        Step length per iteration, the arena, the body radius (the leader's centre stays a
        body radius inside the walls).
    """

    leader: np.ndarray
    lhead: np.ndarray
    noise: np.ndarray
    speed: float
    width: float
    height: float
    body: float


@njit(cache=True)
def reaches(indptr, indices, n, target, sees, reached):
    """:func:`swarmcomm.metrics.task.reaches` (the same masks), with less work: who has node
    ``target`` in N_i is read first, and a trial where nobody has it reaches it from nowhere,
    without building the reversed links.

    sees [B, N] bool receives "target in N_i"; reached [B, N] bool "some path i -> ... ->
    target" (breadth-first search over reversed links).
    """
    cnt = np.zeros(n + 1, np.int64)
    fill = np.zeros(n, np.int64)
    queue = np.empty(n, np.int64)
    for b in range(indptr.shape[0]):
        ip = indptr[b]
        ix = indices[b]
        anyone = False
        for i in range(n):
            seen = False
            for s in range(ip[i], ip[i + 1]):
                if ix[s] == target:
                    seen = True
                    break
            sees[b, i] = seen
            reached[b, i] = False
            anyone = anyone or seen
        if not anyone:
            continue
        # Reverse adjacency among agents: rev[cnt[j]:cnt[j + 1]] lists i with j in N_i.
        cnt[:] = 0
        for i in range(n):
            for s in range(ip[i], ip[i + 1]):
                j = ix[s]
                if j < n:
                    cnt[j + 1] += 1
        for j in range(n):
            cnt[j + 1] += cnt[j]
        rev = np.empty(cnt[n], np.int64)
        fill[:] = cnt[:-1]
        for i in range(n):
            for s in range(ip[i], ip[i + 1]):
                j = ix[s]
                if j < n:
                    rev[fill[j]] = i
                    fill[j] += 1
        head = 0
        tail = 0
        for i in range(n):
            if sees[b, i]:
                reached[b, i] = True
                queue[tail] = i
                tail += 1
        while head < tail:
            j = queue[head]
            head += 1
            for s in range(cnt[j], cnt[j + 1]):
                i = rev[s]
                if not reached[b, i]:
                    reached[b, i] = True
                    queue[tail] = i
                    tail += 1


@njit(cache=True)
def follow_observe(indptr, indices, n, st):
    """Who has the leader (node n) in N_i, who reaches it, and the counts, in place.

    indptr : [B, n + 1] int64; indices : [B, C] int32 (the graph; node n is the leader);
    n : int, agents; st : Stickiness.
    """
    reaches(indptr, indices, n, n, st.sees, st.reached)
    for b in range(st.sees.shape[0]):
        anyone = False
        for i in range(n):
            seen = st.sees[b, i]
            st.astk[b, i] += 1.0 if seen else 0.0
            anyone = anyone or seen
            if st.reached[b, i]:
                st.ever[b, i] = True
        st.sstk[b] += 1.0 if anyone else 0.0


@njit(cache=True)
def clip(x, lo, hi):
    """numpy's clip of a float (its vector loop's order): max(lo, x), then min(hi, that), each
    keeping the second operand on ties and NaN (so a NaN ``x`` stays NaN)."""
    m = lo if lo > x else x
    return hi if hi < m else m


@njit(cache=True)
def follow_move(t, ld):
    """The leader's move from t to t + 1 (``ld``: Leader), in place: heading step
    ``noise[:, t]``, a step of ``speed`` px, reflection at a wall (the heading's component
    across it reversed, the position kept on that axis), clamped inside the walls."""
    lo = ld.body
    hx = ld.width - ld.body
    hy = ld.height - ld.body
    for b in range(ld.leader.shape[0]):
        th = ld.lhead[b, 0] + ld.noise[b, t]
        c = math.cos(th)
        s = math.sin(th)
        x0 = ld.leader[b, 0, 0]
        y0 = ld.leader[b, 0, 1]
        x = x0 + ld.speed * c
        y = y0 + ld.speed * s
        hit_x = (x < lo) or (x > hx)
        hit_y = (y < lo) or (y > hy)
        vx = -c if hit_x else c
        vy = -s if hit_y else s
        ld.leader[b, 0, 0] = clip(x0 if hit_x else x, lo, hx)
        ld.leader[b, 0, 1] = clip(y0 if hit_y else y, lo, hy)
        ld.lhead[b, 0] = math.atan2(vy, vx)
