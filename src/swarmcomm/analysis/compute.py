"""The report's first stage: every statistic of a results table, as plain tables.

:func:`compute` runs, per task and metric, the descriptives, the one-way ANOVA, the chosen
post-hoc test, the compact letters, Kruskal-Wallis and Dunn, the assumption checks, the model x
factor two-way ANOVAs and the n_top test, the primary metric's means and intervals at every
level of each swept parameter (:mod:`~swarmcomm.analysis.sweeps`), then the recommendation
(:mod:`~swarmcomm.analysis.recommend`). A metric declared censored (a time set to the trial
length when its event never happens) gets none of these but its survival analysis instead
(:func:`compute_survival`, :mod:`~swarmcomm.analysis.survival`: Kaplan-Meier, median times,
log-rank tests). It writes no file and composes no text: its rows go to
the :class:`~swarmcomm.analysis.context.Context`'s tables, and what the document needs besides
(the compared trials, the letters) to :class:`TaskResult` and
:class:`~swarmcomm.analysis.context.MetricResult`. :mod:`~swarmcomm.analysis.document` then
composes the blocks and draws the figures from these values alone.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import stats as sps

from swarmcomm.analysis.assumptions import check_assumptions
from swarmcomm.analysis.context import Context, MetricResult, SurvivalResult, significant
from swarmcomm.analysis.format import fmt, level_label
from swarmcomm.analysis.letters import compact_letters
from swarmcomm.analysis.nonparametric import dunn, kruskal_wallis
from swarmcomm.analysis.posthoc import pairwise
from swarmcomm.analysis.recommend import recommend_all
from swarmcomm.analysis.stats import (
    describe_by_model,
    detect_factors,
    higher_is_better,
    is_censored,
    one_way_anova,
    ordered_tasks,
    primary_metrics,
    two_way_anova,
)
from swarmcomm.analysis.survival import (
    TRIAL_LENGTH,
    events_observed,
    kaplan_meier,
    logrank,
    pairwise_logrank,
    survival_by_group,
)
from swarmcomm.analysis.sweeps import compute_sweeps

__all__ = ["TOPO", "TaskResult", "compute", "compute_task", "compute_metric", "compute_survival"]

TOPO = "topological"


@dataclass(frozen=True)
class TaskResult:
    """One task's trials as the analysis splits them.

    Attributes
    ----------
    task : str
    rows, done, failed, comp : pandas.DataFrame
        All its trials, the finished ones, the others, and the finished ones compared across
        models (the topological model at the report's n_top only).
    by_status : str
        ``failed: 2, timeout: 1`` for the unfinished trials.
    factors, skipped : list of str
        Its factor columns, and varying columns with too many values to be factors.
    metrics : list of str
        The metrics analysed (at least one finished value).
    other_n_top : int
        Topological trials at another n_top (used only in the n_top test).
    """

    task: str
    rows: pd.DataFrame
    done: pd.DataFrame
    failed: pd.DataFrame
    comp: pd.DataFrame
    by_status: str
    factors: list[str]
    skipped: list[str]
    metrics: list[str]
    other_n_top: int


def _ranked(means: dict[str, float], metric: str, models: Sequence[str]) -> list[str]:
    """Models best first on ``metric`` (ties keep the display order)."""
    sign = -1.0 if higher_is_better(metric) else 1.0
    return sorted(models, key=lambda m: (sign * means[m], list(models).index(m)))


def _descriptive(task: str, metric: str, y: np.ndarray, g: np.ndarray, letters: dict[str, str],
                 ctx: Context) -> pd.DataFrame:
    """Descriptives per model, mean ranks, letters and the reference values beside them."""
    desc = describe_by_model(y, g, ctx.models)
    ranks = pd.Series(sps.rankdata(y)).groupby(g).mean()
    desc["mean_rank"] = [float(ranks[m]) for m in desc["model"]]
    desc["letters"] = [letters.get(m, "") for m in desc["model"]]
    desc.insert(0, "metric", metric)
    desc.insert(0, "task", task)
    if ctx.reference is not None:
        desc = desc.merge(ctx.reference, on=["task", "metric", "model"], how="left")
    else:
        desc["ref_mean"] = np.nan
        desc["ref_sd"] = np.nan
    for row in desc.to_dict("records"):
        ctx.add("descriptive", row)
    return desc


def _add_pairs(table: str, task: str, metric: str, pairs: pd.DataFrame, extra: dict,
               ctx: Context) -> None:
    rows = pairs.copy()
    for i, (col, value) in enumerate(extra.items()):
        rows.insert(i, col, value)
    rows.insert(0, "metric", metric)
    rows.insert(0, "task", task)
    rows["significant"] = [significant(p, ctx.alpha) for p in rows["p"]]
    for row in rows.to_dict("records"):
        ctx.add(table, row)


def _two_way(task: str, metric: str, sub: pd.DataFrame, factors: Sequence[str],
             ctx: Context) -> list[dict]:
    rows = []
    for f in factors:
        part = sub[sub[f].notna()]
        res = two_way_anova(part[metric].to_numpy(float), part["model"].to_numpy(),
                            part[f].to_numpy())
        row = {"task": task, "metric": metric, "factor": f, **res}
        ctx.add("two_way", row)
        rows.append(row)
    return rows


def _n_top(task: str, metric: str, done: pd.DataFrame, ctx: Context) -> dict | None:
    """Does n_top change the topological results? One-way ANOVA over the n_top levels."""
    topo = done[(done["model"] == TOPO) & done[metric].notna() & done["n_top"].notna()]
    if topo.empty:
        return None
    aov = one_way_anova(topo[metric].to_numpy(float), topo["n_top"].to_numpy(float))
    means = topo.groupby("n_top")[metric].mean()
    row = {"task": task, "metric": metric,
           "levels": ", ".join(level_label(v) for v in means.index), "n": aov.n, "F": aov.F,
           "df_between": aov.df_between, "df_within": aov.df_within, "p": aov.p,
           "eta_sq": aov.eta_sq, "significant": significant(aov.p, ctx.alpha),
           "means": "; ".join(f"{level_label(k)}: {fmt(v)}" for k, v in means.items()),
           "note": "" if aov.k >= 2 else "a single n_top level: nothing to compare"}
    ctx.add("n_top", row)
    return row | {"aov": aov}


def compute_survival(task: TaskResult, metric: str, ctx: Context) -> SurvivalResult | None:
    """The survival analysis of one task x censored metric (None when no compared trial has a
    value): per model the Kaplan-Meier curve, the median time with its interval and the
    restricted mean, the log-rank test across the models and between every pair
    (Holm-adjusted). No ANOVA, rank test or box plot: a censored time's mean is not its mean.

    A time equal to the trial's length (its ``steps``) is censored there; a trial whose length
    is unknown (no ``steps`` column) counts as an event (docs/model.md section 7.1)."""
    sub = task.comp[task.comp[metric].notna()]
    if sub.empty:
        return None
    y, g = sub[metric].to_numpy(float), sub["model"].to_numpy(str)
    lengths = (sub[TRIAL_LENGTH].to_numpy(float) if TRIAL_LENGTH in sub.columns
               else np.full(len(sub), np.nan))
    observed = events_observed(y, lengths)
    models = [m for m in ctx.models if m in set(g)]
    summary = survival_by_group(y, observed, g, models, ctx.alpha)
    for row in summary.to_dict("records"):
        ctx.add("survival", {"task": task.task, "metric": metric, **row})
    test = logrank(y, observed, g)
    notes = []
    if test.k < 2:
        notes.append("a single model: nothing to compare")
    elif test.events == 0:
        notes.append("no event in any trial: every curve stays at 1, the test has no "
                     "information")
    ctx.add("logrank", {"task": task.task, "metric": metric, **test.as_dict(),
                        "significant": significant(test.p, ctx.alpha), "note": "; ".join(notes)})
    pairs = pairwise_logrank(y, observed, g, models)
    pairs = pairs.assign(significant=[significant(p, ctx.alpha) for p in pairs["p_holm"]])
    for row in pairs.to_dict("records"):
        ctx.add("logrank_pairs", {"task": task.task, "metric": metric, **row})
    curves = [(m, kaplan_meier(y[g == m], observed[g == m], ctx.alpha)) for m in models]
    result = SurvivalResult(sub=sub, observed=observed, summary=summary, curves=curves,
                            logrank=test, pairs=pairs,
                            unknown_length=int(np.isnan(lengths).sum()))
    ctx.survival[(task.task, metric)] = result
    return result


def compute_metric(task: TaskResult, metric: str, ctx: Context
                   ) -> MetricResult | SurvivalResult | None:
    """Every statistic of one task x metric (None when no compared trial has a value); a
    censored metric's are those of :func:`compute_survival`."""
    if is_censored(metric):
        return compute_survival(task, metric, ctx)
    sub = task.comp[task.comp[metric].notna()]
    if sub.empty:
        return None
    y, g = sub[metric].to_numpy(float), sub["model"].to_numpy(str)
    models = [m for m in ctx.models if m in set(g)]
    aov = one_way_anova(y, g)
    ctx.add("anova", {"task": task.task, "metric": metric, **aov.as_dict(),
                      "significant": significant(aov.p, ctx.alpha)})
    pairs = pairwise(y, g, ctx.posthoc, ctx.alpha, ctx.models)
    # Fisher's LSD is protected by the omnibus F: without a significant F it is not shown.
    shown = ctx.posthoc != "lsd" or significant(aov.p, ctx.alpha)
    if shown:
        _add_pairs("posthoc", task.task, metric, pairs, {"method": ctx.posthoc}, ctx)
    different = [(a, b) for a, b, p in zip(pairs["model_a"], pairs["model_b"], pairs["p"],
                                           strict=True) if shown and significant(p, ctx.alpha)]
    means = pd.Series(y).groupby(g).mean().to_dict()
    letters = compact_letters(_ranked(means, metric, models), different)
    desc = _descriptive(task.task, metric, y, g, letters, ctx)
    kw = kruskal_wallis(y, g)
    ctx.add("kruskal", {"task": task.task, "metric": metric, **kw.as_dict(),
                        "significant": significant(kw.p, ctx.alpha)})
    rank_pairs = dunn(y, g, ctx.dunn_adjust, ctx.models)
    if significant(kw.p, ctx.alpha):
        _add_pairs("dunn", task.task, metric, rank_pairs, {"adjust": ctx.dunn_adjust or "none"},
                   ctx)
    checks = check_assumptions(y, g)
    equal = not significant(checks.levene_p, ctx.alpha) if math.isfinite(checks.levene_p) \
        else None
    normal = (not significant(checks.normality_p, ctx.alpha)
              if math.isfinite(checks.normality_p) else None)
    ctx.add("assumptions", {"task": task.task, "metric": metric, **checks.as_dict(),
                            "equal_variances": equal, "normal_residuals": normal})
    result = MetricResult(desc=desc, aov=aov, pairs=pairs, kruskal=kw, dunn=rank_pairs,
                          sub=sub, posthoc_shown=shown, letters=letters, checks=checks,
                          equal_variances=equal, normal_residuals=normal,
                          two_way=_two_way(task.task, metric, sub, task.factors, ctx),
                          n_top=_n_top(task.task, metric, task.done, ctx))
    ctx.results[(task.task, metric)] = result
    return result


def compute_task(rows: pd.DataFrame, task: str, ctx: Context) -> TaskResult:
    """Split one task's trials, record its counts, and compute every metric's statistics."""
    done = rows[rows["status"] == "done"]
    failed = rows[rows["status"] != "done"]
    by_status = ", ".join(f"{s}: {c}" for s, c in failed["status"].value_counts().items())
    factors, skipped = detect_factors(done, ctx.excluded)
    other = (done["model"] == TOPO) & done["n_top"].notna() & (done["n_top"] != ctx.n_top)
    metrics = [m for m in ctx.metrics if m in done.columns and done[m].notna().any()]
    result = TaskResult(task=task, rows=rows, done=done, failed=failed, comp=done[~other],
                        by_status=by_status, factors=factors, skipped=skipped, metrics=metrics,
                        other_n_top=int(other.sum()))
    ctx.add("trials", {"task": task, "rows": len(rows), "done": len(done),
                       "left_out": len(failed), "left_out_by_status": by_status,
                       "other_n_top": result.other_n_top, "factors": ", ".join(factors),
                       "skipped_columns": ", ".join(skipped), "metrics": ", ".join(metrics)})
    if not done.empty:
        for metric in metrics:
            compute_metric(result, metric, ctx)
        primary = primary_metrics(ctx.primary).get(task)
        # The prescriptive sweeps, of the primary metric only (means: not of a censored time).
        if primary in metrics and not is_censored(primary):
            compute_sweeps(result, primary, ctx)
    return result


def compute(frame: pd.DataFrame, ctx: Context) -> list[TaskResult]:
    """Every statistic of a prepared results table, task by task in the report's order, then
    the recommendation; the tables are in ``ctx`` (:meth:`Context.tables`)."""
    tasks = ordered_tasks(frame["task"].unique().tolist())
    out = [compute_task(frame[frame["task"] == t], t, ctx) for t in tasks]
    recommend_all(tasks, ctx)
    return out
