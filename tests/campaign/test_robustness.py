"""The robustness study: readings as overrides, applicability, paired seeds, kill -9 and resume."""

from __future__ import annotations

import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

from swarmcomm.campaign.design import load_campaign
from swarmcomm.campaign.identity import seed_key, trial_seed
from swarmcomm.campaign.robustness import (
    READINGS,
    RobustnessCampaign,
    parse_reading,
    parse_readings,
    robustness_campaign,
)
from swarmcomm.campaign.runner import run_campaign
from swarmcomm.campaign.store import load_results
from swarmcomm.config import ConfigError

from .conftest import count_rows, db_rows, write_campaign

#: Two tasks (goal: every reading applies; avoid: not omega), three model levels, one cell
#: per task and model, batches of one trial: many small commits to kill the driver between.
SMALL = """
name: small
seed: 3
trials: 3
batch_size: 1
common:
  fixed: {N: 14, r_r: 10, r_o: 15, r_a: 22.5}
tasks:
  goal: {steps: 250, fixed: {N_o: 1}}
  avoid: {steps: 250}
models: [metric, visual, {topological: {n_top: [7]}}]
"""
READ = "swarming=priority,omega=1"


@pytest.fixture
def small(tmp_path: Path) -> Path:
    return write_campaign(tmp_path, SMALL, "small.yaml")


def _study(small: Path) -> RobustnessCampaign:
    return robustness_campaign(small, readings=READ.split(","))


def test_readings_are_overrides_and_apply_by_field():
    assert READINGS["default"] == {}
    assert parse_reading("zone_sums=plain") == {"zone_sums": "plain"}
    assert parse_reading("rigid_bodies=false") == {"rigid_bodies": False}
    assert parse_reading("omega=0.75+swarming=priority") == {"omega": 0.75,
                                                             "swarming": "priority"}
    assert list(parse_readings(["omega=1"])) == ["default", "omega=1"]
    for bad in ("omega", "omega=", "a/b=1", "x@y=1", "omega=1+omega=2"):
        with pytest.raises(ConfigError):
            parse_reading(bad)
    with pytest.raises(ConfigError, match="no task has an option 'omgea'"):
        parse_readings(["omgea=1"])
    with pytest.raises(ConfigError, match="same overrides"):
        parse_readings({"a=1": {"omega": 1.0}, "omega=1": {"omega": 1}})
    # The design `swarmcomm reproduce` runs, under the 8 readings (structure only: fast).
    paper = RobustnessCampaign(load_campaign("paper", trials=1, validate=False),
                               parse_readings(None), validate=False)
    assert list(paper.readings) == list(READINGS)
    assert paper.applicable["goal"] == list(READINGS)
    assert "spread=push" not in paper.applicable["rally"]
    assert "omega=1" in paper.applicable["follow"] and "omega=1" not in paper.applicable["avoid"]
    base = load_campaign("paper", trials=1).counts()
    for task, (cells, trials) in paper.counts().items():
        assert cells == base[task][0] * len(paper.applicable[task]) and trials == cells


def test_cells_keys_and_paired_seeds(small):
    study = _study(small)
    base = load_campaign(small)
    assert study.applicable == {"goal": ["default", "swarming=priority", "omega=1"],
                                "avoid": ["default", "swarming=priority"]}
    assert study.total_trials == (3 * 3 + 3 * 2) * 3
    assert study.factor_columns[-1] == "reading"
    by_key = {c.key: c for c in base.cells}
    seeds = {t.key: t.seed for t in base.iter_trials()}
    groups: dict[str, set[int]] = {}
    for trial in study.iter_trials():
        cell, _, reading = trial.cell.key.partition("@reading=")
        assert trial.cell.columns["reading"] == reading
        # The key holds the reading, the seed does not: the base trial's seed, every reading.
        assert trial.key == f"{cell}@reading={reading}/{trial.replicate}"
        assert trial.seed == seeds[f"{cell}/{trial.replicate}"]
        assert trial.seed == trial_seed(study.seed, seed_key(trial.key))
        groups.setdefault(f"{cell}/{trial.replicate}", set()).add(trial.seed)
        cfg, ref = trial.cell.config, by_key[cell].config
        if reading == "default":
            assert cfg == ref
        elif reading == "omega=1":
            assert cfg.params.omega == 1.0 and cfg.zones == ref.zones
        else:
            assert cfg.zones.swarming == "priority" and cfg.params == ref.params
    assert all(len(s) == 1 for s in groups.values()) and len(groups) == 6 * 3
    # Keys without a paired part keep their seeds (every existing campaign's).
    assert seed_key("goal/metric/N_o=3/0") == "goal/metric/N_o=3/0"
    assert study.with_trials(1).total_trials == study.total_trials // 3
    assert study.fingerprint != base.fingerprint


def test_design_options_and_refusals(small):
    study = robustness_campaign(small, readings=["rigid_bodies=false"], tasks=["avoid"],
                                fix={"N": 10, "steps": 30})
    assert [d.task for d in study.tasks] == ["avoid"]
    assert all(c.config.swarm.N == 10 and c.config.steps == 30 for c in study.cells)
    assert {c.columns["reading"] for c in study.cells} == {"default", "rigid_bodies=false"}
    with pytest.raises(ConfigError, match="--tasks"):
        robustness_campaign(small, tasks=["rally"])
    with pytest.raises(ConfigError, match="swarming=sideways"):
        robustness_campaign(small, readings=["swarming=sideways"])  # not a value of the field
    sweep = write_campaign(small.parent, SMALL.replace("fixed: {N_o: 1}",
                                                       "fixed: {N_o: 1, omega: 0.3}"), "o.yaml")
    with pytest.raises(ConfigError, match="sets or sweeps itself"):
        robustness_campaign(sweep, readings=["omega=1"])


def _driver(small: Path, out: Path, workers: int) -> subprocess.Popen:
    """``python -m swarmcomm robustness`` in its own process group."""
    return subprocess.Popen(
        [sys.executable, "-m", "swarmcomm", "robustness", "--design", str(small),
         "--readings", READ, "--trials", "3", "--out", str(out), "--workers", str(workers),
         "--no-progress", "--no-figures"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)


def test_kill_9_then_rerun_resumes_and_reports(small, tmp_path):
    out = tmp_path / "study"
    db = out / "results.sqlite"
    total = _study(small).total_trials
    # The uninterrupted run first, in this process: it also compiles the kernels (a cold cache)
    # for the driver below, which is then killed while it runs trials, not while it compiles.
    reference = tmp_path / "reference.sqlite"
    run_campaign(_study(small), reference, workers=0)
    proc = _driver(small, out, workers=1)
    deadline = time.monotonic() + 300
    while count_rows(db) < 3 and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    os.killpg(proc.pid, signal.SIGKILL)  # the driver and its worker, at once
    proc.communicate(timeout=30)
    stored = count_rows(db)
    assert 3 <= stored < total, "the study finished before it could be killed"
    with sqlite3.connect(f"file:{db}?mode=ro", uri=True) as conn:
        assert conn.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    proc = _driver(small, out, workers=1)  # the same command
    stdout, stderr = proc.communicate(timeout=300)
    assert proc.returncode == 0, stderr
    assert f"{total - stored} trials run, 0 failed" in stdout
    frame = load_results(db)
    assert len(frame) == total and frame.key.is_unique and (frame.status == "done").all()
    assert sorted(frame.groupby("reading").size().items()) == [
        ("default", 18), ("omega=1", 9), ("swarming=priority", 18)]
    # Every reading of a cell and replicate has the default's seed.
    frame["base"] = [seed_key(k) for k in frame.key]
    assert (frame.groupby("base")["seed"].nunique() == 1).all()
    _assert_same_trials(db, reference)  # equal to the uninterrupted run, row for row
    report = (out / "report.md").read_text()
    assert "## Robustness of the recommendations" in report
    assert "comparisons use the default reading; the other readings appear in section " \
        "Robustness of the recommendations" in report
    assert (out / "tables" / "robustness.csv").is_file()
    # `swarmcomm analyze` on the database gives the same section.
    from swarmcomm.analysis import analyze

    analyze(db, tmp_path / "again", figures=False)
    again = (tmp_path / "again" / "report.md").read_text()
    section = _section(report)
    assert _section(again) == section
    assert "holds under every reading" in section or "changes under:" in section


def _assert_same_trials(a: Path, b: Path) -> None:
    """Two databases hold the same campaign, cells and trials (except wall_time), row for row;
    a metric column one has and the other lacks (a combination's, registered in this test
    process only) holds no value."""
    ra, rb = db_rows(a), db_rows(b)
    for table in ra:
        assert len(ra[table]) == len(rb[table]), table
        for x, y in zip(ra[table], rb[table], strict=True):
            dx, dy = dict(x), dict(y)
            common = dx.keys() & dy.keys()
            assert {k: dx[k] for k in common} == {k: dy[k] for k in common}, (table, x, y)
            assert all(v is None for k, v in (dx | dy).items() if k not in common), table


def _section(report: str) -> str:
    return report.split("## Robustness of the recommendations", 1)[1].split("\n## ", 1)[0]
