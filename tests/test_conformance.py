"""The plugin conformance checks: every built-in passes, broken plugins fail clearly."""

import numpy as np
import pytest

from swarmcomm.comm.base import MODELS, CommModel
from swarmcomm.metrics.base import METRICS, Metric, TrialMetric, register_metric
from swarmcomm.metrics.dispersion import mean_pairwise_distance
from swarmcomm.tasks.base import TASKS, register
from swarmcomm.tasks.flock import Flock
from swarmcomm.testing import check_comm_model, check_metric, check_task
from tests.reference.brute import metric_ref, topological_ref, visual_ref

REFERENCES = {
    "metric": lambda pos, head, n, occ, p: metric_ref(pos, p.d_met)[:n],
    "topological": lambda pos, head, n, occ, p: topological_ref(pos, p.n_top)[:n],
    "visual": lambda pos, head, n, occ, p: visual_ref(pos, head, obstacles=occ,
                                                      body_radius=p.body_radius, d_vis=p.d_vis,
                                                      phi=p.phi)[:n],
}


@pytest.mark.parametrize("name", MODELS.names())
def test_every_model_conforms(name):
    check_comm_model(type(MODELS.get(name)), reference=REFERENCES.get(name))


@pytest.mark.parametrize("name", TASKS.names())
def test_every_task_conforms(name):
    check_task(type(TASKS.get(name)))


def _dispersion_ref(pos, head, frames):
    first = mean_pairwise_distance(frames[0].pos[None])[0]
    last = mean_pairwise_distance(pos[None])[0]
    return 100.0 * (last - first) / first if first > 0 else 0.0


METRIC_REFERENCES = {"D": _dispersion_ref}


@pytest.mark.parametrize("name", METRICS.names())
def test_every_metric_plugin_conforms(name):
    check_metric(type(METRICS.get(name)), reference=METRIC_REFERENCES.get(name))


def test_broken_metric_plugins_fail_with_a_clear_message():
    class Unregistered(TrialMetric):
        name = "unregistered-test"
        definition = "never registered"

        def finish(self, state, pos, head):
            return np.zeros(pos.shape[0])

    with pytest.raises(AssertionError, match="is not the registered metric"):
        check_metric(Unregistered)

    @register_metric
    class Noisy(TrialMetric):
        name = "noisy-test"
        definition = "a fresh random number per call"

        def finish(self, state, pos, head):
            return np.random.default_rng().random(pos.shape[0])

    @register_metric
    class Batchy(TrialMetric):
        name = "batchy-test"
        definition = "depends on the batch size"

        def finish(self, state, pos, head):
            return np.full(pos.shape[0], float(pos.shape[0]))

    try:
        with pytest.raises(AssertionError, match="Noisy: not deterministic"):
            check_metric(Noisy)
        with pytest.raises(AssertionError, match="Batchy: a trial alone"):
            check_metric(Batchy)
        with pytest.raises(AssertionError, match="differs from the reference"):
            check_metric(type(METRICS.get("D")), reference=lambda p, h, f: 1.0)
    finally:
        METRICS.remove("noisy-test")
        METRICS.remove("batchy-test")


class Jittery(CommModel):
    """Broken: a random neighbour each call."""

    name = "jittery-test"

    def compute(self, scene, params, graph):
        rng = np.random.default_rng()
        n = scene.n_agents
        for b in range(scene.pos.shape[0]):
            graph.set_rows(b, [np.array([(i + 1 + rng.integers(max(n - 1, 1))) % n])
                                if n > 1 else np.zeros(0, int) for i in range(n)])


class SelfLinks(CommModel):
    """Broken: every agent perceives itself."""

    name = "selfish-test"

    def compute(self, scene, params, graph):
        for b in range(scene.pos.shape[0]):
            graph.set_rows(b, [np.array([i]) for i in range(scene.n_agents)])


def test_broken_models_fail_with_a_clear_message():
    with pytest.raises(AssertionError, match="Jittery: not deterministic"):
        check_comm_model(Jittery)
    with pytest.raises(AssertionError, match="SelfLinks: agent 0 links to itself"):
        check_comm_model(SelfLinks)
    with pytest.raises(AssertionError, match="differs from the reference"):
        check_comm_model(type(MODELS.get("metric")),
                         reference=lambda pos, head, n, occ, p: metric_ref(pos, 2 * p.d_met)[:n])


def test_broken_task_fails_with_a_clear_message():
    @register
    class Undeclared(Flock):
        name = "undeclared-metric-test"
        metrics = (Metric("GOOD", "declared", "%", True),)
        primary = "GOOD"

        def finish(self, ts, pos, head):
            b = pos.shape[0]
            return {"GOOD": np.zeros(b), "SECRET": np.ones(b)}

    class NoDirection(Flock):
        name = "no-direction-test"
        metrics = (Metric("X", "no direction"),)
        primary = "X"

    register(NoDirection)
    try:
        with pytest.raises(AssertionError, match=r"Undeclared: finish returns undeclared "
                                                 r"metric\(s\) \['SECRET'\]"):
            check_task(Undeclared)
        with pytest.raises(AssertionError, match="primary metric 'X' has no direction"):
            check_task(NoDirection)
    finally:  # keep the other tests' registry as it was
        TASKS.remove(Undeclared.name)
        TASKS.remove(NoDirection.name)
