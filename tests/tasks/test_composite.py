"""Task combinations (docs/model.md section 5.8): one swarm, several tasks, through their hooks."""

import json
import re
from dataclasses import dataclass

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from swarmcomm.analysis import analyze
from swarmcomm.analysis.stats import default_metrics, primary_metrics
from swarmcomm.campaign.design import Campaign
from swarmcomm.campaign.runner import run_campaign
from swarmcomm.campaign.store import load_results, read_campaign
from swarmcomm.cli import main
from swarmcomm.configure import make_config
from swarmcomm.errors import ConfigError
from swarmcomm.metrics.base import COMMON, metric_plugins
from swarmcomm.simulate import simulate, simulate_batch
from swarmcomm.tasks.base import TASKS, TaskState, get_task, known_tasks, metric_catalog, register
from swarmcomm.tasks.composite import combination, own_links
from swarmcomm.tasks.flock import Flock
from swarmcomm.testing import check_task

EVERY_TRIAL = {m.name for m in COMMON} | {m.name for m in metric_plugins()}


@pytest.fixture(autouse=True)
def _forget_combinations():
    """Combinations built by a test leave the registry afterwards (they are kept per process)."""
    before = set(TASKS.combinations())
    yield
    for name in set(TASKS.combinations()) - before:
        TASKS.remove(name)


@pytest.mark.parametrize("model", ["metric", "visual", "topological"])
@pytest.mark.parametrize("alone,combined,factors", [
    # targets has no force; without obstacles it only watches (its targets are points)
    (("goal", {"N_o": 3}), "goal+targets", {"goal.N_o": 3, "targets.N_o": 0}),
    # goal at weight 0 and without obstacles: its pull is dropped, its events change nothing
    (("avoid", {}), "avoid+goal", {"N_o": 0, "goal.weight": 0}),
    (("follow", {}), "follow+goal", {"N_o": 0, "goal.weight": 0, "follow.omega": 0.5}),
    # the predator at weight 0, so far out that it never enters the arena (no body there)
    (("goal", {"N_o": 3}), "goal+avoid", {"N_o": 3, "avoid.weight": 0,
                                          "predator_start": 1e6}),
])
def test_a_combination_with_an_inert_component_is_the_task_alone(model, alone, combined,
                                                                 factors):
    first = combined.split("+")[0]
    a = simulate(alone[0], model=model, seed=5, N=24, steps=120, **alone[1])
    c = simulate(combined, model=model, seed=5, N=24, steps=120, **factors)
    for name, value in a.metrics.items():
        key = name if name in EVERY_TRIAL else f"{first}.{name}"
        assert c.metrics[key] == value or (np.isnan(value) and np.isnan(c.metrics[key])), name
    assert np.array_equal(a.pos, c.pos) and np.array_equal(a.head, c.head)
    assert {k for k in c.metrics if k not in EVERY_TRIAL} == {
        f"{t}.{m.name}" for t in combined.split("+") for m in get_task(t).metrics}


def test_weights_scale_a_components_force():
    # s = 0.45 at weight 2 is s = 0.9 exactly (doubling is exact in floating point)
    a = simulate("disperse", seed=2, N=30, steps=60, s=0.9, N_o=2)
    c = simulate("disperse+flock", seed=2, N=30, steps=60, s=0.45, N_o=2,
                 **{"disperse.weight": 2})
    assert np.array_equal(a.pos, c.pos) and a.metrics["D"] == c.metrics["D"]
    other = simulate("disperse+flock", seed=2, N=30, steps=60, s=0.9, N_o=2,
                     **{"disperse.weight": 0.5})
    assert not np.array_equal(a.pos, other.pos)


def test_metrics_are_prefixed_and_the_common_ones_recorded_once():
    r = simulate("goal+avoid", model="visual", seed=1, N=20, steps=40)
    own = {k for k in r.metrics if k not in EVERY_TRIAL}
    assert own == {f"goal.{m.name}" for m in get_task("goal").metrics} | {
        f"avoid.{m.name}" for m in get_task("avoid").metrics}
    assert EVERY_TRIAL <= set(r.metrics) and "goal.D" not in r.metrics
    spec = get_task("goal+avoid")
    assert spec.primary == "goal.PR" and get_task("avoid+goal").primary == "D"
    assert spec.default_steps == get_task("goal").default_steps
    assert "goal.PR" in metric_catalog() and metric_catalog()["goal.PR"].higher_is_better
    # a component's declaration is kept whole: its censored times stay times (docs/model.md 7.1)
    for name in ("goal.L", "avoid.TCAP"):
        assert metric_catalog()[name].censored, name
    assert not metric_catalog()["goal.PR"].censored


@dataclass(kw_only=True)
class PostState(TaskState):
    post: np.ndarray  # [B, 1, 2] px: a fixed body beside the swarm's start


class Post(Flock):
    """A perceivable body that never moves, 60 px from the arena centre (tests only)."""

    name = "posttest"
    body_name = "post"

    def init(self, cfg, gens):
        ts = super().init(cfg, gens)
        post = np.tile([cfg.arena.width / 2 + 60.0, cfg.arena.height / 2], (len(gens), 1, 1))
        return PostState(pos=ts.pos, head=ts.head, obstacles=ts.obstacles, post=post)

    def bodies(self, ts):
        return ts.post, np.zeros(ts.post.shape[:2])

    def snapshot(self, ts, b):
        return {"post": ts.post[b, 0].copy()}


@pytest.fixture
def post():
    register(Post)
    yield
    TASKS.remove("posttest")


@pytest.mark.parametrize("combined,leader", [("posttest+follow", 1), ("follow+posttest", 0)])
def test_each_component_sees_its_own_bodies(post, combined, leader):
    steps = 60
    cfg = make_config(combined, model="visual", N=20, steps=steps, wander_sigma=0.0)
    r = simulate_batch(cfg, [3], record=range(steps))[0]
    n = 20
    edges = [np.asarray(f.edges).reshape(-1, 2) for f in r.frames]
    to_leader = [e[e[:, 1] == n + leader, 0] for e in edges]
    to_post = sum(int((e[:, 1] == n + 1 - leader).sum()) for e in edges)
    assert to_post > 0  # the other body is linked, and follow must not take it for its leader
    assert r.metrics["follow.SSTK"] == sum(len(x) > 0 for x in to_leader) > 0
    astk = np.zeros(n)
    for x in to_leader:
        astk[np.unique(x)] += 1
    assert r.metrics["follow.ASTK"] == pytest.approx(astk.mean(), abs=1e-12)
    assert get_task(combined).body_name == ("post or leader" if leader else "leader or post")


@settings(max_examples=60, deadline=None)
@given(data=st.data(), n=st.integers(1, 6), extra=st.integers(0, 4), batch=st.integers(1, 3))
def test_own_links_against_brute_force(data, n, extra, batch):
    m = n + extra
    lo = data.draw(st.integers(n, m))
    hi = data.draw(st.integers(lo, m))
    rows = [[data.draw(st.lists(st.integers(0, m - 1), max_size=m, unique=True))
             for _ in range(n)] for _ in range(batch)]
    cap = max(1, max(sum(len(r) for r in b) for b in rows))
    indptr = np.zeros((batch, n + 1), np.int64)
    indices = np.full((batch, cap + 3), -7, np.int32)  # slack past nnz must be ignored
    for b, rr in enumerate(rows):
        indptr[b, 1:] = np.cumsum([len(r) for r in rr])
        flat = [j for r in rr for j in r]
        indices[b, :len(flat)] = flat
    out_ptr = np.zeros_like(indptr)
    out_idx = np.zeros_like(indices)
    own_links(indptr, indices, n, lo, hi, out_ptr, out_idx)
    for b, rr in enumerate(rows):
        for i, r in enumerate(rr):
            want = [j if j < n else n + j - lo for j in r if j < n or lo <= j < hi]
            assert out_idx[b, out_ptr[b, i]:out_ptr[b, i + 1]].tolist() == want


@pytest.mark.parametrize("task,overrides,needle", [
    ("goall+avoid", {}, "unknown task 'goall'"),
    ("goal+goal", {}, "appears twice"),
    ("goal+", {}, "unknown task ''"),
    ("goal+targets", {"N_o": 3}, "write 'goal.N_o' or 'targets.N_o'"),
    ("goal+avoid", {"goal.omega": 1}, "written 'omega'"),
    ("goal+avoid", {"avoid.weight": -1}, "avoid.weight"),
    ("goal+targets", {"targets.N_o": 500}, "component targets of goal+targets"),
])
def test_bad_combinations_raise_config_error(task, overrides, needle):
    with pytest.raises(ConfigError, match=re.escape(needle)):
        make_config(task, **overrides)


def test_a_combination_is_not_a_component():
    with pytest.raises(ConfigError, match="at least two tasks"):
        combination(["goal"])
    hunt = combination(["goal", "avoid"], name="hunttest")
    register(hunt)
    try:
        check_task(hunt)  # a registered combination passes the task contract
        with pytest.raises(ConfigError, match="is a combination itself"):
            get_task("hunttest+flock")
    finally:
        TASKS.remove("hunttest")


@pytest.mark.parametrize("name", ["goal+avoid", "follow+avoid", "targets+avoid"])
def test_combinations_conform(name):
    check_task(type(get_task(name)))


def test_cli_runs_a_combination(capsys, tmp_path):
    assert main(["simulate", "follow+avoid", "--model", "visual", "--N", "20", "--steps", "15",
                 "--json", "--render", str(tmp_path / "f.png")]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["task"] == "follow+avoid" and "follow.SSTK" in out and "avoid.CAUGHT" in out
    assert out["config"]["follow.weight"] == 1.0 and (tmp_path / "f.png").stat().st_size > 0
    assert main(["simulate", "goal+nosuch"]) == 2


def test_a_campaign_of_combinations_is_ranked_on_its_chosen_primary(tmp_path):
    c = Campaign.from_dict({
        "name": "combos", "seed": 4, "trials": 3, "common": {"fixed": {"N": 12}},
        "tasks": {"goal+avoid": {"steps": 30, "primary": "avoid.CAUGHT",
                                 "fixed": {"strategy": "pursue"}},
                  "follow+avoid": {"steps": 30}},
        "models": ["metric", "visual"]})
    assert [cell.key for cell in c.cells][:2] == ["goal+avoid/metric/-", "goal+avoid/visual/-"]
    db = tmp_path / "c.sqlite"
    rep = run_campaign(c, db, workers=0)
    assert (rep.done, rep.failed) == (12, 0)
    assert read_campaign(db).definition["tasks"]["goal+avoid"]["primary"] == "avoid.CAUGHT"
    tables = analyze(db, tmp_path / "report", metrics=["avoid.CAUGHT", "follow.SSTK"])
    rec = tables["recommendation"].set_index("task")
    assert rec.loc["goal+avoid", "metric"] == "avoid.CAUGHT"  # chosen by the campaign file
    assert rec.loc["follow+avoid", "metric"] == "follow.SSTK"  # declared: the first's primary
    frame = load_results(db)
    means = frame[frame.task == "goal+avoid"].groupby("model")["avoid.CAUGHT"].mean()
    assert rec.loc["goal+avoid", "best_mean"] == means.min()  # lower is better for CAUGHT


def test_campaign_files_name_and_check_combinations():
    c = Campaign.from_dict({"tasks": [["goal", "avoid"], "flock"], "models": ["metric"]},
                           validate=False)
    assert [d.task for d in c.tasks] == ["goal+avoid", "flock"]
    for spec, needle in [({"goal+avoid": {"primary": "PR"}}, "not a metric of task"),
                         ({"goal+avoid": {"primary": "avoid.D"}}, "write 'D'"),
                         ({"goal+avoid": {"primary": "OVL"}}, "no direction"),
                         ({"goal+avoid": {"primary": 3}}, "expected a metric name"),
                         ({"goal+targets": {"factors": {"N_o": [1, 2]}}}, "goal.N_o"),
                         ({"goal+avoidd": None}, "did you mean 'avoid'")]:
        with pytest.raises(ConfigError, match=needle):
            Campaign.from_dict({"tasks": spec, "models": ["metric"]})


def test_the_analysis_knows_a_tables_combinations():
    assert known_tasks(["targets+avoid", "flock", "nosuch+flock"]) == ["targets+avoid", "flock"]
    assert "targets.PF" in default_metrics()
    assert primary_metrics()["targets+avoid"] == "targets.PF"
    assert primary_metrics({"targets+avoid": "D"})["targets+avoid"] == "D"
