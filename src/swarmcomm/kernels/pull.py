"""Compiled task forces and reach tests: the pull toward (or away from) a point, and which
agents are within a radius of one.

The tasks call these every iteration for every agent of a batch (goal, rally, follow, avoid,
disperse); each is the same float arithmetic as its numpy form (libm's hypot, the division,
the weight, then the mask), so the results are equal bit for bit.
"""

from __future__ import annotations

import math

from numba import njit

__all__ = ["pull_batch", "within_batch"]


@njit(cache=True)
def pull_batch(pos, target, weight, mask, away, out):
    """Force of ``weight`` toward (or ``away`` from) a target, per agent.

    Parameters
    ----------
    pos : [B, N, 2] float64, px
    target : [B, M, 2] float64, px
        One point per trial (M = 1) or one per agent (M = N).
    weight : float
    mask : [B, N] bool or [B, 0]
        The agents that feel the force; [B, 0]: all of them.
    away : bool
        Push away from the target instead of pulling toward it.
    out : [B, N, 2] float64
        Receives ``weight * v / |v|`` (v = target - pos, or pos - target when ``away``), 0 for
        an agent exactly at its target, times the mask.
    """
    n_b, n = pos.shape[0], pos.shape[1]
    per_agent = target.shape[1] != 1
    masked = mask.shape[1] == n
    for b in range(n_b):
        for i in range(n):
            t = i if per_agent else 0
            if away:
                vx = pos[b, i, 0] - target[b, t, 0]
                vy = pos[b, i, 1] - target[b, t, 1]
            else:
                vx = target[b, t, 0] - pos[b, i, 0]
                vy = target[b, t, 1] - pos[b, i, 1]
            norm = math.hypot(vx, vy)
            fx = 0.0
            fy = 0.0
            if norm > 0.0:
                fx = vx / norm
                fy = vy / norm
            fx = fx * weight
            fy = fy * weight
            if masked:
                m = 1.0 if mask[b, i] else 0.0
                fx = fx * m
                fy = fy * m
            out[b, i, 0] = fx
            out[b, i, 1] = fy


@njit(cache=True)
def within_batch(pos, point, radius, out):
    """out [B, N] bool: agents within ``radius`` px (inclusive) of ``point`` [B, 2]; pos
    [B, N, 2]."""
    for b in range(pos.shape[0]):
        for i in range(pos.shape[1]):
            out[b, i] = math.hypot(pos[b, i, 0] - point[b, 0], pos[b, i, 1] - point[b, 1]) <= radius
