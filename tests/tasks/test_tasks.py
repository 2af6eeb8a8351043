import json

import numpy as np
import pytest

from swarmcomm.comm import names as model_names
from swarmcomm.configure import make_config
from swarmcomm.simulate import simulate, simulate_batch
from swarmcomm.tasks import get_task
from swarmcomm.tasks import names as task_names

EXPECTED = {
    "targets": {"PF"}, "goal": {"PR", "PR_end", "L", "DINF"}, "rally": {"PR", "PR_end", "DINF"},
    "disperse": set(), "avoid": {"CAUGHT"}, "follow": {"ASTK", "SSTK", "INF"}, "flock": set(),
}
COMMON = {"NCC", "SCC", "I", "D", "POL", "MIL", "DEG", "OVL"}


def test_study_defaults():
    steps = {t: get_task(t).default_steps for t in EXPECTED}
    assert steps == {"targets": 1000, "goal": 1000, "rally": 750, "disperse": 200,
                     "avoid": 200, "follow": 2000, "flock": 1000}
    assert {"targets", "goal", "rally", "disperse", "avoid", "follow", "flock"} <= set(task_names())


@pytest.mark.parametrize("task", task_names())
@pytest.mark.parametrize("model", model_names())
def test_every_task_with_every_model(task, model):
    r = simulate(task, model=model, seed=2, N=24, steps=30)
    assert COMMON | EXPECTED.get(task, set()) <= set(r.metrics)
    assert all(np.isfinite(v) for v in r.metrics.values()), r.metrics
    assert np.isfinite(r.pos).all()


@pytest.mark.parametrize("task", task_names())
def test_determinism_per_task(task):
    a = simulate(task, model="visual", seed=9, N=20, steps=25).to_dict()
    b = simulate(task, model="visual", seed=9, N=20, steps=25).to_dict()
    a.pop("wall_time"), b.pop("wall_time")
    assert json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)


def test_found_targets_stay_found():
    # The topological swarm spreads out, so it finds targets within a few hundred iterations.
    r = simulate("targets", model="topological", seed=1, N=60, steps=600, N_t=30,
                 record=list(range(0, 601, 20)))
    found = np.array([f.task["found"] for f in r.frames])
    assert (np.diff(found.astype(int), axis=0) >= 0).all()
    assert found[-1].sum() > 0
    assert r.metrics["PF"] == pytest.approx(100 * found[-1].mean())


def test_latency_is_trial_length_when_never_everyone():
    r = simulate("goal", model="topological", seed=1, N=30, steps=20, N_o=0)
    assert r.metrics["L"] == 20


def test_latency_zero_and_pr_100_when_everyone_starts_in_the_goal():
    # A goal area larger than the arena: everyone is informed at iteration 0 and stays in it.
    r = simulate("goal", model="metric", seed=1, N=30, steps=30, N_o=0, goal_radius=3000.0,
                 goal_distance=0.01)
    assert r.metrics["L"] == 0
    assert r.metrics["PR"] == r.metrics["PR_end"] == 100.0


def test_information_spreads_one_hop_per_iteration():
    cfg = make_config("goal", model="metric", N=40, steps=300, N_o=0)
    r = simulate_batch(cfg, [4], record=list(range(300)))[0]
    counts = [f.task["informed"].sum() for f in r.frames]
    assert all(b >= a for a, b in zip(counts, counts[1:]))


def test_rally_information_never_spreads():
    r = simulate("rally", model="metric", seed=1, N=50, steps=200, p_i=0.16,
                 record=[0, 100, 200])
    counts = [int(f.task["informed"].sum()) for f in r.frames]
    assert counts == [8, 8, 8]


@pytest.mark.parametrize("g", [1, 2, 4])
def test_rally_groups(g):
    r = simulate("rally", model="metric", seed=3, N=40, steps=1, g=g, record=[0])
    pos = r.frames[0].pos
    from swarmcomm.comm import neighbor_graph
    from swarmcomm.metrics import connected_components

    A = neighbor_graph("metric", pos, r.frames[0].head, d_met=60.0)
    assert connected_components(A) == g


def test_topological_never_isolated():
    for task in ("flock", "disperse", "follow"):
        r = simulate(task, model="topological", seed=1, N=30, steps=60)
        assert r.metrics["I"] == 0.0


def test_strong_disperse_push_disperses():
    r = simulate("disperse", model="metric", seed=1, N=50, s=1.35)
    assert r.metrics["D"] > 0


def test_leader_is_a_node_not_a_member():
    r = simulate("follow", model="metric", seed=1, N=20, steps=200, d_met=2000.0,
                 record=[0, 199])
    f = r.frames[-1]
    assert f.bodies is not None and f.bodies.shape == (1, 2)
    assert (f.edges[:, 0] < 20).all()  # the leader perceives nothing
    assert (f.edges[:, 1] == 20).any()  # agents perceive it
    assert 0 < r.metrics["SSTK"] <= 200
    assert 0 <= r.metrics["ASTK"] <= r.metrics["SSTK"]
    assert 0 <= r.metrics["INF"] <= 1


def test_predator_occludes_but_is_not_a_node():
    r = simulate("avoid", model="visual", seed=1, N=30, steps=100, record=[50])
    f = r.frames[0]
    assert f.bodies is None
    assert len(f.occluders) == 1
    assert (f.edges < 30).all()


def test_predator_pushes_agents_away():
    calm = simulate("avoid", model="metric", seed=1, N=50, push=0.0)
    pushed = simulate("avoid", model="metric", seed=1, N=50, push=4.0)
    assert pushed.metrics["D"] > calm.metrics["D"]
