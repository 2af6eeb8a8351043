"""The ``swarmcomm analyze`` subcommand and :func:`swarmcomm.analysis.analyze`."""

from __future__ import annotations

import argparse
import sys
import types
from pathlib import Path

import pandas as pd
import pytest

from swarmcomm.analysis import analyze
from swarmcomm.analysis.cli import add_parser, run_analyze
from swarmcomm.analysis.report import analyze_frame
from swarmcomm.cli_args import db_of
from swarmcomm.config import ConfigError


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="swarmcomm")
    add_parser(parser.add_subparsers(dest="command", required=True))
    return parser


@pytest.fixture
def fake_store(monkeypatch, campaign_factory):
    """Stand in for swarmcomm.campaign.store (written elsewhere): load_results(db_path)."""
    frame = campaign_factory(replicates=1, seed=4, tasks=["avoid", "follow"])
    calls: list[Path] = []

    def load_results(db_path):
        calls.append(Path(db_path))
        if Path(db_path).read_bytes() != b"db":
            raise ConfigError(f"not a results database: {db_path}")
        return frame.copy()

    module = types.ModuleType("swarmcomm.campaign.store")
    module.load_results = load_results
    module.cell_configs = lambda db_path: {}  # where the trial lengths (steps) come from
    # What the report's provenance reads from a database.
    module.read_campaign = lambda db_path: types.SimpleNamespace(
        definition={"trials": 1}, seed=4, name="fake")
    module.run_history = lambda db_path: pd.DataFrame(
        columns=["id", "started", "finished", "version", "code", "backend", "workers", "done",
                 "failed", "interrupted"])
    monkeypatch.setitem(sys.modules, "swarmcomm.campaign.store", module)
    return calls


def test_parser_defaults_and_options():
    args = _parser().parse_args(["analyze", "results.sqlite"])
    assert args.command == "analyze" and db_of(args) == Path("results.sqlite")
    args = _parser().parse_args(["analyze", "--db", "results.sqlite"])
    assert db_of(args) == Path("results.sqlite")
    assert (args.out, args.n_top, args.alpha, args.reference, args.metrics) == (
        "report", 7, 0.05, None, None)  # a string: Path("") would be the current folder
    assert args.func is run_analyze
    args = _parser().parse_args(["analyze", "r.sqlite", "--out", "rep/", "--n-top", "5",
                                 "--alpha", "0.01", "--reference", "ref.csv",
                                 "--metrics", "PF, NCC"])
    assert (args.out, args.n_top, args.alpha, args.reference, args.metrics) == (
        "rep/", 5, 0.01, Path("ref.csv"), ["PF", "NCC"])


def test_handler_writes_report(fake_store, tmp_path, capsys):
    db = tmp_path / "results.sqlite"
    db.write_bytes(b"db")
    out = tmp_path / "report"
    args = _parser().parse_args(["analyze", str(db), "--out", str(out), "--metrics", "D,SSTK"])
    assert args.func(args) == 0
    assert fake_store == [db]
    assert (out / "report.md").is_file() and (out / "report.html").is_file()
    assert (out / "tables" / "recommendation.csv").is_file()
    rec = pd.read_csv(out / "tables" / "recommendation.csv")
    assert rec["task"].tolist() == ["avoid", "follow"]
    assert "report written to" in capsys.readouterr().out


def test_missing_database_raises_config_error(tmp_path):
    args = _parser().parse_args(["analyze", str(tmp_path / "nope.sqlite"), "--out",
                                 str(tmp_path / "r")])
    with pytest.raises(ConfigError, match="not found"):
        run_analyze(args)
    assert not (tmp_path / "r").exists()


def test_invalid_database_error_passes_through(fake_store, tmp_path):
    db = tmp_path / "junk.sqlite"
    db.write_bytes(b"junk")
    with pytest.raises(ConfigError, match="not a results database"):
        analyze(db, tmp_path / "r")


@pytest.mark.parametrize("alpha", ["0", "1", "1.5", "-0.2"])
def test_alpha_out_of_range(tmp_path, alpha):
    db = tmp_path / "results.sqlite"
    db.write_bytes(b"db")
    args = _parser().parse_args(["analyze", str(db), "--alpha", alpha])
    with pytest.raises(ConfigError, match="alpha"):
        run_analyze(args)


def test_bad_reference_fails_before_loading(fake_store, tmp_path):
    db = tmp_path / "results.sqlite"
    db.write_bytes(b"db")
    ref = tmp_path / "ref.csv"
    ref.write_text("task,model\navoid,metric\n")
    args = _parser().parse_args(["analyze", str(db), "--out", str(tmp_path / "r"),
                                 "--reference", str(ref)])
    with pytest.raises(ConfigError, match="lacks column"):
        run_analyze(args)
    assert fake_store == []


def test_unknown_metric_is_refused_and_nothing_written(campaign_factory, tmp_path):
    frame = campaign_factory(replicates=1, seed=4, tasks=["avoid"])
    out = tmp_path / "report"
    with pytest.raises(ConfigError, match="unknown metric.*'NOPE'"):
        analyze_frame(frame, out, metrics=["D", "NOPE"])
    assert not out.exists()
