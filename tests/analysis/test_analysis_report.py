"""The analysis report from synthetic campaign-shaped results (swarmcomm.analysis.report)."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from PIL import Image

from swarmcomm.analysis import analyze_frame
from swarmcomm.analysis.report import TABLE_COLUMNS, load_reference
from swarmcomm.config import ConfigError

PLANTED = {"targets": "visual", "goal": "metric", "rally": "delaunay", "disperse": "topological",
           "avoid": "visual", "follow": "metric"}


@pytest.fixture(scope="module")
def campaign(campaign_factory):
    frame = campaign_factory(replicates=2, seed=1)
    # a user task without a primary metric, and a task whose every trial failed
    extra = frame[frame["task"] == "avoid"].copy()
    extra["task"] = "mytask"
    dead = frame[frame["task"] == "follow"].head(5).copy()
    dead["task"], dead["status"] = "broken", "failed"
    return pd.concat([frame, extra, dead], ignore_index=True)


@pytest.fixture(scope="module")
def report(campaign, tmp_path_factory):
    """The campaign's report without figures: for the tests of its numbers and text (the
    figures: test_report_renders_with_nontrivial_figures)."""
    out = tmp_path_factory.mktemp("report")
    return out, analyze_frame(campaign, out, figures=False)


def test_planted_model_is_recommended_and_significant(report):
    _, tables = report
    rec = tables["recommendation"].set_index("task")
    assert set(rec.index) == set(PLANTED)  # mytask and broken have no primary metric
    for task, model in PLANTED.items():
        row = rec.loc[task]
        assert row["best"] == model
        assert row["diff"] > 2 and row["stat"] > 0
        assert row["p"] < 1e-3 and row["omnibus_significant"] and row["significant"]
    anova = tables["anova"].set_index(["task", "metric"])
    lsd = tables["posthoc"]
    assert set(lsd["method"]) == {"lsd"}
    for task, model in PLANTED.items():
        metric = rec.loc[task, "metric"]
        assert anova.loc[(task, metric), "significant"]
        pairs = lsd[(lsd["task"] == task) & (lsd["metric"] == metric)]
        assert len(pairs) == 6
        for r in pairs.itertuples():
            if model in (r.model_a, r.model_b):
                sign = 1 if r.model_a == model else -1
                assert sign * r.diff > 0 and sign * r.stat > 0 and r.p < 0.05


def test_failed_rows_and_n_top_restriction_are_reported(report, campaign):
    out, tables = report
    trials = tables["trials"].set_index("task")
    for task, rows in campaign.groupby("task"):
        n_failed = int((rows["status"] != "done").sum())
        assert trials.loc[task, "left_out"] == n_failed
        assert trials.loc[task, "done"] == len(rows) - n_failed
    desc = tables["descriptive"]
    done = campaign[campaign["status"] == "done"]
    sel = desc[(desc["task"] == "targets") & (desc["metric"] == "PF")].set_index("model")
    topo = done[(done["task"] == "targets") & (done["model"] == "topological")]
    assert sel.loc["topological", "n"] == int((topo["n_top"] == 7).sum())
    assert sel.loc["metric", "n"] == int(((done["task"] == "targets")
                                          & (done["model"] == "metric")).sum())
    text = (out / "report.md").read_text()
    n_failed = int((campaign[campaign["task"] == "targets"]["status"] != "done").sum())
    assert f"{n_failed} unfinished trials" in text
    assert "No finished trial" in text  # the task whose every trial failed


def test_factors_metrics_and_tables(report):
    out, tables = report
    trials = tables["trials"].set_index("task")
    assert trials.loc["targets", "factors"] == "N, r_r, N_o, N_t"
    assert trials.loc["avoid", "factors"] == "N, r_r"
    assert trials.loc["goal", "metrics"] == "PR, L, DINF, NCC, SCC, I, POL"  # task first
    two = tables["two_way"]
    assert set(two[two["task"] == "rally"]["factor"]) == {"N", "r_r", "p_i", "g"}
    assert two["F_interaction"].notna().all()
    assert (two["df_interaction"] == 3).all()
    # NCC has a planted N main effect
    ncc_n = two[(two["metric"] == "NCC") & (two["factor"] == "N")]
    assert (ncc_n["p_factor"] < 1e-3).all()
    for name, columns in TABLE_COLUMNS.items():
        assert list(tables[name].columns) == columns
        assert list(pd.read_csv(out / "tables" / f"{name}.csv").columns) == columns


@pytest.fixture(scope="module")
def drawn(campaign_factory, tmp_path_factory):
    """Two tasks' report with its figures, 57 of them: box plots of every metric overall and
    by each factor, the effect-size figures and the sweeps, with failed trials among the rows.
    Returns ``(frame, folder, tables)``."""
    frame = campaign_factory(replicates=2, seed=1, tasks=["targets", "goal"])
    out = tmp_path_factory.mktemp("drawn") / "report"
    return frame, out, analyze_frame(frame, out)


def test_report_renders_with_nontrivial_figures(drawn):
    frame, out, tables = drawn
    # goal's L is a censored time: Kaplan-Meier curves instead of box plots
    assert set(tables["figures"]["kind"]) == {"box", "effects", "sweep", "kaplan-meier"}
    assert not (tables["figures"].query("kind == 'box'")["metric"] == "L").any()
    assert (frame["status"] != "done").any()
    md = (out / "report.md").read_text()
    html = (out / "report.html").read_text()
    assert md.startswith("# swarmcomm analysis report") and "<table>" in html
    assert "style='width:" in html  # figures shown at their size in inches
    links = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", md)
    assert len(links) == len(tables["figures"]) > 50
    assert set(links) == set(tables["figures"]["path"])
    assert set(re.findall(r"<img src='([^']+)'", html)) == set(links)
    for rel in links:
        path = out / rel
        assert path.is_file() and path.stat().st_size > 2048, rel
        with Image.open(path) as im:
            assert im.format == "PNG"
            lo, hi = zip(*im.convert("RGB").getextrema())
            assert min(h - lo_ for lo_, h in zip(lo, hi)) > 50, f"{rel} is nearly one colour"
    assert len(list((out / "figures").glob("*.png"))) == len(links)
    fig = tables["figures"]
    overall = fig[(fig["task"] == "targets") & (fig["metric"] == "PF") & (fig["factor"] == "")]
    assert overall["n"].iloc[0] == tables["descriptive"].query(
        "task == 'targets' and metric == 'PF'")["n"].sum()
    assert f"{overall['n'].iloc[0]} trials" in md


def test_n_top_effect_detected(campaign_factory, tmp_path):
    frame = campaign_factory(replicates=3, seed=5, tasks=["avoid"], n_top_slope=2.0)
    tables = analyze_frame(frame, tmp_path, metrics=["D", "NCC"])
    nt = tables["n_top"].set_index("metric")
    assert nt.loc["D", "levels"] == "5, 6, 7, 8"
    assert nt.loc["D", "significant"] and nt.loc["D", "df_between"] == 3
    assert not nt.loc["NCC", "significant"] or nt.loc["NCC", "p"] > 1e-4
    figs = tables["figures"]
    assert set(figs.loc[figs["kind"] == "box", "metric"]) == {"D", "NCC"}
    assert list(figs.loc[figs["kind"] == "effects", "task"]) == ["avoid"]


def test_no_effect_recommendation_is_flagged(campaign_factory, tmp_path):
    frame = campaign_factory(replicates=2, seed=11, tasks=["follow", "avoid"], effects={})
    tables = analyze_frame(frame, tmp_path, alpha=0.001, metrics=["D", "SSTK"], figures=False)
    rec = tables["recommendation"]
    assert len(rec) == 2 and rec["p"].notna().all()
    for r in rec.itertuples():
        if not r.omnibus_significant:
            assert "not significant" in r.note and not r.significant
    assert not rec["omnibus_significant"].all()
    skipped_lsd = tables["anova"][~tables["anova"]["significant"]]
    lsd_keys = set(zip(tables["posthoc"]["task"], tables["posthoc"]["metric"]))
    assert not lsd_keys & set(zip(skipped_lsd["task"], skipped_lsd["metric"]))


def test_reference_values_beside_ours(campaign_factory, tmp_path):
    frame = campaign_factory(replicates=1, seed=2, tasks=["avoid"])
    ref = tmp_path / "ref.csv"
    ref.write_text("task,metric,model,mean,sd,source\navoid,D,metric,81.5,4.25,paper\n"
                   "avoid,D,visual,90.0,,paper\ngoal,PR,metric,50,1,paper\n")
    tables = analyze_frame(frame, tmp_path / "out", reference=ref, metrics=["D"],
                           figures=False)
    d = tables["descriptive"].set_index("model")
    assert d.loc["metric", "ref_mean"] == 81.5 and d.loc["metric", "ref_sd"] == 4.25
    assert d.loc["visual", "ref_mean"] == 90.0 and math.isnan(d.loc["visual", "ref_sd"])
    assert math.isnan(d.loc["delaunay", "ref_mean"])
    md = (tmp_path / "out" / "report.md").read_text()
    assert "reference mean (SD)" in md and "81.5 (4.25)" in md and "90 (\u2013)" in md


@pytest.mark.parametrize("content, match", [
    (None, "not found"),
    ("task,metric,model,mean\navoid,D,metric,1\n", "lacks column"),
    ("task,metric,model,mean,sd\navoid,D,metric,high,1\n", "must be a number"),
    ("task,metric,model,mean,sd\navoid,D,metric,1,x\n", "must be a number"),
    ("task,metric,model,mean,sd\navoid,D,metric,1,1\navoid,D,metric,2,1\n", "repeats"),
    ("", "not a readable CSV"),
])
def test_bad_reference_raises_config_error(tmp_path, content, match):
    path = tmp_path / "ref.csv"
    if content is not None:
        path.write_text(content)
    with pytest.raises(ConfigError, match=match):
        load_reference(path)


@pytest.mark.parametrize("alpha", [0.0, 1.0, -0.1, 1.5, math.nan])
def test_alpha_out_of_range_raises(tmp_path, alpha):
    frame = pd.DataFrame({"task": ["avoid"], "model": ["metric"], "status": ["done"], "D": [1.0]})
    with pytest.raises(ConfigError, match="alpha"):
        analyze_frame(frame, tmp_path, alpha=alpha)
    assert not (tmp_path / "report.md").exists()


@pytest.mark.parametrize("n_top", [0, -1, 7.5, True])
def test_bad_n_top_raises(tmp_path, n_top):
    frame = pd.DataFrame({"task": ["avoid"], "model": ["metric"], "status": ["done"], "D": [1.0]})
    with pytest.raises(ConfigError, match="n_top"):
        analyze_frame(frame, tmp_path, n_top=n_top)


def test_missing_required_column_raises(tmp_path):
    with pytest.raises(ConfigError, match="status"):
        analyze_frame(pd.DataFrame({"task": ["a"], "model": ["metric"]}), tmp_path)


def test_degenerate_frames_do_not_crash(tmp_path):
    rng = np.random.default_rng(0)
    rows = []
    for model in ["metric", "visual"]:
        for rep in range(4):
            rows.append({"task": "avoid", "model": model, "n_top": None, "status": "done",
                         "D": 5.0, "I": rng.normal(), "NCC": np.inf, "N": 50})
    rows.append({"task": "follow", "model": "metric", "n_top": None, "status": "done",
                 "SSTK": 3.0, "N": 50})
    rows.append({"task": "follow", "model": "topological", "n_top": 7, "status": "failed",
                 "SSTK": None, "N": 50})
    tables = analyze_frame(pd.DataFrame(rows), tmp_path)
    an = tables["anova"].set_index(["task", "metric"])
    assert math.isnan(an.loc[("avoid", "D"), "F"])  # zero variance
    assert math.isnan(an.loc[("follow", "SSTK"), "F"])  # a single model
    assert ("avoid", "NCC") not in an.index  # only non-finite values
    rec = tables["recommendation"].set_index("task")
    assert rec.loc["follow", "best"] == "metric" and pd.isna(rec.loc["follow", "runner_up"])
    assert math.isnan(rec.loc["avoid", "p"])
    assert tables["posthoc"].empty and tables["two_way"].empty
    assert (tmp_path / "report.html").is_file()
    for rel in tables["figures"]["path"]:
        assert Path(tmp_path / rel).is_file()


def test_empty_frame_writes_a_report(tmp_path):
    frame = pd.DataFrame(columns=["task", "model", "status", "PF"])
    tables = analyze_frame(frame, tmp_path)
    assert all(t.empty for t in tables.values())
    assert "0 trials" in (tmp_path / "report.md").read_text()


def test_report_states_and_keeps_its_provenance(golden_numbers):
    import json

    import yaml

    rep, _ = golden_numbers
    lines = (rep / "report.md").read_text().splitlines()
    assert lines[2].startswith("Campaign: golden (seed 20261216")
    assert lines[4].startswith("Computed by: 1 run(s) from 2026-12-22")
    assert lines[6].startswith("Analysed by swarmcomm")
    definition = yaml.safe_load((rep / "provenance" / "campaign.yaml").read_text())
    assert definition["name"] == "golden" and definition["trials"] == 1
    assert "numba" in json.loads((rep / "provenance" / "versions.json").read_text())["analysis"]
    assert (rep / "provenance" / "runs.csv").read_text().count("\n") == 2


def test_figures_in_every_requested_format_at_the_requested_resolution(tmp_path):
    from pathlib import Path

    from PIL import Image

    from swarmcomm.analysis import analyze
    from swarmcomm.config import ConfigError

    db = Path(__file__).resolve().parents[1] / "data" / "golden.sqlite"
    # SSTK: one task's (follow's) figures, every kind of them
    tables = analyze(db, tmp_path / "rep", formats="png,pdf,svg", dpi=100, metrics=["SSTK"],
                     self_contained=True)
    assert set(tables["figures"]["kind"]) == {"box", "effects", "sweep"}
    for rel in tables["figures"]["path"]:
        assert rel.endswith(".png")  # the report links the PNG
        for fmt in ("png", "pdf", "svg"):
            assert (tmp_path / "rep" / rel).with_suffix(f".{fmt}").stat().st_size > 0
    html = (tmp_path / "rep" / "report.html").read_text()  # and the page embeds the PNGs
    assert html.count("src='data:image/png;base64,") == len(tables["figures"])
    assert "src='data:image/svg" not in html and "application/pdf" not in html
    first = tmp_path / "rep" / tables["figures"]["path"].iloc[0]
    small = Image.open(first).size
    analyze(db, tmp_path / "rep200", metrics=["SSTK"])  # the default: 200 dpi
    big = Image.open(tmp_path / "rep200" / tables["figures"]["path"].iloc[0]).size
    assert big[0] == 2 * small[0] and big[1] == 2 * small[1]
    with pytest.raises(ConfigError, match="figure format"):
        analyze(db, tmp_path / "bad", formats="png,gif")
    with pytest.raises(ConfigError, match="dpi"):
        analyze(db, tmp_path / "bad", dpi=5)
    assert not (tmp_path / "bad").exists()


def test_p_values_alignment_and_tests_that_cannot_run(golden_numbers):
    rep, _ = golden_numbers
    md = (rep / "report.md").read_text()
    html = (rep / "report.html").read_text()
    assert "p < 0.001" in md and "e-0" not in md.split("p < 0.001")[0][-20:]
    assert "|:---|---:|" in md  # text columns left, numbers right
    assert "<td class='n'>" in html and "<td>metric</td>" in html
    # (figures shown at their size: test_report_renders_with_nontrivial_figures)
    # golden has a single n_top level (5): the n_top test cannot run, so no paragraph on it
    assert "Means by n_top" not in md
    assert "single n_top level" in (rep / "tables" / "n_top.csv").read_text()


def test_contents_anchors_links_and_a_self_contained_page(golden_report):
    import re

    # The self-contained golden report of test_report_options.py's LSD case (made once).
    rep, _ = golden_report(n_top=5, metrics=["PF", "PR", "D", "SSTK", "NCC"], posthoc="lsd",
                           formats="png", dpi=60, self_contained=True, figures=True)
    html = (rep / "report.html").read_text()
    md = (rep / "report.md").read_text()
    ids = re.findall(r"id='([^']+)'", html)
    assert len(ids) == len(set(ids)) and "task-targets" in ids and "targets-pf" in ids
    hrefs = re.findall(r"href='#([^']+)'", html)
    assert hrefs and set(hrefs) <= set(ids)  # every link of the page resolves
    md_ids = set(re.findall(r'<a id="([^"]+)"></a>', md))
    assert set(re.findall(r"\]\(#([^)]+)\)", md)) <= md_ids
    # the recommendation rows link to their task's section and primary metric's section
    assert "<td><a href='#task-follow'>follow</a></td>" in html
    assert "[follow](#task-follow) | [SSTK](#follow-sstk)" in md
    # self-contained: no reference to another file
    assert not re.findall(r"(?:src|href)='(?!data:|#)", html)
    assert html.count("src='data:image/png;base64,") == md.count("](figures/")


def test_box_plots_draw_every_trial_and_the_mean(tmp_path):
    import numpy as np
    from matplotlib.figure import Figure

    from swarmcomm.analysis import plots

    fig = Figure()
    ax = fig.add_subplot()
    samples = [np.arange(10.0), np.arange(1000.0), np.zeros(0)]
    plots.draw_boxes(ax, [("", samples)], ["a", "b", "c"], ["r", "g", "b"], (0, 1000), 0.0)
    dots, means = ax.lines[0], ax.lines[1]
    assert len(dots.get_xdata()) == 10 + plots.MAX_POINTS  # thinned past MAX_POINTS
    assert list(means.get_ydata()) == [4.5, 499.5]  # one diamond per non-empty box
    again = Figure().add_subplot()
    plots.draw_boxes(again, [("", samples)], ["a", "b", "c"], ["r", "g", "b"], (0, 1000), 0.0)
    assert np.array_equal(again.lines[0].get_xdata(), dots.get_xdata())  # seeded jitter


def test_glossary_and_axis_units(golden_numbers):
    rep, _ = golden_numbers
    md = (rep / "report.md").read_text()
    glossary = md.split("## Glossary of metrics")[1]
    assert "| PR | percent of agents within the reach radius" in glossary
    assert "| % | higher |" in glossary
    from swarmcomm.analysis.format import axis_label

    assert axis_label("D") == "D: dispersion increase (%)"
    assert axis_label("NCC") == "NCC: connected components (components)"
    assert axis_label("PR", "difference in ") == "PR: difference in agents within reach (%)"


def test_without_figures_the_same_numbers_and_text_and_no_figure(drawn, tmp_path):
    frame, with_figures, tables = drawn  # every kind of figure (the test above)
    bare = analyze_frame(frame, tmp_path / "b", figures=False)
    assert len(tables["figures"]) > 50 and not tables["sweeps"].empty
    for name, table in tables.items():
        if name != "figures":
            pd.testing.assert_frame_equal(bare[name], table)
    assert bare["figures"].empty and list(bare["figures"].columns) == TABLE_COLUMNS["figures"]
    assert not (tmp_path / "b" / "figures").exists()
    md, html = ((tmp_path / "b" / f"report.{ext}").read_text() for ext in ("md", "html"))
    assert "](figures/" not in md and "<img" not in html and "figures=False" in md
    # Every section but the effect-size figures' stays, the sweeps' with their tables.
    headings = re.findall(r"^#+ .*$", md, re.M)
    drawn_md = (with_figures / "report.md").read_text()
    assert headings == [h for h in re.findall(r"^#+ .*$", drawn_md, re.M)
                        if not h.endswith("pairwise effects")]
    assert "### targets: PF against the swept parameters" in md
    assert md.count("| parameter | model | best level |") == 2
    assert (tmp_path / "b" / "tables" / "figures.csv").is_file()
