"""PR, the study's percent reached ("the fraction of the swarm that reached the goal (50 pixels
around goal's center)"): every agent that was within the reach radius at least once during the
trial; PR_end, the agents within it at the end (docs/model.md section 6)."""

from __future__ import annotations

import contextlib
import sqlite3
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from swarmcomm.campaign.store import load_results, rerun
from swarmcomm.configure import make_config
from swarmcomm.metrics.task import within
from swarmcomm.simulate import simulate_batch
from swarmcomm.stepper import Stepper
from swarmcomm.tasks import get_task

GOLDEN = Path(__file__).resolve().parents[1] / "data" / "golden.sqlite"

#: Small arenas and a wide area, so that agents reach it (and some leave it) in a short trial.
REACHING = {
    "goal": dict(N=20, steps=150, N_o=0, goal_radius=60.0, goal_distance=0.3, width=400.0,
                 height=400.0),
    "rally": dict(N=20, steps=150, reach_radius=40.0, width=400.0, height=400.0, p_i=0.3),
}


def test_pr_is_the_primary_metric_and_counts_the_agents_that_reached_the_area():
    for task in ("goal", "rally"):
        spec = get_task(task)
        names = [m.name for m in spec.metrics]
        assert names[:2] == ["PR", "PR_end"] and "PR_ever" not in names
        assert spec.primary == "PR"
        pr, end = spec.metrics[:2]
        assert "at least once" in pr.definition and pr.higher_is_better
        assert "final state" in end.definition and end.higher_is_better and not end.diagnostic
    combo = get_task("goal+avoid")
    assert combo.primary == "goal.PR"
    assert {"goal.PR", "goal.PR_end"} <= {m.name for m in combo.metrics}
    assert not any(m.name.endswith("PR_ever") for m in combo.metrics)


@pytest.mark.parametrize("task,model", [("goal", "visual"), ("rally", "metric"),
                                        ("rally", "topological")])
def test_pr_equals_the_agents_ever_within_reach_iteration_by_iteration(task, model):
    """PR against an independent count: the agents within the reach radius at any of the
    iterations t = 0 .. steps (final state included); PR_end at the final state alone."""
    cfg = make_config(task, model=model, **REACHING[task])
    run = Stepper(cfg, list(range(6)))
    point = run.ts.goal if task == "goal" else run.ts.point
    ever = np.zeros((run.n_b, cfg.swarm.N), bool)
    seen: list[int] = []

    def hook(s: Stepper) -> None:
        seen.append(s.t)
        ever[:] |= within(s.pos, point, s.ts.radius)

    run.run(hook)
    assert seen == list(range(cfg.steps + 1))
    metrics = run.finish()
    assert np.array_equal(metrics["PR"], 100.0 * ever.mean(axis=1))
    assert np.array_equal(metrics["PR_end"], 100.0 * within(run.pos, point, run.ts.radius)
                          .mean(axis=1))
    assert (metrics["PR"] >= metrics["PR_end"]).all()


def test_agents_that_reached_the_rally_area_and_left_count_in_pr_alone():
    cfg = make_config("rally", model="metric", **REACHING["rally"])
    got = [r.metrics for r in simulate_batch(cfg, list(range(6)))]
    assert any(m["PR"] > m["PR_end"] for m in got)  # some left (or passed through) the area
    assert any(m["PR"] == 100.0 and m["PR_end"] == 0.0 for m in got)


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(task=st.sampled_from(["goal", "rally", "goal+avoid"]),
       model=st.sampled_from(["metric", "visual", "topological"]),
       seed=st.integers(0, 2**31 - 1), n=st.integers(8, 30), steps=st.integers(1, 120))
def test_pr_is_never_below_pr_end(task, model, seed, n, steps):
    kw = {"N": n, "steps": steps, "width": 400.0, "height": 400.0}
    if task == "rally":
        kw["reach_radius"] = 40.0
    else:
        kw.update(N_o=0, goal_radius=60.0, goal_distance=0.3)
    cfg = make_config(task, model=model, **kw)
    prefix = "goal." if task == "goal+avoid" else ""
    for r in simulate_batch(cfg, [seed, seed + 1]):
        pr, end = r.metrics[f"{prefix}PR"], r.metrics[f"{prefix}PR_end"]
        assert 0.0 <= end <= pr <= 100.0


def _stored_columns() -> dict[str, tuple[float | None, float | None]]:
    """key -> (PR, PR_ever) as the golden database (schema 1, before PR was redefined) stores
    them, read without the store's renaming."""
    uri = f"{GOLDEN.as_uri()}?immutable=1"
    with contextlib.closing(sqlite3.connect(uri, uri=True)) as conn:
        rows = conn.execute("SELECT key, PR, PR_ever FROM trials WHERE task IN ('goal', 'rally')"
                            " AND status = 'done'").fetchall()
    return {k: (pr, ever) for k, pr, ever in rows}


def test_the_golden_campaign_reads_its_pr_ever_as_pr_and_its_pr_as_pr_end():
    stored = _stored_columns()
    assert len(stored) == 2 * 3 * 8
    frame = load_results(GOLDEN).set_index("key")
    assert "PR_ever" not in frame.columns
    for key, (end, ever) in stored.items():
        assert frame.at[key, "PR"] == ever and frame.at[key, "PR_end"] == end
        assert frame.at[key, "PR"] >= frame.at[key, "PR_end"]


@pytest.mark.parametrize("task", ["goal", "rally"])
def test_a_rerun_of_a_golden_trial_gives_its_pr_ever_as_pr(task):
    stored = _stored_columns()
    key = next(k for k in sorted(stored) if k.startswith(f"{task}/visual/N=130"))
    got = rerun(GOLDEN, key).metrics
    assert (got["PR_end"], got["PR"]) == stored[key]
    assert "PR_ever" not in got
