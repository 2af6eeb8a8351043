"""One definition of an iteration: Stepper.sense / step / run, shared by simulate, the learning
environment and the viewer's recorder."""

from __future__ import annotations

import numpy as np
import pytest

from swarmcomm.configure import make_config
from swarmcomm.env.core import SwarmCore
from swarmcomm.errors import ConfigError
from swarmcomm.simulate import simulate_batch
from swarmcomm.stepper import Stepper
from swarmcomm.view.record import record_trial


def _same(a: dict, b: dict) -> None:
    assert set(a) == set(b)
    for k in a:
        x, y = np.asarray(a[k], float), np.asarray(b[k], float)
        assert np.array_equal(x, y, equal_nan=True), k


@pytest.mark.parametrize("task,model", [("targets", "visual"), ("follow", "topological"),
                                        ("avoid", "metric")])
def test_run_is_the_loop_written_out(task, model):
    cfg = make_config(task, model=model, N=20, steps=25)
    run = Stepper(cfg, [3, 4])
    run.run()
    manual = Stepper(cfg, [3, 4])
    manual.sense()
    for _ in range(cfg.steps):
        manual.step()
    _same(run.finish(), manual.finish())
    assert np.array_equal(run.pos, manual.pos) and np.array_equal(run.head, manual.head)
    got = simulate_batch(cfg, [3, 4])
    for b, r in enumerate(got):
        for k, v in run.finish().items():
            assert np.array_equal(np.float64(r.metrics[k]), np.float64(v[b]), equal_nan=True), k


def test_hook_sees_every_iteration_and_the_final_state_only_when_asked():
    cfg = make_config("flock", N=10, steps=6)
    seen: list[int] = []
    Stepper(cfg, [0]).run(lambda st: seen.append(st.t))
    assert seen == list(range(7))
    seen.clear()
    Stepper(cfg, [0]).run(lambda st: seen.append(st.t), final_graph=False)
    assert seen == list(range(6))


def test_a_finished_trial_refuses_another_step():
    cfg = make_config("flock", N=10, steps=3)
    run = Stepper(cfg, [0])
    run.run()
    with pytest.raises(ConfigError, match="over"):
        run.step()
    with pytest.raises(ConfigError, match="already advanced"):
        run.run()


def test_the_three_users_give_the_same_trial():
    """simulate, the environment under the rule's controls and the viewer's recorder."""
    cfg = make_config("rally", model="visual", N=18, steps=30)
    ref = simulate_batch(cfg, [11])[0].metrics
    rec = record_trial(cfg, 11, stride=7)
    _same(ref, rec.metrics)
    core = SwarmCore(cfg, 1, record_metrics=True)
    core.reset([11])
    for _ in range(cfg.steps):
        core.step(core.rule_action())
    env = {k: float(v[0]) for k, v in core.metrics().items()}
    _same(ref, env)
