"""The built-in tasks' compiled hooks equal their numpy references bit for bit
(``tests/reference/tasks_ref.py``): hook by hook on random states (hypothesis), and over whole
trials of every task, every avoid strategy and combinations, with and without bodies."""

from __future__ import annotations

import copy
import dataclasses

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from swarmcomm import stepper as stepper_module
from swarmcomm.comm.base import Graph
from swarmcomm.configure import make_config
from swarmcomm.kernels.rng import trial_generator
from swarmcomm.simulate import seed_sequence
from swarmcomm.stepper import Stepper
from swarmcomm.tasks import get_task
from swarmcomm.tasks.base import pull
from swarmcomm.world import place_disks, place_in_disk
from tests.reference.tasks_ref import place_disks_ref, place_in_disk_ref, pull_ref, reference

SETTINGS = settings(max_examples=60, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow])


# ----------------------------------------------------------------------------- equality
def same(a, b) -> bool:
    """Equal bit for bit: the same type, and for arrays the same shape, dtype and bytes."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        a, b = np.asarray(a), np.asarray(b)
        return a.shape == b.shape and a.dtype == b.dtype and \
            np.ascontiguousarray(a).tobytes() == np.ascontiguousarray(b).tobytes()
    if isinstance(a, (list, tuple)):
        return type(a) is type(b) and len(a) == len(b) and all(
            same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, float) and isinstance(b, float):
        return np.float64(a).tobytes() == np.float64(b).tobytes()
    return a == b


#: Buffers and graph views: how the state is computed, not what it is.
SCRATCH = {"force_out", "disks", "views", "fresh"}


def assert_same_state(fast, ref, where=""):
    assert type(fast) is type(ref)
    for f in dataclasses.fields(fast):
        if f.name in SCRATCH:
            continue
        a, b = getattr(fast, f.name), getattr(ref, f.name)
        if f.name == "parts":
            for k, (pa, pb) in enumerate(zip(a, b, strict=True)):
                assert_same_state(pa, pb, f"{where}parts[{k}].")
            continue
        assert same(a, b), f"{where}{f.name} differs"


# ----------------------------------------------------------------------------- random states
def random_graph(rng, n_b, n, n_nodes, cap_extra=0):
    """A random CSR graph: each agent links to up to 8 other nodes (some to the bodies)."""
    g = Graph(n_b, n, n_nodes, cap=max(16, 8 * n + cap_extra))
    for b in range(n_b):
        k = 0
        for i in range(n):
            others = np.delete(np.arange(n_nodes), i)
            m = int(rng.integers(0, min(8, len(others)) + 1))
            nb = rng.choice(others, size=m, replace=False) if m else np.zeros(0, int)
            g.indices[b, k:k + m] = nb
            k += m
            g.indptr[b, i + 1] = k
        g.nnz[b] = k
    return g


def random_pos(rng, n_b, n, w, h, point=None):
    """Positions over the arena and a little beyond; some agents exactly at ``point``."""
    pos = np.stack([rng.uniform(-30, w + 30, (n_b, n)), rng.uniform(-30, h + 30, (n_b, n))], -1)
    if point is not None:
        at = rng.random((n_b, n)) < 0.1
        pos[at] = np.broadcast_to(point[:, None, :], pos.shape)[at]
    return np.ascontiguousarray(pos)


def state(task, seed, n_b, n, **factors):
    cfg = make_config(task, N=n, steps=50, **factors)
    ts = get_task(task).init(cfg, [trial_generator(seed_sequence(seed + b)) for b in range(n_b)])
    return cfg, ts


def run_hooks(task_name, ts, t, pos, graph):
    """Every per-iteration hook, compiled and reference, on copies of one state; both outputs
    and both states must agree."""
    task = get_task(task_name)
    ref = reference(task)
    fast_ts, ref_ts = copy.deepcopy(ts), copy.deepcopy(ts)
    head = np.zeros(pos.shape[:2])
    for hook in ("occluders", "bodies"):
        assert same(getattr(task, hook)(fast_ts), getattr(ref, hook)(ref_ts)), hook
    task.observe(fast_ts, t, pos, head, graph)
    ref.observe(ref_ts, t, pos, head, graph)
    assert_same_state(fast_ts, ref_ts, "observe: ")
    assert same(task.force(fast_ts, pos, head, graph), ref.force(ref_ts, pos, head, graph))
    task.move(fast_ts, t)
    ref.move(ref_ts, t)
    assert_same_state(fast_ts, ref_ts, "move: ")
    assert same(task.occluders(fast_ts), ref.occluders(ref_ts))
    assert same(task.bodies(fast_ts), ref.bodies(ref_ts))


@SETTINGS
@given(seed=st.integers(0, 2**31), n=st.integers(1, 24), n_b=st.integers(1, 3),
       task=st.sampled_from(["goal", "rally"]), t=st.integers(0, 40),
       spread=st.sampled_from(["pull", "push"]))
def test_goal_and_rally_hooks_equal_the_reference(seed, n, n_b, task, t, spread):
    rng = np.random.default_rng(seed)
    cfg, ts = state(task, seed, n_b, n, **({"g": 1} if task == "rally" else {"spread": spread}))
    w, h = cfg.arena.width, cfg.arena.height
    point = ts.goal if task == "goal" else ts.point
    ts.radius = float(rng.choice([1.0, 50.0, 400.0]))
    ts.informed[:] = rng.random((n_b, n)) < rng.choice([0.0, 0.2, 1.0])
    ts.ever[:] = rng.random((n_b, n)) < 0.3
    ts.dinf_sum[:] = rng.random(n_b)
    ts.dinf_n[:] = rng.integers(0, 5, n_b)
    ts.first[:] = rng.choice([-1, 3], n_b)
    ts.everyone[:] = rng.choice([-1, 7], n_b)
    pos = random_pos(rng, n_b, n, w, h, point)
    run_hooks(task, ts, t, pos, random_graph(rng, n_b, n, n))


@SETTINGS
@given(seed=st.integers(0, 2**31), n=st.integers(1, 24), n_b=st.integers(1, 3),
       t=st.integers(0, 49))
def test_follow_hooks_equal_the_reference(seed, n, n_b, t):
    rng = np.random.default_rng(seed)
    cfg, ts = state("follow", seed, n_b, n)
    w, h, body = cfg.arena.width, cfg.arena.height, cfg.swarm.body_radius
    # Leaders anywhere, often against a wall or a corner, so that they reflect.
    ts.leader[:, 0, 0] = rng.choice([body, w - body, rng.uniform(0, w)], n_b)
    ts.leader[:, 0, 1] = rng.choice([body, h - body, rng.uniform(0, h)], n_b)
    ts.lhead[:, 0] = rng.uniform(-4, 4, n_b)
    ts.noise[:] = rng.normal(0, 1.0, ts.noise.shape)
    ts.speed = float(rng.choice([1.0, 3.0, 40.0]))
    ts.astk[:] = rng.integers(0, 9, (n_b, n))
    ts.sstk[:] = rng.integers(0, 9, n_b)
    ts.ever[:] = rng.random((n_b, n)) < 0.3
    pos = random_pos(rng, n_b, n, w, h, ts.leader[:, 0, :])
    run_hooks("follow", ts, t, pos, random_graph(rng, n_b, n, n + 1))


@SETTINGS
@given(seed=st.integers(0, 2**31), n=st.integers(1, 24), n_b=st.integers(1, 3),
       n_pred=st.integers(1, 4), strategy=st.sampled_from(["line", "pursue", "encircle", "relay"]),
       target=st.sampled_from(["nearest", "centroid"]), t=st.integers(0, 200))
def test_avoid_hooks_equal_the_reference(seed, n, n_b, n_pred, strategy, target, t):
    rng = np.random.default_rng(seed)
    cfg, ts = state("avoid", seed, n_b, n, n_pred=n_pred, strategy=strategy,
                    pursue_target=target, relay_period=int(rng.integers(1, 30)))
    w, h, body = cfg.arena.width, cfg.arena.height, cfg.swarm.body_radius
    # Predators in the arena, on or beyond its edge; some on an agent or on their aim point.
    ts.pred[:] = np.stack([rng.uniform(-3 * body, w + 3 * body, (n_b, n_pred)),
                           rng.uniform(-3 * body, h + 3 * body, (n_b, n_pred))], -1)
    pos = random_pos(rng, n_b, n, w, h)
    close = rng.random((n_b, n)) < 0.3  # agents touching or near a predator
    j = rng.integers(0, n_pred, (n_b, n))
    offset = rng.normal(0, 2 * body, (n_b, n, 2))
    pos[close] = (np.take_along_axis(ts.pred, j[..., None], axis=1) + offset)[close]
    ts.phead[:] = rng.uniform(-4, 4, (n_b, n_pred))
    ts.aim = np.ascontiguousarray(np.where(rng.random((n_b, n_pred, 1)) < 0.2, ts.pred,
                                           rng.uniform(0, w, (n_b, n_pred, 2))))
    ts.hold[:] = rng.integers(0, ts.capture_k + 1, (n_b, n))
    ts.captured[:] = rng.random((n_b, n)) < rng.choice([0.0, 0.5, 1.0])
    ts.caught[:] = rng.random((n_b, n)) < 0.3
    ts.t_cap[:] = rng.choice([-1, 4], n_b)
    ts.lcc_sum[:] = rng.random(n_b)
    ts.lcc_n[:] = rng.integers(0, 5, n_b)
    run_hooks("avoid", ts, t, pos, random_graph(rng, n_b, n, n))


@SETTINGS
@given(seed=st.integers(0, 2**31), n=st.integers(1, 24), n_b=st.integers(1, 3))
def test_disperse_and_targets_hooks_equal_the_reference(seed, n, n_b):
    rng = np.random.default_rng(seed)
    for task in ("disperse", "targets"):
        cfg, ts = state(task, seed, n_b, n)
        point = ts.centre if task == "disperse" else None
        pos = random_pos(rng, n_b, n, cfg.arena.width, cfg.arena.height, point)
        run_hooks(task, ts, 3, pos, random_graph(rng, n_b, n, n))


@settings(SETTINGS, max_examples=300)
@given(seed=st.integers(0, 2**31), n=st.integers(0, 12), n_b=st.integers(1, 3),
       kind=st.sampled_from(["point", "per-agent", "one"]),
       mask=st.sampled_from(["none", "bool", "bool-view", "float", "row"]),
       away=st.booleans(), with_out=st.booleans(),
       weight=st.sampled_from([0.7, -1.5, 0.0, -0.0, 1e300, np.inf, np.nan]),
       odd=st.booleans())
def test_pull_equals_the_reference(seed, n, n_b, kind, mask, away, with_out, weight, odd):
    rng = np.random.default_rng(seed)
    pos = rng.uniform(0, 100, (n_b, n, 2))
    point = {"point": rng.uniform(0, 100, (n_b, 2)), "per-agent": rng.uniform(0, 100, (n_b, n, 2)),
             "one": rng.uniform(0, 100, (n_b, 1, 2))}[kind]
    if kind == "point" and n:
        pos[:, 0] = point  # an agent at the point feels nothing
        pos[:, -1, 0] = point[:, 0]  # and one level with it: a zero component
    if odd:  # signed zeros, huge, infinite and NaN coordinates
        pick = rng.random(pos.shape) < 0.3
        pos[pick] = rng.choice([0.0, -0.0, 1e308, -1e308, np.inf, -np.inf, np.nan], pick.sum())
    m = {"none": None, "bool": rng.random((n_b, n)) < 0.5,
         "bool-view": (rng.random((n_b, 2 * n)) < 0.5)[:, ::2],
         "float": rng.random((n_b, n)), "row": rng.random(n) < 0.5}[mask]
    out = np.full((n_b, n, 2), np.nan) if with_out else None
    with np.errstate(all="ignore"):
        got = pull(pos, point, weight, m, away, out=out)
        assert same(got, pull_ref(pos, point, weight, m, away))
    if with_out:
        assert got is out


# ----------------------------------------------------------------------------- placement
def _outcome(fn, *args):
    """What a placement gives: its array, or the type of its refusal."""
    try:
        return fn(*args)
    except Exception as err:  # noqa: BLE001 - the same refusal is expected of both
        return type(err)


@SETTINGS
@given(seed=st.integers(0, 2**31), n=st.integers(0, 80), keep=st.integers(0, 4),
       gap=st.sampled_from([0.0, 3.0]), radius=st.sampled_from([0.0, 2.0, 6.0, 30.0]),
       disk=st.sampled_from([5.0, 25.0, 60.0]))
def test_placement_equals_the_reference(seed, n, keep, gap, radius, disk):
    rng = np.random.default_rng(seed)
    keep_out = np.column_stack([rng.uniform(0, 300, keep), rng.uniform(0, 200, keep),
                                rng.uniform(5, 30, keep)])
    for new, ref, args in [
            (place_disks, place_disks_ref, (n, radius, 300.0, 200.0, keep_out, gap, 2.0)),
            (place_in_disk, place_in_disk_ref, (n, (150.0, 100.0), disk, radius, keep_out[:1]))]:
        g1, g2 = np.random.default_rng(seed), np.random.default_rng(seed)
        assert same(_outcome(new, g1, *args), _outcome(ref, g2, *args))
        assert same(g1.random(3), g2.random(3))  # the same draws were used


# ----------------------------------------------------------------------------- whole trials
TRIALS = [
    ("targets", "metric", {}), ("goal", "metric", {}), ("goal", "visual", {"N_o": 3}),
    ("goal", "topological", {"spread": "push"}), ("goal", "visual", {"spread": "push"}),
    ("rally", "topological", {"g": 2}), ("disperse", "metric", {}), ("flock", "metric", {}),
    ("avoid", "metric", {}), ("avoid", "visual", {"n_pred": 2}),
    ("avoid", "metric", {"strategy": "pursue", "n_pred": 3}),
    ("avoid", "metric", {"strategy": "pursue", "pursue_target": "centroid"}),
    ("avoid", "metric", {"strategy": "encircle", "n_pred": 3}),
    ("avoid", "visual", {"strategy": "relay", "n_pred": 3, "relay_period": 7}),
    ("follow", "visual", {}), ("follow", "metric", {}),
    ("goal+avoid", "visual", {}), ("follow+avoid", "metric", {"strategy": "pursue"}),
    ("rally+follow", "visual", {}),
]


@pytest.mark.parametrize(("task", "model", "factors"), TRIALS)
def test_whole_trials_equal_the_reference(task, model, factors, monkeypatch):
    cfg = make_config(task, model=model, N=20, steps=80, **factors)
    seeds = [3, 4, 5]
    fast = Stepper(cfg, seeds)
    fast.run()
    real = stepper_module.get_task
    monkeypatch.setattr(stepper_module, "get_task", lambda name: reference(real(name)))
    ref = Stepper(cfg, seeds)
    assert ref.task is not fast.task
    ref.run()
    assert same(fast.pos, ref.pos) and same(fast.head, ref.head)
    assert same(fast.graph.indptr, ref.graph.indptr)
    assert_same_state(fast.ts, ref.ts)
    assert same(fast.finish(), ref.finish())
