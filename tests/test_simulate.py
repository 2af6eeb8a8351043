import numpy as np
import pytest

from swarmcomm.configure import make_config
from swarmcomm.simulate import simulate, simulate_batch

MODELS = ["metric", "topological", "visual"]


@pytest.mark.parametrize("model", MODELS)
def test_same_seed_same_numbers(model):
    a = simulate("flock", model=model, seed=3, N=40, steps=60, p_drop=0.1)
    b = simulate("flock", model=model, seed=3, N=40, steps=60, p_drop=0.1)
    assert a.metrics == b.metrics
    np.testing.assert_array_equal(a.pos, b.pos)
    c = simulate("flock", model=model, seed=4, N=40, steps=60)
    assert not np.array_equal(a.pos, c.pos)


@pytest.mark.parametrize("task", ["flock", "goal", "follow", "avoid"])
def test_batch_independence(task):
    cfg = make_config(task, model="visual", N=30, steps=40)
    batch = simulate_batch(cfg, [5, 6, 7, 8])
    for seed, res in zip([5, 6, 7, 8], batch):
        alone = simulate_batch(cfg, [seed])[0]
        assert alone.metrics == res.metrics
        np.testing.assert_array_equal(alone.pos, res.pos)
    # Order within a batch does not matter either.
    rev = simulate_batch(cfg, [8, 7, 6, 5])
    assert rev[0].metrics == batch[3].metrics


@pytest.mark.parametrize("model", MODELS)
def test_agents_stay_in_arena_and_out_of_obstacles(model):
    cfg = make_config("targets", model=model, N=60, N_o=9, steps=1000)
    for res in simulate_batch(cfg, [1, 2]):
        assert np.isfinite(res.pos).all() and np.isfinite(res.head).all()
        r = cfg.swarm.body_radius
        assert (res.pos >= r - 1e-9).all()
        assert (res.pos[:, 0] <= cfg.arena.width - r + 1e-9).all()
        assert (res.pos[:, 1] <= cfg.arena.height - r + 1e-9).all()


def test_never_inside_an_obstacle_during_a_trial():
    cfg = make_config("disperse", model="metric", N=100, N_o=9, s=1.35, steps=300)
    res = simulate_batch(cfg, [3], record=list(range(0, 301, 10)))[0]
    for f in res.frames:
        for x, y, rad in f.occluders:
            d = np.hypot(f.pos[:, 0] - x, f.pos[:, 1] - y)
            assert (d >= rad + cfg.swarm.body_radius - 1e-6).all()


@pytest.mark.parametrize("model", MODELS + ["delaunay"])
def test_coincident_agents_no_nan(model, monkeypatch):
    from swarmcomm.tasks.flock import Flock

    real = Flock.init

    def stacked(self, cfg, gens):
        ts = real(self, cfg, gens)
        ts.pos[:] = 500.0  # every agent on the same spot
        return ts

    monkeypatch.setattr(Flock, "init", stacked)
    res = simulate("flock", model=model, seed=1, N=10, steps=20)
    assert np.isfinite(res.pos).all() and np.isfinite(res.head).all()
    assert all(np.isfinite(v) for v in res.metrics.values())


def test_series_lengths_and_stride():
    r = simulate("flock", seed=1, N=20, steps=50, metric_stride=5)
    assert all(len(v) == 10 for v in r.series.values())
    assert r.metrics["NCC"] == pytest.approx(r.series["NCC"].mean())


def test_priority_form_differs_from_additive():
    a = simulate("flock", seed=2, N=40, steps=100)
    b = simulate("flock", seed=2, N=40, steps=100, swarming="priority")
    assert not np.array_equal(a.pos, b.pos)


def test_noise_free_single_agent_goes_straight():
    r = simulate("flock", seed=1, N=1, steps=10, noise_sigma=0.0, record=[0, 10])
    start, end = r.frames[0], r.frames[1]
    step = end.pos[0] - start.pos[0]
    assert np.hypot(*step) == pytest.approx(20.0)
    assert end.head[0] == pytest.approx(start.head[0])


def test_config_is_kept_not_silently_overridden():
    import pytest as _pytest

    from swarmcomm.config import ConfigError
    from swarmcomm.configure import make_config
    from swarmcomm.simulate import simulate

    cfg = make_config("goal", model="visual", N=12, steps=5)
    r = simulate(config=cfg)
    assert (r.task, r.model, r.config.swarm.N) == ("goal", "visual", 12)
    assert simulate("goal", config=cfg, model="topological").model == "topological"
    with _pytest.raises(ConfigError, match="base configuration is for task 'goal'"):
        make_config("rally", base=cfg)


@pytest.mark.slow
def test_cold_cache_says_so_once_and_compile_time_is_not_wall_time(tmp_path):
    """A cold numba cache: one line on stderr, and the trial's wall_time leaves compiling out."""
    import json
    import os
    import subprocess
    import sys
    import time

    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    cmd = [sys.executable, "-m", "swarmcomm", "simulate", "flock", "--N", "20", "--steps", "10",
           "--json"]
    t0 = time.perf_counter()
    cold = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True)
    elapsed = time.perf_counter() - t0
    lines = [line for line in cold.stderr.splitlines() if "compiling" in line]
    assert len(lines) == 1, cold.stderr
    # Compiling takes seconds; the trial itself (20 agents, 10 iterations) a few milliseconds.
    assert json.loads(cold.stdout)["wall_time"] < elapsed / 10
    warm = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True)
    assert "compiling" not in warm.stderr


def test_json_summary_carries_the_resolved_configuration_and_versions():
    import swarmcomm
    from swarmcomm.configure import make_config

    out = swarmcomm.simulate("goal", model="visual", N=20, steps=5, seed=2).to_dict()
    assert out["config"]["N"] == 20 and out["config"]["task"] == "goal"
    assert out["config"]["d_vis"] is None or out["config"]["d_vis"] > 0
    assert {"swarmcomm", "code", "numba", "numpy", "python"} <= set(out["provenance"])
    assert make_config("goal", **{k: v for k, v in out["config"].items()
                                            if k != "task"}).flat() == out["config"]
