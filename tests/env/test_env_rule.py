"""The environment inherits the compiled step: with the rule's action it is the trial that
simulate() runs, bit for bit; same seed and actions give the same observations in any batch;
each task's episode return is its metric's increment (docs/model.md section 11)."""

import math

import numpy as np
import pytest

from swarmcomm.env.core import SwarmCore, episode_seed, resolve_config
from swarmcomm.metrics.task import within
from swarmcomm.simulate import simulate_batch
from swarmcomm.stepper import Stepper


@pytest.mark.parametrize("task,model", [
    ("goal", "visual"), ("targets", "topological"), ("follow", "visual"), ("avoid", "metric"),
    ("rally", "delaunay"), ("disperse", "metric"), ("flock", "topological_range"),
    ("goal+avoid", "visual")])
def test_rule_action_is_simulate(task, model):
    cfg = resolve_config(task, model, {"N": 16, "steps": 40, "p_drop": 0.1})
    core = SwarmCore(cfg, 2, record_metrics=True)
    core.reset([5, 6])
    done = False
    while not done:
        _, _, done = core.step(core.rule_action())
    res = simulate_batch(cfg, [5, 6])
    for b in range(2):
        np.testing.assert_array_equal(core.stepper.pos[b], res[b].pos)
        np.testing.assert_array_equal(core.stepper.head[b], res[b].head)
    metrics = core.metrics()
    for b in range(2):
        for name, value in res[b].metrics.items():
            np.testing.assert_equal(metrics[name][b], value, err_msg=name)


def test_weight_control_of_one_is_the_default_step():
    """Stepper.advance with weight 1 equals the default path, with the priority form too."""
    cfg = resolve_config("goal", "metric", {"N": 25, "steps": 10, "swarming": "priority",
                                            "r_r": 20.0, "r_o": 30.0, "r_a": 60.0})
    a, b = Stepper(cfg, [3]), Stepper(cfg, [3])
    for _ in range(10):
        for run in (a, b):
            run.communicate()
            run.events()
        a.advance()
        b.advance(weight=np.ones((1, 25)))
        np.testing.assert_array_equal(a.pos, b.pos)
        np.testing.assert_array_equal(a.head, b.head)


def test_turn_control_sets_the_heading_change():
    cfg = resolve_config("flock", "metric", {"N": 10, "steps": 5, "noise_sigma": 0.0,
                                             "rigid_bodies": False})
    core = SwarmCore(cfg, 1, action="turn")
    core.reset([1])
    h0 = core.stepper.head.copy()
    p0 = core.stepper.pos.copy()
    act = np.linspace(-1.0, 1.0, 10)[None, :] * 2.0  # beyond the range: clipped to +-1
    core.step(act)
    turn = np.clip(act, -1, 1) * cfg.swarm.max_turn
    want = (h0 + turn + math.pi) % (2 * math.pi) - math.pi
    # Far from the walls (the swarm starts in the centre): no reflection; then one move.
    np.testing.assert_allclose(core.stepper.head, want, atol=1e-12)
    step = core.stepper.pos - p0
    np.testing.assert_allclose(step[..., 0], cfg.swarm.speed * np.cos(want), atol=1e-9)
    np.testing.assert_allclose(step[..., 1], cfg.swarm.speed * np.sin(want), atol=1e-9)


def test_same_seed_same_actions_same_observations_in_any_batch():
    cfg = resolve_config("avoid", "visual", {"N": 12, "steps": 15})
    rng = np.random.default_rng(3)
    acts = rng.uniform(0, 1, (15, 3, 12))
    big = SwarmCore(cfg, 3)
    alone = SwarmCore(cfg, 1)
    again = SwarmCore(cfg, 1)
    seq = [big.reset([4, 9, 5])[1:2]]
    one = [alone.reset([9])]
    two = [again.reset([9])]
    for t in range(15):
        seq.append(big.step(acts[t])[0][1:2])
        one.append(alone.step(acts[t, 1:2])[0])
        two.append(again.step(acts[t, 1:2])[0])
    np.testing.assert_array_equal(np.stack(seq), np.stack(one))
    np.testing.assert_array_equal(np.stack(one), np.stack(two))


def test_episode_seeds():
    root = np.random.SeedSequence(8)
    assert episode_seed(8, 0).entropy == 8 and episode_seed(8, 0).spawn_key == ()
    s1, s2 = episode_seed(root, 1), episode_seed(root, 2)
    assert s1.spawn_key == (2, 1) and s2.spawn_key == (2, 2)
    assert not np.array_equal(s1.generate_state(2), s2.generate_state(2))


def _episode(task, model, factors, seed=2):
    cfg = resolve_config(task, model, {"N": 20, "steps": 60, **factors})
    core = SwarmCore(cfg, 1)
    core.reset([seed])
    start = core.stepper.ts
    first = {"pos": core.stepper.pos.copy(),
             "found": getattr(start, "found", np.zeros((1, 0))).copy(),
             "sees": getattr(start, "sees", np.zeros((1, 20))).copy(),
             "caught": getattr(start, "caught", np.zeros((1, 20))).copy()}
    ret, done = 0.0, False
    while not done:
        _, r, done = core.step(core.rule_action())
        ret += r.mean()
    return ret, core.metrics(), first, core.stepper.ts


def test_returns_are_the_metrics_increments():
    ret, m, first, ts = _episode("goal", "metric", {"N_o": 0, "goal_distance": 0.3,
                                                    "goal_radius": 100.0, "width": 400.0,
                                                    "height": 400.0}, seed=1)
    pr0 = 100 * within(first["pos"], ts.goal, ts.radius).mean()
    assert m["PR_end"][0] > pr0
    assert ret == pytest.approx(m["PR_end"][0] - pr0)
    ret, m, first, _ = _episode("targets", "metric", {"N_t": 30, "N_o": 0, "width": 300.0,
                                                      "height": 300.0})
    assert m["PF"][0] > 0
    assert ret == pytest.approx(m["PF"][0] - 100 * first["found"].mean())
    ret, m, _, _ = _episode("disperse", "metric", {})
    assert ret == pytest.approx(m["D"][0])
    ret, m, first, _ = _episode("follow", "visual", {})
    assert m["ASTK"][0] > 0
    assert ret == pytest.approx(m["ASTK"][0] - first["sees"].mean())
    ret, m, first, _ = _episode("avoid", "metric", {"steps": 120}, seed=1)
    assert m["CAUGHT"][0] > 0
    assert ret == pytest.approx(-(m["CAUGHT"][0] - 100 * first["caught"].mean()))
    ret, _, _, _ = _episode("flock", "metric", {})
    assert 0.0 < ret <= 1.0
