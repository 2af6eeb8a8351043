"""Campaigns that store the per-iteration series, their export and their figure."""

import numpy as np
import pandas as pd
import pytest

from swarmcomm.campaign.design import Campaign
from swarmcomm.campaign.runner import run_campaign
from swarmcomm.campaign.store import decode_series, encode_series, load_series, rerun
from swarmcomm.cli import main

DESIGN = {"name": "ser", "seed": 2, "trials": 2, "series": True,
          "tasks": {"flock": {"fixed": {"N": 12, "steps": 15}},
                    "goal": {"fixed": {"N": 12, "steps": 15, "N_o": 0}}},
          "models": ["metric", "topological", "visual"]}


def test_encoding_round_trip():
    v = np.random.default_rng(1).normal(size=50)
    np.testing.assert_allclose(decode_series(encode_series(v)), v.astype(np.float32))


@pytest.mark.parametrize("workers", [0, 2])
def test_series_stored_with_their_rows(tmp_path, workers):
    db = tmp_path / "s.sqlite"
    report = run_campaign(Campaign.from_dict(DESIGN), db, workers=workers)
    assert (report.done, report.failed) == (12, 0)
    long = load_series(db)
    assert len(long) == 12 * 6 * 15
    assert set(long.series) == {"NCC", "SCC", "I", "DEG", "POL", "MIL"}
    key = long.key.iloc[0]
    again = rerun(db, key)
    got = long[(long.key == key) & (long.series == "POL")].sort_values("i")["value"]
    np.testing.assert_allclose(got, again.series["POL"].astype(np.float32), rtol=0, atol=0)


def test_export_and_figure(tmp_path, capsys):
    db = tmp_path / "s.sqlite"
    run_campaign(Campaign.from_dict(DESIGN), db, workers=0)
    assert main(["export", str(db), "--series", "--out", str(tmp_path / "s.parquet")]) == 0
    assert len(pd.read_parquet(tmp_path / "s.parquet")) == 12 * 6 * 15
    assert main(["figure", "series", str(db), "--out", str(tmp_path / "s.png")]) == 0
    assert (tmp_path / "s.png").stat().st_size > 10_000
    plain = dict(DESIGN, series=False, name="plain")
    run_campaign(Campaign.from_dict(plain), tmp_path / "p.sqlite", workers=0)
    capsys.readouterr()
    assert main(["figure", "series", str(tmp_path / "p.sqlite")]) == 2
    assert "series: true" in capsys.readouterr().err


def test_series_are_a_parquet_side_table(tmp_path):
    from swarmcomm.campaign.series import side_folder

    db = tmp_path / "s.sqlite"
    run_campaign(Campaign.from_dict(DESIGN), db, workers=0)
    folder = side_folder(db)
    assert folder.name == "s.sqlite.series" and list(folder.glob("part-*.parquet"))
    side = pd.read_parquet(folder)  # any Parquet reader takes the folder as one table
    assert len(side) == 12 * 6 and set(side.columns) == {"key", "series", "values"}
    assert all(len(v) == 15 for v in side["values"])
    import sqlite3

    with sqlite3.connect(db) as conn:  # the database holds no copy
        assert conn.execute("SELECT 1 FROM sqlite_master WHERE name = 'series'").fetchone() \
            is None


def test_orphan_and_repeated_parts_are_read_once(tmp_path):
    from swarmcomm.campaign.series import side_folder, write_part

    db = tmp_path / "s.sqlite"
    run_campaign(Campaign.from_dict(DESIGN), db, workers=0)
    before = load_series(db)
    side = pd.read_parquet(side_folder(db))
    # a batch written again by a resumed run, and one whose rows were never committed
    write_part(side_folder(db), list(zip(side["key"], side["series"], side["values"])))
    write_part(side_folder(db), [("flock/ghost/0", "POL", np.ones(15))])
    after = load_series(db)
    pd.testing.assert_frame_equal(before, after)


def test_resume_adds_series_without_duplicates_and_legacy_tables_still_read(tmp_path):
    import shutil
    import sqlite3

    from swarmcomm.campaign.series import side_folder
    from swarmcomm.campaign.store import SERIES_TABLE
    from swarmcomm.config import ConfigError

    db = tmp_path / "s.sqlite"
    run_campaign(Campaign.from_dict(dict(DESIGN, trials=1)), db, workers=0)
    report = run_campaign(Campaign.from_dict(DESIGN), db, workers=0)  # 2 replicates now
    assert report.done == 6
    whole = tmp_path / "w.sqlite"
    run_campaign(Campaign.from_dict(DESIGN), whole, workers=0)
    a, b = load_series(db), load_series(whole)
    assert len(a) == 12 * 6 * 15 and not a.duplicated(["key", "series", "i"]).any()
    pd.testing.assert_frame_equal(a, b)
    # a database from before the side table: its series table is read as before
    legacy = tmp_path / "legacy.sqlite"
    shutil.copy(whole, legacy)
    side = pd.read_parquet(side_folder(whole))
    with sqlite3.connect(legacy) as conn:
        conn.execute(SERIES_TABLE)
        conn.executemany("INSERT INTO series (key, name, data) VALUES (?, ?, ?)",
                         [(k, n, encode_series(v)) for k, n, v in
                          zip(side["key"], side["series"], side["values"])])
    pd.testing.assert_frame_equal(load_series(legacy), b)
    # a new database beside the series of an old one of the same name is refused
    db.unlink()
    with pytest.raises(ConfigError, match="holds the series of an earlier database"):
        run_campaign(Campaign.from_dict(DESIGN), db, workers=0)
    assert not db.exists()
