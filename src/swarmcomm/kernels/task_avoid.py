"""Compiled hooks of the avoid task (docs/model.md section 5.5): the predators' disks, contact
and capture bookkeeping, the push away from them, and the steering strategies' aim and move.

Each hook is one call per iteration for a whole batch. The float arithmetic is that of the
numpy hooks (and of :mod:`swarmcomm.tasks.predators`), in the same order: libm's hypot, atan2,
cos and sin, numpy's remainder, clip, minimum and maximum, sums from 0 in agent order. So the
results are equal to them bit for bit (``tests/reference/tasks_ref.py``).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from swarmcomm.kernels.pull import masked_zero

__all__ = ["LINE", "PURSUE", "ENCIRCLE", "RELAY", "STRATEGIES", "Arena", "Contacts", "Hunt",
           "predator_disks", "avoid_observe", "avoid_aim", "push_away", "steer_apart"]

#: Strategy codes of the kernels (``AvoidParams.strategy``).
LINE, PURSUE, ENCIRCLE, RELAY = 0, 1, 2, 3
STRATEGIES = {"line": LINE, "pursue": PURSUE, "encircle": ENCIRCLE, "relay": RELAY}


class Arena(NamedTuple):
    """The predators and the geometry their tests use.

    pred : [B, P, 2] float64, px
        Predator centres.
    body, width, height : float, px
        Body radius and the arena: a predator is present while its body overlaps the arena.
    touch : float, px
        Centre distance below which an agent touches a predator ((2 + TOUCH) body radii).
    r_a : float, px
        Reach of the push (an agent nearer than r_a to a present predator is pushed).
    capture_k : int
        Consecutive iterations of contact that capture an agent.
    """

    pred: np.ndarray
    body: float
    width: float
    height: float
    touch: float
    r_a: float
    capture_k: int


class Contacts(NamedTuple):
    """The bookkeeping ``observe`` updates in place (:class:`swarmcomm.tasks.avoid.AvoidState`).

    caught, captured : [B, N] bool; near : [B, P, N] bool; hold : [B, N] int64;
    t_cap : [B] int64; lcc_sum, lcc_n, lcc_now : [B] float64.
    """

    caught: np.ndarray
    near: np.ndarray
    hold: np.ndarray
    captured: np.ndarray
    t_cap: np.ndarray
    lcc_sum: np.ndarray
    lcc_n: np.ndarray
    lcc_now: np.ndarray


class Hunt(NamedTuple):
    """What a steering strategy aims with.

    strategy : int
        :data:`PURSUE`, :data:`ENCIRCLE` or :data:`RELAY` (:data:`LINE` aims at nothing).
    nearest : bool
        Pursuers chase the nearest free agent (else the free agents' centroid).
    bearing : [B, P, 2] float64
        Each predator's unit approach / station bearing.
    aim : [B, P, 2] float64, px
        Receives each predator's aim point.
    attacking : [B, P] bool
        Receives the relay's attacker (relay only).
    step, rho_min : float, px
        Encircle: how much closer each aim is than the predator, and the smallest ring.
    period : int; standoff : float, px
        Relay: iterations per attacker, and the waiting predators' ring radius.
    """

    strategy: int
    nearest: bool
    bearing: np.ndarray
    aim: np.ndarray
    attacking: np.ndarray
    step: float
    rho_min: float
    period: int
    standoff: float


@njit(cache=True)
def _present(pred, b, p, body, width, height):
    x = pred[b, p, 0]
    y = pred[b, p, 1]
    return (x >= -body) and (x <= width + body) and (y >= -body) and (y <= height + body)


@njit(cache=True)
def predator_disks(pred, body, width, height, out):
    """out [B, P, 3]: each predator's disk (x, y, radius), radius 0 once its body has left the
    arena. pred [B, P, 2] px; body, width, height px."""
    for b in range(pred.shape[0]):
        for p in range(pred.shape[1]):
            out[b, p, 0] = pred[b, p, 0]
            out[b, p, 1] = pred[b, p, 1]
            out[b, p, 2] = body if _present(pred, b, p, body, width, height) else 0.0


@njit(cache=True)
def _mod(a, m):
    """numpy's remainder of floats (the sign of ``m``)."""
    r = np.fmod(a, m)
    if r != 0.0:
        if (m < 0.0) != (r < 0.0):
            r += m
    else:
        r = math.copysign(0.0, m)
    return r


@njit(cache=True)
def _clip(x, lo, hi):
    """numpy's clip of a float (see :func:`swarmcomm.kernels.task_follow.clip`)."""
    m = lo if lo > x else x
    return hi if hi < m else m


@njit(cache=True)
def avoid_aim(pos, t, arena, captured, hunt):
    """Each steering predator's aim point for its move from t to t + 1, in place (``hunt``:
    Hunt; see :meth:`swarmcomm.tasks.avoid.Avoid._hunt`), from the agents ``pos`` [B, N, 2]
    px not ``captured`` [B, N] (after iteration t's captures); nothing for :data:`LINE`."""
    if hunt.strategy == LINE:
        return
    pred = arena.pred
    n_b, n_p, n = pred.shape[0], pred.shape[1], pos.shape[1]
    attacker = (t // hunt.period) % n_p if hunt.strategy == RELAY else 0
    for b in range(n_b):
        # The centroid of the free agents (of all, where all are captured): sums from 0.
        all_caught = True
        for i in range(n):
            if not captured[b, i]:
                all_caught = False
                break
        sx = 0.0
        sy = 0.0
        sw = 0.0
        for i in range(n):
            w = 1.0 if (all_caught or not captured[b, i]) else 0.0
            sx += pos[b, i, 0] * w
            sy += pos[b, i, 1] * w
            sw += w
        cx = sx / sw
        cy = sy / sw
        for p in range(n_p):
            ux = hunt.bearing[b, p, 0]
            uy = hunt.bearing[b, p, 1]
            if hunt.strategy == ENCIRCLE:
                rho = math.hypot(pred[b, p, 0] - cx, pred[b, p, 1] - cy)
                r = rho - hunt.step
                if not (r > hunt.rho_min or np.isnan(r)):  # numpy's maximum
                    r = hunt.rho_min
                hunt.aim[b, p, 0] = cx + ux * r
                hunt.aim[b, p, 1] = cy + uy * r
                continue
            if hunt.nearest:  # the nearest free agent (first minimum; a NaN wins)
                best = 0
                best_d = np.inf
                for i in range(n):
                    if captured[b, i] and not all_caught:
                        d = np.inf
                    else:
                        dx = pos[b, i, 0] - pred[b, p, 0]
                        dy = pos[b, i, 1] - pred[b, p, 1]
                        d = dx * dx + dy * dy
                    if i == 0 or d < best_d or (np.isnan(d) and not np.isnan(best_d)):
                        best = i
                        best_d = d
                    if np.isnan(best_d):
                        break
                chase_x = pos[b, best, 0]
                chase_y = pos[b, best, 1]
            else:
                chase_x = cx
                chase_y = cy
            if hunt.strategy == RELAY:
                hunt.attacking[b, p] = p == attacker
                if p != attacker:
                    chase_x = cx + ux * hunt.standoff
                    chase_y = cy + uy * hunt.standoff
            hunt.aim[b, p, 0] = chase_x
            hunt.aim[b, p, 1] = chase_y


@njit(cache=True)
def avoid_observe(indptr, indices, pos, t, arena, st):
    """The events of iteration t, in place (see :meth:`swarmcomm.tasks.avoid.Avoid.observe`).

    Parameters
    ----------
    indptr : [B, N + 1] int64; indices : [B, C] int32
        The neighbour graph N_i(t).
    pos : [B, N, 2] float64, px
    t : int
    arena : Arena
    st : Contacts
        Updated: contact (caught), reach (near), consecutive contact (hold), capture and its
        first iteration, the largest component summed over iterations with a predator present.
    """
    pred = arena.pred
    n_b, n_p, n = pred.shape[0], pred.shape[1], pos.shape[1]
    inside = np.empty(n_p, np.bool_)
    largest_component(indptr, indices, n, st.lcc_now)
    for b in range(n_b):
        attacked = False
        for p in range(n_p):
            inside[p] = _present(pred, b, p, arena.body, arena.width, arena.height)
            attacked = attacked or inside[p]
        any_new = False
        for i in range(n):
            touch = False
            for p in range(n_p):
                d = math.hypot(pos[b, i, 0] - pred[b, p, 0], pos[b, i, 1] - pred[b, p, 1])
                if d < arena.touch and inside[p]:
                    touch = True
                st.near[b, p, i] = d < arena.r_a and inside[p]
            if touch:
                st.caught[b, i] = True
                st.hold[b, i] += 1
            else:
                st.hold[b, i] = 0
            if st.hold[b, i] >= arena.capture_k and not st.captured[b, i]:
                st.captured[b, i] = True
                any_new = True
        if st.t_cap[b] < 0 and any_new:
            st.t_cap[b] = t
        st.lcc_sum[b] += st.lcc_now[b] if attacked else 0.0
        st.lcc_n[b] += 1.0 if attacked else 0.0


@njit(cache=True)
def push_away(pos, pred, push, near, out):
    """out [B, N, 2]: the sum over predators p, in order, of the push of weight ``push`` away
    from p for the agents near it (``near`` [B, P, N]); the first term as it is, the others
    added (as ``f = pull_0; f += pull_1 ...``). pos [B, N, 2], pred [B, P, 2] px."""
    n_b, n_p, n = pred.shape[0], pred.shape[1], pos.shape[1]
    for b in range(n_b):
        for i in range(n):
            sx = 0.0
            sy = 0.0
            for p in range(n_p):
                vx = pos[b, i, 0] - pred[b, p, 0]
                vy = pos[b, i, 1] - pred[b, p, 1]
                ok = False
                if not near[b, p, i]:  # out of reach: a signed zero, without the hypot
                    ok, fx, fy = masked_zero(vx, vy, push)
                if not ok:
                    norm = math.hypot(vx, vy)
                    fx = 0.0
                    fy = 0.0
                    if norm > 0.0:
                        fx = vx / norm
                        fy = vy / norm
                    m = 1.0 if near[b, p, i] else 0.0
                    fx = fx * push * m
                    fy = fy * push * m
                if p == 0:
                    sx = fx
                    sy = fy
                else:
                    sx += fx
                    sy += fy
            out[b, i, 0] = sx
            out[b, i, 1] = sy


@njit(cache=True)
def steer_apart(q, psi, aim, speed, turn, width, height, body, sweeps):
    """Move steering predators from t to t + 1, in place (q [B, P, 2] px, psi [B, P] rad):
    turn toward the aim point by at most ``turn`` rad and step ``speed`` px along the new
    heading, or only as far as the aim (:func:`swarmcomm.tasks.predators.steer`); then keep
    them apart and inside the arena (:func:`swarmcomm.tasks.predators.keep_apart`, at most
    ``sweeps`` sweeps)."""
    two_pi = 2.0 * math.pi
    for b in range(q.shape[0]):
        for p in range(q.shape[1]):
            vx = aim[b, p, 0] - q[b, p, 0]
            vy = aim[b, p, 1] - q[b, p, 1]
            dist = math.hypot(vx, vy)
            want = math.atan2(vy, vx)
            delta = _mod(want - psi[b, p] + math.pi, two_pi) - math.pi
            h = psi[b, p] + (_clip(delta, -turn, turn) if dist > 0 else 0.0)
            h = _mod(h + math.pi, two_pi) - math.pi
            psi[b, p] = h
            step = speed if (speed < dist or np.isnan(speed)) else dist  # numpy's minimum
            q[b, p, 0] += step * math.cos(h)
            q[b, p, 1] += step * math.sin(h)
    keep_apart(q, width, height, body, sweeps)


#: Least distance from a steering predator's centre to a wall, in body radii: its own radius,
#: an agent's diameter, and twice the contact slack (docs/model.md section 2), so that an agent
#: always fits between a predator and a wall.
WALL_GAP = 3.05
#: Least distance between two predators' centres, in body radii: two radii, an agent's
#: diameter between them, and the slack on both sides.
PAIR_GAP = 4.1


@njit(cache=True)
def keep_apart(q, width, height, body, sweeps):
    """Keep steering predators apart and inside the arena, in place.

    Parameters
    ----------
    q : [B, P, 2] float64, px
        Predator positions (updated in place).
    width, height, body : float, px
        The arena and the body radius.
    sweeps : int
        Most Gauss-Seidel sweeps per trial: pairs closer than :data:`PAIR_GAP` body radii are
        moved apart equally along their centre line (a coincident pair along x), then every
        predator is clamped to :data:`WALL_GAP` body radii from the walls; it stops at the first
        sweep that moves nothing.
    """
    gap = PAIR_GAP * body
    lo = WALL_GAP * body
    hx = max(width - lo, lo)
    hy = max(height - lo, lo)
    n_pred = q.shape[1]
    for b in range(q.shape[0]):
        for _ in range(sweeps):
            moved = False
            for i in range(n_pred):
                for j in range(i + 1, n_pred):
                    dx = q[b, j, 0] - q[b, i, 0]
                    dy = q[b, j, 1] - q[b, i, 1]
                    d = math.sqrt(dx * dx + dy * dy)
                    if d >= gap:
                        continue
                    if d > 0.0:
                        ux, uy = dx / d, dy / d
                    else:
                        ux, uy = 1.0, 0.0
                    half = 0.5 * (gap - d) * (1.0 + 1e-9)
                    q[b, i, 0] -= ux * half
                    q[b, i, 1] -= uy * half
                    q[b, j, 0] += ux * half
                    q[b, j, 1] += uy * half
                    moved = True
            for i in range(n_pred):
                x = min(max(q[b, i, 0], lo), hx)
                y = min(max(q[b, i, 1], lo), hy)
                if x != q[b, i, 0] or y != q[b, i, 1]:
                    q[b, i, 0] = x
                    q[b, i, 1] = y
                    moved = True
            if not moved:
                break


@njit(cache=True)
def _root(parent, i):
    while parent[i] != i:
        parent[i] = parent[parent[i]]  # path halving
        i = parent[i]
    return i


@njit(cache=True)
def largest_component(indptr, indices, n, out):
    """Fraction of agents in the largest weakly connected component, per trial.

    Parameters
    ----------
    indptr : [B, n + 1] int64; indices : [B, cap] int32
        The neighbour graphs (rows are the n agents; indices >= n, non-member nodes, are
        ignored; link direction is ignored).
    n : int
        Number of agents.
    out : [B] float64
        Receives the size of the largest component divided by n (union-find with path halving
        and union by size; a trial stops at the first agent whose links join everyone).
    """
    parent = np.empty(n, np.int64)
    size = np.empty(n, np.int64)
    for b in range(indptr.shape[0]):
        for i in range(n):
            parent[i] = i
            size[i] = 1
        best = 1 if n > 0 else 0
        for i in range(n):
            for s in range(indptr[b, i], indptr[b, i + 1]):
                j = indices[b, s]
                if j >= n:
                    continue
                ri = _root(parent, i)
                rj = _root(parent, j)
                if ri == rj:
                    continue
                if size[ri] < size[rj]:
                    ri, rj = rj, ri
                parent[rj] = ri
                size[ri] += size[rj]
                if size[ri] > best:
                    best = size[ri]
            if best == n:  # one component holds every agent: no link can change it
                break
        out[b] = best / n if n > 0 else 0.0
