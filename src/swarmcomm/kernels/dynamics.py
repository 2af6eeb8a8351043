"""Compiled heading and position update: zonal swarming, environment, noise, turn limit, motion.

One call advances every agent of every trial of a batch by one synchronous iteration: all
forces are computed from the state of the previous iteration (the input arrays) and written to
fresh output arrays.

The state is a heading angle theta_i and its unit vector h_i, kept together (docs/model.md
section 4.4): the zone sums and the walls read h_i, so no cosine or sine of an old heading is
ever taken, a clamped turn is a rotation by the precomputed cosine and sine of ``max_turn``,
and the heading noise is a ziggurat draw (no elementary function in 99 % of draws).

The model's parameters travel as one structured record (:data:`MOTION`, fields read by
name), built once per batch by :func:`motion_params`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from swarmcomm.kernels.rng import NOISE, counter_prefix, ziggurat_normal

ADDITIVE = 0
PRIORITY = 1

#: How the zones' sums enter the swarming direction (``zones.zone_sums``, docs/model.md
#: section 4.1): each sum as a unit vector, or the sums themselves.
UNIT = 0
PLAIN = 1

#: Who steers an agent (``zones.steered_by``, docs/model.md section 4.1): the members of N_i
#: within r_a, or every member (those at d >= r_o attract whatever their distance).
ZONES = 0
LINKS = 1

#: How :func:`advance_steered` sets each agent's heading: by the rule, by the rule with a
#: learner's weight on the swarming direction, or by a learner's turn.
RULE = 0
WEIGHT = 1
TURN = 2


#: A sum of unit vectors shorter than this has cancelled: it is zero, not a direction. Exactly
#: opposite neighbours (two agents pressed against the same wall) otherwise leave a rounding
#: residue of about 1e-16 whose sign, not the model, would choose the heading.
CANCELLED = 1e-12

_PI = math.pi
_TWO_PI = 2.0 * math.pi


#: The motion update's parameters (docs/model.md sections 2 and 4) as one structured record:
#: lengths in px, angles in rad, weights dimensionless; ``cos_turn`` and ``sin_turn`` are
#: ``math.cos(max_turn)`` and ``math.sin(max_turn)``, computed once; ``form`` is ``ADDITIVE``
#: or ``PRIORITY``, ``sums`` ``UNIT`` or ``PLAIN``, ``steer`` ``ZONES`` or ``LINKS``. A kernel
#: reads the fields by name (``mp.r_o``), so two parameters cannot be swapped by position. (A
#: record rather than a named tuple: numba types a record array's argument in its fast path, a
#: named tuple's in Python, about 1.7 us more per call.)
MOTION = np.dtype([("width", np.float64), ("height", np.float64), ("body_r", np.float64),
                   ("speed", np.float64), ("noise_sigma", np.float64),
                   ("max_turn", np.float64), ("cos_turn", np.float64),
                   ("sin_turn", np.float64), ("margin", np.float64),
                   ("w_obstacle", np.float64), ("r_r", np.float64), ("r_o", np.float64),
                   ("r_a", np.float64), ("w_r", np.float64), ("w_o", np.float64),
                   ("w_a", np.float64), ("form", np.int64), ("sums", np.int64),
                   ("steer", np.int64)], align=True)


def motion_params(*, width: float, height: float, body_r: float, speed: float,
                  noise_sigma: float, max_turn: float, margin: float, w_obstacle: float,
                  r_r: float, r_o: float, r_a: float, w_r: float, w_o: float, w_a: float,
                  form: int, sums: int = UNIT, steer: int = ZONES) -> np.ndarray:
    """The motion record of these parameters: a ``[1]`` array of :data:`MOTION`, built once per
    batch (the kernels read its element 0). ``form``: ``ADDITIVE`` or ``PRIORITY``;
    ``sums``: ``UNIT`` or ``PLAIN``; ``steer``: ``ZONES`` or ``LINKS``."""
    for name, value, allowed in (("form", form, (ADDITIVE, PRIORITY)),
                                 ("sums", sums, (UNIT, PLAIN)), ("steer", steer, (ZONES, LINKS))):
        if int(value) not in allowed:
            raise ValueError(f"{name} must be one of {allowed}, got {value!r}")
    turn = float(max_turn)
    rec = np.zeros(1, MOTION)
    rec[0] = (width, height, body_r, speed, noise_sigma, turn, math.cos(turn), math.sin(turn),
              margin, w_obstacle, r_r, r_o, r_a, w_r, w_o, w_a, int(form), int(sums),
              int(steer))
    return rec


def motion_of(cfg) -> np.ndarray:
    """The motion record of a validated :class:`~swarmcomm.config.TrialConfig`."""
    z, a, s = cfg.zones, cfg.arena, cfg.swarm
    return motion_params(width=a.width, height=a.height, body_r=s.body_radius, speed=s.speed,
                         noise_sigma=s.noise_sigma, max_turn=s.max_turn,
                         margin=cfg.wall_margin, w_obstacle=a.w_obstacle, r_r=z.r_r,
                         r_o=z.r_o, r_a=z.r_a, w_r=z.w_r, w_o=z.w_o, w_a=z.w_a,
                         form=PRIORITY if z.swarming == "priority" else ADDITIVE,
                         sums=PLAIN if z.zone_sums == "plain" else UNIT,
                         steer=LINKS if z.steered_by == "links" else ZONES)


@njit(cache=True, inline="always")
def _unit(x, y):
    """(x, y) times 1 / |(x, y)|; zero when shorter than ``CANCELLED``."""
    n = math.sqrt(x * x + y * y)
    if n > CANCELLED:
        inv = 1.0 / n
        return x * inv, y * inv
    return 0.0, 0.0


@njit(cache=True, inline="always")
def wrap_angle(a):
    """Angle wrapped to [-pi, pi) (the general form, for any finite angle)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@njit(cache=True, inline="always")
def wrap_near(a):
    """Angle wrapped to [-pi, pi): ``a`` itself when inside, one turn of 2 pi added or taken
    for ``a`` within one turn of the range (no rounding beyond that one operation), and
    :func:`wrap_angle` beyond."""
    if a >= _PI:
        a -= _TWO_PI
    elif a < -_PI:
        a += _TWO_PI
    if a >= _PI or a < -_PI:
        a = wrap_angle(a)
    return a


#: Taylor coefficients (-1)^k / (2k + 1)! and (-1)^k / (2k)!, k >= 1, of sine and cosine.
_S3, _S5, _S7, _S9, _S11, _S13, _S15, _S17 = (
    (-1.0) ** k / math.factorial(2 * k + 1) for k in range(1, 9))
_C2, _C4, _C6, _C8, _C10, _C12, _C14, _C16, _C18 = (
    (-1.0) ** k / math.factorial(2 * k) for k in range(1, 10))
#: Where the polynomials of :func:`sincos_small` hold: the next Taylor term is below 1e-19.
SMALL_ANGLE = math.pi / 4.0


@njit(cache=True, inline="always")
def sincos_small(x):
    """(cos x, sin x): Taylor polynomials of degree 18 and 17 in Horner form for
    ``|x| <= SMALL_ANGLE`` (within 2 ulp of the exact values; additions and products only,
    so the same bits on every CPU), libm beyond."""
    if not abs(x) <= SMALL_ANGLE:
        return math.cos(x), math.sin(x)
    x2 = x * x
    s = x + x * x2 * (_S3 + x2 * (_S5 + x2 * (_S7 + x2 * (_S9 + x2 * (
        _S11 + x2 * (_S13 + x2 * (_S15 + x2 * _S17)))))))
    c = 1.0 + x2 * (_C2 + x2 * (_C4 + x2 * (_C6 + x2 * (_C8 + x2 * (
        _C10 + x2 * (_C12 + x2 * (_C14 + x2 * (_C16 + x2 * _C18))))))))
    return c, s


@njit(cache=True)
def heading_vectors(head, hvec):
    """The unit heading vectors of headings: ``hvec[..., 0] = cos(head)``, ``hvec[..., 1] =
    sin(head)`` (libm's scalar functions, so the same bits on every CPU's SIMD width).

    Parameters
    ----------
    head : [B, N] rad
    hvec : [B, N, 2]
        Receives the vectors.
    """
    for b in range(head.shape[0]):
        for i in range(head.shape[1]):
            hvec[b, i, 0] = math.cos(head[b, i])
            hvec[b, i, 1] = math.sin(head[b, i])


#: Relative margin of the squared-distance prefilter before an obstacle's exact distance test
#: (far larger than rounding, so the prefilter never changes a decision).
_PREFILTER = 1e-7


#: Smallest squared distance a unit vector is taken over: coincident agents (d2 = 0) give
#: 0 * 1e150 = 0, no direction and no NaN. Distinct positions of agents in the arena differ by
#: at least one ulp of their coordinates (d2 > 1e-40), far above it.
_TINY = 1e-300

#: From this many neighbours on, the zone sums run as three vectorisable passes
#: (:func:`_zone_sums_long`) rather than one loop with a branch per neighbour.
LONG_ROW = 16


@njit(cache=True, inline="always")
def _zone_sums_short(st, ix, q0, q1, n, i, rr2, ro2, ra2):
    """The zone sums of agent i over ``ix[q0:q1]``, one branch per neighbour: (rx, ry, ox,
    oy, ax, ay, n_rep). Bit for bit :func:`_zone_sums_long`: both add the same terms in the
    same order (a sum that starts at +0 and gains only +-0 terms stays +0)."""
    xi = st[i, 0]
    yi = st[i, 1]
    rx = ry = ox = oy = ax = ay = 0.0
    n_rep = 0
    un = np.uint64(n)
    for q in range(q0, q1):
        j = np.uint64(ix[q])  # node ids are non-negative: no wraparound test
        if j >= un:
            continue
        ex = st[j, 0] - xi
        ey = st[j, 1] - yi
        d2 = ex * ex + ey * ey
        # Zones on squared distances: the orientation zone needs no square root.
        if d2 < rr2:
            n_rep += 1
            inv = 1.0 / math.sqrt(max(d2, _TINY))
            rx -= ex * inv
            ry -= ey * inv
        elif d2 < ro2:
            ox += st[j, 2]
            oy += st[j, 3]
        elif d2 < ra2:
            inv = 1.0 / math.sqrt(max(d2, _TINY))
            ax += ex * inv
            ay += ey * inv
    return rx, ry, ox, oy, ax, ay, n_rep


@njit(cache=True, error_model="numpy")  # its own function: the main loop stays small
def _zone_sums_long(st, work, ix, q0, q1, n, i, rr2, ro2, ra2):
    """The zone sums of agent i over ``ix[q0:q1]`` in three passes over ``work`` [12, >= q1 -
    q0]: gather the members' offsets, squared distances and headings (rows 0-4); every
    neighbour's term in every zone, zero outside it (rows 5-11: no branch, so the square roots
    and divisions run as vector instructions, and a packed cluster costs no mispredicted
    jumps); then the sums, in the neighbours' order."""
    xi = st[i, 0]
    yi = st[i, 1]
    un = np.uint64(n)
    k = 0
    for q in range(q0, q1):
        j = np.uint64(ix[q])
        if j >= un:
            continue
        ex = st[j, 0] - xi
        ey = st[j, 1] - yi
        work[0, k] = ex
        work[1, k] = ey
        work[2, k] = ex * ex + ey * ey
        work[3, k] = st[j, 2]
        work[4, k] = st[j, 3]
        k += 1
    for q in range(k):
        d2 = work[2, q]
        inv = 1.0 / math.sqrt(max(d2, _TINY))
        ux = work[0, q] * inv
        uy = work[1, q] * inv
        mr = np.float64(d2 < rr2)
        mo = np.float64((d2 >= rr2) & (d2 < ro2))
        ma = np.float64((d2 >= rr2) & (d2 >= ro2) & (d2 < ra2))
        work[5, q] = mr * ux
        work[6, q] = mr * uy
        work[7, q] = mo * work[3, q]
        work[8, q] = mo * work[4, q]
        work[9, q] = ma * ux
        work[10, q] = ma * uy
        work[11, q] = mr
    rx = ry = ox = oy = ax = ay = 0.0
    reps = 0.0
    for q in range(k):
        rx -= work[5, q]
        ry -= work[6, q]
        ox += work[7, q]
        oy += work[8, q]
        ax += work[9, q]
        ay += work[10, q]
        reps += work[11, q]
    return rx, ry, ox, oy, ax, ay, int(reps)


@njit(cache=True, inline="always")
def _swarming(st, work, ix, q0, q1, n, i, rr2, ro2, ra2, mp):
    """Agent i's swarming direction s_i: zone sums over N_i (``ix[q0:q1]``; non-member nodes
    j >= n skipped), each zone normalised to a unit vector (zero when empty; ``sums ==
    PLAIN``: the sums themselves), weighted, then normalised; the current heading when the
    sum is zero. ``ra2`` is r_a squared, or infinite when every member steers (``steer ==
    LINKS``: the caller's choice, so the zone sums need no branch of their own).

    ``st`` [N, 4] holds (x, y, hx, hy) of every agent side by side (a neighbour is one row,
    one cache line); ``work`` is scratch for :func:`_zone_sums_long`.
    """
    if q1 - q0 >= LONG_ROW:
        rx, ry, ox, oy, ax, ay, n_rep = _zone_sums_long(st, work, ix, q0, q1, n, i, rr2,
                                                        ro2, ra2)
    else:
        rx, ry, ox, oy, ax, ay, n_rep = _zone_sums_short(st, ix, q0, q1, n, i, rr2, ro2,
                                                         ra2)
    if mp.sums == PLAIN:
        fx = mp.w_r * rx
        fy = mp.w_r * ry
        if mp.form != PRIORITY or n_rep == 0:
            fx += mp.w_o * ox
            fy += mp.w_o * oy
            fx += mp.w_a * ax
            fy += mp.w_a * ay
        sx, sy = _unit(fx, fy)
        if sx == 0.0 and sy == 0.0:
            sx = st[i, 2]
            sy = st[i, 3]
        return sx, sy
    ux, uy = _unit(rx, ry)
    fx = mp.w_r * ux
    fy = mp.w_r * uy
    if mp.form != PRIORITY or n_rep == 0:
        ux, uy = _unit(ox, oy)
        fx += mp.w_o * ux
        fy += mp.w_o * uy
        ux, uy = _unit(ax, ay)
        fx += mp.w_a * ux
        fy += mp.w_a * uy
    sx, sy = _unit(fx, fy)
    if sx == 0.0 and sy == 0.0:
        sx = st[i, 2]
        sy = st[i, 3]
    return sx, sy


@njit(cache=True, inline="always")
def _obstacle_push(obs, xi, yi, dx, dy, mp):
    """The desired direction plus ``w_obstacle`` unit(p_i - c_k) for every obstacle k whose
    centre is closer than its radius + ``margin``."""
    for k in range(obs.shape[0]):
        ex = xi - obs[k, 0]
        ey = yi - obs[k, 1]
        near = (obs[k, 2] + mp.margin) * (1.0 + _PREFILTER)
        if ex * ex + ey * ey >= near * near:
            continue  # certainly beyond: the exact test below would say so
        dist = math.sqrt(ex * ex + ey * ey)
        if dist < obs[k, 2] + mp.margin:
            ux, uy = _unit(ex, ey)
            dx += mp.w_obstacle * ux
            dy += mp.w_obstacle * uy
    return dx, dy


@njit(cache=True, inline="always")
def _turn(theta, hx, hy, turn, mp):
    """The heading after a turn, clamped to +- ``max_turn``: (theta', hx', hy').

    A clamped turn rotates h by the precomputed cosine and sine of ``max_turn`` and renormalises
    it (so rounding never lets |h| drift); any other turn takes the cosine and sine of the
    new angle. theta' is wrapped to [-pi, pi).
    """
    c = mp.cos_turn
    s = mp.sin_turn
    if turn >= mp.max_turn:
        theta = wrap_near(theta + mp.max_turn)
        x = c * hx - s * hy
        y = s * hx + c * hy
    elif turn <= -mp.max_turn:
        theta = wrap_near(theta - mp.max_turn)
        x = c * hx + s * hy
        y = c * hy - s * hx
    else:
        theta = wrap_near(theta + turn)
        return theta, math.cos(theta), math.sin(theta)
    inv = 1.0 / math.sqrt(x * x + y * y)
    return theta, x * inv, y * inv


@njit(cache=True, inline="always")
def _steer(theta, hx, hy, dx, dy, ce, se, mp):
    """The heading after turning toward the desired direction d rotated by the noise angle
    (its cosine ``ce`` and sine ``se``), the turn clamped to +- ``max_turn``: (theta', hx',
    hy'), with theta' in [-pi, pi].

    The turn is the angle of (C, S) = R(noise) (h . d, h x d), the target direction relative
    to the heading: it is clamped when C <= |(C, S)| cos(max_turn), toward the side of S
    (S <= 0 turns clockwise, as the wrap to [-pi, pi) sends an exact reversal to -pi). A
    clamped turn rotates h by +- ``max_turn`` (:func:`_turn`); any other turn heads along
    R(noise) d, and theta' is the angle of the new heading. d = 0 counts as d = h.
    """
    if dx != 0.0 or dy != 0.0:
        dot = hx * dx + hy * dy
        crs = hx * dy - hy * dx
    else:
        dot = 1.0
        crs = 0.0
    c = dot * ce - crs * se
    s = dot * se + crs * ce
    rho = math.sqrt(c * c + s * s)
    if c <= rho * mp.cos_turn:
        return _turn(theta, hx, hy, mp.max_turn if s > 0.0 else -mp.max_turn, mp)
    gx = hx * c - hy * s
    gy = hx * s + hy * c
    inv = 1.0 / math.sqrt(gx * gx + gy * gy)
    gx *= inv
    gy *= inv
    return math.atan2(gy, gx), gx, gy


@njit(cache=True, inline="always")
def _move(obs, xi, yi, theta, hx, hy, mp):
    """Walls reflect the heading, then the agent moves and is projected out of walls and
    obstacles: (x', y', theta', hx', hy')."""
    # Walls: reflect the heading of an agent near a wall and moving toward it.
    bounce = False
    edge = mp.margin + mp.body_r
    if (xi < edge and hx < 0.0) or (xi > mp.width - edge and hx > 0.0):
        hx = -hx
        bounce = True
    if (yi < edge and hy < 0.0) or (yi > mp.height - edge and hy > 0.0):
        hy = -hy
        bounce = True
    if bounce:
        theta = math.atan2(hy, hx)
    nx = min(max(xi + mp.speed * hx, mp.body_r), mp.width - mp.body_r)
    ny = min(max(yi + mp.speed * hy, mp.body_r), mp.height - mp.body_r)
    for k in range(obs.shape[0]):
        cx = obs[k, 0]
        cy = obs[k, 1]
        reach = obs[k, 2] + mp.body_r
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
    return nx, ny, theta, hx, hy


@njit(cache=True, error_model="numpy")  # every division is guarded: no error to raise
def advance_steered(state, graph, ftask, obstacles, keys, t, motion, mode, control, out):
    """One synchronous iteration for a batch, by the rule or under per-agent controls.

    Parameters
    ----------
    state : (pos [B, N, 2] px, head [B, N] rad, hvec [B, N, 2])
        State at iteration t (only the agents); ``hvec`` holds the unit heading vectors
        (:func:`heading_vectors` of ``head`` at t = 0, then this kernel's output).
    graph : (indptr [B, N + 1], indices [B, cap])
        Neighbour sets N_i (CSR, see :mod:`swarmcomm.kernels.neighbors`).
    ftask : [B, N, 2]
        Task force, in units of the unit swarming direction.
    obstacles : [B, K, 3]
        Obstacle disks (x, y, radius), px.
    keys : [B] uint64
        Trial kernel keys (heading noise is drawn from (key, t, i)).
    t : int
        The iteration.
    motion : [1] MOTION
        The parameters (:func:`motion_params`).
    mode : int
        ``RULE`` (``control`` unused), ``WEIGHT`` or ``TURN``: the controls a learner sets in
        the learning environment (docs/model.md section 11).
    control : [B, N] float64
        ``WEIGHT``: a weight a_i on the swarming direction, d_i = a_i s_i + F_task,i +
        F_env,i (a_i = 1 for every agent is the rule, bit for bit: ``1.0 * x == x``).
        ``TURN``: the heading change itself, a_i + noise, clamped to +- ``max_turn``; the
        swarming and obstacle terms are then not computed (walls, motion and project-out are
        those of every trial).
    out : (pos, head, hvec)
        Receive the state at iteration t + 1 (arrays distinct from ``state``'s).

    The swarming direction is unit(F_swarm) with F_swarm = w_r unit(F_r) + w_o unit(F_o) +
    w_a unit(F_a) (additive form) or w_r unit(F_r) alone when any neighbour is in the repulsion
    zone (``form == PRIORITY``, Couzin et al. 2002); the current heading when F_swarm is zero.
    With ``sums == PLAIN`` the zones' sums enter unnormalised, F_swarm = w_r F_r + w_o F_o +
    w_a F_a (w_r F_r alone under ``PRIORITY``). With ``steer == LINKS`` every member of N_i
    at d >= r_o is in the attraction zone, beyond r_a too (docs/model.md section 4.1).

    Walls reflect the heading of an agent within ``margin`` that moves toward them; obstacles
    push agents within ``margin`` of their surface away from their centre. After moving, an
    agent that overlaps a wall or an obstacle is projected back onto the boundary (project-out),
    so no agent ever leaves the arena or enters an obstacle.

    Heading noise: agent i's draw is :func:`swarmcomm.kernels.rng.ziggurat_normal` of
    (key, NOISE, t) and i, a pure function of (key, t, i).
    """
    mp = motion[0]
    pos, head, hvec = state
    indptr, indices = graph
    out_pos, out_head, out_hvec = out
    n_b = pos.shape[0]
    n = pos.shape[1]
    rr2 = mp.r_r * mp.r_r
    ro2 = mp.r_o * mp.r_o
    # Every member steers: the attraction zone has no outer edge (d2 < inf for every agent).
    ra2 = math.inf if mp.steer == LINKS else mp.r_a * mp.r_a
    sigma = mp.noise_sigma
    noisy = sigma > 0.0
    st = np.empty((n, 4))
    longest = 0
    for b in range(n_b):
        for i in range(n):
            longest = max(longest, indptr[b, i + 1] - indptr[b, i])
    work = np.empty((12, longest if longest >= LONG_ROW else 0))
    for b in range(n_b):
        p = pos[b]
        hv = hvec[b]
        for j in range(n):
            st[j, 0] = p[j, 0]
            st[j, 1] = p[j, 1]
            st[j, 2] = hv[j, 0]
            st[j, 3] = hv[j, 1]
        ip = indptr[b]
        ix = indices[b]
        obs = obstacles[b]
        prefix = counter_prefix(keys[b], NOISE, t)
        for i in range(n):
            z = ziggurat_normal(prefix, i) if noisy else 0.0
            xi = p[i, 0]
            yi = p[i, 1]
            theta = head[b, i]
            if mode == TURN:
                turn = control[b, i]
                if noisy:
                    turn += sigma * z
                theta, hx, hy = _turn(theta, hv[i, 0], hv[i, 1], turn, mp)
            else:
                sx, sy = _swarming(st, work, ix, ip[i], ip[i + 1], n, i, rr2, ro2, ra2, mp)
                if mode == WEIGHT:
                    w = control[b, i]
                    dx = w * sx + ftask[b, i, 0]
                    dy = w * sy + ftask[b, i, 1]
                else:
                    dx = sx + ftask[b, i, 0]
                    dy = sy + ftask[b, i, 1]
                dx, dy = _obstacle_push(obs, xi, yi, dx, dy, mp)
                ce, se = sincos_small(sigma * z) if noisy else (1.0, 0.0)
                theta, hx, hy = _steer(theta, hv[i, 0], hv[i, 1], dx, dy, ce, se, mp)
            nx, ny, theta, hx, hy = _move(obs, xi, yi, theta, hx, hy, mp)
            out_pos[b, i, 0] = nx
            out_pos[b, i, 1] = ny
            out_head[b, i] = theta
            out_hvec[b, i, 0] = hx
            out_hvec[b, i, 1] = hy


@njit(cache=True)
def advance_batch(state, graph, ftask, obstacles, keys, t, motion, out):
    """One synchronous iteration for a batch by the rule (docs/model.md section 4):
    :func:`advance_steered` without controls, same parameters."""
    advance_steered(state, graph, ftask, obstacles, keys, t, motion, RULE, np.zeros((0, 0)),
                    out)
