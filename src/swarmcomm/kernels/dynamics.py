"""Compiled heading and position update: zonal swarming, environment, noise, turn limit, motion.

One call advances every agent of every trial of a batch by one synchronous iteration: all
forces are computed from the state of the previous iteration (the input arrays) and written to
fresh output arrays.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from swarmcomm.kernels.rng import NOISE, normal

ADDITIVE = 0
PRIORITY = 1

#: How :func:`advance_steered` sets each agent's heading: by the rule, by the rule with a
#: learner's weight on the swarming direction, or by a learner's turn.
RULE = 0
WEIGHT = 1
TURN = 2


#: A sum of unit vectors shorter than this has cancelled: it is zero, not a direction. Exactly
#: opposite neighbours (two agents pressed against the same wall) otherwise leave a rounding
#: residue of about 1e-16 whose sign, not the model, would choose the heading.
CANCELLED = 1e-12


@njit(cache=True, inline="always")
def _unit(x, y):
    n = math.sqrt(x * x + y * y)
    if n > CANCELLED:
        return x / n, y / n
    return 0.0, 0.0


@njit(cache=True, inline="always")
def wrap_angle(a):
    """Angle wrapped to [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


#: Relative margin of the squared-distance prefilter before an obstacle's exact distance test
#: (far larger than rounding, so the prefilter never changes a decision).
_PREFILTER = 1e-7


@njit(cache=True, inline="always")
def _swarming(p, ix, q0, q1, n, i, cos_h, sin_h, rr2, ro2, ra2, w_r, w_o, w_a, form):
    """Agent i's swarming direction s_i: zone sums over N_i (``ix[q0:q1]``; non-member nodes
    j >= n skipped), each zone normalised to a unit vector (zero when empty), weighted, then
    normalised; the current heading when the sum is zero."""
    xi = p[i, 0]
    yi = p[i, 1]
    rx = ry = ox = oy = ax = ay = 0.0
    n_rep = 0
    for q in range(q0, q1):
        j = ix[q]
        if j >= n:
            continue
        ex = p[j, 0] - xi
        ey = p[j, 1] - yi
        d2 = ex * ex + ey * ey
        # Zones on squared distances: the orientation zone needs no square root.
        if d2 < rr2:
            n_rep += 1
            if d2 > 0.0:  # coincident agents give no direction (and no NaN)
                inv = 1.0 / math.sqrt(d2)
                rx -= ex * inv
                ry -= ey * inv
        elif d2 < ro2:
            ox += cos_h[j]
            oy += sin_h[j]
        elif d2 < ra2:
            inv = 1.0 / math.sqrt(d2)
            ax += ex * inv
            ay += ey * inv
    ux, uy = _unit(rx, ry)
    fx = w_r * ux
    fy = w_r * uy
    if form != PRIORITY or n_rep == 0:
        ux, uy = _unit(ox, oy)
        fx += w_o * ux
        fy += w_o * uy
        ux, uy = _unit(ax, ay)
        fx += w_a * ux
        fy += w_a * uy
    sx, sy = _unit(fx, fy)
    if sx == 0.0 and sy == 0.0:
        sx = cos_h[i]
        sy = sin_h[i]
    return sx, sy


@njit(cache=True, error_model="numpy")  # every division is guarded: no error to raise
def advance_steered(pos, head, indptr, indices, ftask, obstacles, keys, t,
                    width, height, body_r, speed, noise_sigma, max_turn, margin, w_obstacle,
                    r_r, r_o, r_a, w_r, w_o, w_a, form, mode, control, out_pos, out_head):
    """One synchronous iteration for a batch, by the rule or under per-agent controls.

    Parameters
    ----------
    pos : [B, N, 2] px; head : [B, N] rad
        State at iteration t (only the agents).
    indptr : [B, N + 1]; indices : [B, cap]
        Neighbour sets N_i (CSR, see :mod:`swarmcomm.kernels.neighbors`).
    ftask : [B, N, 2]
        Task force, in units of the unit swarming direction.
    obstacles : [B, K, 3]
        Obstacle disks (x, y, radius), px.
    keys : [B] uint64
        Trial kernel keys (heading noise is drawn from (key, t, i)).
    mode : int
        ``RULE`` (``control`` unused), ``WEIGHT`` or ``TURN``: the controls a learner sets in
        the learning environment (docs/model.md section 11).
    control : [B, N] float64
        ``WEIGHT``: a weight a_i on the swarming direction, d_i = a_i s_i + F_task,i +
        F_env,i (a_i = 1 for every agent is the rule, bit for bit: ``1.0 * x == x``).
        ``TURN``: the heading change itself, a_i + noise, clamped to +- ``max_turn``; the
        swarming and obstacle terms are then not computed (walls, motion and project-out are
        those of every trial).
    out_pos, out_head
        Receive the state at iteration t + 1.

    The swarming direction is unit(F_swarm) with F_swarm = w_r unit(F_r) + w_o unit(F_o) +
    w_a unit(F_a) (additive form) or w_r unit(F_r) alone when any neighbour is in the repulsion
    zone (``form == PRIORITY``, Couzin et al. 2002); the current heading when F_swarm is zero.

    Walls reflect the heading of an agent within ``margin`` that moves toward them; obstacles
    push agents within ``margin`` of their surface away from their centre. After moving, an
    agent that overlaps a wall or an obstacle is projected back onto the boundary (project-out),
    so no agent ever leaves the arena or enters an obstacle.
    """
    n_b = pos.shape[0]
    n = pos.shape[1]
    lo_x = body_r
    hi_x = width - body_r
    lo_y = body_r
    hi_y = height - body_r
    rr2 = r_r * r_r
    ro2 = r_o * r_o
    ra2 = r_a * r_a
    cos_h = np.empty(n)
    sin_h = np.empty(n)
    for b in range(n_b):
        p = pos[b]
        h = head[b]
        ip = indptr[b]
        ix = indices[b]
        for j in range(n):
            cos_h[j] = math.cos(h[j])
            sin_h[j] = math.sin(h[j])
        for i in range(n):
            xi = p[i, 0]
            yi = p[i, 1]
            theta = h[i]
            if mode == TURN:
                turn = control[b, i]
                if noise_sigma > 0.0:
                    turn += noise_sigma * normal(keys[b], NOISE, t, i)
            else:
                sx, sy = _swarming(p, ix, ip[i], ip[i + 1], n, i, cos_h, sin_h, rr2, ro2, ra2,
                                   w_r, w_o, w_a, form)
                if mode == WEIGHT:
                    w = control[b, i]
                    dx = w * sx + ftask[b, i, 0]
                    dy = w * sy + ftask[b, i, 1]
                else:
                    dx = sx + ftask[b, i, 0]
                    dy = sy + ftask[b, i, 1]
                for k in range(obstacles.shape[1]):
                    cx = obstacles[b, k, 0]
                    cy = obstacles[b, k, 1]
                    ex = xi - cx
                    ey = yi - cy
                    near = (obstacles[b, k, 2] + margin) * (1.0 + _PREFILTER)
                    if ex * ex + ey * ey >= near * near:
                        continue  # certainly beyond: the exact test below would say so
                    dist = math.sqrt(ex * ex + ey * ey)
                    if dist < obstacles[b, k, 2] + margin:
                        ux, uy = _unit(ex, ey)
                        dx += w_obstacle * ux
                        dy += w_obstacle * uy
                target = theta
                if dx != 0.0 or dy != 0.0:
                    target = math.atan2(dy, dx)
                if noise_sigma > 0.0:
                    target += noise_sigma * normal(keys[b], NOISE, t, i)
                turn = wrap_angle(target - theta)
            turn = min(max(turn, -max_turn), max_turn)
            theta = theta + turn
            hx = math.cos(theta)
            hy = math.sin(theta)
            # Walls: reflect the heading of an agent near a wall and moving toward it.
            bounce = False
            if (xi < margin + body_r and hx < 0.0) or (xi > width - margin - body_r and hx > 0.0):
                hx = -hx
                bounce = True
            if (yi < margin + body_r and hy < 0.0) or (yi > height - margin - body_r and hy > 0.0):
                hy = -hy
                bounce = True
            theta = math.atan2(hy, hx) if bounce else wrap_angle(theta)
            nx = min(max(xi + speed * hx, lo_x), hi_x)
            ny = min(max(yi + speed * hy, lo_y), hi_y)
            for k in range(obstacles.shape[1]):
                cx = obstacles[b, k, 0]
                cy = obstacles[b, k, 1]
                reach = obstacles[b, k, 2] + body_r
                ex = nx - cx
                ey = ny - cy
                far = reach * (1.0 + _PREFILTER)
                if ex * ex + ey * ey >= far * far:
                    continue
                dist = math.sqrt(ex * ex + ey * ey)
                if dist < reach:
                    if dist > 0.0:
                        nx = cx + ex / dist * reach
                        ny = cy + ey / dist * reach
                    else:
                        nx = cx - hx * reach
                        ny = cy - hy * reach
            out_pos[b, i, 0] = nx
            out_pos[b, i, 1] = ny
            out_head[b, i] = theta



@njit(cache=True)
def advance_batch(pos, head, indptr, indices, ftask, obstacles, keys, t,
                  width, height, body_r, speed, noise_sigma, max_turn, margin, w_obstacle,
                  r_r, r_o, r_a, w_r, w_o, w_a, form, out_pos, out_head):
    """One synchronous iteration for a batch by the rule (docs/model.md section 4):
    :func:`advance_steered` without controls, same parameters."""
    advance_steered(pos, head, indptr, indices, ftask, obstacles, keys, t, width, height,
                    body_r, speed, noise_sigma, max_turn, margin, w_obstacle, r_r, r_o, r_a,
                    w_r, w_o, w_a, form, RULE, np.zeros((0, 0)), out_pos, out_head)
