"""Store: the results database, load_results, status, export and re-running a stored trial."""

from __future__ import annotations

import json
import math
import sqlite3
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from swarmcomm.campaign.design import config_from_json, load_campaign, trial_seed
from swarmcomm.campaign.runner import run_campaign
from swarmcomm.campaign.store import (
    campaign_status,
    load_results,
    read_campaign,
    rerun,
)
from swarmcomm.cli import main
from swarmcomm.config import ConfigError
from swarmcomm.simulate import simulate

from .conftest import file_digest, write_campaign


@pytest.fixture
def done_db(tiny, tmp_path):
    """The TINY campaign, run in process."""
    db = tmp_path / "results.sqlite"
    report = run_campaign(load_campaign(tiny), db, workers=0)
    assert (report.done, report.failed, report.remaining) == (72, 0, 0)
    return db


def test_load_results_columns(done_db):
    frame = load_results(done_db)
    assert list(frame.columns[:9]) == ["key", "task", "model", "n_top", "r_r", "r_o",
                                       "r_o_ratio", "s", "replicate"]
    assert list(frame.columns[9:13]) == ["seed", "status", "wall_time", "error"]
    for metric in ("PF", "NCC", "L", "SCC", "PR", "DINF", "D", "I", "ASTK", "SSTK", "INF",
                   "POL", "DEG"):
        assert metric in frame.columns and frame[metric].dtype == float
    assert len(frame) == 72 and frame["key"].is_unique
    assert (frame["status"] == "done").all() and frame["error"].isna().all()
    assert frame.loc[frame.model == "metric", "n_top"].isna().all()
    assert set(frame.loc[frame.model == "topological", "n_top"]) == {3.0, 5.0}
    assert set(frame["r_o"]) == {15.0, 20.0, 18.0, 24.0}
    assert frame.loc[frame.task == "flock", "s"].isna().all()
    assert frame.loc[frame.task == "flock", "NCC"].notna().all()
    assert frame["seed"].dtype == np.int64
    assert all(trial_seed(11, k) == s for k, s in zip(frame.key, frame.seed, strict=True))


def test_stored_configuration(done_db):
    stored = read_campaign(done_db)
    assert (stored.name, stored.seed, stored.trials) == ("tiny", 11, 3)
    assert stored.definition["tasks"]["flock"]["fixed"] == {"N": 16, "steps": 25}
    with sqlite3.connect(done_db) as conn:
        assert conn.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
        config = conn.execute("SELECT config FROM cells WHERE cell = ?",
                              ("disperse/topological,n_top=5/r_o_ratio=2,r_r=12,s=0.5",)
                              ).fetchone()[0]
    cfg = config_from_json(config)
    assert (cfg.task, cfg.comm.n_top, cfg.zones.r_o, cfg.params.s, cfg.steps) == (
        "disperse", 5, 24.0, 0.5, 20)


def test_rerun_reproduces_stored_metrics(done_db):
    frame = load_results(done_db).set_index("key")
    for key in (frame.index[0], frame.index[-1], frame.index[17]):
        result = rerun(done_db, key)
        assert result.metrics  # every metric equal, exactly
        for name, value in result.metrics.items():
            stored = frame.loc[key, name]
            assert value == stored or (math.isnan(value) and math.isnan(stored)), name
    # The stored seed with the cell's configuration, through the public simulate().
    key = frame.index[5]
    row = frame.loc[key]
    again = simulate("flock", model="topological", seed=int(row.seed), N=16, steps=25,
                     r_r=row.r_r, r_o=row.r_o, n_top=int(row.n_top))
    assert again.metrics["D"] == row.D
    with pytest.raises(ConfigError, match="no trial with key 'flock/metric/nope/0'"):
        rerun(done_db, "flock/metric/nope/0")
    with pytest.raises(ConfigError, match="did you mean"):
        rerun(done_db, frame.index[0][:-1] + "9")


def test_status_and_export(done_db, tmp_path, capsys):
    status = campaign_status(done_db)
    assert status.loc["flock"].tolist() == [12, 36, 36, 0, 0]
    assert status.loc["disperse"].tolist() == [12, 36, 36, 0, 0]
    assert main(["campaign", "status", "--db", str(done_db)]) == 0
    out = capsys.readouterr().out
    assert "flock" in out and "disperse" in out and "72" in out
    frame = load_results(done_db)
    for fmt in ("csv", "parquet"):
        out_file = tmp_path / f"results.{fmt}"
        assert main(["export", "--db", str(done_db), "--format", fmt, "--out",
                     str(out_file)]) == 0
        back = pd.read_csv(out_file) if fmt == "csv" else pd.read_parquet(out_file)
        # every column of load_results, then each trial's full configuration
        assert list(back.columns) == [*frame.columns, "config"] and len(back) == len(frame)
        assert np.allclose(back["D"], frame["D"]) and (back["key"] == frame["key"]).all()
        cells = {c.key: c for c in load_campaign(done_db.parent / "tiny.yaml").cells}
        for key, text in zip(back["key"], back["config"], strict=True):
            cfg = config_from_json(text)  # the export rebuilds each trial's configuration
            assert cfg.flat() == json.loads(text) | {"task": cfg.task}
            assert cfg == cells[key.rpartition("/")[0]].config
    assert main(["export", "--db", str(done_db), "--out", str(tmp_path / "x.txt")]) == 2
    assert "give --format csv or parquet" in capsys.readouterr().err


def test_not_a_campaign_database(tmp_path, tiny, capsys):
    missing = tmp_path / "missing.sqlite"
    with pytest.raises(ConfigError, match="results database not found"):
        load_results(missing)
    other = tmp_path / "other.sqlite"
    with sqlite3.connect(other) as conn:
        conn.execute("CREATE TABLE t (x)")
    with pytest.raises(ConfigError, match="not a swarmcomm campaign database"):
        load_results(other)
    junk = tmp_path / "junk.sqlite"
    junk.write_bytes(b"not a database at all, not at all" * 100)
    with pytest.raises(ConfigError, match="not a swarmcomm campaign database"):
        load_results(junk)
    before = file_digest(other), file_digest(junk)
    for db in (other, junk):
        assert main(["campaign", "run", str(tiny), "--db", str(db), "--workers", "0"]) == 2
        assert "not a swarmcomm campaign database" in capsys.readouterr().err
        assert main(["campaign", "status", "--db", str(db)]) == 2
        assert "not a swarmcomm campaign database" in capsys.readouterr().err
    assert (file_digest(other), file_digest(junk)) == before
    assert main(["campaign", "status", "--db", str(missing)]) == 2
    assert main(["export", "--db", str(missing), "--out", str(tmp_path / "a.csv")]) == 2
    assert not missing.exists() and not (tmp_path / "a.csv").exists()


def test_different_campaign_is_refused(done_db, tmp_path, capsys):
    from .conftest import TINY

    before = file_digest(done_db)
    changed = write_campaign(tmp_path, TINY.replace("steps: 25", "steps: 26"), "changed.yaml")
    assert main(["campaign", "run", str(changed), "--db", str(done_db), "--workers", "0"]) == 2
    err = capsys.readouterr().err
    assert "holds a different campaign ('tiny', seed 11)" in err
    assert "steps=25 there and steps=26 here" in err
    reseeded = write_campaign(tmp_path, TINY.replace("seed: 11", "seed: 12"), "seed.yaml")
    assert main(["campaign", "run", str(reseeded), "--db", str(done_db), "--workers", "0"]) == 2
    assert "holds a different campaign" in capsys.readouterr().err
    more = write_campaign(tmp_path, TINY.replace("[10, 12]", "[10, 12, 14]"), "more.yaml")
    assert main(["campaign", "run", str(more), "--db", str(done_db), "--workers", "0"]) == 2
    assert "is not in the database" in capsys.readouterr().err
    assert file_digest(done_db) == before


@pytest.mark.parametrize("argv,needle", [
    (["--trials", "0"], "--trials: must be at least 1"),
    (["--workers", "-1"], "--workers must be at least 0"),
    (["--batch-size", "0"], "--batch-size must be at least 1"),
])
def test_invalid_run_arguments(tiny, tmp_path, capsys, argv, needle):
    db = tmp_path / "results.sqlite"
    assert main(["campaign", "run", str(tiny), "--db", str(db), *argv]) == 2
    assert needle in capsys.readouterr().err
    assert not db.exists()


def test_invalid_arguments_exit_2(tiny, tmp_path, capsys):
    db = tmp_path / "results.sqlite"
    for argv in (["campaign", "run", str(tiny)],  # --db missing: argparse
                 ["campaign", "run", str(tiny), "--db", str(db), "--workers", "two"],
                 ["campaign", "frobnicate"]):
        with pytest.raises(SystemExit) as exc:
            main(argv)
        assert exc.value.code == 2
    capsys.readouterr()
    assert main(["campaign", "run", str(tmp_path / "nope.yaml"), "--db", str(db)]) == 2
    assert "campaign file not found" in capsys.readouterr().err
    assert main(["campaign", "run", "papr", "--db", str(db)]) == 2
    assert "no campaign file or preset named 'papr'" in capsys.readouterr().err
    assert main(["campaign", "run", str(tiny), "--db", str(tmp_path / "no" / "r.sqlite")]) == 2
    assert "does not exist (create it first)" in capsys.readouterr().err
    assert not db.exists()


GOLDEN = Path(__file__).resolve().parents[1] / "data" / "golden.sqlite"


def test_a_database_path_with_uri_characters_reads_and_resumes(tmp_path):
    import shutil

    folder = tmp_path / "exp#2?x%1"
    folder.mkdir()
    db = folder / "r.sqlite"
    shutil.copy(GOLDEN, db)
    assert len(load_results(db)) == 168
    assert read_campaign(db).name == "golden"
    assert len(campaign_status(db)) == 7
    report = run_campaign(load_campaign(GOLDEN.with_suffix(".yaml")), db, workers=0)
    assert (report.done, report.skipped, report.remaining) == (0, 168, 0)  # resumed: all done


def test_a_damaged_database_is_refused_by_every_command(tmp_path):
    import shutil
    import subprocess
    import sys

    db = tmp_path / "r.sqlite"
    shutil.copy(GOLDEN, db)
    data = bytearray(db.read_bytes())
    for offset in range(8192, len(data) - 4096, 4096):  # damage a byte of every other page
        data[offset + 100] ^= 0xFF
    db.write_bytes(bytes(data))
    golden_yaml = GOLDEN.with_suffix(".yaml")
    for args in (["campaign", "status", str(db)], ["export", str(db), "--out",
                                                   str(tmp_path / "x.csv")],
                 ["analyze", str(db), "--out", str(tmp_path / "rep")],
                 ["campaign", "run", str(golden_yaml), "--db", str(db), "--workers", "0"]):
        r = subprocess.run([sys.executable, "-m", "swarmcomm", *args], capture_output=True,
                           text=True, timeout=120)
        assert r.returncode == 2, (args, r.stdout, r.stderr)
        assert "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1
        assert "damaged" in r.stderr or "not a swarmcomm campaign database" in r.stderr
    assert not (tmp_path / "x.csv").exists() and not (tmp_path / "rep").exists()


@pytest.mark.parametrize("where", ["schema", "value"])
def test_bytes_that_are_not_utf8_are_damage_not_a_crash(tmp_path, where):
    """A byte that breaks UTF-8 in the schema (SQLite's message quotes it) or in a stored text
    value passes SQLite's structural check; it is still reported as damage, exit code 2."""
    from swarmcomm.cli import main

    data = bytearray(GOLDEN.read_bytes())
    mark = b"CREATE TABLE" if where == "schema" else b"targets"
    at = data.index(mark) + (3 if where == "schema" else 2)
    data[at] = 0x80
    db = tmp_path / "r.sqlite"
    db.write_bytes(bytes(data))
    for argv in (["campaign", "status", str(db)], ["export", str(db), "--out",
                                                   str(tmp_path / "x.csv")]):
        assert main(argv) == 2
    assert not (tmp_path / "x.csv").exists()


def test_a_second_driver_through_a_symlink_or_hard_link_is_refused(tmp_path):
    import os

    from swarmcomm.campaign.runner import _Lock

    db = tmp_path / "r.sqlite"
    (tmp_path / "via_symlink.sqlite").symlink_to(db)
    with _Lock(db):
        os.link(db, tmp_path / "via_hardlink.sqlite")
        for other in ("via_symlink.sqlite", "via_hardlink.sqlite"):
            with pytest.raises(ConfigError, match="another campaign driver"):
                with _Lock(tmp_path / other):
                    pass
    with _Lock(tmp_path / "via_hardlink.sqlite"):  # free again once the first has finished
        pass


@pytest.fixture
def read_only_copy(tmp_path):
    """golden.sqlite on a read-only filesystem (a tmpfs remounted read-only; needs root)."""
    import shutil
    import subprocess

    mnt = tmp_path / "ro"
    mnt.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "tmpfs", str(mnt)],
                      capture_output=True).returncode != 0:
        pytest.skip("cannot mount a filesystem here (needs root)")
    try:
        shutil.copy(GOLDEN, mnt / "r.sqlite")
        assert subprocess.run(["mount", "-o", "remount,ro", str(mnt)]).returncode == 0
        yield mnt / "r.sqlite"
    finally:
        subprocess.run(["umount", str(mnt)])


def test_a_database_on_a_read_only_filesystem_is_read_and_not_written(read_only_copy, tmp_path,
                                                                      capsys):
    assert len(load_results(read_only_copy)) == 168
    assert main(["campaign", "status", str(read_only_copy)]) == 0
    assert main(["export", str(read_only_copy), "--out", str(tmp_path / "x.csv")]) == 0
    capsys.readouterr()
    golden_yaml = GOLDEN.with_suffix(".yaml")
    assert main(["campaign", "run", str(golden_yaml), "--db", str(read_only_copy),
                 "--workers", "0"]) == 2
    assert "Read-only file system" in capsys.readouterr().err


def test_parquet_export_carries_the_definition_runs_and_versions(tmp_path):
    import pyarrow.parquet as pq

    out = tmp_path / "g.parquet"
    assert main(["export", str(GOLDEN), "--out", str(out)]) == 0
    meta = json.loads(pq.read_table(out).schema.metadata[b"swarmcomm"])
    assert meta["campaign"]["name"] == "golden" and meta["seed"] == 20261216
    assert len(meta["runs"]) == 1 and meta["runs"][0]["done"] == 168
    assert {"swarmcomm", "code", "numpy", "numba", "python"} <= set(meta["exported_by"])
    frame = pd.read_parquet(out)
    assert str(frame["N"].dtype) in ("int64", "Int64")  # an integer factor stays an integer


def test_a_database_of_an_earlier_version_resumes_but_a_changed_campaign_is_refused(tmp_path):
    # tests/data/earlier_version.sqlite (the golden campaign as commit 52390b6 stored it) was
    # stored before the fields of the newer models existed (d_top, hybrid_a ...): its cells,
    # read by this version, take their defaults and equal the campaign's, so it resumes. A
    # real change of a cell is still refused.
    import shutil

    from swarmcomm.campaign.design import cell_config_json
    from swarmcomm.campaign.store import check_same_campaign
    from swarmcomm.config import ConfigError

    db = tmp_path / "r.sqlite"
    shutil.copy(GOLDEN.with_name("earlier_version.sqlite"), db)
    campaign = load_campaign(GOLDEN.with_suffix(".yaml"))
    stored = read_campaign(db)
    assert stored.fingerprint != campaign.fingerprint  # written with fewer fields
    assert "hybrid_a" in cell_config_json(campaign.cells[0].config)
    assert check_same_campaign(db, campaign) is not None
    text = GOLDEN.with_suffix(".yaml").read_text()
    assert "fixed: {steps: 120}" in text
    changed = tmp_path / "changed.yaml"
    changed.write_text(text.replace("fixed: {steps: 120}", "fixed: {steps: 120, w_obstacle: 2.0}"))
    with pytest.raises(ConfigError, match="w_obstacle"):
        check_same_campaign(db, load_campaign(changed))


# ----------------------------------------------------------------------------- PR renamed
#: Goal and rally trials whose agents reach the area (and some leave it). (No combination: one
#: built in this process would add its columns to every database created after it, and the
#: campaign tests compare databases written here with those a driver process writes.)
REACH = """
name: reach
seed: 3
trials: 2
batch_size: 4
common:
  fixed: {N: 16, width: 400, height: 400}
tasks:
  rally: {steps: 120, fixed: {reach_radius: 40, p_i: 0.3}, primary: PR_end}
  goal: {steps: 60, fixed: {N_o: 0, goal_radius: 60}}
models: [metric, visual]
"""


def _trial_columns(db: Path) -> tuple[int, set[str]]:
    import contextlib

    with contextlib.closing(sqlite3.connect(f"{db.as_uri()}?mode=ro", uri=True)) as conn:
        version = conn.execute("SELECT schema_version FROM campaign").fetchone()[0]
        return version, {r[1] for r in conn.execute("PRAGMA table_info(trials)")}


def _as_schema_1(src: Path, dst: Path) -> None:
    """A copy of a database as schema 1 stored it: PR_ever (reached at least once) and PR (at
    the end), a chosen primary PR_end named PR."""
    import contextlib
    import shutil

    shutil.copy(src, dst)
    with contextlib.closing(sqlite3.connect(dst)) as conn:
        conn.execute('ALTER TABLE trials RENAME COLUMN "PR" TO "PR_ever"')
        conn.execute('ALTER TABLE trials RENAME COLUMN "PR_end" TO "PR"')
        definition = json.loads(conn.execute("SELECT definition FROM campaign").fetchone()[0])
        definition["tasks"]["rally"]["primary"] = "PR"
        conn.execute("UPDATE campaign SET schema_version = 1, definition = ?",
                     (json.dumps(definition),))
        conn.commit()


def test_a_database_of_schema_1_is_read_renamed_and_resumed_under_its_own_names(tmp_path,
                                                                                capsys):
    from swarmcomm.analysis.provenance import from_database, provenance_lines
    from swarmcomm.campaign.store import SCHEMA_VERSION

    campaign = load_campaign(write_campaign(tmp_path, REACH, "reach.yaml"))
    new = tmp_path / "new.sqlite"
    assert run_campaign(campaign, new, workers=0).done == 8
    version, columns = _trial_columns(new)
    assert version == SCHEMA_VERSION == 2
    assert {"PR", "PR_end"} <= columns
    assert not any(c.endswith("PR_ever") for c in columns)
    assert read_campaign(new).renamed == {}
    expected = load_results(new)
    rally = expected[expected["task"] == "rally"]
    assert (rally["PR"] > rally["PR_end"]).any()  # the two counts differ: a swap would show
    assert (rally["PR"] >= rally["PR_end"]).all()
    goal = expected[expected["task"] == "goal"]
    assert (goal["PR"] >= goal["PR_end"]).all() and goal["PR"].notna().all()

    old = tmp_path / "old.sqlite"
    _as_schema_1(new, old)
    stored = read_campaign(old)
    assert stored.schema_version == 1
    assert stored.renamed == {"PR_ever": "PR", "PR": "PR_end"}
    assert stored.definition["tasks"]["rally"]["primary"] == "PR_end"
    pd.testing.assert_frame_equal(load_results(old), expected)

    # status says it once, on its output; export once, on stderr, its data as the new one's
    assert main(["campaign", "status", str(old)]) == 0
    notes = [line for line in capsys.readouterr().out.splitlines() if "read renamed" in line]
    assert len(notes) == 1 and notes[0].startswith(
        "note: this database (schema 1) was written when PR counted the agents within reach at "
        "the end; its columns are read renamed, PR_ever as PR and PR as PR_end: PR now counts "
        "the agents that reached the area at least once")
    assert main(["campaign", "status", str(new)]) == 0
    assert "read renamed" not in capsys.readouterr().out
    for db in (old, new):
        assert main(["export", str(db), "--out", str(tmp_path / f"{db.stem}.csv")]) == 0
        captured = capsys.readouterr()
        assert "read renamed" not in captured.out
        assert captured.err.count("read renamed") == (db == old)
        assert len(captured.err.strip().splitlines()) == (db == old)
    pd.testing.assert_frame_equal(pd.read_csv(tmp_path / "old.csv"),
                                  pd.read_csv(tmp_path / "new.csv"))
    import pyarrow.parquet as pq

    assert main(["export", str(old), "--out", str(tmp_path / "old.parquet")]) == 0
    meta = json.loads(pq.read_table(tmp_path / "old.parquet").schema.metadata[b"swarmcomm"])
    assert meta["renamed_columns"] == stored.renamed
    capsys.readouterr()
    # the report's header states it with the campaign
    assert from_database(old).renamed == stored.renamed
    assert provenance_lines(from_database(old))[0].endswith(
        " Note: the database was written when PR counted the agents within reach at the end; "
        "its columns are read renamed, PR_ever as PR and PR as PR_end: PR now counts the agents "
        "that reached the area at least once (the study's percent reached), PR_end those within "
        "reach at the end (docs/model.md section 6).")
    assert "Note" not in provenance_lines(from_database(new))[0]

    # A resume adds trials under the database's own names: no column holds two meanings.
    with sqlite3.connect(old) as conn:
        conn.execute("DELETE FROM trials WHERE replicate = 1")
    conn.close()
    assert run_campaign(campaign, old, workers=0).done == 4
    version, columns = _trial_columns(old)
    assert version == 1 and {"PR", "PR_ever"} <= columns
    assert not any(c.endswith("PR_end") for c in columns)
    pd.testing.assert_frame_equal(load_results(old).drop(columns="wall_time"),
                                  expected.drop(columns="wall_time"))


def test_the_stored_databases_of_schema_1_read_pr_ever_as_pr(tmp_path):
    import shutil

    for name in ("golden.sqlite", "earlier_version.sqlite"):
        stored = read_campaign(GOLDEN.with_name(name))
        assert stored.schema_version == 1
        assert stored.renamed == {"PR_ever": "PR", "PR": "PR_end"}
        frame = load_results(GOLDEN.with_name(name))
        assert {"PR", "PR_end"} <= set(frame.columns) and "PR_ever" not in frame.columns
    # A column named as today beside the one read under that name cannot be read.
    db = tmp_path / "r.sqlite"
    shutil.copy(GOLDEN, db)
    with sqlite3.connect(db) as conn:
        conn.execute('ALTER TABLE trials ADD COLUMN "PR_end" REAL')
    conn.close()
    with pytest.raises(ConfigError, match="has a column PR_end beside PR, which a database of "
                                          "schema 1 names what is now PR_end"):
        load_results(db)


def test_a_combination_s_columns_of_schema_1_are_renamed_under_their_prefix(tmp_path):
    from swarmcomm.campaign.store import _renamed, _stored_as

    columns = ["key", "task", "model", "n_top", "N", "replicate", "seed", "status", "wall_time",
               "error", "goal.PR", "goal.PR_ever", "goal.L", "avoid.CAUGHT", "PR", "PR_ever", "D"]
    assert _renamed(tmp_path, 1, columns, ["N"]) == {
        "PR_ever": "PR", "PR": "PR_end", "goal.PR_ever": "goal.PR", "goal.PR": "goal.PR_end"}
    assert _renamed(tmp_path, 2, columns, ["N"]) == {}
    # a resumed database of schema 1 stores a trial's metrics under its own names
    assert [_stored_as(m) for m in ("goal.PR", "goal.PR_end", "PR", "PR_end", "goal.L")] == [
        "goal.PR_ever", "goal.PR", "PR_ever", "PR", "goal.L"]
