"""Damaged databases: every stored value is checked on open, readers leave no SQLite files,
hard links never hide a write-ahead log, and the series folder holds each series once."""

from __future__ import annotations

import contextlib
import os
import shutil
import sqlite3
import subprocess
import sys
import textwrap
from pathlib import Path

import pandas as pd
import pytest

import swarmcomm.campaign.backends as backends
import swarmcomm.campaign.store as store_module
from swarmcomm.campaign.design import Campaign, load_campaign
from swarmcomm.campaign.runner import run_campaign
from swarmcomm.campaign.series import side_folder, write_part
from swarmcomm.campaign.store import (
    ResultStore,
    TrialOutcome,
    campaign_status,
    check_same_campaign,
    load_results,
    load_series,
)
from swarmcomm.cli import main
from swarmcomm.config import ConfigError

from .conftest import count_rows, file_digest

GOLDEN = Path(__file__).resolve().parents[1] / "data" / "golden.sqlite"
PREFIX = "swarmcomm: error: the results database is damaged: "
FIRST_TRIAL = "rowid = (SELECT MIN(rowid) FROM {table})"


def _first_key() -> str:
    with contextlib.closing(sqlite3.connect(f"{GOLDEN.as_uri()}?immutable=1", uri=True)) as c:
        return c.execute("SELECT key FROM trials ORDER BY rowid LIMIT 1").fetchone()[0]


#: The key of the golden database's first trial row: the one each damage below is written to.
FIRST = _first_key()

#: (table, column, value written, text the message names): every kind the issue lists, and
#: a wrong storage class in a column of each table.
KINDS = [
    ("campaign", "definition", "{", "campaign.definition holds the text '{'"),
    ("campaign", "definition", '{"tasks": [1]}', "campaign.definition has tasks as a list"),
    ("campaign", "seed", "abc", "campaign.seed holds the text 'abc' (expected an integer)"),
    ("campaign", "trials", 0, "campaign.trials holds the integer 0 (expected at least 1)"),
    ("campaign", "name", b"\x00", "campaign.name holds the blob X'00' (expected text)"),
    ("campaign", "factor_columns", '["nosuch"]', "names the column 'nosuch', which the trials"),
    ("campaign", "factor_columns", "5", "campaign.factor_columns holds a number"),
    ("campaign", "factor_columns", "[", "campaign.factor_columns holds the text '['"),
    ("cells", "config", "{", "cells.config of cell 'targets/metric/N=25,p_drop=0,"),
    ("cells", "config", "[1]", "(expected the cell's configuration as a JSON object)"),
    ("cells", "idx", 1.5, "cells.idx of cell 'targets/metric/N=25,p_drop=0,swarming=additive' "
                          "holds the number 1.5"),
    ("trials", "seed", "abc", f"trials.seed of trial '{FIRST}' holds the text 'abc' (expected an integer)"),
    ("trials", "replicate", "abc", f"trials.replicate of trial '{FIRST}'"),
    ("trials", "PF", "abc", f"trials.PF of trial '{FIRST}' holds the text 'abc' (expected a number or NULL)"),
    ("trials", "N", "25", f"trials.N of trial '{FIRST}' holds the text '25' (expected a number, as 167 other"),
    ("trials", "N", b"\x01", f"trials.N of trial '{FIRST}'"),
    ("trials", "status", "maybe", f"trials.status of trial '{FIRST}'"),
    ("trials", "cell", "nosuch", f"trials.cell of trial '{FIRST}'"),
    ("trials", "key", "x/0", "trials.key of trial 'x/0' holds the text 'x/0' (expected its "
                             "cell's key"),
    ("trials", "error", b"\xff", f"trials.error of trial '{FIRST}'"),
    ("runs", "done", "x", "runs.done of run 1 holds the text 'x' (expected an integer)"),
    ("runs", "workers", 1.5, "runs.workers of run 1 holds the number 1.5"),
]

COMMANDS = [["campaign", "status", "{db}"], ["export", "{db}", "--out", "{out}/x.csv"],
            ["analyze", "{db}", "--out", "{out}/rep", "--metrics", "PF", "--dpi", "40"]]


def damage(db: Path, table: str, column: str, value, where: str = FIRST_TRIAL) -> None:
    """Write ``value`` into one row of a copy of the golden database, past SQLite's CHECK
    constraints (as a damaged page or another tool would)."""
    shutil.copy(GOLDEN, db)
    with contextlib.closing(sqlite3.connect(db)) as conn:
        conn.execute("PRAGMA ignore_check_constraints = ON")
        conn.execute(f'UPDATE {table} SET "{column}" = ? WHERE {where.format(table=table)}',
                     (value,))
        conn.commit()


def listing(*folders: Path) -> dict[str, list[str]]:
    return {str(f): sorted(p.name for p in f.iterdir()) for f in folders}


def refused_everywhere(db: Path, out: Path, needle: str | tuple[str, ...], capsys) -> None:
    """Every reading command exits 2 with one damaged-database line naming ``needle`` (each
    of them), and writes nothing, beside the database or where its output would go."""
    needles = (needle,) if isinstance(needle, str) else needle
    before = listing(db.parent, out), file_digest(db)
    for argv in COMMANDS:
        argv = [a.format(db=db, out=out) for a in argv]
        assert main(argv) == 2, argv
        captured = capsys.readouterr()
        lines = captured.err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith(PREFIX), (argv, captured.err)
        assert all(n in lines[0] for n in needles), (argv, lines[0])
        assert lines[0].endswith("from a copy, or start a new --db"), lines[0]
        assert "Traceback" not in captured.err + captured.out
        assert (listing(db.parent, out), file_digest(db)) == before, argv


@pytest.mark.parametrize("table,column,value,needle", KINDS,
                         ids=[f"{t}.{c}={v!r}" for t, c, v, _ in KINDS])
def test_each_damaged_database_kind_is_refused_by_every_reading_command(
        tmp_path, capsys, table, column, value, needle):
    (tmp_path / "db").mkdir()
    (tmp_path / "out").mkdir()
    db = tmp_path / "db" / "r.sqlite"
    damage(db, table, column, value)
    refused_everywhere(db, tmp_path / "out", needle, capsys)


def _golden_columns() -> list[tuple[str, str]]:
    with contextlib.closing(sqlite3.connect(f"{GOLDEN.as_uri()}?immutable=1", uri=True)) as c:
        return [(t, r[1]) for t in ("campaign", "cells", "trials", "runs")
                for r in c.execute(f"PRAGMA table_info({t})") if (t, r[1]) != ("runs", "id")]


@pytest.mark.parametrize("table,column", _golden_columns(),
                         ids=[f"{t}.{c}" for t, c in _golden_columns()])
def test_a_value_of_the_wrong_storage_class_in_any_column_is_named(tmp_path, capsys, table,
                                                                     column):
    """Text where a number belongs, a blob where text belongs, in every column (runs.id, an
    INTEGER PRIMARY KEY, holds any integer, and only integers)."""
    kind = store_module._COLUMNS[table].get(column, "level" if column in ("N", "swarming",
                                                                          "p_drop") else
                                            "number?")
    value = 2 if (table, column) == ("campaign", "id") else \
        "abc" if kind in ("integer", "integer?", "number?") else b"\x00"
    (tmp_path / "db").mkdir()
    (tmp_path / "out").mkdir()
    db = tmp_path / "db" / "r.sqlite"
    damage(db, table, column, value)
    refused_everywhere(db, tmp_path / "out", f"{table}.{column}", capsys)


@pytest.mark.parametrize("table,column", [("trials", "error"), ("trials", "swarming"),
                                          ("cells", "model"), ("campaign", "version"),
                                          ("runs", "backend")])
def test_text_that_is_not_utf8_is_named(tmp_path, capsys, table, column):
    (tmp_path / "db").mkdir()
    (tmp_path / "out").mkdir()
    db = tmp_path / "db" / "r.sqlite"
    shutil.copy(GOLDEN, db)
    with contextlib.closing(sqlite3.connect(db)) as conn:
        conn.execute(f"UPDATE {table} SET {column} = CAST(X'41FF80' AS TEXT) WHERE "
                     f"{FIRST_TRIAL.format(table=table)}")
        conn.commit()
    refused_everywhere(db, tmp_path / "out", (f"{table}.{column}", "which is not UTF-8 text"),
                       capsys)


def test_a_null_in_a_not_null_column_is_named_too(tmp_path, capsys):
    """A schema rewritten without its NOT NULL (another tool, a damaged page): SQLite's own
    check passes, the validation names the row."""
    (tmp_path / "db").mkdir()
    (tmp_path / "out").mkdir()
    db = tmp_path / "db" / "r.sqlite"
    shutil.copy(GOLDEN, db)
    with contextlib.closing(sqlite3.connect(db)) as conn:
        conn.execute("PRAGMA writable_schema = ON")
        conn.execute("UPDATE sqlite_master SET sql = replace(sql, 'seed INTEGER NOT NULL, "
                     "status', 'seed INTEGER, status') WHERE name = 'trials'")
        conn.commit()
    with contextlib.closing(sqlite3.connect(db)) as conn:
        conn.execute(f"UPDATE trials SET seed = NULL WHERE {FIRST_TRIAL.format(table='trials')}")
        conn.commit()
    refused_everywhere(db, tmp_path / "out", f"trials.seed of trial '{FIRST}' holds NULL (expected an integer)", capsys)


def test_a_missing_runs_table_and_a_newer_schema(tmp_path, capsys):
    db = tmp_path / "r.sqlite"
    shutil.copy(GOLDEN, db)
    with contextlib.closing(sqlite3.connect(db)) as conn:
        conn.execute("DROP TABLE runs")
        conn.commit()
    assert main(["campaign", "status", str(db)]) == 2
    assert PREFIX + "its runs table is missing" in capsys.readouterr().err
    damage(db, "campaign", "schema_version", 3, "1")
    assert main(["campaign", "status", str(db)]) == 2
    assert "has database schema 3; this swarmcomm reads schema 2 and earlier ones" in \
        capsys.readouterr().err
    damage(db, "campaign", "schema_version", 0, "1")
    assert main(["campaign", "status", str(db)]) == 2
    assert "campaign.schema_version holds the integer 0 (expected a schema from 1 to 2)" in \
        capsys.readouterr().err


def test_a_replicate_count_made_smaller_is_damage(tiny, tmp_path, capsys):
    db = tmp_path / "r.sqlite"
    run_campaign(load_campaign(tiny), db, workers=0)
    capsys.readouterr()  # the run's own output (a first compile says so on stderr)
    with contextlib.closing(sqlite3.connect(db)) as conn:
        conn.execute("UPDATE campaign SET trials = 2")
        conn.commit()
    assert main(["campaign", "status", str(db)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(PREFIX + "trials.replicate of trial '") and "/2' holds the integer 2 " \
        "(expected a replicate below the campaign's 2 trials per cell)" in err


def test_a_damaged_database_is_refused_before_a_run_writes(tmp_path, capsys):
    db = tmp_path / "r.sqlite"
    damage(db, "trials", "PF", "abc")
    before = listing(tmp_path), file_digest(db)
    assert main(["campaign", "run", str(GOLDEN.with_suffix(".yaml")), "--db", str(db),
                 "--workers", "0"]) == 2
    assert capsys.readouterr().err.startswith(PREFIX + "trials.PF of trial")
    assert (listing(tmp_path), file_digest(db)) == before


# ----------------------------------------------------------------------------- no -wal, -shm
def test_reading_commands_leave_a_closed_database_as_they_found_it(tmp_path, capsys):
    db = tmp_path / "r.sqlite"
    shutil.copy(GOLDEN, db)
    before = listing(tmp_path), file_digest(db), os.stat(db).st_mtime_ns
    for argv in (["campaign", "status", str(db), "--failed"],
                 ["simulate", "--from-db", str(db), "--key", load_results(db)["key"][0]]):
        assert main(argv) == 0
        assert (listing(tmp_path), file_digest(db), os.stat(db).st_mtime_ns) == before, argv
    out = tmp_path.parent / f"{tmp_path.name}-out"
    out.mkdir()
    assert main(["export", str(db), "--out", str(out / "x.csv")]) == 0
    assert (listing(tmp_path), file_digest(db)) == before[:2]
    capsys.readouterr()


def test_status_while_a_run_writes_sees_its_rows_and_leaves_its_log(tiny, tmp_path):
    db = tmp_path / "r.sqlite"
    campaign = load_campaign(tiny)
    trials = list(campaign.iter_trials())
    store = ResultStore(db, campaign)
    try:
        store.write(trials[:2], [TrialOutcome(t.key, "done", {"D": 1.0}, 0.1) for t in trials[:2]])
        wal = db.with_name(db.name + "-wal")
        assert wal.stat().st_size > 0  # the rows are in the writer's log, not yet in the file
        assert campaign_status(db)["done"].sum() == 2
        assert wal.exists() and db.with_name(db.name + "-shm").exists()
        store.write(trials[2:3], [TrialOutcome(trials[2].key, "done", {"D": 1.0}, 0.1)])
        assert campaign_status(db)["done"].sum() == 3  # the writer still writes its own log
    finally:
        store.checkpoint()
        store.close()
    assert listing(tmp_path) == {str(tmp_path): ["r.sqlite", "tiny.yaml"]}
    assert campaign_status(db)["done"].sum() == 3
    assert listing(tmp_path) == {str(tmp_path): ["r.sqlite", "tiny.yaml"]}


# ----------------------------------------------------------------------------- the log and links
def test_a_finished_or_interrupted_run_leaves_every_result_in_the_file(tiny, tmp_path,
                                                                        monkeypatch):
    """Even while a reader holds the log open (SQLite then cannot fold it in at close)."""
    db = tmp_path / "r.sqlite"
    real, calls = backends.run_batch, []

    def run_batch(job):
        calls.append(job)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real(job)

    monkeypatch.setattr(backends, "run_batch", run_batch)
    reader = None
    try:
        report = run_campaign(load_campaign(tiny), db, workers=0)
        assert report.interrupted and report.done == count_rows(db) > 0
        reader = sqlite3.connect(f"file:{db}?mode=ro", uri=True)
        reader.execute("SELECT COUNT(*) FROM trials").fetchone()
        alone = tmp_path / "alone"
        alone.mkdir()
        shutil.copy(db, alone / "r.sqlite")  # the file without its log
        assert count_rows(alone / "r.sqlite") == report.done
        monkeypatch.undo()
        report = run_campaign(load_campaign(tiny), db, workers=0)  # resumed, reader still open
        assert report.remaining == 0
        shutil.copy(db, alone / "r.sqlite")
        assert count_rows(alone / "r.sqlite") == report.planned
    finally:
        if reader is not None:
            reader.close()


KILLED = """
import os, sys
from swarmcomm.campaign import store
from swarmcomm.campaign.design import load_campaign
from swarmcomm.campaign.runner import run_campaign

# the process dies as with kill -9 when the run ends: nothing folds the log into the file
store.ResultStore.checkpoint = lambda self: os._exit(0)
run_campaign(load_campaign(sys.argv[1]), sys.argv[2], workers=0)
"""


def test_a_hard_link_never_hides_the_log_of_a_killed_run(tiny, tmp_path, capsys):
    db, link = tmp_path / "r.sqlite", tmp_path / "link.sqlite"
    subprocess.run([sys.executable, "-c", textwrap.dedent(KILLED), str(tiny), str(db)],
                   check=True, timeout=300)
    wal = db.with_name(db.name + "-wal")
    assert wal.stat().st_size > 0  # every result is still in r.sqlite-wal
    os.link(db, link)
    (tmp_path / "out").mkdir()
    before = listing(tmp_path), file_digest(db), file_digest(wal)
    for argv in (["campaign", "status", str(link)],
                 ["export", str(link), "--out", str(tmp_path / "out" / "x.csv")],
                 ["campaign", "run", str(tiny), "--db", str(link), "--workers", "0"]):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert "is another name (a hard link) of" in err and "r.sqlite-wal holds results" in err
        assert (listing(tmp_path), file_digest(db), file_digest(wal)) == before, argv
    assert campaign_status(db)["remaining"].sum() == 0  # by its own name, whole
    report = run_campaign(load_campaign(tiny), db, workers=0)
    assert report.skipped == report.planned and not wal.exists()
    assert campaign_status(link)["remaining"].sum() == 0  # the file now holds everything
    report = run_campaign(load_campaign(tiny), link, workers=0)
    assert report.skipped == report.planned


def test_a_run_through_a_file_with_names_outside_its_folder_is_refused(tiny, tmp_path):
    db = tmp_path / "r.sqlite"
    run_campaign(load_campaign(tiny), db, workers=0)
    (tmp_path / "elsewhere").mkdir()
    os.link(db, tmp_path / "elsewhere" / "r.sqlite")
    assert campaign_status(db)["remaining"].sum() == 0  # reading is safe
    with pytest.raises(ConfigError, match="has 2 names .hard links., some outside its folder"):
        check_same_campaign(db, load_campaign(tiny))
    os.link(db, tmp_path / "beside.sqlite")  # a name in the folder is checked, and allowed
    (tmp_path / "elsewhere" / "r.sqlite").unlink()
    assert check_same_campaign(db, load_campaign(tiny)) is not None


# ----------------------------------------------------------------------------- series
DESIGN = {"name": "ser", "seed": 2, "trials": 2, "batch_size": 2, "series": True,
          "tasks": {"flock": {"fixed": {"N": 12, "steps": 15}}},
          "models": ["metric", "topological", "visual"]}


def test_the_next_run_removes_orphan_and_partial_parts(tmp_path, monkeypatch):
    """A batch whose part was written but whose rows were never committed (the run stopped
    between the two), and a part's hidden temporary: the folder read raw then holds each
    done trial's series once, as load_series does."""
    db = tmp_path / "s.sqlite"
    campaign = Campaign.from_dict(DESIGN)
    real, calls = store_module.ResultStore.transaction, []

    @contextlib.contextmanager
    def transaction(self):
        calls.append(1)
        if len(calls) == 4:  # creation, the run's start, one batch: then the second batch
            raise KeyboardInterrupt
        with real(self) as conn:
            yield conn

    monkeypatch.setattr(store_module.ResultStore, "transaction", transaction)
    report = run_campaign(campaign, db, workers=0)
    monkeypatch.undo()
    assert report.interrupted and report.done == 2
    folder = side_folder(db)
    side = pd.read_parquet(folder)
    assert len(side) == 4 * 6  # the orphan's 2 trials x 6 series too
    (folder / ".part-00000000000000000001-1.parquet.tmp-0-1-x.part.parquet").write_bytes(b"PAR")
    report = run_campaign(campaign, db, workers=0)
    assert report.done == 4 and report.remaining == 0
    side = pd.read_parquet(folder)
    assert not side.duplicated(["key", "series"]).any() and len(side) == 6 * 6
    assert set(side["key"]) == set(load_results(db)["key"])
    assert sorted(p.name for p in folder.iterdir() if p.name.startswith(".")) == []
    long = load_series(db)
    assert len(long) == 6 * 6 * 15
    # a part written again for done trials (an orphan whose keys a later part holds) goes too
    write_part(folder, list(zip(side["key"], side["series"], side["values"])))
    again = pd.read_parquet(folder)
    assert again.duplicated(["key", "series"]).sum() == 36
    run_campaign(campaign, db, workers=0)
    pd.testing.assert_frame_equal(pd.read_parquet(folder).sort_values(["key", "series"])
                                  .reset_index(drop=True)[["key", "series"]],
                                  side.sort_values(["key", "series"])
                                  .reset_index(drop=True)[["key", "series"]])
    pd.testing.assert_frame_equal(load_series(db), long)


def test_a_damaged_series_part_or_legacy_series_is_refused(tmp_path, capsys):
    db = tmp_path / "s.sqlite"
    run_campaign(Campaign.from_dict(DESIGN), db, workers=0)
    part = sorted(side_folder(db).glob("part-*.parquet"))[0]
    good = part.read_bytes()
    out = tmp_path / "x.parquet"
    for bad in (b"not parquet", good[: len(good) // 2]):
        part.write_bytes(bad)
        assert main(["export", str(db), "--series", "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert err.startswith(PREFIX + f"its series part {part.name}") and "Traceback" not in err
        assert not out.exists()
    import pyarrow as pa
    import pyarrow.parquet as pq

    pq.write_table(pa.table({"key": [1], "series": ["POL"], "values": [[1.0]]}), part)
    assert main(["export", str(db), "--series", "--out", str(out)]) == 2
    assert "holds key as int64 (expected text)" in capsys.readouterr().err
    part.write_bytes(good)
    # the series table of databases before the side table: a value that is not a series
    with contextlib.closing(sqlite3.connect(db)) as conn:
        conn.execute(store_module.SERIES_TABLE)
        key = conn.execute("SELECT key FROM trials LIMIT 1").fetchone()[0]
        conn.execute("INSERT INTO series VALUES (?, 'POL', ?)", (key, b"\x00\x01"))
        conn.commit()
    assert main(["export", str(db), "--series", "--out", str(out)]) == 2
    assert f"series.data of series '{key} POL' is not a compressed series" in \
        capsys.readouterr().err
    with contextlib.closing(sqlite3.connect(db)) as conn:
        conn.execute("UPDATE series SET data = 'text'")
        conn.commit()
    assert main(["export", str(db), "--series", "--out", str(out)]) == 2
    assert f"series.data of series '{key} POL' holds the text 'text'" in capsys.readouterr().err
