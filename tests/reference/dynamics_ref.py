"""Plain-Python reference of one synchronous iteration (docs/model.md sections 2 and 4).

It follows the compiled kernel's formulation (:mod:`swarmcomm.kernels.dynamics`) operation for
operation, so that the two agree bit for bit: squared distances for the zones, the heading
kept as an angle and its unit vector, the turn as the angle of the target direction relative
to the heading, a clamped turn as a rotation by cos / sin of ``max_turn``, and the heading
noise drawn by the same ziggurat from the counter-based hashes. Python's floats are IEEE
doubles and its ``math`` functions are the same libm calls the kernel makes.
"""

import math

from swarmcomm.kernels.dynamics import CANCELLED, RULE, TURN, WEIGHT
from swarmcomm.kernels.rng import NOISE, ZIG_FI, ZIG_KI, ZIG_R, ZIG_WI, hash4

__all__ = ["RULE", "TURN", "WEIGHT", "noise_ref", "step_ref", "unit", "wrap"]


TINY = 1e-300


def unit(x, y):
    """x, y normalised; zero when shorter than ``CANCELLED``."""
    n = math.sqrt(x * x + y * y)
    return (x * (1.0 / n), y * (1.0 / n)) if n > CANCELLED else (0.0, 0.0)


def wrap(a):
    """a wrapped to [-pi, pi): one turn added or taken when that suffices, else the modulo."""
    if a >= math.pi:
        a -= 2.0 * math.pi
    elif a < -math.pi:
        a += 2.0 * math.pi
    if not -math.pi <= a < math.pi:
        a = (a + math.pi) % (2.0 * math.pi) - math.pi
    return a


SIN = [(-1.0) ** k / math.factorial(2 * k + 1) for k in range(1, 9)]  # x^3 ... x^17
COS = [(-1.0) ** k / math.factorial(2 * k) for k in range(1, 10)]  # x^2 ... x^18


def sincos_small(x):
    """(cos x, sin x): Taylor polynomials in Horner form within pi / 4, libm beyond."""
    if not abs(x) <= math.pi / 4.0:
        return math.cos(x), math.sin(x)
    x2 = x * x
    s = SIN[-1]
    for coef in reversed(SIN[:-1]):
        s = coef + x2 * s
    c = COS[-1]
    for coef in reversed(COS[:-1]):
        c = coef + x2 * c
    return 1.0 + x2 * c, x + x * x2 * s


def rotate(x, y, c, s):
    """(x, y) rotated by the angle whose cosine and sine are c and s."""
    return c * x - s * y, s * x + c * y


def normalised(x, y):
    inv = 1.0 / math.sqrt(x * x + y * y)
    return x * inv, y * inv


def turned(theta, hx, hy, turn, max_turn):
    """The heading after a turn clamped to +- max_turn: a clamped turn rotates h by cos / sin
    of +- max_turn (renormalised), any other takes cos and sin of the new angle."""
    if turn >= max_turn or turn <= -max_turn:
        sign = 1.0 if turn >= max_turn else -1.0
        return (wrap(theta + sign * max_turn),
                *normalised(*rotate(hx, hy, math.cos(max_turn), sign * math.sin(max_turn))))
    theta = wrap(theta + turn)
    return theta, math.cos(theta), math.sin(theta)


def noise_ref(key, t, i):
    """Agent i's standard normal draw: the ziggurat of Marsaglia & Tsang (2000) on the
    counter-based hashes of (key, NOISE, t, i, j), j = 2a for attempt a's layer, sign and
    abscissa, 2a + 1 for its wedge uniform, 2**40 + 2b, + 1 for the tail's b-th try."""
    def bits(j):
        return int(hash4(key, NOISE, t, i, j))

    def u(j):  # uniform in [0, 1)
        return (bits(j) >> 11) * 2.0**-53

    a = 0
    while True:
        h = bits(2 * a)
        layer, neg, rabs = h & 0xFF, (h >> 8) & 1, (h >> 9) & (2**52 - 1)
        x = float(rabs) * float(ZIG_WI[layer])
        x = -x if neg else x
        if rabs < int(ZIG_KI[layer]):
            return x
        if layer == 0:
            b = 0
            while True:
                xx = -math.log(1.0 - u(2**40 + 2 * b)) * (1.0 / ZIG_R)
                yy = -math.log(1.0 - u(2**40 + 2 * b + 1))
                if yy + yy > xx * xx:
                    return -(ZIG_R + xx) if neg else ZIG_R + xx
                b += 1
        f_hi, f_lo = float(ZIG_FI[layer - 1]), float(ZIG_FI[layer])
        if (f_hi - f_lo) * u(2 * a + 1) + f_lo < math.exp(-0.5 * x * x):
            return x
        a += 1


def swarming(pos, hvec, nbrs, i, *, r_r, r_o, r_a, w_r, w_o, w_a, priority, plain=False,
             links=False):
    """Agent i's unit swarming direction s_i (docs/model.md sections 4.1 and 4.2).

    ``plain``: the zones' sums are weighted as they are (``zone_sums: plain``), not as unit
    vectors. ``links``: every member of N_i steers, those at d >= r_o attract whatever their
    distance (``steered_by: links``).
    """
    n = len(pos)
    xi, yi = pos[i]
    rep, ori, att = [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]
    any_rep = False
    for j in nbrs[i]:
        if j >= n:  # a task's body, not an agent
            continue
        dx, dy = pos[j][0] - xi, pos[j][1] - yi
        d2 = dx * dx + dy * dy
        inv = 1.0 / math.sqrt(max(d2, TINY))  # coincident agents: 0 * 1e150, no direction
        if d2 < r_r * r_r:
            any_rep = True
            rep[0] -= dx * inv
            rep[1] -= dy * inv
        elif d2 < r_o * r_o:
            ori[0] += hvec[j][0]
            ori[1] += hvec[j][1]
        elif links or d2 < r_a * r_a:
            att[0] += dx * inv
            att[1] += dy * inv
    if plain:
        f = [w_r * rep[0], w_r * rep[1]]
        if not (priority and any_rep):
            for w, v in ((w_o, ori), (w_a, att)):
                f[0] += w * v[0]
                f[1] += w * v[1]
        s = unit(*f)
        return tuple(hvec[i]) if s == (0.0, 0.0) else s
    f = [w_r * c for c in unit(*rep)]
    if not (priority and any_rep):
        for w, v in ((w_o, ori), (w_a, att)):
            u = unit(*v)
            f[0] += w * u[0]
            f[1] += w * u[1]
    s = unit(*f)
    return tuple(hvec[i]) if s == (0.0, 0.0) else s


def step_ref(pos, head, hvec, nbrs, ftask, obstacles, key, t, *, width, height, body_r,
             speed, noise_sigma, max_turn, margin, w_obstacle, r_r, r_o, r_a, w_r, w_o, w_a,
             priority, plain=False, links=False, mode=RULE, control=None):
    """One iteration for one trial; nbrs[i] lists N_i, hvec[i] is agent i's unit heading.

    ``plain`` and ``links`` as in :func:`swarming`; ``mode`` and ``control`` as in
    :func:`swarmcomm.kernels.dynamics.advance_steered`.
    Returns (new_pos, new_head, new_hvec) lists.
    """
    n = len(pos)
    new_pos, new_head, new_hvec = [], [], []
    for i in range(n):
        xi, yi = pos[i]
        theta = head[i]
        hx, hy = hvec[i]
        xi_noise = noise_ref(key, t, i) if noise_sigma > 0 else 0.0
        if mode == TURN:
            turn = control[i]
            if noise_sigma > 0:
                turn += noise_sigma * xi_noise
        else:
            s = swarming(pos, hvec, nbrs, i, r_r=r_r, r_o=r_o, r_a=r_a, w_r=w_r, w_o=w_o,
                         w_a=w_a, priority=priority, plain=plain, links=links)
            a = control[i] if mode == WEIGHT else 1.0
            d = [a * s[0] + ftask[i][0], a * s[1] + ftask[i][1]]
            for cx, cy, rad in obstacles:
                ex, ey = xi - cx, yi - cy
                if math.sqrt(ex * ex + ey * ey) < rad + margin:
                    u = unit(ex, ey)
                    d[0] += w_obstacle * u[0]
                    d[1] += w_obstacle * u[1]
            # The target direction relative to the heading, (h . d, h x d) (h itself when d
            # is zero), turned by the noise angle: the turn is its angle, clamped.
            rel = ((hx * d[0] + hy * d[1], hx * d[1] - hy * d[0])
                   if (d[0] != 0.0 or d[1] != 0.0) else (1.0, 0.0))
            ce, se = sincos_small(noise_sigma * xi_noise) if noise_sigma > 0 else (1.0, 0.0)
            c, s = rotate(*rel, ce, se)
            if c <= math.sqrt(c * c + s * s) * math.cos(max_turn):  # |turn| >= max_turn
                turn = max_turn if s > 0.0 else -max_turn
            else:  # head along the noisy target
                hx, hy = normalised(*rotate(hx, hy, c, s))
                theta = math.atan2(hy, hx)
                turn = None
        if turn is not None:
            theta, hx, hy = turned(theta, hx, hy, turn, max_turn)
        # Walls reflect the heading of an agent near them and moving toward them.
        bounce = False
        if (xi < margin + body_r and hx < 0) or (xi > width - (margin + body_r) and hx > 0):
            hx, bounce = -hx, True
        if (yi < margin + body_r and hy < 0) or (yi > height - (margin + body_r) and hy > 0):
            hy, bounce = -hy, True
        if bounce:
            theta = math.atan2(hy, hx)
        nx = min(max(xi + speed * hx, body_r), width - body_r)
        ny = min(max(yi + speed * hy, body_r), height - body_r)
        for cx, cy, rad in obstacles:
            ex, ey = nx - cx, ny - cy
            dist = math.sqrt(ex * ex + ey * ey)
            reach = rad + body_r
            if dist < reach:
                if dist > 0:
                    nx, ny = cx + ex / dist * reach, cy + ey / dist * reach
                else:
                    nx, ny = cx - hx * reach, cy - hy * reach
        new_pos.append((nx, ny))
        new_head.append(theta)
        new_hvec.append((hx, hy))
    return new_pos, new_head, new_hvec
