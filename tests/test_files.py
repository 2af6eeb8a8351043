"""Atomic outputs: killed at any moment, a command leaves the old output or none, never a
fragment; an overwrite keeps the old file until the new one is whole."""

from __future__ import annotations

import contextlib
import os
import random
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from swarmcomm.errors import ConfigError
from swarmcomm.files import atomic_file, is_temporary, staged_folder

CAMPAIGN = """
name: atomic
seed: 3
trials: 2
common: {fixed: {N: 12}}
tasks: {flock: {steps: 15}, disperse: {steps: 10, fixed: {N_o: 1}}}
models: [metric, visual, {topological: {n_top: [3]}}]
"""


def _cli(*args: str, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "swarmcomm", *args], capture_output=True,
                          text=True, timeout=300, **kw)


@pytest.fixture(scope="module")
def db(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("atomic")
    (d / "c.yaml").write_text(textwrap.dedent(CAMPAIGN))
    r = _cli("campaign", "run", str(d / "c.yaml"), "--db", str(d / "r.sqlite"), "--workers",
             "0", "--no-progress")
    assert r.returncode == 0, r.stderr
    return d / "r.sqlite"


def test_atomic_file_keeps_the_old_file_when_writing_fails(tmp_path):
    out = tmp_path / "table.csv"
    out.write_text("old, good\n")
    with pytest.raises(RuntimeError), atomic_file(out) as tmp:
        tmp.write_text("half a ta")
        raise RuntimeError("killed")
    assert out.read_text() == "old, good\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["table.csv"]  # no temporary left
    with atomic_file(out) as tmp:
        assert tmp.suffix == ".csv" and tmp.parent == tmp_path
        tmp.write_text("new\n")
    assert out.read_text() == "new\n"
    mask = os.umask(0)
    os.umask(mask)
    assert out.stat().st_mode & 0o777 == 0o666 & ~mask  # not mkstemp's private 0600


def test_output_paths_that_cannot_be_files_are_refused(tmp_path):
    with pytest.raises(ConfigError, match="it is a folder"), atomic_file(tmp_path):
        pass
    with pytest.raises(ConfigError, match="does not exist"), atomic_file(tmp_path / "no" / "x"):
        pass


def test_staged_folder_replaces_the_report_and_keeps_other_files(tmp_path):
    (tmp_path / "results.sqlite").write_text("db")
    (tmp_path / "report.md").write_text("old")
    (tmp_path / "figures").mkdir()
    (tmp_path / "figures" / "stale.png").write_text("old")
    with pytest.raises(RuntimeError), staged_folder(tmp_path, last=("report.md",)) as stage:
        (stage / "report.md").write_text("new")
        raise RuntimeError("killed")
    assert (tmp_path / "report.md").read_text() == "old"
    with staged_folder(tmp_path, last=("report.md",)) as stage:
        (stage / "figures").mkdir()
        (stage / "figures" / "a.png").write_text("new")
        (stage / "report.md").write_text("new")
    assert (tmp_path / "results.sqlite").read_text() == "db"
    assert sorted(p.name for p in (tmp_path / "figures").iterdir()) == ["a.png"]
    assert (tmp_path / "report.md").read_text() == "new"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["figures", "report.md",
                                                          "results.sqlite"]


def _kill_at_random(cmd: list[str], seconds: float, rng: random.Random) -> None:
    proc = subprocess.Popen([sys.executable, "-m", "swarmcomm", *cmd],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    time.sleep(rng.uniform(0.0, seconds))
    with contextlib.suppress(ProcessLookupError):
        os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()


@pytest.mark.slow
@pytest.mark.parametrize("fmt", ["csv", "parquet"])
def test_kill_during_export_leaves_the_old_file_or_the_whole_new_one(db, tmp_path, fmt):
    ref = tmp_path / f"ref.{fmt}"
    t0 = time.perf_counter()  # the whole export's time: the kills fall within it
    assert _cli("export", str(db), "--out", str(ref)).returncode == 0
    took = time.perf_counter() - t0
    rng = random.Random(fmt)
    out = tmp_path / f"out.{fmt}"
    for k in range(6):
        old = None if k < 3 else b"an older export, complete\n"
        if old is not None:
            out.write_bytes(old)
        _kill_at_random(["export", str(db), "--out", str(out)], took, rng)
        if out.exists():
            assert out.read_bytes() in (ref.read_bytes(), old)  # never a fragment
        else:
            assert old is None
        out.unlink(missing_ok=True)
    # A kill leaves at most its own hidden temporary; the next export of the same file removes
    # it (its process is gone) and leaves none of its own.
    assert _cli("export", str(db), "--out", str(out)).returncode == 0
    assert not [p.name for p in tmp_path.iterdir() if is_temporary(p.name)]


@pytest.mark.slow
def test_kill_during_analyze_leaves_the_old_report_or_none(db, tmp_path):
    ref = tmp_path / "ref"
    t0 = time.perf_counter()  # the whole analysis's time: the kills fall within it
    assert _cli("analyze", str(db), "--out", str(ref)).returncode == 0
    took = time.perf_counter() - t0
    want = (ref / "report.md").read_text()
    figures = sorted(p.name for p in (ref / "figures").iterdir())
    out = tmp_path / "report"
    rng = random.Random(7)
    for _ in range(4):
        (out / "figures").mkdir(parents=True, exist_ok=True)
        (out / "report.md").write_text("the report of another database\n")
        (out / "figures" / "other.png").write_text("not ours")
        _kill_at_random(["analyze", str(db), "--out", str(out)], took, rng)
        report = out / "report.md"
        if report.exists() and report.read_text() == want:
            assert sorted(p.name for p in (out / "figures").iterdir()) == figures
        else:  # the old report whole, or none
            assert not report.exists() or report.read_text().startswith("the report of another")
            if report.exists():
                assert (out / "figures" / "other.png").exists()
    # The staging folders and swapped entries of the killed runs go with the next report.
    assert _cli("analyze", str(db), "--out", str(out)).returncode == 0
    assert not [p.name for p in out.iterdir() if is_temporary(p.name)]
    assert (out / "report.md").read_text() == want


def test_out_naming_a_directory_is_one_line_and_exit_2(db, tmp_path):
    for cmd in (["export", str(db), "--out", str(tmp_path)],
                ["simulate", "--steps", "3", "--render", str(tmp_path)]):
        r = _cli(*cmd)
        assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
        assert len(r.stderr.strip().splitlines()) == 1
