"""Compiled task forces and reach tests: the pull toward (or away from) a point, and which
agents are within a radius of one.

The tasks call these every iteration for every agent of a batch (goal, rally, follow, avoid,
disperse); each is the same float arithmetic as its numpy form (libm's hypot, the division,
the weight, then the mask), so the results are equal bit for bit.
"""

from __future__ import annotations

import math

from numba import njit

__all__ = ["pull_batch", "pull_point", "masked_zero", "within_batch"]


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
def masked_zero(vx, vy, weight):
    """The force of an agent outside the mask, ``(v / |v|) * weight * 0.0`` per component,
    without the hypot: a signed zero, the sign of ``v``'s component (+ where v = 0) times
    that of ``weight``. Returns (ok, fx, fy); ok is false, and the force must be computed,
    where v or the weight is not finite (NaN or an infinity can give NaN)."""
    if not (math.isfinite(vx) and math.isfinite(vy) and math.isfinite(weight)):
        return False, 0.0, 0.0
    if vx == 0.0 and vy == 0.0:  # |v| = 0: the force is 0.0 before the weight
        return True, 0.0 * weight * 0.0, 0.0 * weight * 0.0
    return True, math.copysign(0.0, vx) * weight * 0.0, math.copysign(0.0, vy) * weight * 0.0


@njit(cache=True)
def pull_point(pos, point, weight, mask, away, out):
    """:func:`pull_batch` toward (or away from) one point per trial, given as ``point``
    [B, 2] float64 px (no [B, 1, 2] view to build); the same bits. An agent outside the mask
    gets its signed zero without the hypot (:func:`masked_zero`).

    pos [B, N, 2] px; weight float; mask [B, N] bool or [B, 0] (every agent); away bool;
    out [B, N, 2] receives the force.
    """
    n_b, n = pos.shape[0], pos.shape[1]
    masked = mask.shape[1] == n
    for b in range(n_b):
        px = point[b, 0]
        py = point[b, 1]
        for i in range(n):
            if away:
                vx = pos[b, i, 0] - px
                vy = pos[b, i, 1] - py
            else:
                vx = px - pos[b, i, 0]
                vy = py - pos[b, i, 1]
            if masked and not mask[b, i]:
                ok, fx, fy = masked_zero(vx, vy, weight)
                if ok:
                    out[b, i, 0] = fx
                    out[b, i, 1] = fy
                    continue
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
