"""Times to an event that may never happen: Kaplan-Meier curves, median times and log-rank tests.

A metric declared ``censored`` (:class:`swarmcomm.metrics.base.Metric`; L, the goal task's
latency, and TCAP, the avoid task's time to the first capture) is a time in iterations that is
set to the trial length (``steps``) when its event never happens within the trial: it is
right-censored there (docs/model.md section 7.1). Such a time is not analysed with an ANOVA (a
mean of censored times is not the mean time) but with the methods of survival analysis:

- the Kaplan-Meier estimate of the fraction of trials whose event has not yet happened, per
  model, with its pointwise interval (Greenwood's variance on the log(-log) scale);
- the median time with its interval (from the curve's interval), which is *not reached* when
  the curve never falls to one half within the longest follow-up;
- the restricted mean time up to a common horizon (the area under the curve), which exists
  even where the median does not;
- the log-rank test of equal curves across all models and between every pair, the pairs'
  p-values adjusted by Holm's step-down method.

The estimates and tests are lifelines' own (:class:`lifelines.KaplanMeierFitter`,
:func:`lifelines.statistics.multivariate_logrank_test`,
:func:`lifelines.statistics.pairwise_logrank_test`); Holm's adjustment is statsmodels'
:func:`~statsmodels.stats.multitest.multipletests`. Every function here takes plain arrays and
returns numbers or a :class:`pandas.DataFrame`; none reads files, and only
:func:`plot_survival` writes one. In the tables a time that is not reached is NaN (empty in
the CSV files) with ``horizon`` the longest follow-up, shown as "not reached (> T)".
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import pandas as pd

__all__ = ["TRIAL_LENGTH", "LogRankResult", "MedianTime", "events_observed", "kaplan_meier",
           "median_time", "restricted_mean", "survival_by_group", "logrank",
           "pairwise_logrank", "with_trial_lengths", "plot_survival"]

#: The results-table column holding each trial's length in iterations (the configuration
#: field ``steps``): the time at which a censored metric is censored.
TRIAL_LENGTH = "steps"


def events_observed(times: np.ndarray, lengths: np.ndarray | float | None) -> np.ndarray:
    """Which times are events and which are censored at the trial length.

    Parameters
    ----------
    times : array_like of float, shape (n,)
        The metric's values, iterations (finite).
    lengths : array_like of float, shape (n,), float or None
        Each trial's length ``steps``, iterations; NaN or None where it is unknown.

    Returns
    -------
    ndarray of bool, shape (n,)
        True where the event happened (the time is below the trial length, or the length is
        unknown), False where the time equals (or exceeds) the trial length: censored there.
    """
    t = np.asarray(times, dtype=float)
    if lengths is None:
        return np.ones(t.shape, dtype=bool)
    n = np.broadcast_to(np.asarray(lengths, dtype=float), t.shape)
    return ~(np.isfinite(n) & (t >= n))


def _fitter(times: np.ndarray, observed: np.ndarray, alpha: float, label: str = "KM"):
    from lifelines import KaplanMeierFitter

    t = np.asarray(times, dtype=float)
    if t.size == 0:
        raise ValueError("Kaplan-Meier needs at least one time")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return KaplanMeierFitter(alpha=alpha, label=label).fit(
            t, np.asarray(observed, dtype=bool), label=label)


def kaplan_meier(times: np.ndarray, observed: np.ndarray, alpha: float = 0.05) -> pd.DataFrame:
    """The Kaplan-Meier estimate of one sample.

    Parameters
    ----------
    times : array_like of float, shape (n,)
        Time of each trial's event or censoring, iterations (n >= 1).
    observed : array_like of bool, shape (n,)
        True for an event, False for a censored time.
    alpha : float
        The interval's level is 1 - alpha.

    Returns
    -------
    pandas.DataFrame
        One row per distinct time (0 first): ``time`` (iterations), ``at_risk`` (trials whose
        event has not happened just before it), ``events``, ``censored`` (at that time),
        ``survival`` (fraction of trials whose event has not happened by then) and its
        pointwise interval ``ci_low, ci_high``.
    """
    kmf = _fitter(times, observed, alpha)
    table = kmf.event_table
    ci = kmf.confidence_interval_
    return pd.DataFrame({
        "time": table.index.to_numpy(float),
        "at_risk": table["at_risk"].to_numpy(int),
        "events": table["observed"].to_numpy(int),
        "censored": table["censored"].to_numpy(int),
        "survival": kmf.survival_function_.iloc[:, 0].to_numpy(float),
        "ci_low": ci.iloc[:, 0].to_numpy(float),
        "ci_high": ci.iloc[:, 1].to_numpy(float)})


@dataclass(frozen=True)
class MedianTime:
    """The median time of one sample and its interval, iterations.

    Attributes
    ----------
    median, ci_low, ci_high : float
        inf where not reached: the curve (or its interval's bound) never falls to one half
        within the longest follow-up.
    horizon : float
        The longest follow-up (largest time), iterations: a median not reached is beyond it.
    """

    median: float
    ci_low: float
    ci_high: float
    horizon: float

    @property
    def reached(self) -> bool:
        """Whether the median is reached within the follow-up."""
        return math.isfinite(self.median)


def median_time(times: np.ndarray, observed: np.ndarray, alpha: float = 0.05) -> MedianTime:
    """The Kaplan-Meier median time (the first time the curve is at most one half) with its
    1 - alpha interval (where the interval's bounds of the curve cross one half; lifelines'
    :func:`~lifelines.utils.median_survival_times`).

    Parameters
    ----------
    times, observed, alpha
        As in :func:`kaplan_meier`.

    Returns
    -------
    MedianTime
    """
    from lifelines.utils import median_survival_times

    kmf = _fitter(times, observed, alpha)
    ci = median_survival_times(kmf.confidence_interval_).to_numpy(float).ravel()
    return MedianTime(float(kmf.median_survival_time_), float(ci[0]), float(ci[1]),
                      float(np.max(np.asarray(times, dtype=float))))


def restricted_mean(times: np.ndarray, observed: np.ndarray, horizon: float) -> float:
    """The restricted mean time up to ``horizon``: the area under the Kaplan-Meier curve from 0
    to ``horizon``, iterations (lifelines'
    :func:`~lifelines.utils.restricted_mean_survival_time`)."""
    from lifelines.utils import restricted_mean_survival_time

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return float(restricted_mean_survival_time(_fitter(times, observed, 0.05),
                                                   t=float(horizon)))


def survival_by_group(times: np.ndarray, observed: np.ndarray, groups: np.ndarray,
                      order: Sequence[str] | None = None, alpha: float = 0.05) -> pd.DataFrame:
    """Per group: the trials, events, the median time with its interval and the restricted mean.

    Parameters
    ----------
    times : array_like of float, shape (n,)
        Event or censoring time of each trial, iterations.
    observed : array_like of bool, shape (n,)
        True for an event.
    groups : array_like of str, shape (n,)
        Group (model) of each trial.
    order : sequence of str, optional
        Row order (groups absent from the data are skipped); default sorted.
    alpha : float
        The median's interval is at level 1 - alpha.

    Returns
    -------
    pandas.DataFrame
        Columns ``model, n, events, censored, median, median_ci_low, median_ci_high`` (NaN
        where not reached), ``median_reached`` (bool), ``horizon`` (the group's longest
        follow-up, iterations), ``rmst`` (restricted mean time) and ``rmst_horizon`` (the
        horizon it is restricted to, the same for every group so that they compare: the
        shortest of the groups' longest follow-ups that end censored, usually the trial
        length).
    """
    t = np.asarray(times, dtype=float)
    e = np.asarray(observed, dtype=bool)
    g = np.asarray(groups).astype(str)
    present = set(g.tolist())
    names = [m for m in (order if order is not None else sorted(present)) if m in present]
    tau = _common_horizon(t, e, g, names)
    rows = []
    for m in names:
        sel = g == m
        med = median_time(t[sel], e[sel], alpha)

        def _cut(x: float) -> float:
            return x if math.isfinite(x) else math.nan

        rows.append({"model": m, "n": int(sel.sum()), "events": int(e[sel].sum()),
                     "censored": int((~e[sel]).sum()), "median": _cut(med.median),
                     "median_ci_low": _cut(med.ci_low), "median_ci_high": _cut(med.ci_high),
                     "median_reached": med.reached, "horizon": med.horizon,
                     "rmst": restricted_mean(t[sel], e[sel], tau), "rmst_horizon": tau})
    return pd.DataFrame(rows, columns=["model", "n", "events", "censored", "median",
                                       "median_ci_low", "median_ci_high", "median_reached",
                                       "horizon", "rmst", "rmst_horizon"])


def _common_horizon(t: np.ndarray, e: np.ndarray, g: np.ndarray, names: Sequence[str]) -> float:
    """The horizon every group's curve is known up to: the smallest of the groups' longest
    follow-ups that end censored (a curve that ends at an event stays there), else the
    longest time of all."""
    if not names:
        return math.nan
    limits = []
    for m in names:
        tm, em = t[g == m], e[g == m]
        last = float(tm.max())
        limits.append(last if not em[tm == last].all() else math.inf)
    tau = min(limits)
    return tau if math.isfinite(tau) else float(t.max())


@dataclass(frozen=True)
class LogRankResult:
    """The log-rank test of equal curves across groups.

    Attributes
    ----------
    stat : float
        The chi-squared statistic (NaN with fewer than two groups).
    df : float
        Its degrees of freedom, k - 1.
    p : float
        Its p-value (NaN with fewer than two groups).
    n, k, events : int
        Trials, groups and events.
    """

    stat: float
    df: float
    p: float
    n: int
    k: int
    events: int

    def as_dict(self) -> dict[str, float | int]:
        """Return the fields as a plain dictionary."""
        return asdict(self)


def logrank(times: np.ndarray, observed: np.ndarray, groups: np.ndarray) -> LogRankResult:
    """The log-rank test across every group (lifelines'
    :func:`~lifelines.statistics.multivariate_logrank_test`).

    Parameters
    ----------
    times, observed, groups
        As in :func:`survival_by_group`.

    Returns
    -------
    LogRankResult
        With no event at all, lifelines' statistic is 0 and p is 1 (the curves are all flat at
        one: nothing tells them apart).
    """
    from lifelines.statistics import multivariate_logrank_test

    t = np.asarray(times, dtype=float)
    e = np.asarray(observed, dtype=bool)
    g = np.asarray(groups).astype(str)
    k = int(np.unique(g).size)
    if k < 2:
        return LogRankResult(math.nan, float(max(k - 1, 0)), math.nan, int(t.size), k,
                             int(e.sum()))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = multivariate_logrank_test(t, g, e)
    return LogRankResult(float(res.test_statistic), float(res.degrees_of_freedom),
                         float(res.p_value), int(t.size), k, int(e.sum()))


def pairwise_logrank(times: np.ndarray, observed: np.ndarray, groups: np.ndarray,
                     order: Sequence[str] | None = None) -> pd.DataFrame:
    """The log-rank test of every pair of groups, with Holm's step-down adjustment.

    Parameters
    ----------
    times, observed, groups, order
        As in :func:`survival_by_group`; pairs follow ``order`` (A before B).

    Returns
    -------
    pandas.DataFrame
        One row per pair: ``model_a, model_b, n_a, n_b, events_a, events_b, stat``
        (chi-squared, 1 df), ``p`` (unadjusted, lifelines'
        :func:`~lifelines.statistics.pairwise_logrank_test`) and ``p_holm`` (Holm-adjusted
        over the pairs). Empty with fewer than two groups.
    """
    from lifelines.statistics import pairwise_logrank_test
    from statsmodels.stats.multitest import multipletests

    t = np.asarray(times, dtype=float)
    e = np.asarray(observed, dtype=bool)
    g = np.asarray(groups).astype(str)
    present = set(g.tolist())
    names = [m for m in (order if order is not None else sorted(present)) if m in present]
    columns = ["model_a", "model_b", "n_a", "n_b", "events_a", "events_b", "stat", "p",
               "p_holm"]
    if len(names) < 2:
        return pd.DataFrame(columns=columns)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        summary = pairwise_logrank_test(t, g, e).summary
    rows = []
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            key = (a, b) if (a, b) in summary.index else (b, a)
            hit = summary.loc[key]
            rows.append({"model_a": a, "model_b": b, "n_a": int((g == a).sum()),
                         "n_b": int((g == b).sum()), "events_a": int(e[g == a].sum()),
                         "events_b": int(e[g == b].sum()),
                         "stat": float(hit["test_statistic"]), "p": float(hit["p"])})
    out = pd.DataFrame(rows, columns=columns[:-1])
    out["p_holm"] = multipletests(out["p"].to_numpy(float), method="holm")[1]
    return out


def with_trial_lengths(frame: pd.DataFrame, configs: Mapping[str, str]) -> pd.DataFrame:
    """The results table with each trial's length (``steps``) from its cell's configuration.

    A campaign's results table carries ``steps`` only where it is a factor; the cells'
    stored configurations carry it always.

    Parameters
    ----------
    frame : pandas.DataFrame
        Results with a ``key`` column (``CELL/REPLICATE``).
    configs : mapping of str to str
        Cell key -> its configuration as JSON
        (:func:`swarmcomm.campaign.store.cell_configs`).

    Returns
    -------
    pandas.DataFrame
        ``frame`` itself when it has a ``steps`` column (or no ``key``), else a copy with
        ``steps`` added (NaN for a trial whose cell or length is unknown).
    """
    import json

    if TRIAL_LENGTH in frame.columns or "key" not in frame.columns:
        return frame
    lengths: dict[str, float] = {}
    for cell, text in configs.items():
        try:
            value = json.loads(text).get(TRIAL_LENGTH)
        except (ValueError, AttributeError):
            value = None
        lengths[cell] = float(value) if isinstance(value, int | float) else math.nan
    cells = frame["key"].astype(str).str.rsplit("/", n=1).str[0]
    out = frame.copy()
    out[TRIAL_LENGTH] = cells.map(lengths).astype(float)
    return out


# --------------------------------------------------------------------------- figure


def plot_survival(curves: Sequence[tuple[str, pd.DataFrame]], colors: Mapping[str, str],
                  title: str, xlabel: str, path: Path, formats: Sequence[str] = ("png",),
                  dpi: int = 200, horizon: float | None = None) -> float:
    """Write the Kaplan-Meier curves of a censored metric, one per model.

    Parameters
    ----------
    curves : sequence of (str, pandas.DataFrame)
        Each model and its :func:`kaplan_meier` table.
    colors : mapping of str to str
        Colour per model (:func:`swarmcomm.analysis.plots.model_colors`).
    title, xlabel : str
        Figure title and x-axis label (the metric, its name and unit).
    path : pathlib.Path
        File to write, once per format with its suffix replaced.
    formats : sequence of str
        ``png``, ``pdf``, ``svg``.
    dpi : int
        Resolution of raster formats, dots per inch.
    horizon : float, optional
        The trial length, iterations: a dotted vertical line.

    Returns
    -------
    float
        The figure's width, inches.

    Notes
    -----
    Step curves (the estimate is constant between events), their pointwise intervals as
    light bands, and a tick at each time where trials were censored (at the curve's height).
    """
    from matplotlib.figure import Figure

    from swarmcomm.analysis.plots import DPI, save_figure

    # Axes of 3.2 x 2.45 in, the legend in 1.7 in at their right (each model on two lines).
    width, height = 0.65 + 3.2 + 1.85, 3.3
    fig = Figure(figsize=(width, height), dpi=DPI)
    ax = fig.add_axes((0.65 / width, 0.5 / height, 3.2 / width, 2.45 / height))
    right = 0.0
    for model, km in curves:
        color = colors.get(model, "black")
        t = km["time"].to_numpy(float)
        s = km["survival"].to_numpy(float)
        right = max(right, float(t.max()))
        ax.fill_between(t, km["ci_low"].to_numpy(float), km["ci_high"].to_numpy(float),
                        step="post", color=color, alpha=0.15, linewidth=0)
        n, events = int(km["at_risk"].iloc[0]), int(km["events"].sum())
        ax.step(t, s, where="post", color=color, linewidth=1.4,
                label=f"{model}\nn = {n}, events {events}")
        cens = km["censored"].to_numpy(int) > 0
        if cens.any():
            ax.plot(t[cens], s[cens], linestyle="none", marker="|", markersize=9,
                    markeredgewidth=1.3, color=color)
    if horizon is not None and math.isfinite(horizon):
        ax.axvline(horizon, color="0.4", linestyle=":", linewidth=0.9)
        ax.text(horizon, 1.03, "trial length", ha="right", va="bottom", fontsize=7,
                color="0.3")
        right = max(right, float(horizon))
    ax.axhline(0.5, color="0.75", linestyle="--", linewidth=0.7, zorder=0)
    ax.set_xlim(0, right * 1.03 if right > 0 else 1.0)
    ax.set_ylim(-0.02, 1.08)
    ax.set_xlabel(xlabel, fontsize=8)
    ax.set_ylabel("trials without the event\n(Kaplan-Meier estimate, fraction)", fontsize=8)
    ax.tick_params(labelsize=7)
    ax.set_title(title, fontsize=8)
    from matplotlib.lines import Line2D

    handles, labels = ax.get_legend_handles_labels()
    handles.append(Line2D([], [], linestyle="none", marker="|", markersize=9,
                          markeredgewidth=1.3, color="0.2"))
    labels.append("censored trials")
    ax.legend(handles, labels, loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=7,
              frameon=False, title="model", title_fontsize=7)
    return save_figure(fig, path, formats, dpi)
