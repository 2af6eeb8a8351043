"""The compiled update against the plain-Python reference, bit for bit, on random inputs."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from swarmcomm.kernels.dynamics import (
    ADDITIVE,
    LINKS,
    PLAIN,
    PRIORITY,
    RULE,
    TURN,
    UNIT,
    WEIGHT,
    ZONES,
    advance_batch,
    advance_steered,
    heading_vectors,
    motion_params,
)
from swarmcomm.kernels.rng import (
    NOISE,
    ZIG_R,
    counter_prefix,
    hash4,
    hash_from,
    normal,
    uniform,
    ziggurat_normal,
)
from swarmcomm.metrics.task import direct_influence, discover, reaches, spread
from tests.reference.dynamics_ref import noise_ref, step_ref, wrap

PARAMS = dict(width=300.0, height=200.0, body_r=3.0, speed=2.0, noise_sigma=0.05,
              max_turn=0.15, margin=10.0, w_obstacle=1.0, r_r=10.0, r_o=20.0, r_a=40.0,
              w_r=1.0, w_o=1.0, w_a=1.0)


def csr(nbrs):
    indptr = np.zeros(len(nbrs) + 1, np.int64)
    indptr[1:] = np.cumsum([len(r) for r in nbrs])
    flat = [j for r in nbrs for j in r]
    return indptr, np.array(flat + [0], np.int32)


def vectors(head):
    hvec = np.empty(head.shape + (2,))
    heading_vectors(head.reshape(1, -1), hvec.reshape(1, -1, 2))
    return hvec


def kernel_step(pos, head, hvec, nbrs, ftask, obstacles, key, t, p, priority, mode=RULE,
                control=None, plain=False, links=False):
    """One compiled iteration of one trial (a batch of one) -> (pos, head, hvec); ``plain``
    and ``links`` are the readings ``zone_sums: plain`` and ``steered_by: links``."""
    indptr, indices = csr(nbrs)
    out = (np.empty((1,) + pos.shape), np.empty((1,) + head.shape), np.empty((1,) + pos.shape))
    mp = motion_params(form=PRIORITY if priority else ADDITIVE, sums=PLAIN if plain else UNIT,
                       steer=LINKS if links else ZONES, **p)
    state = (pos[None], head[None], hvec[None])
    args = (state, (indptr[None], indices[None]), ftask[None],
            np.asarray(obstacles, np.float64).reshape(1, -1, 3), np.array([key], np.uint64), t,
            mp)
    if mode == RULE:
        advance_batch(*args, out)
    else:
        advance_steered(*args, mode, np.asarray(control, np.float64)[None], out)
    return out[0][0], out[1][0], out[2][0]


def assert_bitwise(got, want):
    """Equal as float64 bit patterns (so -0.0 != 0.0 and every rounding counts)."""
    got = np.ascontiguousarray(got, np.float64)
    want = np.ascontiguousarray(np.asarray(want, np.float64).reshape(got.shape))
    assert (got.view(np.uint64) == want.view(np.uint64)).all(), np.abs(got - want).max()


@st.composite
def states(draw):
    n = draw(st.sampled_from([1, 2, 3, 8, 17, 25, 40]))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    spread_ = draw(st.sampled_from([15.0, 60.0, 250.0]))
    pos = rng.uniform(0, spread_, (n, 2)) + [3.0, 3.0]
    pos = np.minimum(pos, [297.0, 197.0])
    if n > 2 and draw(st.booleans()):
        pos[1] = pos[0]  # coincident agents
    if draw(st.booleans()):  # agents on the walls and in their margins
        k = rng.integers(0, n, max(1, n // 3))
        pos[k, rng.integers(0, 2, len(k))] = rng.choice([3.0, 8.0, 190.0, 197.0], len(k))
    head = rng.uniform(-np.pi, np.pi, n)
    if draw(st.booleans()):
        head[rng.integers(0, n)] = -np.pi  # the edge of the range
    nbrs = [sorted(rng.choice([j for j in range(n + 1) if j != i], size=rng.integers(0, n),
                              replace=False).tolist()) if n > 1 else [] for i in range(n)]
    ftask = rng.normal(0, 0.5, (n, 2)) * draw(st.sampled_from([0.0, 1.0]))
    k = draw(st.integers(0, 3))
    obstacles = np.column_stack([rng.uniform(40, 260, k), rng.uniform(40, 160, k),
                                 rng.uniform(5, 30, k)])
    if k and draw(st.booleans()):  # an agent inside an obstacle's margin, one on its centre
        pos[0] = obstacles[0, :2] + [obstacles[0, 2] + 0.5, 0.0]
        if n > 1:
            pos[-1] = obstacles[0, :2]
    params = dict(PARAMS, noise_sigma=draw(st.sampled_from([0.0, 0.05, 0.5, 4.0])),
                  max_turn=draw(st.sampled_from([0.05, 0.15, 1.0, math.pi])),
                  w_obstacle=draw(st.sampled_from([1.0, 2.5])))
    readings = dict(plain=draw(st.booleans()), links=draw(st.booleans()))
    return pos, head, nbrs, ftask, obstacles, seed, draw(st.booleans()), params, readings


@settings(max_examples=400, deadline=None)
@given(states(), st.integers(0, 10_000), st.sampled_from([RULE, WEIGHT, TURN]), st.data())
def test_advance_matches_reference(state, t, mode, data):
    pos, head, nbrs, ftask, obstacles, key, priority, p, readings = state
    n = len(head)
    rng = np.random.default_rng(key + 1)
    control = None
    if mode == WEIGHT:
        control = data.draw(st.sampled_from([np.ones(n), rng.uniform(-2, 2, n)]))
    elif mode == TURN:
        control = rng.uniform(-1.0, 1.0, n) * data.draw(st.sampled_from([0.0, 0.1, 1.0]))
    hvec = vectors(head)
    got = kernel_step(pos, head, hvec, nbrs, ftask, obstacles, key, t, p, priority, mode,
                      control, **readings)
    want = step_ref(pos.tolist(), head.tolist(), hvec.tolist(), nbrs, ftask.tolist(),
                    obstacles.tolist(), np.uint64(key), t, priority=priority, mode=mode,
                    control=None if control is None else control.tolist(), **readings, **p)
    for g, w in zip(got, want, strict=True):
        assert_bitwise(g, w)
    new_pos, new_head, new_hvec = got
    assert np.isfinite(new_pos).all() and np.isfinite(new_head).all()
    assert ((new_head >= -np.pi) & (new_head <= np.pi)).all()
    assert np.allclose(np.hypot(new_hvec[:, 0], new_hvec[:, 1]), 1.0, rtol=0, atol=1e-15)
    if mode == WEIGHT and (control == 1.0).all():  # a weight of one is the rule, bit for bit
        for g, w in zip(got, kernel_step(pos, head, hvec, nbrs, ftask, obstacles, key, t, p,
                                         priority, **readings), strict=True):
            assert_bitwise(g, w)


def test_turns_are_limited_and_walls_reflect():
    # Every agent wants to turn around: each turns by exactly max_turn (a rotation of its
    # unit vector), except those a wall reflects.
    n = 12
    pos = np.column_stack([np.linspace(20.0, 280.0, n), np.full(n, 100.0)])
    pos[0] = [5.0, 100.0]  # in the left wall's margin
    head = np.full(n, np.pi)  # moving left (and -x for the agent on the left wall)
    hvec = vectors(head)
    ftask = np.tile([5.0, 0.0], (n, 1))  # d_i points right: a turn of pi wanted
    p = dict(PARAMS, noise_sigma=0.0)
    new_pos, new_head, new_hvec = kernel_step(pos, head, hvec, [[]] * n, ftask, [], 1, 0, p,
                                              False)
    turned = new_head[1:]
    # turn = wrap(0 - pi) = -pi: clamped to -max_turn, from pi
    np.testing.assert_allclose(turned, np.pi - 0.15, rtol=0, atol=1e-15)
    np.testing.assert_allclose(new_hvec[1:, 0], np.cos(np.pi - 0.15), atol=1e-15)
    np.testing.assert_allclose(new_hvec[1:, 1], np.sin(np.pi - 0.15), atol=1e-15)
    assert new_hvec[0, 0] > 0 and new_pos[0, 0] > pos[0, 0]  # reflected off the left wall
    assert new_head[0] == pytest.approx(math.atan2(new_hvec[0, 1], new_hvec[0, 0]))


def test_headings_stay_consistent_over_many_steps():
    # Clamped turns rotate h_i; free turns take cos and sin of theta_i. After many iterations
    # h_i is still the unit vector of theta_i to rounding.
    rng = np.random.default_rng(5)
    n = 40
    pos = rng.uniform(20, 180, (n, 2))
    head = rng.uniform(-np.pi, np.pi, n)
    hvec = vectors(head)
    nbrs = [[j for j in range(n) if j != i] for i in range(n)]
    p = dict(PARAMS, noise_sigma=0.3, max_turn=0.05)
    clamped = 0
    for t in range(300):
        ftask = rng.normal(0, 2.0, (n, 2))
        new = kernel_step(pos, head, hvec, nbrs, ftask, [], 9, t, p, False)
        clamped += int(np.sum(np.isclose(np.abs(np.diff(np.unwrap(np.stack([head, new[1]]),
                                                                 axis=0), axis=0)), 0.05)))
        pos, head, hvec = new
    assert clamped > 1000  # the rotation path was taken
    np.testing.assert_allclose(hvec[:, 0], np.cos(head), rtol=0, atol=1e-13)
    np.testing.assert_allclose(hvec[:, 1], np.sin(head), rtol=0, atol=1e-13)


def test_noise_is_a_pure_function_of_the_counters():
    key = np.uint64(0xDEADBEEF)
    for t in (0, 7, 123_456):
        prefix = counter_prefix(key, NOISE, t)
        for i in (0, 1, 2, 3, 1001):
            for j in (0, 1, 2**40 + 3):
                assert hash_from(prefix, i, j) == hash4(key, NOISE, t, i, j)
    # The compiled ziggurat against the reference's, in its rare branches too (the wedge and
    # the tail beyond r: about 1 % and 0.03 % of draws).
    draws = [(t, i) for t in range(40) for i in range(500)]
    got = np.array([ziggurat_normal(np.uint64(counter_prefix(key, NOISE, t)), i)
                    for t, i in draws])
    want = np.array([noise_ref(key, t, i) for t, i in draws])
    assert_bitwise(got, want)
    assert (np.abs(got) > ZIG_R).sum() >= 2
    # The draw of agent i does not depend on how many agents the kernel moves.
    pos = np.array([[100.0, 100.0], [150.0, 120.0], [50.0, 60.0]])
    head = np.array([0.1, 0.2, 0.3])
    p = dict(PARAMS, max_turn=math.pi)
    a = kernel_step(pos, head, vectors(head), [[], [], []], np.zeros((3, 2)), [], 4, 2, p, False)
    b = kernel_step(pos[:1], head[:1], vectors(head[:1]), [[]], np.zeros((1, 2)), [], 4, 2, p,
                    False)
    assert a[1][0] == b[1][0]


def test_counter_rng_statistics():
    u = np.array([uniform(np.uint64(7), 1, t, i, 0) for t in range(200) for i in range(100)])
    assert abs(u.mean() - 0.5) < 0.01 and abs(u.var() - 1 / 12) < 0.005
    z = np.array([normal(np.uint64(7), 1, t, i) for t in range(200) for i in range(100)])
    assert abs(z.mean()) < 0.03 and abs(z.std() - 1) < 0.03
    # The heading noise: standard normal (Kolmogorov-Smirnov), neighbours uncorrelated.
    from scipy import stats

    z = np.array([[ziggurat_normal(np.uint64(counter_prefix(np.uint64(7), NOISE, t)), i)
                   for i in range(200)] for t in range(500)])
    assert abs(z.mean()) < 0.01 and abs(z.std() - 1) < 0.01
    assert stats.kstest(z.ravel(), "norm").pvalue > 1e-3
    assert abs(np.corrcoef(z[:, 0::2].ravel(), z[:, 1::2].ravel())[0, 1]) < 0.01
    assert abs(np.mean(np.abs(z) > 1.96) - 0.05) < 0.003
    # Different keys give different streams; the same counters give the same number.
    assert uniform(np.uint64(1), 1, 0, 0, 0) != uniform(np.uint64(2), 1, 0, 0, 0)
    assert uniform(np.uint64(1), 1, 5, 3, 0) == uniform(np.uint64(1), 1, 5, 3, 0)


def test_wrap():
    for a in (0.0, -math.pi, math.pi, 3 * math.pi, -7.5, 1e3, math.pi - 1e-16):
        w = wrap(a)
        assert -math.pi <= w < math.pi
        assert math.isclose(math.cos(w), math.cos(a), abs_tol=1e-12)


# ----------------------------------------------------------------------------- task kernels
@st.composite
def graphs(draw):
    n = draw(st.integers(1, 20))
    rng = np.random.default_rng(draw(st.integers(0, 2**31)))
    p = draw(st.floats(0, 0.5))
    nbrs = [[j for j in range(n + 1) if j != i and rng.random() < p] for i in range(n)]
    informed = rng.random(n) < draw(st.floats(0, 1))
    return n, nbrs, informed


@settings(max_examples=150, deadline=None)
@given(graphs())
def test_task_kernels_match_python(g):
    n, nbrs, informed = g
    indptr, indices = csr(nbrs)
    ip, ix = indptr[None], indices[None]
    # one hop of spread
    inf = informed[None].copy()
    spread(ip, ix, inf, n)
    want = [informed[i] or any(j < n and informed[j] for j in nbrs[i]) for i in range(n)]
    assert inf[0].tolist() == want
    # direct influence
    out = np.zeros(1)
    direct_influence(ip, ix, informed[None], n, out)
    un = [i for i in range(n) if not informed[i]]
    if not un or informed.sum() == 0:
        assert np.isnan(out[0])
    else:
        linked = [i for i in un if any(j < n and informed[j] for j in nbrs[i])
                  or any(i in nbrs[k] and informed[k] for k in range(n))]
        assert out[0] == pytest.approx(len(linked) / len(un))
    # paths to node n (the leader)
    sees = np.zeros((1, n), bool)
    reached = np.zeros((1, n), bool)
    reaches(ip, ix, n, n, sees, reached)
    good = {i for i in range(n) if n in nbrs[i]}
    changed = True
    while changed:
        new = {i for i in range(n) if any(j in good for j in nbrs[i] if j < n)} - good
        changed = bool(new)
        good |= new
    assert set(np.nonzero(reached[0])[0]) == good
    assert set(np.nonzero(sees[0])[0]) == {i for i in range(n) if n in nbrs[i]}


def test_discover_matches_python():
    rng = np.random.default_rng(3)
    pos = rng.uniform(0, 100, (2, 30, 2))
    targets = rng.uniform(0, 100, (2, 15, 2))
    found = np.zeros((2, 15), bool)
    found[0, 0] = True
    discover(pos, targets, found, 10.0)
    for b in range(2):
        for q in range(15):
            near = (np.hypot(*(pos[b] - targets[b, q]).T) <= 10.0).any()
            assert found[b, q] == (near or (b == 0 and q == 0))


def test_cancelled_repulsion_keeps_the_heading():
    # Two repelling neighbours exactly left and right of an agent pressed against the top wall:
    # the unit vectors cancel up to rounding, and the swarming force must be zero (keep the
    # heading), not a direction chosen by the sign of a 1e-16 residue.
    x = 229.90767085034398
    pos = np.array([[x, 197.0], [x + 6.733863721520805, 197.0], [x - 6.368445074564249, 197.0]])
    head = np.array([-0.9054914467778272, 0.3, 2.0])
    hvec = vectors(head)
    nbrs = [[1, 2], [], []]
    p = dict(PARAMS, noise_sigma=0.0)
    got = kernel_step(pos, head, hvec, nbrs, np.zeros((3, 2)), [], 1, 0, p, False)
    assert got[1][0] == pytest.approx(head[0])  # moving away from the wall: no bounce
    want = step_ref(pos.tolist(), head.tolist(), hvec.tolist(), nbrs, [[0, 0]] * 3, [],
                    np.uint64(1), 0, priority=False, **p)
    for g, w in zip(got, want, strict=True):
        assert_bitwise(g, w)


def test_order_parameters_from_vectors():
    from swarmcomm.metrics.order import order_parameters, order_parameters_vec

    rng = np.random.default_rng(2)
    pos = rng.uniform(0, 100, (3, 30, 2))
    head = rng.uniform(-np.pi, np.pi, (3, 30))
    hvec = np.empty((3, 30, 2))
    heading_vectors(head, hvec)
    a = np.zeros((2, 3, 4))
    order_parameters(pos, head, a[0], a[1], 2)
    b = np.zeros((2, 3, 4))
    order_parameters_vec(pos, hvec, b[0], b[1], 2)
    assert_bitwise(b, a)
    assert a[:, :, 2].all()


def test_small_angle_sincos_is_within_one_ulp_of_libm():
    from swarmcomm.kernels.dynamics import SMALL_ANGLE, sincos_small

    rng = np.random.default_rng(4)
    xs = np.concatenate([rng.uniform(-SMALL_ANGLE, SMALL_ANGLE, 5000),
                         rng.normal(0, 0.05, 5000), [SMALL_ANGLE, -SMALL_ANGLE, 0.0, 1e-300]])
    for x in xs.tolist():
        c, s = sincos_small(x)
        assert abs(c - math.cos(x)) <= math.ulp(math.cos(x))
        assert abs(s - math.sin(x)) <= math.ulp(math.sin(x))
    assert sincos_small(2.0) == (math.cos(2.0), math.sin(2.0))  # libm beyond


#: Steps a packed swarm (rows above LONG_ROW: the vectorised zone sums) with noise, walls and
#: an obstacle; prints the final state's bytes.
_WORKER = '''
import numpy as np
from swarmcomm.kernels.dynamics import advance_batch, heading_vectors, motion_params
rng = np.random.default_rng(1)
b, n = 2, 60
pos = rng.uniform(3.0, 60.0, (b, n, 2))
head = rng.uniform(-np.pi, np.pi, (b, n))
hvec = np.empty_like(pos)
heading_vectors(head, hvec)
d = np.hypot(*(pos[:, :, None, :] - pos[:, None, :, :]).transpose(3, 0, 1, 2))
obstacles = np.array([[[30.0, 30.0, 5.0]]] * b)
mp = motion_params(width=300.0, height=200.0, body_r=3.0, speed=2.0, noise_sigma=0.05,
                   max_turn=0.15, margin=10.0, w_obstacle=1.0, r_r=10.0, r_o=20.0, r_a=40.0,
                   w_r=1.0, w_o=1.0, w_a=1.0, form=0)
keys = np.array([5, 6], np.uint64)
for t in range(30):
    nb = [[np.flatnonzero((d[k, i] < 40.0) & (np.arange(n) != i)) for i in range(n)]
          for k in range(b)]
    indptr = np.array([np.concatenate([[0], np.cumsum([len(r) for r in rows])]) for rows in nb])
    indices = np.zeros((b, indptr[:, -1].max() + 1), np.int32)
    for k in range(b):
        flat = np.concatenate(nb[k])
        indices[k, :len(flat)] = flat
    out = (np.empty_like(pos), np.empty_like(head), np.empty_like(hvec))
    advance_batch((pos, head, hvec), (indptr, indices), np.zeros_like(pos), obstacles, keys, t,
                  mp, out)
    pos, head, hvec = out
    d = np.hypot(*(pos[:, :, None, :] - pos[:, None, :, :]).transpose(3, 0, 1, 2))
assert max(len(r) for rows in nb for r in rows) > 16
print(pos.tobytes().hex() + head.tobytes().hex() + hvec.tobytes().hex())
'''


def test_generic_x86_64_build_gives_the_hosts_bits():
    # The vectorised zone sums, the polynomial sine and cosine and the rotations use IEEE
    # operations only: numba's build for a generic x86-64 CPU (SSE2) gives the same bits as
    # the host's (AVX2, FMA ...), the rule of issue 23 (tests/test_cpu_generic.py runs whole
    # trials; this one makes sure the long rows are among them).
    import subprocess
    import sys

    from tests.test_cpu_generic import SRC, _env

    outs = []
    for generic in (True, False):
        proc = subprocess.run([sys.executable, "-c", _WORKER], env=_env(generic, SRC),
                              cwd=SRC, text=True, capture_output=True, timeout=1800)
        assert proc.returncode == 0, proc.stderr[-3000:]
        outs.append(proc.stdout.strip().splitlines()[-1])
    assert outs[0] == outs[1]
