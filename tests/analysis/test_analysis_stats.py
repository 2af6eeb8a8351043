"""Statistics of swarmcomm.analysis.stats against scipy and hand computations."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats as sps

from swarmcomm.analysis.stats import (
    describe_by_model,
    detect_factors,
    one_way_anova,
    ordered_models,
    two_way_anova,
)


def _groups(rng: np.random.Generator, sizes: list[int], shifts: list[float]):
    values = np.concatenate([rng.normal(s, 1.0, n) for n, s in zip(sizes, shifts)])
    labels = np.concatenate([[f"g{i}"] * n for i, n in enumerate(sizes)])
    return values, labels


@pytest.mark.parametrize("seed", range(5))
def test_one_way_equals_scipy_f_oneway(seed):
    rng = np.random.default_rng(seed)
    y, g = _groups(rng, [7, 12, 9, 15], [0.0, 0.4, -0.2, 0.9])
    res = one_way_anova(y, g)
    ref = sps.f_oneway(*[y[g == k] for k in np.unique(g)])
    assert res.F == pytest.approx(ref.statistic, rel=1e-10)
    assert res.p == pytest.approx(ref.pvalue, rel=1e-8)
    assert (res.df_between, res.df_within, res.n, res.k) == (3, 39, 43, 4)
    grand = y.mean()
    ss_b = sum(len(y[g == k]) * (y[g == k].mean() - grand) ** 2 for k in np.unique(g))
    assert res.eta_sq == pytest.approx(ss_b / np.sum((y - grand) ** 2), rel=1e-10)


def test_one_way_degenerate_cases_give_nan():
    single = one_way_anova(np.array([1.0, 2.0, 3.0]), np.array(["a"] * 3))
    assert math.isnan(single.F) and math.isnan(single.p) and single.k == 1
    flat = one_way_anova(np.full(6, 2.5), np.array(list("aabbcc")))
    assert math.isnan(flat.F) and math.isnan(flat.p) and math.isnan(flat.eta_sq)
    exact = one_way_anova(np.array([1.0, 1.0, 2.0, 2.0]), np.array(list("aabb")))
    assert math.isnan(exact.F) and exact.eta_sq == pytest.approx(1.0)
    no_df = one_way_anova(np.array([1.0, 2.0]), np.array(["a", "b"]))
    assert math.isnan(no_df.F) and math.isnan(no_df.mse)
    empty = one_way_anova(np.zeros(0), np.zeros(0, dtype=str))
    assert empty.n == 0 and math.isnan(empty.F)


def test_one_way_false_positive_rate_near_alpha():
    rng = np.random.default_rng(12345)
    n_sets, hits = 400, 0
    for _ in range(n_sets):
        y, g = _groups(rng, [15, 15, 15, 15], [0.0, 0.0, 0.0, 0.0])
        hits += one_way_anova(y, g).p < 0.05
    assert 0.02 <= hits / n_sets <= 0.09


def _balanced_two_way(rng: np.random.Generator):
    models, levels, reps = ["metric", "visual", "topological"], ["10", "20"], 4
    effect = {("metric", "10"): 0.0, ("metric", "20"): 1.0, ("visual", "10"): 0.5,
              ("visual", "20"): -0.5, ("topological", "10"): 2.0, ("topological", "20"): 2.5}
    rows = [(m, lv, effect[m, lv] + rng.normal())
            for m in models for lv in levels for _ in range(reps)]
    return pd.DataFrame(rows, columns=["model", "level", "y"]), len(models), len(levels), reps


def test_two_way_equals_hand_computed_balanced_example():
    frame, a, b, r = _balanced_two_way(np.random.default_rng(7))
    y = frame["y"].to_numpy()
    grand = y.mean()
    m_mean = frame.groupby("model")["y"].mean()
    l_mean = frame.groupby("level")["y"].mean()
    cell = frame.groupby(["model", "level"])["y"].transform("mean").to_numpy()
    mi = frame["model"].map(m_mean).to_numpy()
    lj = frame["level"].map(l_mean).to_numpy()
    ss_a = b * r * np.sum((m_mean - grand) ** 2)
    ss_b = a * r * np.sum((l_mean - grand) ** 2)
    ss_ab = np.sum((cell - mi - lj + grand) ** 2)  # summed over observations = r * sum over cells
    ss_e = np.sum((y - cell) ** 2)
    df_a, df_b, df_ab, df_e = a - 1, b - 1, (a - 1) * (b - 1), a * b * (r - 1)
    mse = ss_e / df_e
    f_ab = ss_ab / df_ab / mse
    res = two_way_anova(y, frame["model"].to_numpy(), frame["level"].to_numpy())
    assert res["F_interaction"] == pytest.approx(f_ab, rel=1e-9)
    assert res["df_interaction"] == df_ab and res["df_resid"] == df_e
    assert res["p_interaction"] == pytest.approx(sps.f.sf(f_ab, df_ab, df_e), rel=1e-8)
    assert res["partial_eta_sq_interaction"] == pytest.approx(ss_ab / (ss_ab + ss_e), rel=1e-9)
    assert res["F_factor"] == pytest.approx(ss_b / df_b / mse, rel=1e-9)
    assert res["partial_eta_sq_factor"] == pytest.approx(ss_b / (ss_b + ss_e), rel=1e-9)
    assert res["F_model"] == pytest.approx(ss_a / df_a / mse, rel=1e-9)
    assert (res["n"], res["n_models"], res["n_levels"], res["note"]) == (24, 3, 2, "")


def test_two_way_incomplete_crossing_and_degenerate_cases():
    frame, *_ = _balanced_two_way(np.random.default_rng(3))
    extra = pd.DataFrame({"model": ["visual"] * 3, "level": ["30"] * 3, "y": [1.0, 2.0, 3.0]})
    frame = pd.concat([frame, extra], ignore_index=True)
    res = two_way_anova(frame["y"].to_numpy(), frame["model"].to_numpy(),
                        frame["level"].to_numpy())
    # only visual was seen at level 30: metric and topological drop out, one model is left
    assert math.isnan(res["F_interaction"]) and "dropped" in res["note"]
    one_level = two_way_anova(np.arange(6.0), np.array(list("aabbcc")), np.array(["x"] * 6))
    assert math.isnan(one_level["F_interaction"]) and one_level["n_levels"] == 1
    flat = two_way_anova(np.ones(8), np.array(list("aabbaabb")), np.array(list("xxxxyyyy")))
    assert math.isnan(flat["F_interaction"]) and math.isnan(flat["p_interaction"])
    empty = two_way_anova(np.zeros(0), np.zeros(0, dtype=str), np.zeros(0, dtype=str))
    assert math.isnan(empty["F_interaction"]) and empty["n"] == 0


def test_describe_by_model():
    y = np.array([1.0, 2.0, 3.0, 10.0, 20.0, 5.0])
    g = np.array(["visual", "visual", "visual", "metric", "metric", "mine"])
    d = describe_by_model(y, g)
    assert d["model"].tolist() == ["metric", "visual", "mine"]
    assert d["n"].tolist() == [2, 3, 1]
    assert d["mean"].tolist() == pytest.approx([15.0, 2.0, 5.0])
    assert d["sd"].iloc[0] == pytest.approx(np.std([10.0, 20.0], ddof=1))
    assert math.isnan(d["sd"].iloc[2])
    assert d["median"].tolist() == pytest.approx([15.0, 2.0, 5.0])


def test_detect_factors():
    frame = pd.DataFrame({
        "key": list("abcdef"), "task": ["t"] * 6, "model": ["metric"] * 6, "seed": range(6),
        "N": [50, 50, 100, 100, 200, 200], "r_r": [10.0] * 6, "d_vis": [np.nan] * 6,
        "t_start": np.linspace(0, 1, 6), "PF": [1.0, 2, 3, 4, 5, 6], "swarming": ["a", "b"] * 3,
    })
    factors, skipped = detect_factors(frame, ["PF"], max_levels=5)
    assert factors == ["N", "swarming"]
    assert skipped == ["t_start"]


def test_ordered_models():
    assert ordered_models(["zeta", "delaunay", "metric", "alpha", "topological", "visual"]) == [
        "metric", "visual", "topological", "delaunay", "alpha", "zeta"]
