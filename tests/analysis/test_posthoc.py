"""Post-hoc comparisons, Kruskal-Wallis/Dunn and the assumption checks against the libraries
(scikit-posthocs, statsmodels, scipy) and the textbook formulas, on fixed data sets."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
import scikit_posthocs as sp
from scipy import stats as sps
from statsmodels.stats.multicomp import pairwise_tukeyhsd
from statsmodels.stats.multitest import multipletests

from swarmcomm.analysis.assumptions import check_assumptions
from swarmcomm.analysis.nonparametric import dunn, kruskal_wallis
from swarmcomm.analysis.posthoc import POSTHOC_METHODS, pairwise
from swarmcomm.analysis.stats import one_way_anova

ORDER = ["metric", "visual", "topological"]


def _data(seed: int = 3) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    y = np.concatenate([rng.normal(0, 1, 30), rng.normal(0.6, 1.6, 25), rng.normal(1, 0.8, 40)])
    g = np.array(["metric"] * 30 + ["visual"] * 25 + ["topological"] * 40)
    return y, g


def _frame(y, g):
    return pd.DataFrame({"y": y, "g": g})


def test_lsd_equals_textbook_formula():
    data = {"metric": [1.0, 2.0, 3.0], "visual": [4.0, 5.0, 6.0, 7.0],
            "topological": [2.0, 2.0, 3.5]}
    y = np.concatenate(list(data.values()))
    g = np.concatenate([[k] * len(v) for k, v in data.items()])
    n, k = len(y), len(data)
    mse = sum(np.sum((np.array(v) - np.mean(v)) ** 2) for v in data.values()) / (n - k)
    assert one_way_anova(y, g).mse == pytest.approx(mse)
    table = pairwise(y, g, "lsd")
    # order follows the built-in model order: metric, visual, topological
    assert list(zip(table.model_a, table.model_b)) == [
        ("metric", "visual"), ("metric", "topological"), ("visual", "topological")]
    for row in table.itertuples():
        a, b = np.array(data[row.model_a]), np.array(data[row.model_b])
        se = math.sqrt(mse * (1 / a.size + 1 / b.size))
        t = (a.mean() - b.mean()) / se
        assert row.stat == pytest.approx(t, rel=1e-12)
        assert row.p == pytest.approx(2 * sps.t.sf(abs(t), n - k), rel=1e-10)
        half = sps.t.ppf(0.975, n - k) * se
        assert (row.ci_low, row.ci_high) == pytest.approx((row.diff - half, row.diff + half))
        assert row.d == pytest.approx((a.mean() - b.mean()) / math.sqrt(mse))


def test_lsd_and_holm_against_scikit_posthocs_and_statsmodels():
    y, g = _data()
    lsd = pairwise(y, g, "lsd", order=ORDER)
    ref = sp.posthoc_lsd(_frame(y, g), val_col="y", group_col="g")
    for row in lsd.itertuples():
        assert row.p == pytest.approx(ref.loc[row.model_a, row.model_b], rel=1e-12)
    holm = pairwise(y, g, "holm", order=ORDER)
    adjusted = multipletests(lsd["p"].to_numpy(), method="holm")[1]
    assert holm["p"].to_numpy() == pytest.approx(adjusted, rel=1e-12)
    # Bonferroni intervals: wider than the unadjusted ones
    assert (holm["ci_high"] - holm["ci_low"] > lsd["ci_high"] - lsd["ci_low"]).all()


def test_tukey_against_statsmodels():
    y, g = _data()
    ours = pairwise(y, g, "tukey", order=ORDER)
    ref = pairwise_tukeyhsd(y, g, alpha=0.05)
    table = pd.DataFrame(ref.summary().data[1:], columns=ref.summary().data[0])
    for row in ours.itertuples():
        hit = table[(table.group1 == row.model_a) & (table.group2 == row.model_b)]
        sign = -1.0  # statsmodels' meandiff is mean(group2) - mean(group1)
        if hit.empty:
            hit, sign = table[(table.group1 == row.model_b) & (table.group2 == row.model_a)], 1
        # the summary rounds to 4 decimals; the exact values:
        assert row.diff == pytest.approx(sign * float(hit.meandiff.iloc[0]), abs=1e-4)
        assert row.p == pytest.approx(float(hit["p-adj"].iloc[0]), abs=1e-4)
        lo, hi = sorted((sign * float(hit.lower.iloc[0]), sign * float(hit.upper.iloc[0])))
        assert (row.ci_low, row.ci_high) == pytest.approx((lo, hi), abs=1e-4)
    exact = sps.tukey_hsd(*[y[g == m] for m in ORDER])
    assert ours.loc[0, "p"] == pytest.approx(exact.pvalue[0, 1], rel=1e-12)


def test_games_howell_against_scikit_posthocs_and_welch_formula():
    y, g = _data()
    ours = pairwise(y, g, "games-howell", order=ORDER)
    ref = sp.posthoc_games_howell(_frame(y, g), val_col="y", group_col="g")
    for row in ours.itertuples():
        a, b = y[g == row.model_a], y[g == row.model_b]
        va, vb = a.var(ddof=1) / a.size, b.var(ddof=1) / b.size
        df = (va + vb) ** 2 / (va ** 2 / (a.size - 1) + vb ** 2 / (b.size - 1))
        q = (a.mean() - b.mean()) / math.sqrt(va + vb) * math.sqrt(2)
        assert row.p == pytest.approx(ref.loc[row.model_a, row.model_b], rel=1e-10)
        assert row.p == pytest.approx(sps.studentized_range.sf(abs(q), 3, df), rel=1e-8)
        assert (row.stat, row.df) == pytest.approx((q, df))
        assert row.ci_low < row.diff < row.ci_high


@pytest.mark.parametrize("method", POSTHOC_METHODS)
def test_every_method_undefined_without_error_variance(method):
    y = np.array([1.0, 1.0, 2.0, 2.0, 3.0, 3.0])
    g = np.array(list("aabbcc"))
    table = pairwise(y, g, method)
    assert len(table) == 3 and table["p"].isna().all() and table["ci_low"].isna().all()
    assert table["diff"].notna().all()


def test_unknown_method_is_refused():
    with pytest.raises(ValueError, match="post-hoc"):
        pairwise(np.arange(4.0), np.array(list("aabb")), "scheffe")


def test_kruskal_and_dunn_against_scipy_and_scikit_posthocs():
    y, g = _data()
    y = np.round(y, 1)  # ties: both tests tie-correct
    kw = kruskal_wallis(y, g)
    ref = sps.kruskal(*[y[g == m] for m in ORDER])
    assert (kw.H, kw.p) == pytest.approx((ref.statistic, ref.pvalue), rel=1e-12)
    assert kw.epsilon_sq == pytest.approx(ref.statistic / (len(y) - 1))
    for adjust in (None, "holm"):
        table = dunn(y, g, adjust, order=ORDER)
        lib = sp.posthoc_dunn(_frame(y, g), val_col="y", group_col="g", p_adjust=adjust)
        for row in table.itertuples():
            assert row.p == pytest.approx(lib.loc[row.model_a, row.model_b], rel=1e-12)
    # Dunn's z by hand (tie-corrected), unadjusted
    ranks = sps.rankdata(y)
    n = len(y)
    _, counts = np.unique(y, return_counts=True)
    tie = np.sum(counts ** 3 - counts) / (12 * (n - 1))
    table = dunn(y, g, None, order=ORDER)
    for row in table.itertuples():
        ra, rb = ranks[g == row.model_a], ranks[g == row.model_b]
        se = math.sqrt((n * (n + 1) / 12 - tie) * (1 / ra.size + 1 / rb.size))
        z = (ra.mean() - rb.mean()) / se
        assert row.p == pytest.approx(2 * sps.norm.sf(abs(z)), rel=1e-10)
        assert row.mean_rank_a == pytest.approx(ra.mean())


def test_rank_tests_undefined_when_all_tied():
    y, g = np.full(6, 2.0), np.array(list("aabbcc"))
    assert math.isnan(kruskal_wallis(y, g).p)
    assert dunn(y, g)["p"].isna().all()


def test_assumptions_against_scipy():
    y, g = _data()
    res = check_assumptions(y, g)
    lev = sps.levene(*[y[g == m] for m in np.unique(g)], center="median")
    assert (res.levene_W, res.levene_p) == pytest.approx((lev.statistic, lev.pvalue))
    resid = y - pd.Series(y).groupby(g).transform("mean").to_numpy()
    sw = sps.shapiro(resid)
    assert res.normality_test == "Shapiro-Wilk"
    assert (res.normality_stat, res.normality_p) == pytest.approx((sw.statistic, sw.pvalue))
    assert res.skew == pytest.approx(sps.skew(resid))
    rng = np.random.default_rng(0)
    big = check_assumptions(rng.exponential(1.0, 6000), np.repeat(["a", "b", "c"], 2000))
    assert big.normality_test == "D'Agostino-Pearson" and big.normality_p < 1e-6
    assert big.skew > 1.5  # the exponential's skewness is 2


def test_assumptions_degenerate():
    res = check_assumptions(np.array([1.0, 1.0, 2.0, 2.0]), np.array(list("aabb")))
    assert res.normality_test == "" and math.isnan(res.normality_p)
    single = check_assumptions(np.array([1.0, 2.0, 4.0]), np.array(["a"] * 3))
    assert math.isnan(single.levene_p) and single.normality_test == "Shapiro-Wilk"
