"""The report's second stage: the document, typed blocks composed from computed results.

Every number in the text comes from :mod:`~swarmcomm.analysis.compute`'s results
(:class:`~swarmcomm.analysis.compute.TaskResult`,
:class:`~swarmcomm.analysis.context.MetricResult`, the context's tables); this module only
phrases them and draws the figures they describe: per task x metric the descriptives with
the compact letter display, the one-way ANOVA, the post-hoc table with its intervals, the
rank tests, the assumption checks, the two-way ANOVAs, the n_top test and the box plots; per
task the effect-size figure and the prescriptive sweep; the recommendation and assumption
summaries. A censored metric (a time set to the trial length when its event never happens)
has its survival analysis instead: the median times, the log-rank tests and the Kaplan-Meier
figure (:func:`survival_blocks`).
:mod:`~swarmcomm.analysis.write` and :mod:`~swarmcomm.analysis.latex` render the blocks and
tables.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pandas as pd

from swarmcomm.analysis import forest, plots, survival, sweeps
from swarmcomm.analysis.compute import TaskResult
from swarmcomm.analysis.context import Context, MetricResult, SurvivalResult, significant
from swarmcomm.analysis.format import (
    axis_label,
    counts_text,
    dash_note,
    fmt,
    fmt_p,
    fmt_time,
    level_label,
    slug,
    sorted_levels,
    table,
)
from swarmcomm.analysis.posthoc import POSTHOC_NAMES
from swarmcomm.analysis.recommend import LOGRANK
from swarmcomm.analysis.stats import OneWayResult, higher_is_better, primary_metrics
from swarmcomm.analysis.write import Block, Figure, Heading, Para, Table, anchor

__all__ = ["task_blocks", "metric_blocks", "survival_blocks", "effects_figure", "sweep_blocks",
           "recommendation_blocks", "assumptions_blocks", "anova_text"]


def _p_phrase(p: float) -> str:
    text = fmt_p(p)
    return f"p {text}" if text.startswith("<") else f"p = {text}"


def _verdict(p: float, alpha: float) -> str:
    return ("significant" if significant(p, alpha) else "not significant") + \
        f" at alpha = {fmt(alpha)}"


def anova_text(aov: OneWayResult, alpha: float, what: str) -> str:
    """The sentence reporting a one-way ANOVA (its statistics named only where defined)."""
    if not math.isfinite(aov.F):
        eta = f", eta squared = {fmt(aov.eta_sq, 3)}" if math.isfinite(aov.eta_sq) else ""
        return (f"One-way ANOVA of {what} ({fmt(aov.df_between)} and {fmt(aov.df_within)} df"
                f"{eta}): F undefined (fewer than two groups, no residual df or zero "
                "variance).")
    return (f"One-way ANOVA of {what}: F({fmt(aov.df_between)}, {fmt(aov.df_within)}) = "
            f"{fmt(aov.F)}, {_p_phrase(aov.p)}, eta squared = {fmt(aov.eta_sq, 3)}; "
            f"{_verdict(aov.p, alpha)}.")


# --------------------------------------------------------------------------- one metric


def _descriptive_block(desc: pd.DataFrame, with_ref: bool) -> list[Block]:
    cells = {
        "model": desc["model"].tolist(),
        "n": [fmt(v) for v in desc["n"]],
        "mean (SD)": [f"{fmt(m)} ({fmt(s)})" for m, s in zip(desc["mean"], desc["sd"],
                                                            strict=True)],
        "median": [fmt(v) for v in desc["median"]],
        "mean rank": [fmt(v) for v in desc["mean_rank"]],
        "group": desc["letters"].tolist(),
    }
    if with_ref:
        cells["reference mean (SD)"] = [
            "" if math.isnan(m) else f"{fmt(m)} ({fmt(s)})"
            for m, s in zip(desc["ref_mean"], desc["ref_sd"], strict=True)]
    block = Table(pd.DataFrame(cells))
    return [block, *dash_note(block, "an SD needs at least two trials"
                              + ("; a reference without its SD" if with_ref else ""))]


def _posthoc_blocks(res: MetricResult, ctx: Context) -> list[Block]:
    name = POSTHOC_NAMES[ctx.posthoc]
    if not res.posthoc_shown:
        return [Para("Fisher's LSD not run: the omnibus F test is not significant.")]
    level = f"{fmt(100 * (1 - ctx.alpha))} %"
    what = {"lsd": f"on the pooled error term (MSE = {fmt(res.aov.mse)}, df = "
                   f"{fmt(res.aov.df_within)})",
            "holm": "(pooled-error t tests, Holm's step-down adjustment; Bonferroni intervals)",
            "tukey": "(Tukey-Kramer; simultaneous intervals)",
            "games-howell": "(Welch standard errors and df: no equal-variance assumption)"}
    rows = res.pairs.assign(
        significant=[significant(p, ctx.alpha) for p in res.pairs["p"]],
        ci=[f"[{fmt(lo)}, {fmt(hi)}]" for lo, hi in zip(res.pairs["ci_low"],
                                                         res.pairs["ci_high"], strict=True)])
    stat = "t" if ctx.posthoc in ("lsd", "holm") else "q"
    block = table(rows, {"model_a": "model A", "model_b": "model B", "diff": "A - B",
                         "ci": f"{level} CI", "stat": stat, "df": "df", "p": "p", "d": "d",
                         "significant": "significant"})
    return [Para(f"{name} {what[ctx.posthoc]}, {level} intervals of A - B:"), block,
            *dash_note(block, "no error variance within the compared models, or a model with "
                       "a single trial")]


def _rank_blocks(res: MetricResult, ctx: Context) -> list[Block]:
    kw = res.kruskal
    if not math.isfinite(kw.H):
        return [Para(f"Non-parametric companion, Kruskal-Wallis ({fmt(kw.df)} df): H undefined "
                     "(fewer than two groups or every value tied).")]
    blocks: list[Block] = [Para(
        f"Non-parametric companion, Kruskal-Wallis: H({fmt(kw.df)}) = {fmt(kw.H)}, "
        f"{_p_phrase(kw.p)}, epsilon squared = {fmt(kw.epsilon_sq, 3)}; "
        f"{_verdict(kw.p, ctx.alpha)}.")]
    if not significant(kw.p, ctx.alpha):
        return blocks
    rows = res.dunn.assign(significant=[significant(p, ctx.alpha) for p in res.dunn["p"]])
    how = "Holm-adjusted" if ctx.dunn_adjust else "unadjusted, protected by the Kruskal-Wallis test"
    block = table(rows, {"model_a": "model A", "model_b": "model B",
                         "mean_rank_a": "mean rank A", "mean_rank_b": "mean rank B",
                         "p": "p", "significant": "significant"})
    return blocks + [Para(f"Dunn's test of mean ranks ({how}):"), block,
                     *dash_note(block, "every value of the pair tied")]


def _assumption_block(res: MetricResult) -> list[Block]:
    c, equal, normal = res.checks, res.equal_variances, res.normal_residuals
    levene = (f"Levene (median-centred) W = {fmt(c.levene_W)}, {_p_phrase(c.levene_p)}"
              if equal is not None else "Levene undefined")
    norm = (f"{c.normality_test} on the residuals {fmt(c.normality_stat)}, "
            f"{_p_phrase(c.normality_p)}, skewness {fmt(c.skew, 3)}, excess kurtosis "
            f"{fmt(c.excess_kurtosis, 3)}" if normal is not None else
            "residual normality undefined")
    doubts = [w for w, bad in (("unequal variances", equal is False),
                               ("non-normal residuals", normal is False)) if bad]
    tail = (f" The ANOVA's assumptions are doubtful ({' and '.join(doubts)}); the "
            "Kruskal-Wallis test does not rest on them." if doubts else "")
    return [Para(f"Assumptions: {levene}; {norm}.{tail}")]


def _two_way_blocks(res: MetricResult) -> list[Block]:
    if not res.two_way:
        return [Para("No extra factor varies in this task: no two-way ANOVA.")]
    block = table(pd.DataFrame(res.two_way), {
        "factor": "factor", "F_interaction": "F", "df_interaction": "df",
        "df_resid": "df resid", "p_interaction": "p",
        "partial_eta_sq_interaction": "partial eta sq", "p_factor": "p (factor)",
        "note": "note"})
    return [Para("Model x factor two-way ANOVA (type II, factor categorical), interaction term:"),
            block, *dash_note(block, "the row's note says why")]


def _n_top_blocks(res: MetricResult, ctx: Context) -> list[Block]:
    row = res.n_top
    if row is None or row["aov"].k < 2:  # a single level: the table's note says so
        return []
    aov = row["aov"]
    text = anova_text(aov, ctx.alpha, f"n_top ({row['levels']}) among {aov.n} topological "
                      "trials")
    return [Para(f"{text} Means by n_top: {row['means']}.")]


# --------------------------------------------------------------------------- figures


def _metric_figures(task: str, metric: str, sub: pd.DataFrame, factors: Sequence[str],
                    left: str, letters: dict[str, str], ctx: Context) -> list[Block]:
    """The overall box plot (with the letters) and one figure per factor."""
    if not ctx.figures:
        return []
    models = [m for m in ctx.models if m in set(sub["model"])]
    by_model = {m: grp[metric].to_numpy(float) for m, grp in sub.groupby("model")}
    name = f"{slug(task)}__{slug(metric)}"
    rel = f"figures/{name}__all.{ctx.shown}"
    width = plots.plot_overall([by_model[m] for m in models], models, ctx.colors,
                               f"{task}: {metric} by model (n = {len(sub)})", axis_label(metric),
                               ctx.out_dir / rel, ctx.formats, ctx.dpi,
                               letters=[letters.get(m, "") for m in models])
    shared = ("Models sharing a letter do not differ significantly "
              f"({POSTHOC_NAMES[ctx.posthoc]}, alpha = {fmt(ctx.alpha)}). "
              if len(set(letters.values())) > 1 else "")
    caption = (f"{task}, {metric} by model: {len(sub)} trials "
               f"({counts_text(sub['model'].to_numpy(str), models)}). {shared}Left out: {left}.")
    ctx.add("figures", {"task": task, "metric": metric, "kind": "box", "factor": "", "path": rel,
                        "n": len(sub), "left_out": left})
    blocks: list[Block] = [Figure(rel, caption, f"{task} {metric} by model", width)]
    for f in factors:
        blocks.append(_factor_figure(task, metric, sub, f, models, left, ctx))
    return blocks


def _factor_figure(task: str, metric: str, sub: pd.DataFrame, factor: str,
                   models: Sequence[str], left: str, ctx: Context) -> Block:
    """One figure: the metric by model, one panel per level of ``factor``."""
    part = sub[sub[factor].notna()]
    panels = []
    for level in sorted_levels(part[factor]):
        cell = part[part[factor] == level]
        groups = {m: g[metric].to_numpy(float) for m, g in cell.groupby("model")}
        panels.append((f"{factor} = {level_label(level)} (n = {len(cell)})",
                       [groups.get(m, np.zeros(0)) for m in models]))
    rel = f"figures/{slug(task)}__{slug(metric)}__by_{slug(factor)}.{ctx.shown}"
    width = plots.plot_by_factor(panels, models, ctx.colors,
                                 f"{task}: {metric} by model and {factor} (n = {len(part)})",
                                 axis_label(metric), ctx.out_dir / rel, ctx.formats, ctx.dpi)
    extra = len(sub) - len(part)
    more = f"; {extra} trials without a value of {factor}" if extra else ""
    caption = (f"{task}, {metric} by model, one panel per level of {factor}: {len(part)} trials. "
               f"Left out: {left}{more}.")
    ctx.add("figures", {"task": task, "metric": metric, "kind": "box", "factor": factor,
                        "path": rel, "n": len(part), "left_out": left + more})
    return Figure(rel, caption, f"{task} {metric} by model and {factor}", width)


def metric_blocks(task: TaskResult, metric: str, left: str, ctx: Context) -> list[Block]:
    """The section of one task x metric, heading first; draws its box plots.

    Parameters
    ----------
    task : TaskResult
        The task's trials and factors.
    metric : str
        The metric column.
    left : str
        What was left out, for the text and the captions.
    ctx : Context
        Options and the computed results.
    """
    if (task.task, metric) in ctx.survival:
        return survival_blocks(task, metric, left, ctx)
    blocks: list[Block] = [Heading(3, f"{task.task}: {metric}")]
    res = ctx.results.get((task.task, metric))
    if res is None:
        return blocks + [Para(f"No value of {metric} among the compared trials.")]
    missing = len(task.comp) - len(res.sub)
    left_metric = left + (f"; {missing} finished trials without a value" if missing else "")
    g = res.sub["model"].to_numpy(str)
    blocks += [Para(f"{len(res.sub)} trials ({counts_text(g, ctx.models)}); left out: "
                    f"{left_metric}."),
               *_descriptive_block(res.desc, ctx.reference is not None),
               Para(anova_text(res.aov, ctx.alpha, "the communication model"))]
    blocks += _posthoc_blocks(res, ctx)
    blocks += _rank_blocks(res, ctx)
    blocks += _assumption_block(res)
    blocks += _two_way_blocks(res)
    blocks += _n_top_blocks(res, ctx)
    blocks += _metric_figures(task.task, metric, res.sub, task.factors, left_metric,
                              res.letters, ctx)
    return blocks


def _bound(x: float, horizon: float) -> str:
    """An interval bound of a median time: '> T' where it is not reached."""
    return fmt(x) if math.isfinite(x) else f"> {fmt(horizon)}"


def survival_blocks(task: TaskResult, metric: str, left: str, ctx: Context) -> list[Block]:
    """The section of one task x censored metric: per model the trials, events, median time
    with its interval and restricted mean, the log-rank tests (across the models, and every
    pair Holm-adjusted) and the Kaplan-Meier figure; no ANOVA (docs/model.md section 7.1).

    Parameters
    ----------
    task, metric, left, ctx
        As in :func:`metric_blocks`.
    """
    res = ctx.survival[(task.task, metric)]
    level = f"{fmt(100 * (1 - ctx.alpha))} %"
    summary, test = res.summary, res.logrank
    missing = len(task.comp) - len(res.sub)
    left_metric = left + (f"; {missing} finished trials without a value" if missing else "")
    g = res.sub["model"].to_numpy(str)
    censored = int((~res.observed).sum())
    lengths = sorted(set(summary["horizon"].tolist()))
    unknown = (f" The length of {res.unknown_length} trials is unknown (no steps column): "
               "their times count as events." if res.unknown_length else "")
    intro = (f"{len(res.sub)} trials ({counts_text(g, ctx.models)}); left out: {left_metric}. "
             f"{metric} is a time to an event, set to the trial length when the event never "
             f"happens: {censored} of {len(res.sub)} trials ended without it and are censored "
             f"there (longest follow-up {', '.join(fmt(v) for v in lengths)} iterations). It is "
             "analysed as a time to an event: Kaplan-Meier curves, median times and log-rank "
             f"tests; no ANOVA, rank test or box plot (a mean of censored times is not the mean "
             f"time).{unknown}")
    rows = pd.DataFrame({
        "model": summary["model"], "n": [fmt(v) for v in summary["n"]],
        "events": [fmt(v) for v in summary["events"]],
        "censored": [fmt(v) for v in summary["censored"]],
        "median": [fmt_time(m, h, r) for m, h, r in zip(summary["median"], summary["horizon"],
                                                         summary["median_reached"], strict=True)],
        f"{level} CI": [f"[{_bound(lo, h)}, {_bound(hi, h)}]" for lo, hi, h in zip(
            summary["median_ci_low"], summary["median_ci_high"], summary["horizon"],
            strict=True)],
        "restricted mean": [f"{fmt(v)} (to {fmt(t)})" for v, t in zip(
            summary["rmst"], summary["rmst_horizon"], strict=True)]})
    median_note = (f"Median: the first time at which the Kaplan-Meier curve is at most one half; "
                   f"its {level} interval is where the curve's pointwise interval (Greenwood, "
                   "log(-log) scale) crosses one half; 'not reached (> T)' and '> T': beyond "
                   "the longest follow-up T, iterations. Restricted mean: the area under the "
                   "curve up to the common horizon, the mean time when every time is capped "
                   "there.")
    if not math.isfinite(test.stat):
        verdict = "not computable (a single model: nothing to compare)."
    else:
        verdict = (f"chi-squared({fmt(test.df)}) = {fmt(test.stat)}, {_p_phrase(test.p)}; "
                   f"{_verdict(test.p, ctx.alpha)}"
                   + (" (no event in any trial: every curve stays at 1, the test has no "
                      "information)." if test.events == 0 else "."))
    blocks: list[Block] = [Heading(3, f"{task.task}: {metric}"), Para(intro), Table(rows),
                           Para(median_note),
                           Para(f"Log-rank test of equal curves across the models "
                                f"({test.events} events in {test.n} trials): {verdict}")]
    if len(res.pairs):
        pairs = table(res.pairs, {"model_a": "model A", "model_b": "model B",
                                  "events_a": "events A", "events_b": "events B",
                                  "stat": "chi-squared", "p": "p", "p_holm": "p (Holm)",
                                  "significant": "significant"})
        blocks += [Para("Pairwise log-rank tests (1 df each), p adjusted by Holm's step-down "
                        f"method over the {len(res.pairs)} pair{'s' if len(res.pairs) != 1 else ''}; "
                        "significant: adjusted p < "
                        f"{fmt(ctx.alpha)}:"), pairs,
                   *dash_note(pairs, "the pair's log-rank test is undefined")]
    return blocks + _survival_figure(task.task, metric, res, left_metric, ctx)


def _survival_figure(task: str, metric: str, res: SurvivalResult, left: str,
                     ctx: Context) -> list[Block]:
    """The Kaplan-Meier figure of one task x censored metric (nothing without figures)."""
    if not ctx.figures:
        return []
    rel = f"figures/{slug(task)}__{slug(metric)}__km.{ctx.shown}"
    level = f"{fmt(100 * (1 - ctx.alpha))} %"
    horizon = float(res.summary["horizon"].max())
    width = survival.plot_survival(res.curves, ctx.colors,
                                   f"{task}: {metric}, Kaplan-Meier by model (n = {len(res.sub)})",
                                   axis_label(metric), ctx.out_dir / rel, ctx.formats, ctx.dpi,
                                   horizon=horizon)
    g = res.sub["model"].to_numpy(str)
    caption = (f"{task}, {metric}: the fraction of trials whose event has not happened yet "
               f"against time, per model (Kaplan-Meier step curves, light bands: pointwise "
               f"{level} intervals, ticks: trials censored at that time, dotted line: the trial "
               f"length, dashed line: one half, where the median is read). {len(res.sub)} "
               f"trials ({counts_text(g, ctx.models)}). Left out: {left}.")
    ctx.add("figures", {"task": task, "metric": metric, "kind": "kaplan-meier", "factor": "",
                        "path": rel, "n": len(res.sub), "left_out": left})
    return [Figure(rel, caption, f"{task} {metric} Kaplan-Meier curves by model", width)]


def _left_out_text(task: TaskResult, n_top: int) -> str:
    parts = [f"{len(task.failed)} unfinished trials" + (f" ({task.by_status})"
                                                        if task.by_status else "")]
    if task.other_n_top:
        parts.append(f"{task.other_n_top} topological trials at n_top != {n_top}")
    return ", ".join(parts)


def _task_summary(task: TaskResult, ctx: Context) -> str:
    levels = ", ".join(f"{f} ({', '.join(level_label(v) for v in sorted_levels(task.done[f]))})"
                       for f in task.factors) or "none"
    text = (f"{len(task.rows)} trials, {len(task.done)} finished and analysed, "
            f"{len(task.failed)} left out (not finished). Model comparisons use the topological "
            f"model at n_top = {ctx.n_top}" + (
                f" ({task.other_n_top} topological trials at other n_top are used only in the "
                "n_top test)" if task.other_n_top else "") +
            f". Factors: {levels}. Metrics: {', '.join(task.metrics) or 'none'}.")
    if task.skipped:
        text += (" Varying columns not treated as factors (too many values): "
                 f"{', '.join(task.skipped)}.")
    return text


def task_blocks(task: TaskResult, ctx: Context) -> list[Block]:
    """One task's section: its counts, every metric's section and the effect-size figure."""
    blocks: list[Block] = [Heading(2, f"Task: {task.task}"), Para(_task_summary(task, ctx))]
    if task.done.empty:
        return blocks + [Para("No finished trial: nothing to analyse.")]
    left = _left_out_text(task, ctx.n_top)
    for metric in task.metrics:
        blocks += metric_blocks(task, metric, left, ctx)
    return blocks + effects_figure(task.task, task.metrics, ctx) + sweep_blocks(task, ctx)


def effects_figure(task: str, metrics: Sequence[str], ctx: Context) -> list[Block]:
    """The task's effect-size figure: every pair's mean difference with its interval, one
    panel per metric (nothing when no metric has a pair, or without figures)."""
    if not ctx.figures:
        return []
    panels = []
    for m in metrics:
        res = ctx.results.get((task, m))
        if res is None or not len(res.pairs):
            continue
        # Fisher's LSD says nothing without a significant F: every pair is drawn hollow then.
        protected = ctx.posthoc != "lsd" or significant(res.aov.p, ctx.alpha)
        sig = [protected and significant(p, ctx.alpha) for p in res.pairs["p"]]
        panels.append((axis_label(m, "difference in "), res.pairs, sig))
    if not panels:
        return []
    rel = f"figures/{slug(task)}__effects.{ctx.shown}"
    level = f"{fmt(100 * (1 - ctx.alpha))} %"
    name = POSTHOC_NAMES[ctx.posthoc]
    width = forest.plot_effects(panels, f"{task}: pairwise mean differences, {level} intervals "
                                f"({name})", ctx.out_dir / rel, ctx.formats, ctx.dpi)
    caption = (f"{task}: the difference of the means of every pair of models (A - B), with its "
               f"{level} interval by {name}, one panel per metric; filled: significant at alpha = "
               f"{fmt(ctx.alpha)}, hollow: not. The dotted line is no difference.")
    ctx.add("figures", {"task": task, "metric": "", "kind": "effects", "factor": "",
                        "path": rel, "n": int(sum(len(p) for _, p, _ in panels)),
                        "left_out": ""})
    return [Heading(3, f"{task}: pairwise effects"),
            Figure(rel, caption, f"{task} pairwise mean differences", width)]


# --------------------------------------------------------------------------- sweeps


def sweep_blocks(task: TaskResult, ctx: Context) -> list[Block]:
    """The task's prescriptive sweep: its primary metric against every swept numeric
    parameter (the ``sweeps`` table), a figure (unless ``ctx.figures`` is off) and the best
    level per parameter and model; nothing when no parameter is swept."""
    rows = ctx.frame("sweeps")
    rows = rows[rows["task"] == task.task]
    if rows.empty:
        return []
    metric = str(rows["metric"].iloc[0])
    params = list(dict.fromkeys(rows["parameter"]))
    labels = sweeps.sweep_labels(task, params)
    panels = [(labels[p], [sweeps.Series(m, g["level"].to_numpy(float), g["mean"].to_numpy(float),
                                         g["ci_low"].to_numpy(float), g["ci_high"].to_numpy(float))
                           for m, g in rows[rows["parameter"] == p].groupby("model", sort=False)])
              for p in params]
    level = f"{fmt(100 * (1 - ctx.alpha))} %"
    figure: list[Block] = []
    if ctx.figures:
        rel = f"figures/{slug(task.task)}__{slug(metric)}__sweeps.{ctx.shown}"
        width = sweeps.plot_sweeps(panels, ctx.colors, f"{task.task}: {metric} against the "
                                   f"swept parameters (mean, {level} t interval)",
                                   axis_label(metric), ctx.out_dir / rel, ctx.formats, ctx.dpi)
        counts = {p: int(rows.loc[rows["parameter"] == p, "n"].sum()) for p in params}
        caption = (f"{task.task}: the mean of {metric} at each level of every swept parameter, "
                   f"per model (dots, joined by lines); the band is the {level} Student t "
                   "interval of each level's mean (mean +/- t SD / sqrt(n), t the Student "
                   "quantile at n - 1 df), drawn between the levels. Trials per panel: "
                   f"{', '.join(f'{p} {n}' for p, n in counts.items())}.")
        ctx.add("figures", {"task": task.task, "metric": metric, "kind": "sweep",
                            "factor": ", ".join(params), "path": rel, "n": max(counts.values()),
                            "left_out": _left_out_text(task, ctx.n_top)})
        figure.append(Figure(rel, caption, f"{task.task} {metric} against the swept parameters",
                             width))
    sign = 1.0 if higher_is_better(metric) else -1.0
    best = [g.loc[(sign * g["mean"]).idxmax()] for _, g in
            rows.groupby(["parameter", "model"], sort=False)]
    spread = rows.groupby(["parameter", "model"], sort=False)["mean"].agg(np.ptp).to_list()
    summary = pd.DataFrame({
        "parameter": [b["parameter"] for b in best], "model": [b["model"] for b in best],
        "best level": [level_label(b["level"]) for b in best],
        "n": [fmt(b["n"]) for b in best],
        f"mean [{level} CI]": [f"{fmt(b['mean'])} [{fmt(b['ci_low'])}, {fmt(b['ci_high'])}]"
                               for b in best],
        "range of the means": [fmt(v) for v in spread]})
    best_table = Table(summary)
    text = (f"Prescriptive sweep of {metric}, the task's primary metric: for each swept numeric "
            "parameter (a factor or model parameter with more than one level, a relative factor "
            "by its ratio) and each model with more than one of its levels, the mean at every "
            "level with its Student t interval. A level's mean pools the trials over the other "
            f"factors' levels; the topological model is at n_top = {ctx.n_top} except on the "
            "n_top axis, which takes every n_top. As a rule of thumb, intervals that do not "
            "overlap differ, while overlapping ones may still differ (Cumming and Finch 2005); "
            "the post-hoc tables and the two-way ANOVAs test that. Best level: the highest mean"
            + (" (lowest: lower is better)" if sign < 0 else "")
            + "; the range of the means says how much the parameter matters. Values in "
            "tables/sweeps.csv.")
    return [Heading(3, f"{task.task}: {metric} against the swept parameters"), Para(text),
            *figure, best_table, *dash_note(best_table, "an interval needs at least two trials "
                                            "at the level")]


# --------------------------------------------------------------------------- summaries


def recommendation_blocks(tasks: Sequence[str], ctx: Context) -> list[Block]:
    """The recommendation section: its table (``tables/recommendation.csv``, filled by
    :func:`recommend_all`) and the tasks it cannot rank."""
    primary = primary_metrics(ctx.primary)
    skipped = [task if task not in primary else f"{task} ({primary[task]} not recorded)"
               for task in tasks
               if task not in primary or ((task, primary[task]) not in ctx.results
                                          and (task, primary[task]) not in ctx.survival)]
    rec = ctx.frame("recommendation")
    name = POSTHOC_NAMES[ctx.posthoc]
    protection = (" The LSD p-value is given even when the omnibus F test is not significant; "
                  "the note flags it." if ctx.posthoc == "lsd" else "")
    censored = (rec["posthoc"] == LOGRANK).to_numpy(bool) if not rec.empty else np.zeros(0)
    blocks: list[Block] = [Heading(2, "Recommendation"), Para(
        "Per task, the best model on its primary metric (higher is better, lower for a metric "
        "declared so), its value (the mean over the compared trials), the runner-up and the "
        f"test of their difference by {name}.{protection} "
        "Beside it, the rank tests' conclusion: the best model by mean rank and Dunn's test "
        "against the next, after Kruskal-Wallis; 'agree' says whether both name the same best "
        "model with the same verdict."
        + (" A primary metric that is a censored time (set to the trial length when its event "
           "never happens) is ranked by its Kaplan-Meier median instead (the restricted mean "
           "on ties) and tested by the Holm-adjusted pairwise log-rank test; it has no rank "
           "test beside it." if censored.any() else ""))]
    if not rec.empty:
        def _value(row: dict, which: str) -> str:
            if row["posthoc"] == LOGRANK:
                if which == "runner_up" and row["runner_up"] is None:
                    return fmt(None)
                return "median " + fmt_time(row[f"{which}_median"], row["horizon"])
            return fmt(row[f"{which}_mean"])

        records = rec.to_dict("records")
        shown = rec.assign(best_value=[_value(r, "best") for r in records],
                           runner_up_value=[_value(r, "runner_up") for r in records],
                           test=[r["posthoc"] if r["posthoc"] == LOGRANK else name
                                 for r in records])
        frame = table(shown, {"task": "task", "metric": "metric", "best": "best",
                              "best_value": "best value", "runner_up": "runner-up",
                              "runner_up_value": "runner-up value", "diff": "difference",
                              "test": "test", "p": "p", "significant": "significant",
                              "rank_best": "best by rank", "dunn_p": "Dunn p", "agree": "agree",
                              "note": "note"}).frame
        # Each row links to its task's section and to the section of its primary metric.
        block = Table(frame, links={
            "task": [anchor(f"Task: {t}") for t in rec["task"]],
            "metric": [anchor(f"{t}: {m}") for t, m in zip(rec["task"], rec["metric"],
                                                           strict=True)]})
        blocks += [block, *dash_note(block, "the note says why" + (
            "; a censored time has no mean, no difference beside a median not reached, and no "
            "rank test" if censored.any() else ""))]
    if skipped:
        blocks.append(Para(f"Not ranked (no primary metric): {', '.join(skipped)}."))
    return blocks


def assumptions_blocks(ctx: Context) -> list[Block]:
    """Every ANOVA's assumption checks in one table, and how many fail."""
    checks = ctx.frame("assumptions")
    if checks.empty:
        return []
    unequal = int((checks["equal_variances"] == False).sum())  # noqa: E712 (None: undefined)
    skewed = int((checks["normal_residuals"] == False).sum())  # noqa: E712
    text = (f"Of {len(checks)} one-way ANOVAs, {unequal} show unequal variances (Levene, "
            f"median-centred) and {skewed} non-normal residuals (Shapiro-Wilk up to 5,000 "
            "trials, D'Agostino-Pearson beyond) at alpha = "
            f"{fmt(ctx.alpha)}. With many trials these tests flag small departures; the "
            "skewness and excess kurtosis (0 for normal errors) say how large they are. Where "
            "an assumption fails, read the Kruskal-Wallis test and Dunn's test beside the "
            "ANOVA; the recommendation says where their conclusions differ.")
    block = table(checks, {
        "task": "task", "metric": "metric", "n": "n", "levene_W": "Levene W",
        "levene_p": "Levene p", "normality_test": "normality test",
        "normality_stat": "statistic", "normality_p": "p", "skew": "skewness",
        "excess_kurtosis": "excess kurtosis"})
    return [Heading(2, "Assumptions of the ANOVA"), Para(text), block,
            *dash_note(block, "Levene's test needs two models with some variance; the "
                       "residuals' normality, skewness and kurtosis need residuals that vary")]
