"""Running: backends and worker counts agree, failures are stored and retried, kills resume."""

from __future__ import annotations

import contextlib
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

import swarmcomm.campaign.backends as backends
import swarmcomm.campaign.progress as progress
import swarmcomm.campaign.work as work
from swarmcomm.campaign.design import load_campaign
from swarmcomm.campaign.runner import run_campaign
from swarmcomm.campaign.store import campaign_status, load_results
from swarmcomm.cli import main

from .conftest import SLOW, assert_same_db, count_rows, write_campaign


@pytest.fixture
def reference(tiny, tmp_path):
    """The TINY campaign run in process, uninterrupted."""
    db = tmp_path / "reference.sqlite"
    run_campaign(load_campaign(tiny), db, workers=0)
    return db


def test_worker_counts_give_identical_databases(tiny, tmp_path, reference):
    campaign = load_campaign(tiny)
    for workers in (1, 2):
        db = tmp_path / f"w{workers}.sqlite"
        report = run_campaign(campaign, db, workers=workers)
        assert (report.backend, report.workers, report.done, report.failed) == (
            "local", workers, 72, 0)
        assert_same_db(db, reference)


def test_batch_size_does_not_change_results(tiny, tmp_path, reference):
    db = tmp_path / "b.sqlite"
    run_campaign(load_campaign(tiny), db, workers=0, batch_size=3)
    assert_same_db(db, reference)


def _failing_simulate(bad_seed: int):
    real = work.simulate_batch

    def simulate_batch(cfg, seeds, **kw):
        if bad_seed in seeds:
            raise FloatingPointError("boom")
        return real(cfg, seeds, **kw)

    return simulate_batch


def test_failed_trial_is_stored_and_retried(tiny, tmp_path, reference, monkeypatch, capsys):
    frame = load_results(reference)
    bad = frame.iloc[4]  # in a batch of two: its neighbour must still be done
    monkeypatch.setattr(work, "simulate_batch", _failing_simulate(int(bad.seed)))
    db = tmp_path / "results.sqlite"
    assert main(["campaign", "run", str(tiny), "--db", str(db), "--workers", "0",
                 "--no-progress"]) == 1
    out = capsys.readouterr().out
    assert "1 trials failed" in out and bad.key in out
    got = load_results(db).set_index("key")
    assert len(got) == 72 and (got.status == "failed").sum() == 1
    row = got.loc[bad.key]
    assert row.status == "failed" and row.error.startswith("FloatingPointError: boom (at ")
    assert row[["NCC", "D"]].isna().all() and row.seed == bad.seed
    assert campaign_status(db).loc[bad.task, "failed"] == 1
    assert main(["campaign", "status", "--db", str(db), "--failed"]) == 0
    assert f"failed {bad.key}: FloatingPointError: boom" in capsys.readouterr().out
    # Still failing: retried, still failed, nothing else runs again.
    report = run_campaign(load_campaign(tiny), db, workers=0)
    assert (report.skipped, report.done, report.failed) == (71, 0, 1)
    monkeypatch.undo()
    report = run_campaign(load_campaign(tiny), db, workers=0)
    assert (report.skipped, report.done, report.failed, report.remaining) == (71, 1, 0, 0)
    assert_same_db(db, reference)


def test_interrupt_inline_saves_finished_batches(tiny, tmp_path, reference, monkeypatch):
    real = backends.run_batch
    calls = []

    def run_batch(job):
        calls.append(job)
        if len(calls) == 4:
            raise KeyboardInterrupt
        return real(job)

    monkeypatch.setattr(backends, "run_batch", run_batch)
    db = tmp_path / "results.sqlite"
    report = run_campaign(load_campaign(tiny), db, workers=0)
    assert report.interrupted and report.done == sum(len(j.keys) for j in calls[:3])
    assert count_rows(db) == report.done
    monkeypatch.undo()
    report = run_campaign(load_campaign(tiny), db, workers=0)
    assert not report.interrupted and report.remaining == 0
    assert_same_db(db, reference)


def test_extending_the_replicates_resumes(tiny, tmp_path, reference):
    db = tmp_path / "results.sqlite"
    first = run_campaign(load_campaign(tiny, trials=1), db, workers=0)
    assert first.done == 24
    second = run_campaign(load_campaign(tiny), db, workers=0)
    assert (second.skipped, second.done) == (24, 48)
    assert_same_db(db, reference)
    again = run_campaign(load_campaign(tiny), db, workers=2)
    assert (again.skipped, again.done, again.remaining) == (72, 0, 0)


def test_one_driver_per_database(tiny, tmp_path):
    fcntl = pytest.importorskip("fcntl")
    db = tmp_path / "results.sqlite"
    with open(tmp_path / "results.sqlite.lock", "a") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        with pytest.raises(Exception, match="another campaign driver is writing"):
            run_campaign(load_campaign(tiny), db, workers=0)
    assert not db.exists()


def _as_a_terminal_starts_it() -> None:
    """Ctrl-C as a terminal's foreground job has it: SIGINT neither ignored nor blocked
    (both are inherited, and a test process may have either from earlier tests or threads)."""
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _driver(campaign: Path, db: Path, workers: int) -> subprocess.Popen:
    """``python -m swarmcomm campaign run`` in its own process group."""
    return subprocess.Popen(
        [sys.executable, "-m", "swarmcomm", "campaign", "run", str(campaign),
         "--db", str(db), "--workers", str(workers), "--no-progress"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
        preexec_fn=_as_a_terminal_starts_it)


def _wait_rows(proc: subprocess.Popen, db: Path, at_least: int, timeout: float = 120) -> int:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        n = count_rows(db)
        if n >= at_least or proc.poll() is not None:
            return n
        time.sleep(0.02)
    raise AssertionError("the campaign did not start")


def _integrity(db: Path) -> str:
    with sqlite3.connect(f"file:{db}?mode=ro", uri=True) as conn:
        return conn.execute("PRAGMA integrity_check").fetchone()[0]


def test_sigkill_then_resume_equals_uninterrupted(slow, slow_reference, tmp_path):
    reference = slow_reference
    total = count_rows(reference)
    db = tmp_path / "killed.sqlite"
    for at_least in (1, total // 2):  # kill -9 twice, at different points
        proc = _driver(slow, db, workers=1)
        seen = _wait_rows(proc, db, at_least)
        os.killpg(proc.pid, signal.SIGKILL)  # the driver and its workers, at once
        proc.wait(30)
        proc.communicate()
        assert seen < total, "the campaign finished before it could be killed"
        assert _integrity(db) == "ok"
        assert at_least <= count_rows(db) < total
    proc = _driver(slow, db, workers=2)
    out, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    assert "0 remain" in out
    frame = load_results(db)
    assert len(frame) == total and frame.key.is_unique and (frame.status == "done").all()
    assert_same_db(db, reference)


def test_ctrl_c_stops_cleanly_and_resumes(slow, tmp_path):
    db = tmp_path / "results.sqlite"
    proc = _driver(slow, db, workers=2)
    seen = _wait_rows(proc, db, 2)
    os.killpg(proc.pid, signal.SIGINT)  # what a terminal sends the foreground group
    out, err = proc.communicate(timeout=60)
    total = load_campaign(slow).total_trials
    assert seen < total, "the campaign finished before it could be interrupted"
    assert proc.returncode == 130, (out, err)
    assert _integrity(db) == "ok"
    stopped = count_rows(db)
    assert seen <= stopped < total
    report = run_campaign(load_campaign(slow), db, workers=2)
    assert (report.skipped, report.remaining) == (stopped, 0)
    assert not Path(f"{db}.lock").exists()


@pytest.mark.slow
def test_quick_example_runs_every_task_and_model(tmp_path):
    quick = Path(__file__).resolve().parents[2] / "examples" / "campaigns" / "quick.yaml"
    db = tmp_path / "quick.sqlite"
    report = run_campaign(load_campaign(quick, trials=1), db, workers=2)
    assert (report.failed, report.remaining) == (0, 0)
    frame = load_results(db)
    assert set(frame.task) == {"targets", "goal", "rally", "disperse", "avoid", "follow"}
    assert (frame.groupby(["task", "model"]).size() >= 2).all()
    assert frame.groupby("task").PF.count()["targets"] == frame.task.eq("targets").sum()
    assert frame.loc[frame.task == "follow", "SSTK"].notna().all()


def _pool_workers() -> list[int]:
    """Pids of this process's pool workers (children of its forkserver), from /proc."""
    parent: dict[int, int] = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        parent[int(stat.parent.name)] = int(fields[1])
    servers = [p for p, pp in parent.items() if pp == os.getpid()
               and b"forkserver" in Path(f"/proc/{p}/cmdline").read_bytes()]
    return [p for p, pp in parent.items() if pp in servers]


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc")
def test_killed_pool_worker_has_its_batch_rerun(slow, slow_reference, tmp_path):
    import threading

    reference = slow_reference
    db = tmp_path / "results.sqlite"
    result = {}
    thread = threading.Thread(target=lambda: result.update(
        report=run_campaign(load_campaign(slow), db, workers=2)))
    thread.start()
    deadline = time.monotonic() + 120
    while count_rows(db) < 2 and time.monotonic() < deadline:
        time.sleep(0.02)
    workers = _pool_workers()
    assert workers and count_rows(db) < load_campaign(slow).total_trials
    os.kill(workers[0], signal.SIGKILL)
    thread.join(300)
    report = result["report"]
    assert (report.failed, report.remaining) == (0, 0)
    assert_same_db(db, reference)


@pytest.mark.slow
def test_worker_killed_before_its_first_batch_has_it_rerun(slow, slow_reference, tmp_path):
    import threading

    reference = slow_reference
    db = tmp_path / "results.sqlite"
    result = {}
    thread = threading.Thread(target=lambda: result.update(
        report=run_campaign(load_campaign(slow), db, workers=2)))
    thread.start()
    deadline = time.monotonic() + 120
    # The database appears once the workers have answered the probe, before any batch ends.
    while not (db.exists() and len(_pool_workers()) == 2) and time.monotonic() < deadline:
        time.sleep(0.005)
    assert count_rows(db) == 0  # no batch has finished yet
    os.kill(_pool_workers()[0], signal.SIGKILL)
    thread.join(300)
    report = result["report"]
    assert (report.failed, report.remaining) == (0, 0)
    assert_same_db(db, reference)


def test_plain_progress_lines_when_stderr_is_not_a_terminal(tiny, tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(progress, "PROGRESS_EVERY", 0.0)
    run_campaign(load_campaign(tiny), tmp_path / "p.sqlite", workers=0, progress=True)
    lines = capsys.readouterr().err.strip().splitlines()
    total = load_campaign(tiny).total_trials
    assert lines and lines[-1].startswith(f"tiny: {total}/{total} trials (100.0 %)")
    assert "trials/s, ETA 0:00:00, 0 failed" in lines[-1]


def test_eta_is_weighted_by_agent_steps():
    meter = progress.Meter("m", trials=4, cost=100, done=0, done_cost=0)
    meter.start -= 10.0
    meter.add(1, 0, 25)  # a quarter of the work in 10 s, though a quarter of the trials too
    assert 29.0 < meter.eta() < 31.5
    meter.add(1, 0, 70)  # a heavy trial: most of the work is now done
    assert meter.eta() < 1.0 and meter.done == 2


def _process_group(pgid: int) -> list[int]:
    """Live (not zombie) processes of a process group, from /proc."""
    alive = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            fields = open(f"/proc/{entry}/stat").read().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[2]) == pgid and fields[0] not in ("Z", "X"):
            alive.append(int(entry))
    return alive


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc")
def test_killing_only_the_driver_leaves_no_worker_behind(tmp_path):
    long = SLOW.replace("trials: 4", "trials: 2000")
    path = write_campaign(tmp_path, long, "long.yaml")
    proc = subprocess.Popen([sys.executable, "-m", "swarmcomm", "campaign", "run", str(path),
                             "--db", str(tmp_path / "r.sqlite"), "--workers", "2",
                             "--no-progress"], start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 60
        while len(_process_group(proc.pid)) < 3 and time.monotonic() < deadline:
            time.sleep(0.2)  # the driver, the forkserver and its workers
        assert len(_process_group(proc.pid)) >= 3, "the workers never started"
        time.sleep(1.0)
        os.kill(proc.pid, signal.SIGKILL)  # the driver alone, as the OOM killer does
        proc.wait()
        deadline = time.monotonic() + 10
        while _process_group(proc.pid) and time.monotonic() < deadline:
            time.sleep(0.2)
        assert _process_group(proc.pid) == []
    finally:
        for pid in _process_group(proc.pid):
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)
