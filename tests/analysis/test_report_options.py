"""The report with every option, from a small real campaign (tests/data/golden.sqlite): each
post-hoc method, the rank tests, the assumption checks, letters, effect sizes, LaTeX tables,
anchors, figure formats and the self-contained page."""

from __future__ import annotations

import gc
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from swarmcomm.analysis import analyze, analyze_frame
from swarmcomm.analysis.nonparametric import dunn, kruskal_wallis
from swarmcomm.analysis.posthoc import POSTHOC_METHODS, pairwise
from swarmcomm.analysis.stats import is_censored
from swarmcomm.campaign.store import load_results

DATA = Path(__file__).resolve().parents[1] / "data"
GOLDEN = DATA / "golden.sqlite"
METRICS = ["PF", "PR", "D", "SSTK", "NCC"]


@pytest.fixture(scope="module")
def golden_frame() -> pd.DataFrame:
    return load_results(GOLDEN)


def _compared(frame: pd.DataFrame, task: str, metric: str, n_top: int):
    done = frame[(frame["task"] == task) & (frame["status"] == "done")]
    done = done[(done["model"] != "topological") | (done["n_top"] == n_top)]
    done = done[done[metric].notna()]
    return done[metric].to_numpy(float), done["model"].to_numpy(str)


#: The methods whose report here draws its figures, in these formats. The figure code takes
#: any method's pairs table alike (same columns), so the others check their numbers and text
#: alone (a Games-Howell report with figures: test_cli_posthoc_option; every figure in every
#: format in a self-contained page: test_analysis_report.py::
#: test_figures_in_every_requested_format_at_the_requested_resolution).
DRAWN = {"lsd": ("png",)}


def posthoc_report(golden_report, method: str):
    """The golden report of one post-hoc method (the LSD one is shared with
    test_analysis_report.py::test_contents_anchors_links_and_a_self_contained_page)."""
    return golden_report(n_top=5, metrics=METRICS, posthoc=method,
                         formats=",".join(DRAWN.get(method, ("png",))), dpi=60,
                         self_contained=True, figures=method in DRAWN)


@pytest.mark.parametrize("method", POSTHOC_METHODS)
def test_every_posthoc_option_end_to_end(method, golden_frame, golden_report, monkeypatch):
    # statsmodels' Holm adjustment (Dunn's test beside Tukey, Holm and Games-Howell) runs a full
    # garbage collection on every call: a tenth of a second or more each in this long-lived
    # process, seconds per report and as many for the references below. It frees memory only.
    monkeypatch.setattr(gc, "collect", lambda generation=2: 0)
    out, tables = posthoc_report(golden_report, method)
    formats = DRAWN.get(method, ())
    post = tables["posthoc"]
    assert not post.empty and set(post["method"]) == {method}
    for (task, metric), rows in post.groupby(["task", "metric"]):
        y, g = _compared(golden_frame, task, metric, 5)
        ref = pairwise(y, g, method, order=["metric", "visual", "topological"])
        assert rows["p"].to_numpy() == pytest.approx(ref["p"].to_numpy(), rel=1e-12,
                                                     nan_ok=True)
        ci = rows[rows["ci_low"].notna()]  # NaN where a cell has no error variance
        assert (ci["ci_low"] <= ci["diff"]).all() and (ci["diff"] <= ci["ci_high"]).all()
    for (task, metric), row in tables["kruskal"].set_index(["task", "metric"]).iterrows():
        y, g = _compared(golden_frame, task, metric, 5)
        assert row["p"] == pytest.approx(kruskal_wallis(y, g).p, rel=1e-12, nan_ok=True)
    adjust = None if method == "lsd" else "holm"
    assert set(tables["dunn"]["adjust"]) <= {adjust or "none"}
    for (task, metric), rows in tables["dunn"].groupby(["task", "metric"]):
        y, g = _compared(golden_frame, task, metric, 5)
        ref = dunn(y, g, adjust, order=["metric", "visual", "topological"])
        assert rows["p"].to_numpy() == pytest.approx(ref["p"].to_numpy(), rel=1e-12)
    assert len(tables["assumptions"]) == len(tables["anova"])
    assert set(tables["recommendation"]["posthoc"]) == {method}
    # every figure exists in every format, the effect-size figures among them
    figs = tables["figures"]
    kinds = {"box", "effects", "sweep"} if formats else set()  # sweeps: N and p_drop
    assert set(figs["kind"]) == kinds
    for rel in figs["path"]:
        for fmt in formats:
            assert (out / rel).with_suffix(f".{fmt}").stat().st_size > 0
    assert (out / "figures").is_dir() == bool(formats)
    # every anchor resolves, in the page and in the Markdown
    html = (out / "report.html").read_text()
    md = (out / "report.md").read_text()
    ids = re.findall(r"id='([^']+)'", html)
    assert len(ids) == len(set(ids))
    assert set(re.findall(r"href='#([^']+)'", html)) <= set(ids)
    assert set(re.findall(r"\]\(#([^)]+)\)", md)) <= set(re.findall(r'<a id="([^"]+)"></a>', md))
    assert "assumptions-of-the-anova" in ids
    assert ("follow-pairwise-effects" in ids) == bool(formats)  # the effect-size figure's
    # self-contained: nothing refers to another file
    assert not re.findall(r"(?:src|href)='(?!data:|#)", html)
    assert "Kruskal-Wallis: H(" in md and "Assumptions: Levene" in md
    # the main tables as LaTeX, and a document inputting them all
    tex = out / "tables"
    names = ["recommendation", "descriptive", "anova", "posthoc", "kruskal", "assumptions",
             "two_way"]
    for name in names:
        text = (tex / f"{name}.tex").read_text()
        assert text.count(r"\begin{longtable}") == 1 and r"\bottomrule" in text
        assert "_" not in text.replace(r"\_", "").split(r"\begin{longtable}")[1].replace(
            f"tab:{name}", "")  # every underscore escaped
    assert all(f"\\input{{{n}.tex}}" in (tex / "tables.tex").read_text() for n in names)


@pytest.mark.skipif(shutil.which("pdflatex") is None, reason="no LaTeX toolchain here")
def test_latex_tables_compile(tmp_path):
    analyze(GOLDEN, tmp_path / "rep", n_top=5, metrics=METRICS, posthoc="tukey")
    tex = tmp_path / "rep" / "tables"
    for _ in range(2):  # longtable settles its column widths on the second pass
        run = subprocess.run(["pdflatex", "-interaction=nonstopmode", "-halt-on-error",
                              "tables.tex"], cwd=tex, capture_output=True, text=True, timeout=300)
        assert run.returncode == 0, run.stdout[-3000:]
    assert (tex / "tables.pdf").stat().st_size > 10_000


def test_numbers_unchanged_by_the_library_statistics(golden_numbers):
    """ANOVA and Fisher's LSD come from scipy and scikit-posthocs; the report of the golden
    campaign stored in tests/data/golden_report is reproduced. (Written by the hand-rolled
    statistics before that change, for the golden campaign of commit 52390b6; rewritten by the
    library statistics, which had reproduced it to 1e-12, when issue 23 replaced the golden
    campaign.)"""
    _, tables = golden_numbers  # the default options; the figures do not change a number
    old = pd.read_csv(DATA / "golden_report" / "anova.csv")
    # A censored time (L, TCAP) has no ANOVA since docs/model.md section 7.1: log-rank instead.
    old = old[[not is_censored(m) for m in old["metric"]]]
    new = tables["anova"].merge(old, on=["task", "metric"], suffixes=("", "_old"))
    assert len(new) == len(old) == len(tables["anova"])
    for col in ("F", "p", "eta_sq", "mse"):
        assert new[col].to_numpy(float) == pytest.approx(new[f"{col}_old"].to_numpy(float),
                                                         rel=1e-12, nan_ok=True)
    old = pd.read_csv(DATA / "golden_report" / "lsd.csv")
    post = tables["posthoc"].merge(old, on=["task", "metric", "model_a", "model_b"],
                                   suffixes=("", "_old"))
    assert len(post) == len(old) == len(tables["posthoc"])
    assert post["stat"].to_numpy() == pytest.approx(post["t"].to_numpy(), rel=1e-12)
    for col in ("p", "diff", "se"):
        assert post[col].to_numpy() == pytest.approx(post[f"{col}_old"].to_numpy(), rel=1e-12)


def test_recommendation_notes_where_rank_tests_differ(tmp_path):
    rng = np.random.default_rng(4)
    rows = []
    values = {"metric": np.r_[np.zeros(20), rng.uniform(50, 150, 10)],  # best mean, skewed
              "visual": 10 + rng.normal(0, 1, 30),  # best by rank
              "topological": 5 + rng.normal(0, 1, 30)}
    for model, ys in values.items():
        for i, y in enumerate(ys):
            rows.append({"task": "targets", "model": model, "n_top": 7 if model ==
                         "topological" else None, "replicate": i, "status": "done", "PF": y})
    tables = analyze_frame(pd.DataFrame(rows), tmp_path, metrics=["PF"])
    rec = tables["recommendation"].iloc[0]
    assert rec["best"] == "metric" and rec["rank_best"] == "visual" and not rec["agree"]
    assert "rank tests differ: visual is best by mean rank" in rec["note"]
    assert rec["kruskal_p"] < 1e-4
    checks = tables["assumptions"].iloc[0]
    assert not checks["equal_variances"] and not checks["normal_residuals"]
    md = (tmp_path / "report.md").read_text()
    assert "The ANOVA's assumptions are doubtful" in md
    letters = tables["descriptive"].set_index("model")["letters"]
    assert letters["metric"].startswith("a")  # the best mean holds a


def test_cli_posthoc_option(tmp_path):
    env_run = [sys.executable, "-m", "swarmcomm", "analyze", str(GOLDEN), "--out"]
    ok = subprocess.run(env_run + [str(tmp_path / "t"), "--posthoc", "games-howell",
                                   "--metrics", "D"], capture_output=True, text=True)
    assert ok.returncode == 0, ok.stderr
    assert "games-howell" in (tmp_path / "t" / "tables" / "posthoc.csv").read_text()
    bad = subprocess.run(env_run + [str(tmp_path / "b"), "--posthoc", "scheffe"],
                         capture_output=True, text=True)
    assert bad.returncode == 2 and "posthoc" in bad.stderr and not (tmp_path / "b").exists()
