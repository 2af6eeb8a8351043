"""Rigid bodies in whole trials: no interpenetration at the end of any iteration, any task."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.spatial.distance import pdist

from swarmcomm.comm import names as model_names
from swarmcomm.config import ConfigError
from swarmcomm.configure import make_config
from swarmcomm.kernels.rng import trial_generator
from swarmcomm.simulate import seed_sequence, simulate_batch
from swarmcomm.tasks import get_task
from swarmcomm.tasks import names as task_names

TOL = 1e-6
STUDY_MODELS = ["metric", "topological", "visual"]

#: The densest cell of the study's design: most agents, the smallest zones, most obstacles.
DENSEST = dict(N=200, r_r=10.0, r_o=15.0, r_a=22.5, N_o=9, N_t=30, g=4, p_i=0.24, s=1.35)


def check_frames(result, steps):
    cfg = result.config
    r = cfg.swarm.body_radius
    w, h = cfg.arena.width, cfg.arena.height
    assert len(result.frames) == steps + 1
    for f in result.frames:
        p = f.pos
        assert np.isfinite(p).all()
        if len(p) > 1:
            assert pdist(p).min() >= 2 * r - TOL, f"agents overlap at t={f.t}"
        assert (p >= r - TOL).all() and (p[:, 0] <= w - r + TOL).all() and (
            p[:, 1] <= h - r + TOL).all(), f"agent outside the arena at t={f.t}"
        solids = [f.occluders] if len(f.occluders) else []
        if f.bodies is not None and len(f.bodies):
            solids.append(np.column_stack([f.bodies, np.full(len(f.bodies), r)]))
        for disks in solids:
            for x, y, rad in disks:
                if rad > 0:
                    d = np.hypot(p[:, 0] - x, p[:, 1] - y)
                    assert d.min() >= rad + r - TOL, f"agent inside a solid at t={f.t}"
    assert result.metrics["OVL"] <= TOL


def run(task, model, seed, steps, **factors):
    params = set(get_task(task).Params.model_fields)
    extra = {k: v for k, v in factors.items() if k in params or k in {"N", "r_r", "r_o", "r_a"}}
    cfg = make_config(task, model=model, steps=steps, **extra)
    return simulate_batch(cfg, [seed], record=list(range(steps + 1)))[0]


@pytest.mark.slow
@pytest.mark.parametrize("task", task_names())
@pytest.mark.parametrize("model", model_names())
def test_no_overlap_in_the_densest_paper_cell(task, model):
    steps = 120 if task != "follow" else 200
    check_frames(run(task, model, 5, steps, **DENSEST), steps)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(task=st.sampled_from(["targets", "goal", "rally", "disperse", "avoid", "follow", "flock"]),
       model=st.sampled_from(STUDY_MODELS), seed=st.integers(0, 2**31),
       n=st.sampled_from([2, 10, 50, 200]), r_r=st.sampled_from([10.0, 20.0]),
       swarming=st.sampled_from(["additive", "priority"]))
def test_no_overlap_over_seeds_and_configurations(task, model, seed, n, r_r, swarming):
    steps = 40
    cfg = make_config(task, model=model, steps=steps, N=n, r_r=r_r, r_o=2 * r_r, r_a=4 * r_r,
                      swarming=swarming)
    check_frames(simulate_batch(cfg, [seed], record=list(range(steps + 1)))[0], steps)


def test_bodies_can_be_switched_off():
    cfg = make_config("flock", model="metric", N=100, steps=300, rigid_bodies=False)
    r = simulate_batch(cfg, [1], record=[300])[0]
    gap = pdist(r.frames[-1].pos).min()
    assert gap < 2 * cfg.swarm.body_radius  # they pass through
    assert r.metrics["OVL"] >= 2 * cfg.swarm.body_radius - gap  # and OVL says how deep


def test_a_swarm_that_cannot_fit_is_rejected():
    with pytest.raises(ConfigError, match="cannot fit"):
        make_config("flock", N=1700, width=300.0, height=300.0, start_spacing=6.2)
    make_config("flock", N=1500, width=300.0, height=300.0, start_spacing=6.2)  # 47 %: fits


def test_follow_leader_starts_anywhere_free():
    cfg = make_config("follow", N=100)
    seeds = range(300)
    ts = get_task("follow").init(cfg, [trial_generator(seed_sequence(s)) for s in seeds])
    leader = ts.leader[:, 0, :]
    r = cfg.swarm.body_radius
    # Never on an agent, never in a wall.
    d = np.hypot(ts.pos[..., 0] - leader[:, None, 0], ts.pos[..., 1] - leader[:, None, 1])
    assert d.min() >= 2 * r
    assert (leader >= r).all() and (leader <= cfg.arena.width - r).all()
    # Spread over the arena: every quadrant and the far corners, not beside the swarm.
    mid = cfg.arena.width / 2
    quadrant = (leader[:, 0] > mid).astype(int) * 2 + (leader[:, 1] > mid)
    assert np.bincount(quadrant, minlength=4).min() > 40
    dist = np.hypot(leader[:, 0] - mid, leader[:, 1] - mid)
    assert np.median(dist) > 250 and (dist > 400).any()


def test_pr_is_at_least_pr_end():
    for task in ("goal", "rally"):
        cfg = make_config(task, model="topological", N=60, steps=400, N_o=0) if task == "goal" \
            else make_config(task, model="topological", N=60, steps=400)
        for r in simulate_batch(cfg, list(range(6))):
            assert r.metrics["PR"] >= r.metrics["PR_end"]
            assert 0 <= r.metrics["PR"] <= 100


def test_follow_inf_is_not_always_one():
    cfg = make_config("follow", model="metric", N=50, steps=400)
    inf = [r.metrics["INF"] for r in simulate_batch(cfg, list(range(8)))]
    assert min(inf) < 1.0
