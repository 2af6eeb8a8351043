"""What one analysis run carries from section to section: its options, the rows of every result
table and what the recommendation needs from each task's primary metric.

:data:`TABLE_COLUMNS` is the one list of the report's tables and their columns (each written as
``tables/NAME.csv``).
"""

from __future__ import annotations

import math
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from swarmcomm.analysis.assumptions import Assumptions
from swarmcomm.analysis.nonparametric import KruskalResult
from swarmcomm.analysis.stats import OneWayResult
from swarmcomm.analysis.survival import LogRankResult

__all__ = ["TABLE_COLUMNS", "Context", "MetricResult", "SurvivalResult", "significant"]


#: Columns of every table :func:`~swarmcomm.analysis.report.analyze_frame` returns.
TABLE_COLUMNS: dict[str, list[str]] = {
    "trials": ["task", "rows", "done", "left_out", "left_out_by_status", "other_n_top",
               "factors", "skipped_columns", "metrics"],
    "descriptive": ["task", "metric", "model", "n", "mean", "sd", "median", "mean_rank",
                    "letters", "ref_mean", "ref_sd"],
    "anova": ["task", "metric", "n", "k", "F", "df_between", "df_within", "p", "eta_sq", "mse",
              "significant"],
    "posthoc": ["task", "metric", "method", "model_a", "model_b", "mean_a", "mean_b", "n_a",
                "n_b", "diff", "se", "stat", "df", "p", "ci_low", "ci_high", "d", "significant"],
    "kruskal": ["task", "metric", "n", "k", "H", "df", "p", "epsilon_sq", "significant"],
    "dunn": ["task", "metric", "adjust", "model_a", "model_b", "mean_rank_a", "mean_rank_b",
             "n_a", "n_b", "p", "significant"],
    "assumptions": ["task", "metric", "n", "levene_W", "levene_p", "equal_variances",
                    "normality_test", "normality_stat", "normality_p", "skew",
                    "excess_kurtosis", "normal_residuals"],
    "two_way": ["task", "metric", "factor", "n", "n_models", "n_levels", "F_interaction",
                "df_interaction", "df_resid", "p_interaction", "partial_eta_sq_interaction",
                "F_factor", "df_factor", "p_factor", "partial_eta_sq_factor", "F_model",
                "p_model", "note"],
    "n_top": ["task", "metric", "levels", "n", "F", "df_between", "df_within", "p", "eta_sq",
              "significant", "means", "note"],
    "recommendation": ["task", "metric", "posthoc", "best", "best_mean", "best_n", "runner_up",
                       "runner_up_mean", "runner_up_n", "diff", "stat", "df", "p", "omnibus_F",
                       "omnibus_p", "omnibus_significant", "significant", "rank_best",
                       "rank_runner_up", "kruskal_p", "dunn_p", "rank_significant", "agree",
                       "best_median", "runner_up_median", "horizon", "note"],
    "survival": ["task", "metric", "model", "n", "events", "censored", "median",
                 "median_ci_low", "median_ci_high", "median_reached", "horizon", "rmst",
                 "rmst_horizon"],
    "logrank": ["task", "metric", "n", "k", "events", "stat", "df", "p", "significant",
                "note"],
    "logrank_pairs": ["task", "metric", "model_a", "model_b", "n_a", "n_b", "events_a",
                      "events_b", "stat", "p", "p_holm", "significant"],
    "sweeps": ["task", "metric", "parameter", "model", "level", "n", "mean", "sd", "se", "df",
               "t", "ci_low", "ci_high", "confidence"],
    "figures": ["task", "metric", "kind", "factor", "path", "n", "left_out"],
}


def significant(p: float, alpha: float) -> bool:
    """``p < alpha``, False for an undefined p."""
    return bool(math.isfinite(p) and p < alpha)


@dataclass(frozen=True)
class MetricResult:
    """Every statistic of one task x metric, for the recommendation and the document.

    Attributes
    ----------
    desc : pandas.DataFrame
        Descriptives per model (``model, n, mean, sd, median, mean_rank, letters``).
    aov : OneWayResult
        The one-way ANOVA.
    pairs : pandas.DataFrame
        Every pair by the chosen post-hoc method, shown or not (LSD unprotected when the
        omnibus test fails; the recommendation then says so).
    kruskal : KruskalResult
        The Kruskal-Wallis test.
    dunn : pandas.DataFrame
        Dunn's test of every pair (the ``--posthoc`` family's adjustment).
    sub : pandas.DataFrame
        The compared trials with a value of the metric.
    posthoc_shown : bool
        Whether the post-hoc table is reported (Fisher's LSD only after a significant F).
    letters : dict of str to str
        The compact letter display per model.
    checks : Assumptions
        Levene and residual normality.
    equal_variances, normal_residuals : bool or None
        Their verdicts at alpha (None: undefined).
    two_way : list of dict
        One two-way ANOVA per factor (the rows of the ``two_way`` table).
    n_top : dict or None
        The n_top test's row, with its ANOVA under ``aov`` (None: no topological trial).
    """

    desc: pd.DataFrame
    aov: OneWayResult
    pairs: pd.DataFrame
    kruskal: KruskalResult
    dunn: pd.DataFrame
    sub: pd.DataFrame
    posthoc_shown: bool
    letters: dict[str, str]
    checks: Assumptions
    equal_variances: bool | None
    normal_residuals: bool | None
    two_way: list[dict]
    n_top: dict | None


@dataclass(frozen=True)
class SurvivalResult:
    """The survival analysis of one task x censored metric (docs/model.md section 7.1).

    Attributes
    ----------
    sub : pandas.DataFrame
        The compared trials with a value of the metric.
    observed : numpy.ndarray of bool, shape (n,)
        Per row of ``sub``: True for an event, False for a time censored at the trial length.
    summary : pandas.DataFrame
        Per model (:func:`~swarmcomm.analysis.survival.survival_by_group`): trials, events, the
        median with its interval (NaN: not reached), ``horizon`` and the restricted mean.
    curves : list of (str, pandas.DataFrame)
        Each model's Kaplan-Meier table (:func:`~swarmcomm.analysis.survival.kaplan_meier`).
    logrank : LogRankResult
        The log-rank test across the models.
    pairs : pandas.DataFrame
        Every pair's log-rank test, Holm-adjusted ``p_holm``.
    unknown_length : int
        Trials whose length (``steps``) is unknown, counted as events.
    """

    sub: pd.DataFrame
    observed: np.ndarray
    summary: pd.DataFrame
    curves: list[tuple[str, pd.DataFrame]]
    logrank: LogRankResult
    pairs: pd.DataFrame
    unknown_length: int


@dataclass
class Context:
    """Options and shared state of one analysis run."""

    out_dir: Path
    n_top: int
    alpha: float
    metrics: list[str]
    excluded: list[str]
    reference: pd.DataFrame | None
    models: list[str]
    colors: dict[str, str]
    formats: tuple[str, ...] = ("png",)
    dpi: int = 200
    posthoc: str = "lsd"
    #: Whether figures are drawn (False: no figure, no figure block, an empty figures table).
    figures: bool = True
    #: Task -> the primary metric a campaign file chose (the others rank on their declared one).
    primary: dict[str, str] = field(default_factory=dict)
    rows: dict[str, list[dict]] = field(default_factory=lambda: defaultdict(list))
    results: dict[tuple[str, str], MetricResult] = field(default_factory=dict)
    #: The censored metrics' survival analyses, by (task, metric).
    survival: dict[tuple[str, str], SurvivalResult] = field(default_factory=dict)

    @property
    def shown(self) -> str:
        """The format the report links (PNG when written: browsers show it everywhere)."""
        return "png" if "png" in self.formats else self.formats[0]

    @property
    def dunn_adjust(self) -> str | None:
        """Dunn's adjustment: none beside Fisher's LSD (both protected by their omnibus
        test), Holm's beside the methods that control the familywise error themselves."""
        return None if self.posthoc == "lsd" else "holm"

    def add(self, table: str, row: dict) -> None:
        """Append one row to a result table."""
        self.rows[table].append(row)

    def frame(self, table: str) -> pd.DataFrame:
        """One result table so far, with its documented columns."""
        return pd.DataFrame(self.rows.get(table, []), columns=TABLE_COLUMNS[table])

    def tables(self) -> dict[str, pd.DataFrame]:
        """Return every result table as a DataFrame with its documented columns."""
        return {name: self.frame(name) for name in TABLE_COLUMNS}
