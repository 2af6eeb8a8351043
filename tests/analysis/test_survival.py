"""Censored times (docs/model.md section 7.1): Kaplan-Meier, median times and log-rank tests
equal lifelines' own, a censored primary metric is recommended by the log-rank test and gets no
ANOVA, and no report shows NaN."""

from __future__ import annotations

import math
import re

import numpy as np
import pandas as pd
import pytest
from lifelines import KaplanMeierFitter
from lifelines.statistics import multivariate_logrank_test, pairwise_logrank_test
from lifelines.utils import median_survival_times, restricted_mean_survival_time
from statsmodels.stats.multitest import multipletests

from swarmcomm.analysis import analyze_frame
from swarmcomm.analysis.format import DASH, fmt_time
from swarmcomm.analysis.recommend import LOGRANK
from swarmcomm.analysis.stats import is_censored
from swarmcomm.analysis.survival import (
    events_observed,
    kaplan_meier,
    logrank,
    median_time,
    pairwise_logrank,
    plot_survival,
    restricted_mean,
    survival_by_group,
    with_trial_lengths,
)

T = 120.0
#: Three models; "c" never has its event within the trial (every time censored at T).
TIMES = np.array([5, 8, 12, 12, 30, 120, 3, 4, 40, 40, 120, 120] + [120] * 6, float)
GROUPS = np.array(["a"] * 6 + ["b"] * 6 + ["c"] * 6)


def _observed() -> np.ndarray:
    return events_observed(TIMES, T)


def test_censoring_is_a_time_equal_to_the_trial_length():
    e = events_observed(np.array([3.0, 119.0, 120.0, 50.0]), np.array([120.0, 120, 120, np.nan]))
    assert e.tolist() == [True, True, False, True]  # unknown length: an event
    assert events_observed(np.array([1.0]), None).tolist() == [True]
    assert is_censored("L") and is_censored("TCAP") and not is_censored("PR")


def test_kaplan_meier_equals_lifelines_and_a_hand_computed_case():
    e = _observed()
    for g in "abc":
        sel = GROUPS == g
        km = kaplan_meier(TIMES[sel], e[sel])
        ref = KaplanMeierFitter().fit(TIMES[sel], e[sel])
        np.testing.assert_allclose(km["time"], ref.survival_function_.index.to_numpy(float))
        np.testing.assert_allclose(km["survival"], ref.survival_function_.iloc[:, 0])
        np.testing.assert_allclose(km["ci_low"], ref.confidence_interval_.iloc[:, 0])
        np.testing.assert_allclose(km["ci_high"], ref.confidence_interval_.iloc[:, 1])
        assert km["events"].sum() == e[sel].sum() and km["censored"].sum() == (~e[sel]).sum()
    # By hand, model a: 6 at risk; events at 5, 8, 12 (two), 30; one censored at 120.
    km = kaplan_meier(TIMES[GROUPS == "a"], e[GROUPS == "a"])
    hand = [1.0, 5 / 6, 5 / 6 * 4 / 5, 5 / 6 * 4 / 5 * 2 / 4, 5 / 6 * 4 / 5 * 2 / 4 * 1 / 2,
            5 / 6 * 4 / 5 * 2 / 4 * 1 / 2]
    np.testing.assert_allclose(km["survival"], hand)
    assert km["at_risk"].tolist() == [6, 6, 5, 4, 2, 1]
    # Model c: never an event, the curve stays at 1.
    kc = kaplan_meier(TIMES[GROUPS == "c"], e[GROUPS == "c"])
    assert kc["survival"].tolist() == [1.0, 1.0] and kc["censored"].tolist() == [0, 6]


def test_medians_equal_lifelines_and_a_median_not_reached_is_said_so():
    e = _observed()
    summary = survival_by_group(TIMES, e, GROUPS, ["a", "b", "c"])
    for row in summary.to_dict("records"):
        sel = GROUPS == row["model"]
        ref = KaplanMeierFitter().fit(TIMES[sel], e[sel])
        lo, hi = median_survival_times(ref.confidence_interval_).to_numpy(float).ravel()
        for got, want in ((row["median"], ref.median_survival_time_),
                          (row["median_ci_low"], lo), (row["median_ci_high"], hi)):
            assert (math.isnan(got) and math.isinf(want)) or got == pytest.approx(want)
        assert row["rmst"] == pytest.approx(restricted_mean_survival_time(ref, t=T))
        assert row["rmst_horizon"] == T
    a, b, c = (summary.set_index("model").loc[m] for m in "abc")
    assert a["median"] == 12.0  # by hand: S(8) = 2/3 > 1/2, S(12) = 1/3 <= 1/2
    assert b["median"] == 40.0  # S(4) = 2/3, S(40) = 1/3
    assert not c["median_reached"] and math.isnan(c["median"]) and c["events"] == 0
    assert fmt_time(c["median"], c["horizon"], c["median_reached"]) == "not reached (> 120)"
    assert median_time(TIMES[GROUPS == "c"], e[GROUPS == "c"]).median == math.inf
    assert restricted_mean(TIMES[GROUPS == "c"], e[GROUPS == "c"], T) == pytest.approx(T)


def _hand_logrank(t: np.ndarray, e: np.ndarray, g: np.ndarray, a: str) -> float:
    """The two-group log-rank chi-squared, (O - E)^2 / V summed over the event times."""
    o_minus_e, var = 0.0, 0.0
    for time in np.unique(t[e]):
        at_risk = t >= time
        n, n1 = at_risk.sum(), (at_risk & (g == a)).sum()
        d = (e & (t == time)).sum()
        d1 = (e & (t == time) & (g == a)).sum()
        o_minus_e += d1 - d * n1 / n
        var += d * (n1 / n) * (1 - n1 / n) * (n - d) / (n - 1) if n > 1 else 0.0
    return o_minus_e ** 2 / var


def test_logrank_equals_lifelines_with_a_model_never_reaching_its_event():
    e = _observed()
    test = logrank(TIMES, e, GROUPS)
    ref = multivariate_logrank_test(TIMES, GROUPS, e)
    assert test.stat == pytest.approx(ref.test_statistic) and test.p == pytest.approx(ref.p_value)
    assert test.df == 2 and test.k == 3 and test.events == int(e.sum())
    assert math.isfinite(test.stat) and test.p < 0.05  # c, all censored, still counts
    pairs = pairwise_logrank(TIMES, e, GROUPS, ["a", "b", "c"])
    assert list(zip(pairs["model_a"], pairs["model_b"], strict=True)) == [
        ("a", "b"), ("a", "c"), ("b", "c")]
    summary = pairwise_logrank_test(TIMES, GROUPS, e).summary
    for row in pairs.to_dict("records"):
        want = summary.loc[(row["model_a"], row["model_b"])]
        assert row["stat"] == pytest.approx(want["test_statistic"])
        assert row["p"] == pytest.approx(want["p"])
        sel = np.isin(GROUPS, [row["model_a"], row["model_b"]])
        assert row["stat"] == pytest.approx(_hand_logrank(TIMES[sel], e[sel], GROUPS[sel],
                                                          row["model_a"]))
    np.testing.assert_allclose(pairs["p_holm"], multipletests(pairs["p"], method="holm")[1])
    # Holm by hand: the smallest p times 3, the next times 2 (monotone), the largest alone.
    p = np.sort(pairs["p"].to_numpy())
    hand = np.minimum(1, np.maximum.accumulate(p * [3, 2, 1]))
    np.testing.assert_allclose(np.sort(pairs["p_holm"].to_numpy()), hand)
    # A single model: nothing to compare, no exception; no event at all: lifelines' 0 and 1.
    one = logrank(TIMES[:6], e[:6], GROUPS[:6])
    assert one.k == 1 and math.isnan(one.p) and pairwise_logrank(TIMES[:6], e[:6],
                                                                 GROUPS[:6]).empty
    none = logrank(np.full(4, T), np.zeros(4, bool), np.array(list("aabb")))
    assert none.stat == 0.0 and none.p == pytest.approx(1.0) and none.events == 0


def test_trial_lengths_come_from_the_cells_configuration():
    frame = pd.DataFrame({"key": ["goal/metric/N=25/0", "goal/metric/N=25/1", "x/y/0"],
                          "L": [3.0, 120.0, 5.0]})
    out = with_trial_lengths(frame, {"goal/metric/N=25": '{"steps": 120, "N": 25}'})
    assert out["steps"].tolist()[:2] == [120.0, 120.0] and math.isnan(out["steps"].iloc[2])
    assert "steps" not in frame.columns
    with_steps = frame.assign(steps=50)
    assert with_trial_lengths(with_steps, {}) is with_steps


def _frame(task: str, metric: str, medians: dict[str, float], seed: int = 3) -> pd.DataFrame:
    """Exponential times per model, censored at T = 120 (the trial length, ``steps``)."""
    rng = np.random.default_rng(seed)
    rows = []
    for model, median in medians.items():
        for rep in range(12):
            t = float(np.floor(rng.exponential(median / math.log(2)))) if median else T
            rows.append({"key": f"{task}/{model}/{rep}", "task": task, "model": model,
                         "status": "done", "replicate": rep, "seed": rep, "steps": T,
                         metric: min(t, T), "PR": float(rng.normal(50, 5))})
    return pd.DataFrame(rows)


@pytest.mark.parametrize(("task", "metric", "best", "medians"), [
    ("goal", "L", "visual", {"metric": 60.0, "visual": 8.0, "topological": 0.0}),  # lower better
    ("avoid", "TCAP", "topological", {"metric": 10.0, "visual": 25.0, "topological": 0.0}),
])
def test_a_censored_primary_metric_is_recommended_by_the_log_rank_test(tmp_path, task, metric,
                                                                       best, medians):
    frame = _frame(task, metric, medians)
    tables = analyze_frame(frame, tmp_path / "rep", metrics=[metric, "PR"],
                           primary={task: metric}, figures=(metric == "L"))
    rec = tables["recommendation"].iloc[0]
    surv = tables["survival"].set_index("model")
    pairs = tables["logrank_pairs"]
    assert rec["posthoc"] == LOGRANK and rec["best"] == best
    # The runner-up: the next median in the metric's direction (not reached = beyond T).
    order = sorted(medians, key=lambda m: medians[m] or math.inf,
                   reverse=metric == "TCAP")
    assert rec["runner_up"] == order[1]
    hit = pairs[[{a, b} == {best, order[1]}
                 for a, b in zip(pairs["model_a"], pairs["model_b"], strict=True)]]
    assert len(hit) == 1 and rec["p"] == pytest.approx(hit["p_holm"].iloc[0])
    assert rec["omnibus_p"] == pytest.approx(tables["logrank"]["p"].iloc[0])
    assert rec["significant"] == bool(rec["p"] < 0.05)
    if metric == "L":
        assert rec["best_median"] == surv.loc["visual", "median"]
    else:  # the best never reaches its median: not reached, shown so
        assert not surv.loc["topological", "median_reached"]
        assert math.isnan(rec["best_median"]) and rec["horizon"] == T
    # No ANOVA, no rank test, no assumption check, no descriptives of a censored time.
    for name in ("anova", "kruskal", "assumptions", "descriptive", "posthoc", "two_way"):
        assert not (tables[name]["metric"] == metric).any(), name
    assert (tables["anova"]["metric"] == "PR").any()  # the other metric keeps its ANOVA
    md = (tmp_path / "rep" / "report.md").read_text()
    assert "Log-rank test of equal curves" in md and "Pairwise log-rank tests" in md
    assert "Not ranked" not in md
    if metric == "TCAP":
        assert "median not reached (> 120)" in md  # the recommendation's value
    else:
        kinds = tables["figures"].set_index("metric")["kind"]
        assert kinds.get("L") == "kaplan-meier" and (tmp_path / "rep" / "figures" /
                                                    f"{task}__L__km.png").is_file()
    assert not re.search(r"\bnan\b|\binf\b", md, re.IGNORECASE)


def test_the_figure_is_written(tmp_path):
    e = _observed()
    curves = [(g, kaplan_meier(TIMES[GROUPS == g], e[GROUPS == g])) for g in "abc"]
    width = plot_survival(curves, {"a": "#4C72B0", "b": "#DD8452", "c": "#55A868"},
                          "title", "L: time to inform all (iterations)", tmp_path / "km.png",
                          ("png", "svg"), 60, horizon=T)
    assert width > 0 and (tmp_path / "km.png").stat().st_size > 1000
    assert "censored trials" in (tmp_path / "km.svg").read_text()


def test_the_golden_report_shows_no_nan_anywhere(golden_numbers):
    rep, tables = golden_numbers
    files = [rep / "report.md", rep / "report.html", *sorted((rep / "tables").glob("*.csv")),
             *sorted((rep / "tables").glob("*.tex"))]
    assert len(files) > 10
    for path in files:
        text = path.read_text(encoding="utf-8")
        assert not re.search(r"\bnan\b", text, re.IGNORECASE), path.name
    md = files[0].read_text(encoding="utf-8")
    assert DASH in md and "not computable (" in md  # undefined statistics, with the reason
    # Goal's L: every trial censored at the trial length (120): median not reached, no ANOVA.
    assert "not reached (> 120)" in md
    assert not ((tables["anova"]["task"] == "goal") & (tables["anova"]["metric"] == "L")).any()
    row = tables["logrank"].set_index(["task", "metric"]).loc[("goal", "L")]
    assert row["events"] == 0 and row["p"] == pytest.approx(1.0)
