"""Tiny campaigns (flock, small N, tens of steps) and helpers for the campaign tests."""

from __future__ import annotations

import contextlib
import hashlib
import math
import sqlite3
import textwrap
from pathlib import Path

import pytest

#: Two tasks, a relative factor, three model levels, batches split (batch_size 2 < trials 3).
TINY = """
name: tiny
seed: 11
trials: 3
batch_size: 2
common:
  fixed: {N: 16}
  factors:
    r_r: [10, 12]
    r_o: {times: r_r, levels: [1.5, 2.0]}
tasks:
  flock: {steps: 25}
  disperse: {steps: 20, fixed: {N_o: 1}, factors: {s: [0.5]}}
models: [metric, {topological: {n_top: [3, 5]}}]
"""

#: Slower trials, many batches: for kill / interrupt tests.
SLOW = """
name: slow
seed: 5
trials: 4
batch_size: 2
common:
  factors:
    N: [24, 30]
    r_r: [10, 12]
tasks:
  flock: {steps: 400}
models: [metric, {topological: {n_top: [4, 6]}}]
"""


def write_campaign(directory: Path, text: str, name: str = "campaign.yaml") -> Path:
    """Write a campaign file (dedented) and return its path."""
    path = directory / name
    path.write_text(textwrap.dedent(text))
    return path


@pytest.fixture
def tiny(tmp_path: Path) -> Path:
    """The TINY campaign file."""
    return write_campaign(tmp_path, TINY, "tiny.yaml")


@pytest.fixture
def slow(tmp_path: Path) -> Path:
    """The SLOW campaign file."""
    return write_campaign(tmp_path, SLOW, "slow.yaml")


@pytest.fixture(scope="session")
def slow_reference(tmp_path_factory) -> Path:
    """The SLOW campaign run in process, uninterrupted, once: the database the interrupted,
    killed and distributed runs of it must equal (read only)."""
    from swarmcomm.campaign.design import load_campaign
    from swarmcomm.campaign.runner import run_campaign

    folder = tmp_path_factory.mktemp("slow_reference")
    db = folder / "reference.sqlite"
    run_campaign(load_campaign(write_campaign(folder, SLOW, "slow.yaml")), db, workers=0)
    return db


def _same(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


def db_rows(path: Path) -> dict[str, list[tuple]]:
    """Every row of the campaign, cells and trials tables (trials without wall_time), sorted."""
    with contextlib.closing(sqlite3.connect(f"file:{path}?mode=ro", uri=True)) as conn:
        conn.row_factory = sqlite3.Row
        out = {}
        for table, skip, order in (("campaign", {"started"}, "id"), ("cells", set(), "cell"),
                                   ("trials", {"wall_time"}, "key")):
            rows = conn.execute(f"SELECT * FROM {table} ORDER BY {order}").fetchall()
            out[table] = [tuple((k, r[k]) for k in r.keys() if k not in skip) for r in rows]
        return out


def assert_same_db(a: Path, b: Path) -> None:
    """Two databases hold the same campaign and trials, row for row (except wall_time)."""
    ra, rb = db_rows(a), db_rows(b)
    for table in ra:
        assert len(ra[table]) == len(rb[table]), table
        for x, y in zip(ra[table], rb[table], strict=True):
            assert [k for k, _ in x] == [k for k, _ in y], table
            assert all(_same(u, v) for (_, u), (_, v) in zip(x, y, strict=True)), (table, x, y)


def file_digest(path: Path) -> str:
    """SHA-256 of a file's bytes."""
    return hashlib.sha256(path.read_bytes()).hexdigest()


def count_rows(path: Path) -> int:
    """Trials stored in a database (0 while it does not exist or is being created)."""
    if not path.exists():
        return 0
    try:
        with contextlib.closing(sqlite3.connect(f"file:{path}?mode=ro", uri=True,
                                                timeout=5)) as conn:
            return int(conn.execute("SELECT COUNT(*) FROM trials").fetchone()[0])
    except sqlite3.OperationalError:
        return 0
