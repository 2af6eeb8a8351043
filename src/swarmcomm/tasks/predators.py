"""The avoid task's predators: start formations, strategies and the largest component.

Every function works on a whole batch: predators ``q`` [B, P, 2] px with headings ``psi``
[B, P] rad, agents ``pos`` [B, N, 2] px (docs/model.md section 5.5). A strategy gives each
predator an *aim point*; :func:`steer` turns the predator toward it by at most the turn limit
and moves it; :func:`keep_apart` then keeps the predators apart and inside the arena, with room
for an agent between any two of them and between any of them and a wall, so that rigid bodies
can always be resolved. The ``line`` strategy needs none of this: it keeps a fixed velocity.
"""

from __future__ import annotations

import math

import numpy as np

from swarmcomm.kernels.task_avoid import PAIR_GAP, WALL_GAP, keep_apart, largest_component

__all__ = ["WALL_GAP", "PAIR_GAP", "bearings", "line_offsets", "free_centroid",
           "nearest_free", "encircle_aims", "ring_aims", "relay_attackers", "steer",
           "keep_apart", "largest_component"]

def bearings(theta0: np.ndarray, n_pred: int) -> np.ndarray:
    """Evenly spaced bearings [B, P] rad: theta0 [B] + 2 pi j / P (j = 0 is theta0 itself)."""
    return theta0[:, None] + (2.0 * math.pi / n_pred) * np.arange(n_pred)[None, :]


def line_offsets(n_pred: int, start_radius: float, body: float) -> np.ndarray:
    """Lateral offsets [P] px of ``line`` predators abreast: lanes spread evenly over the start
    disk's diameter, at least :data:`PAIR_GAP` body radii apart; [0.] for one predator."""
    if n_pred == 1:
        return np.zeros(1)
    lane = max(2.0 * start_radius / (n_pred - 1), PAIR_GAP * body)
    return (np.arange(n_pred) - (n_pred - 1) / 2.0) * lane


def free_centroid(pos: np.ndarray, captured: np.ndarray) -> np.ndarray:
    """Centroid [B, 2] px of the agents not captured (of all agents where all are captured)."""
    free = ~captured
    free = np.where(free.any(axis=1, keepdims=True), free, True)
    w = free[..., None].astype(np.float64)
    return (pos * w).sum(axis=1) / w.sum(axis=1)


def nearest_free(q: np.ndarray, pos: np.ndarray, captured: np.ndarray) -> np.ndarray:
    """Position [B, P, 2] px of each predator's nearest agent not yet captured (the nearest
    agent of all where every agent is captured; ties: the lowest index)."""
    d2 = ((pos[:, None, :, :] - q[:, :, None, :]) ** 2).sum(axis=-1)  # [B, P, N]
    blocked = captured & ~captured.all(axis=1, keepdims=True)
    d2 = np.where(blocked[:, None, :], np.inf, d2)
    j = np.argmin(d2, axis=2)  # [B, P]
    return np.take_along_axis(pos, j[..., None], axis=1)


def ring_aims(centre: np.ndarray, u: np.ndarray, radius: np.ndarray | float) -> np.ndarray:
    """Points [B, P, 2] px at ``radius`` (px, scalar or [B, P]) along the unit bearings
    ``u`` [B, P, 2] from ``centre`` [B, 2]."""
    r = np.asarray(radius, np.float64)
    if r.ndim:
        r = r[..., None]
    return centre[:, None, :] + u * r


def encircle_aims(q: np.ndarray, centre: np.ndarray, u: np.ndarray, step: float,
                  rho_min: float) -> np.ndarray:
    """Encirclement: each predator aims one ``step`` (px) closer to ``centre`` [B, 2] than it is
    now, on its own bearing ``u`` [B, P, 2], down to the ring of radius ``rho_min`` px."""
    rho = np.hypot(q[..., 0] - centre[:, None, 0], q[..., 1] - centre[:, None, 1])
    return ring_aims(centre, u, np.maximum(rho - step, rho_min))


def relay_attackers(t: int, period: int, n_b: int, n_pred: int) -> np.ndarray:
    """[B, P] bool: the one attacker of iteration t, predator (t // period) mod P."""
    out = np.zeros((n_b, n_pred), bool)
    out[:, (t // period) % n_pred] = True
    return out


def steer(q: np.ndarray, psi: np.ndarray, aim: np.ndarray, speed: float,
          turn: float) -> None:
    """Turn each predator toward its aim point by at most ``turn`` rad and move it ``speed`` px
    along its new heading, or only as far as the aim point (in place: q [B, P, 2], psi [B, P]).
    A predator already at its aim point neither turns nor moves."""
    v = aim - q
    dist = np.hypot(v[..., 0], v[..., 1])
    want = np.arctan2(v[..., 1], v[..., 0])
    delta = np.mod(want - psi + math.pi, 2.0 * math.pi) - math.pi
    psi += np.where(dist > 0, np.clip(delta, -turn, turn), 0.0)
    psi[:] = np.mod(psi + math.pi, 2.0 * math.pi) - math.pi
    step = np.minimum(speed, dist)
    q[..., 0] += step * np.cos(psi)
    q[..., 1] += step * np.sin(psi)
