"""Statistics of a results table: descriptives, one-way ANOVA, two-way ANOVA.

Pairwise comparisons are in :mod:`~swarmcomm.analysis.posthoc`, the rank tests in
:mod:`~swarmcomm.analysis.nonparametric` and the checks of the ANOVA's assumptions in
:mod:`~swarmcomm.analysis.assumptions`.

Every function here takes plain arrays (or a small frame) and returns numbers or a
:class:`pandas.DataFrame`; none of them reads or writes files. Degenerate inputs (a single
group, zero variance, no residual degrees of freedom, an incomplete model x factor crossing)
give NaN statistics, never an exception.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass

import numpy as np
import pandas as pd
from scipy import stats as sps

from swarmcomm.tasks.base import TASKS, get_task, metric_catalog, task_order
from swarmcomm.tasks.base import names as task_names

__all__ = [
    "default_metrics",
    "diagnostic_metrics",
    "higher_is_better",
    "is_censored",
    "META_COLUMNS",
    "primary_metrics",
    "MODEL_ORDER",
    "MAX_FACTOR_LEVELS",
    "OneWayResult",
    "one_way_anova",
    "two_way_anova",
    "describe_by_model",
    "detect_factors",
    "ordered_models",
    "ordered_tasks",
]


def default_metrics() -> tuple[str, ...]:
    """Metric columns analysed by default: every declared metric
    (:func:`swarmcomm.tasks.base.metric_catalog`, docs/model.md section 6) except the
    diagnostics (OVL), whose extreme the report states instead."""
    return tuple(name for name, m in metric_catalog().items() if not m.diagnostic)


def diagnostic_metrics() -> frozenset[str]:
    """Declared metrics that check the simulation rather than measure the swarm."""
    return frozenset(name for name, m in metric_catalog().items() if m.diagnostic)


def primary_metrics(chosen: Mapping[str, str] | None = None) -> dict[str, str]:
    """Task -> its primary metric: the one ``chosen`` names (a campaign file's choice, stored in
    its database), else the declared one (``Task.primary``), for every registered task and every
    combination built so far (docs/model.md section 5.8)."""
    out = {t: get_task(t).primary for t in task_names() + TASKS.combinations()
           if get_task(t).primary}
    return out | dict(chosen or {})


def higher_is_better(metric: str) -> bool:
    """Direction of a metric for ranking models (declared; higher when undeclared)."""
    m = metric_catalog().get(metric)
    return True if m is None or m.higher_is_better is None else m.higher_is_better


def is_censored(metric: str) -> bool:
    """Whether a metric is a time set to the trial length when its event never happens
    (declared ``censored``: right-censored, analysed by
    :mod:`~swarmcomm.analysis.survival`, docs/model.md section 7.1); False when undeclared."""
    m = metric_catalog().get(metric)
    return bool(m is not None and getattr(m, "censored", False))


#: Columns of a results table that describe a trial rather than configure it.
META_COLUMNS: tuple[str, ...] = (
    "key", "task", "model", "n_top", "replicate", "seed", "status", "wall_time", "error",
)

#: Display order of the built-in communication models (user models follow, sorted).
MODEL_ORDER: tuple[str, ...] = ("metric", "visual", "topological", "delaunay")

#: Display order of the built-in tasks (user tasks follow, sorted).

#: A column with more distinct values than this within a task is not treated as a factor
#: (it is a continuous quantity, not a level of the experiment design).
MAX_FACTOR_LEVELS: int = 12


@dataclass(frozen=True)
class OneWayResult:
    """A one-way ANOVA.

    Attributes
    ----------
    F, p : float
        F statistic and its p-value (NaN when undefined).
    df_between, df_within : float
        Numerator (k - 1) and denominator (n - k) degrees of freedom.
    eta_sq : float
        Eta squared, SS_between / SS_total (NaN when SS_total is zero).
    mse : float
        Pooled error term SS_within / df_within, the denominator of Fisher's LSD.
    n, k : int
        Number of observations and of groups.
    """

    F: float
    df_between: float
    df_within: float
    p: float
    eta_sq: float
    mse: float
    n: int
    k: int

    def as_dict(self) -> dict[str, float]:
        """Return the fields as a plain dictionary."""
        return asdict(self)


def _order_key(name: str, order: Sequence[str]) -> tuple[int, str]:
    return (order.index(name), "") if name in order else (len(order), str(name))


def ordered_models(models: Sequence[str]) -> list[str]:
    """Sort model names: the built-in models in :data:`MODEL_ORDER`, then the others by name.

    Parameters
    ----------
    models : sequence of str
        Model names (duplicates are removed).

    Returns
    -------
    list of str
    """
    return sorted({str(m) for m in models}, key=lambda m: _order_key(m, MODEL_ORDER))


def ordered_tasks(tasks: Sequence[str]) -> list[str]:
    """Sort task names by their declared ``Task.order`` (the study's order for its six), then
    by name; unregistered names last.

    Parameters
    ----------
    tasks : sequence of str
        Task names (duplicates are removed).

    Returns
    -------
    list of str
    """
    return task_order(tasks)


def _group_sums(values: np.ndarray, groups: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return the labels, counts and sums of ``values`` per group label."""
    labels, inverse = np.unique(groups, return_inverse=True)
    counts = np.bincount(inverse).astype(float)
    sums = np.bincount(inverse, weights=values)
    return labels, counts, sums


def one_way_anova(values: np.ndarray, groups: np.ndarray) -> OneWayResult:
    """One-way ANOVA of ``values`` by ``groups`` (the classical fixed-effects F test).

    Parameters
    ----------
    values : array_like of float, shape (n,)
        Observations; they must be finite (drop NaN before calling).
    groups : array_like, shape (n,)
        Group label of each observation.

    Returns
    -------
    OneWayResult
        F and p from :func:`scipy.stats.f_oneway`; eta squared and the pooled error term
        (Fisher's LSD's denominator) from the sums of squares. With fewer than two
        groups, no residual degrees of freedom or zero within-group variance, ``F`` and ``p``
        are NaN (and ``mse`` too where it is undefined).
    """
    y = np.asarray(values, dtype=float)
    g = np.asarray(groups)
    n = int(y.size)
    if n == 0:
        return OneWayResult(math.nan, math.nan, math.nan, math.nan, math.nan, math.nan, 0, 0)
    _, inverse = np.unique(g, return_inverse=True)
    counts = np.bincount(inverse).astype(float)
    means = np.bincount(inverse, weights=y) / counts
    k = int(counts.size)
    grand = y.mean()
    ss_between = float(np.sum(counts * (means - grand) ** 2))
    ss_within = float(np.sum((y - means[inverse]) ** 2))
    ss_total = ss_between + ss_within
    df_b, df_w = float(k - 1), float(n - k)
    mse = ss_within / df_w if df_w > 0 else math.nan
    eta_sq = ss_between / ss_total if ss_total > 0 else math.nan
    tiny = n * (1e-12 * float(np.max(np.abs(y)))) ** 2
    if k < 2 or df_w <= 0 or ss_within <= tiny:
        return OneWayResult(math.nan, df_b, df_w, math.nan, eta_sq, mse, n, k)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = sps.f_oneway(*[y[inverse == i] for i in range(k)])
    return OneWayResult(float(res.statistic), df_b, df_w, float(res.pvalue), eta_sq,
                        float(mse), n, k)


_TWO_WAY_KEYS: tuple[str, ...] = (
    "F_model", "p_model", "F_factor", "df_factor", "p_factor", "partial_eta_sq_factor",
    "F_interaction", "df_interaction", "df_resid", "p_interaction", "partial_eta_sq_interaction",
)


def _nan_two_way(note: str, n: int, models: int, levels: int) -> dict[str, float | int | str]:
    out: dict[str, float | int | str] = dict.fromkeys(_TWO_WAY_KEYS, math.nan)
    out.update(n=n, n_models=models, n_levels=levels, note=note)
    return out


def _complete_crossing(model: np.ndarray, level: np.ndarray) -> np.ndarray:
    """Return a mask of the rows whose model was observed at every level of the factor."""
    models, mi = np.unique(model, return_inverse=True)
    levels, li = np.unique(level, return_inverse=True)
    seen = np.zeros((models.size, levels.size), dtype=bool)
    seen[mi, li] = True
    return seen.all(axis=1)[mi]


def _fit_two_way(frame: pd.DataFrame) -> pd.DataFrame:
    """Fit ``y ~ model * level`` and return the type II ANOVA table.

    Both columns are pandas Categoricals, so patsy codes them as categorical factors
    (treatment contrasts, like ``C()``) through its vectorised path.
    """
    import statsmodels.formula.api as smf
    from statsmodels.stats.anova import anova_lm

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        fit = smf.ols("y ~ model * level", data=frame).fit()
        return anova_lm(fit, typ=2)


def two_way_anova(values: np.ndarray, model: np.ndarray, factor: np.ndarray
                  ) -> dict[str, float | int | str]:
    """Model x factor two-way ANOVA (type II sums of squares, factor as categorical).

    Fitted with statsmodels: ``ols("y ~ model * level")`` with both columns categorical,
    then ``anova_lm(typ=2)``.
    Only models observed at every level of the factor take part (an incomplete crossing has
    no estimable interaction); the ``note`` says when some were dropped.

    Parameters
    ----------
    values : array_like of float, shape (n,)
        Observations (finite).
    model : array_like of str, shape (n,)
        Communication model of each observation.
    factor : array_like, shape (n,)
        Factor level of each observation (treated as categorical; numbers or labels).

    Returns
    -------
    dict
        ``F_model, p_model, F_factor, df_factor, p_factor, partial_eta_sq_factor,
        F_interaction, df_interaction, df_resid, p_interaction, partial_eta_sq_interaction``
        (partial eta squared = SS_effect / (SS_effect + SS_residual)), plus ``n``,
        ``n_models``, ``n_levels`` and ``note``. Statistics are NaN in degenerate cases.
    """
    y = np.asarray(values, dtype=float)
    m_codes, m_names = pd.factorize(np.asarray(model), sort=True)
    l_codes, l_names = pd.factorize(np.asarray(factor), sort=True)
    keep = _complete_crossing(m_codes, l_codes) if y.size else np.zeros(0, dtype=bool)
    present = np.unique(m_codes[keep])
    dropped = sorted(str(m_names[i]) for i in set(range(len(m_names))) - set(present.tolist()))
    y, m_codes, l_codes = y[keep], m_codes[keep], l_codes[keep]
    n_models, n_levels = int(present.size), int(np.unique(l_codes).size)
    note = f"dropped (not observed at every level): {', '.join(dropped)}" if dropped else ""
    if n_models < 2 or n_levels < 2:
        return _nan_two_way((note + "; " if note else "") + "fewer than 2 models or levels",
                            int(y.size), n_models, n_levels)
    df_resid = y.size - n_models * n_levels
    if df_resid <= 0 or np.ptp(y) == 0:
        return _nan_two_way((note + "; " if note else "") + "no residual variance",
                            int(y.size), n_models, n_levels)
    frame = pd.DataFrame({
        "y": y,
        "model": pd.Categorical.from_codes(m_codes, m_names).remove_unused_categories(),
        "level": pd.Categorical.from_codes(l_codes, l_names).remove_unused_categories(),
    })
    try:
        table = _fit_two_way(frame)
    except (ValueError, np.linalg.LinAlgError) as exc:  # pragma: no cover - defensive
        return _nan_two_way(f"fit failed: {exc}", int(y.size), n_models, n_levels)
    return _two_way_row(table, int(y.size), n_models, n_levels, note)


def _two_way_row(table: pd.DataFrame, n: int, n_models: int, n_levels: int,
                 note: str) -> dict[str, float | int | str]:
    """Extract the reported quantities from a statsmodels type II ANOVA table."""
    ss_res = float(table.loc["Residual", "sum_sq"])
    names = {"model": "model", "factor": "level", "interaction": "model:level"}

    def _get(term: str, col: str) -> float:
        value = float(table.loc[names[term], col])
        return value if math.isfinite(value) else math.nan

    def _peta(term: str) -> float:
        ss = _get(term, "sum_sq")
        return ss / (ss + ss_res) if ss + ss_res > 0 else math.nan

    zero_res = ss_res <= 1e-12 * max(float(table["sum_sq"].sum()), 1e-300)
    out: dict[str, float | int | str] = {
        "F_model": math.nan if zero_res else _get("model", "F"),
        "p_model": math.nan if zero_res else _get("model", "PR(>F)"),
        "F_factor": math.nan if zero_res else _get("factor", "F"),
        "df_factor": _get("factor", "df"),
        "p_factor": math.nan if zero_res else _get("factor", "PR(>F)"),
        "partial_eta_sq_factor": _peta("factor"),
        "F_interaction": math.nan if zero_res else _get("interaction", "F"),
        "df_interaction": _get("interaction", "df"),
        "df_resid": float(table.loc["Residual", "df"]),
        "p_interaction": math.nan if zero_res else _get("interaction", "PR(>F)"),
        "partial_eta_sq_interaction": _peta("interaction"),
    }
    out.update(n=n, n_models=n_models, n_levels=n_levels, note=note)
    return out


def describe_by_model(values: np.ndarray, groups: np.ndarray,
                      order: Sequence[str] | None = None) -> pd.DataFrame:
    """Descriptive statistics of ``values`` per group.

    Parameters
    ----------
    values : array_like of float, shape (n,)
        Observations (finite).
    groups : array_like of str, shape (n,)
        Group (model) label of each observation.
    order : sequence of str, optional
        Row order; default :func:`ordered_models`.

    Returns
    -------
    pandas.DataFrame
        Columns ``model, n, mean, sd`` (ddof 1, NaN for a single observation), ``median``.
    """
    frame = pd.DataFrame({"model": np.asarray(groups).astype(str),
                          "y": np.asarray(values, dtype=float)})
    agg = frame.groupby("model", sort=False)["y"].agg(["count", "mean", "std", "median"])
    names = [m for m in (order if order is not None else ordered_models(agg.index)) if m in agg.index]
    agg = agg.loc[names].reset_index()
    agg.columns = ["model", "n", "mean", "sd", "median"]
    agg["n"] = agg["n"].astype(int)
    return agg


def detect_factors(frame: pd.DataFrame, metrics: Sequence[str],
                   max_levels: int = MAX_FACTOR_LEVELS) -> tuple[list[str], list[str]]:
    """Find the factors of one task: non-meta, non-metric columns that vary.

    Parameters
    ----------
    frame : pandas.DataFrame
        The task's finished ("done") trials.
    metrics : sequence of str
        Metric column names (never factors).
    max_levels : int
        Columns with more distinct values are skipped (continuous, not a design factor).

    Returns
    -------
    (factors, skipped) : tuple of list of str
        Factor columns (more than one distinct non-null value, at most ``max_levels``), in
        frame order, and the varying columns skipped for having too many values.
    """
    excluded = set(META_COLUMNS) | set(metrics)
    # A factor swept relative to another (r_o = r_r x ratio) is analysed by its ratio levels:
    # the absolute column is nested in the base factor and would confound the two.
    excluded |= {c[: -len("_ratio")] for c in frame.columns if str(c).endswith("_ratio")}
    factors: list[str] = []
    skipped: list[str] = []
    for col in frame.columns:
        if col in excluded:
            continue
        levels = frame[col].dropna().nunique()
        if levels > max_levels:
            skipped.append(str(col))
        elif levels > 1:
            factors.append(str(col))
    return factors, skipped
