"""A small real campaign, end to end: run, re-run one trial from the database, analyse."""

import json
import textwrap

import numpy as np
import pytest
from PIL import Image

from swarmcomm.cli import main

SMALL = """
name: small
seed: 3
trials: 3
common:
  fixed: {N: 20}
  factors:
    r_r: [10, 20]
    r_o: {times: r_r, levels: [2.0]}
    r_a: {times: r_o, levels: [2.0]}
tasks:
  targets: {steps: 80, factors: {N_t: [5, 10]}, fixed: {N_o: 2}}
  rally: {steps: 80, factors: {p_i: [0.16]}}
  follow: {steps: 80}
models: [metric, visual, {topological: {n_top: [5, 7]}}]
"""

#: The smallest design worth a report, for the wiring of ``reproduce``: one task, two models,
#: two cells each (at trials=1, four trials).
TINY = """
name: tiny
seed: 3
trials: 3
common:
  fixed: {N: 10}
  factors:
    r_r: [10, 20]
    r_o: {times: r_r, levels: [2.0]}
    r_a: {times: r_o, levels: [2.0]}
tasks:
  follow: {steps: 30}
models: [metric, visual]
"""


@pytest.fixture(scope="module")
def campaign_db(tmp_path_factory):
    d = tmp_path_factory.mktemp("e2e")
    spec = d / "small.yaml"
    spec.write_text(textwrap.dedent(SMALL))
    db = d / "small.sqlite"
    assert main(["campaign", "run", str(spec), "--db", str(db), "--workers", "0",
                 "--no-progress"]) == 0
    return d, db


def test_simulate_from_db_reproduces_stored_metrics(campaign_db, capsys):
    from swarmcomm.campaign.store import load_results

    _, db = campaign_db
    df = load_results(db)
    assert len(df) == 3 * (4 + 2 + 2) * 4 and (df.status == "done").all()
    row = df[df.model == "visual"].iloc[0]
    capsys.readouterr()
    assert main(["simulate", "--from-db", str(db), "--key", row.key, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    for metric in ("NCC", "SCC", "D", "PF"):
        if np.isfinite(row[metric]):
            assert out[metric] == row[metric]


def test_report_from_a_real_campaign(campaign_db):
    from swarmcomm import analyze

    d, db = campaign_db
    out = d / "report"
    tables = analyze(db, out)
    md = (out / "report.md").read_text()
    assert (out / "report.html").is_file()
    assert {"targets", "rally", "follow"} <= set(tables["recommendation"]["task"])
    links = [line.split("](")[1].split(")")[0] for line in md.splitlines() if "](figures/" in line]
    assert links
    for link in links:
        png = out / link
        assert png.is_file() and png.stat().st_size > 2000
        img = np.asarray(Image.open(png).convert("L"))
        assert img.std() > 5  # not a blank picture


def test_reproduce_wires_campaign_and_report(tmp_path, monkeypatch):
    import swarmcomm.campaign.design as design
    from swarmcomm.reproduce import reproduce

    spec = tmp_path / "tiny.yaml"
    spec.write_text(textwrap.dedent(TINY))
    real = design.load_campaign
    monkeypatch.setattr(design, "load_campaign",
                        lambda name, trials=None: real(spec, trials=trials))
    r = reproduce(tmp_path / "study", trials=1, workers=0)
    assert r.done == 4 and r.failed == 0 and r.report.is_file()
    assert r.tables["recommendation"]["task"].tolist() == ["follow"]
    again = reproduce(tmp_path / "study", trials=1, workers=0)  # resumes: nothing left to run
    assert again.done == 0
