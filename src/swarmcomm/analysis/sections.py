"""One section of the report: every statistic and figure of one task x metric.

For the models compared (the topological model at the report's n_top): descriptives with the
compact letter display, the one-way ANOVA, the chosen post-hoc comparisons with their
intervals, the non-parametric companion (Kruskal-Wallis, Dunn), the ANOVA's assumption
checks, a model x factor two-way ANOVA per factor, the n_top test and the box plots. Each
number goes to a result table (:class:`~swarmcomm.analysis.context.Context`) and into the
section's text from the same value.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pandas as pd
from scipy import stats as sps

from swarmcomm.analysis import forest, plots
from swarmcomm.analysis.assumptions import check_assumptions
from swarmcomm.analysis.context import Context, MetricResult, significant
from swarmcomm.analysis.format import (
    axis_label,
    counts_text,
    fmt,
    fmt_p,
    level_label,
    slug,
    sorted_levels,
    table,
)
from swarmcomm.analysis.letters import compact_letters
from swarmcomm.analysis.nonparametric import dunn, kruskal_wallis
from swarmcomm.analysis.posthoc import POSTHOC_NAMES, pairwise
from swarmcomm.analysis.stats import (
    OneWayResult,
    describe_by_model,
    higher_is_better,
    one_way_anova,
    two_way_anova,
)
from swarmcomm.analysis.write import Block, Figure, Heading, Para, Table

__all__ = ["analyse_metric", "effects_figure", "TOPO"]

TOPO = "topological"


def _p_phrase(p: float) -> str:
    text = fmt_p(p)
    return f"p {text}" if text.startswith("<") else f"p = {text}"


def _verdict(p: float, alpha: float) -> str:
    return ("significant" if significant(p, alpha) else "not significant") + \
        f" at alpha = {fmt(alpha)}"


def anova_text(aov: OneWayResult, alpha: float, what: str) -> str:
    """The sentence reporting a one-way ANOVA."""
    verdict = _verdict(aov.p, alpha) if math.isfinite(aov.F) else \
        "undefined (fewer than two groups, no residual df or zero variance)"
    return (f"One-way ANOVA of {what}: F({fmt(aov.df_between)}, {fmt(aov.df_within)}) = "
            f"{fmt(aov.F)}, {_p_phrase(aov.p)}, eta squared = {fmt(aov.eta_sq, 3)}; "
            f"{verdict}.")


def _ranked(desc_means: dict[str, float], metric: str, models: Sequence[str]) -> list[str]:
    """Models best first on ``metric`` (stable for ties)."""
    sign = -1.0 if higher_is_better(metric) else 1.0
    return sorted(models, key=lambda m: (sign * desc_means[m], list(models).index(m)))


# --------------------------------------------------------------------------- blocks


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


def _descriptive_block(desc: pd.DataFrame, with_ref: bool) -> Block:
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
    return Table(pd.DataFrame(cells))


def _posthoc_blocks(task: str, metric: str, pairs: pd.DataFrame, aov: OneWayResult,
                    ctx: Context) -> tuple[bool, list[Block]]:
    """The post-hoc table (Fisher's LSD only after a significant F: it is protected by it)."""
    name = POSTHOC_NAMES[ctx.posthoc]
    if ctx.posthoc == "lsd" and not significant(aov.p, ctx.alpha):
        return False, [Para("Fisher's LSD not run: the omnibus F test is not significant.")]
    rows = pairs.copy()
    rows.insert(0, "method", ctx.posthoc)
    rows.insert(0, "metric", metric)
    rows.insert(0, "task", task)
    rows["significant"] = [significant(p, ctx.alpha) for p in rows["p"]]
    for row in rows.to_dict("records"):
        ctx.add("posthoc", row)
    level = f"{fmt(100 * (1 - ctx.alpha))} %"
    what = {"lsd": f"on the pooled error term (MSE = {fmt(aov.mse)}, df = {fmt(aov.df_within)})",
            "holm": "(pooled-error t tests, Holm's step-down adjustment; Bonferroni intervals)",
            "tukey": "(Tukey-Kramer; simultaneous intervals)",
            "games-howell": "(Welch standard errors and df: no equal-variance assumption)"}
    shown = rows.assign(ci=[f"[{fmt(lo)}, {fmt(hi)}]" for lo, hi in
                            zip(rows["ci_low"], rows["ci_high"], strict=True)])
    stat = "t" if ctx.posthoc in ("lsd", "holm") else "q"
    return True, [Para(f"{name} {what[ctx.posthoc]}, {level} intervals of A - B:"),
                  table(shown, {"model_a": "model A", "model_b": "model B", "diff": "A - B",
                                "ci": f"{level} CI", "stat": stat, "df": "df", "p": "p",
                                "d": "d", "significant": "significant"})]


def _rank_blocks(task: str, metric: str, y: np.ndarray, g: np.ndarray, ctx: Context
                 ) -> tuple[object, pd.DataFrame, list[Block]]:
    """Kruskal-Wallis and, where it is significant, Dunn's test."""
    kw = kruskal_wallis(y, g)
    sig = significant(kw.p, ctx.alpha)
    ctx.add("kruskal", {"task": task, "metric": metric, **kw.as_dict(), "significant": sig})
    pairs = dunn(y, g, ctx.dunn_adjust, ctx.models)
    text = "undefined (fewer than two groups or every value tied)" if not math.isfinite(kw.H) \
        else _verdict(kw.p, ctx.alpha)
    blocks: list[Block] = [Para(
        f"Non-parametric companion, Kruskal-Wallis: H({fmt(kw.df)}) = {fmt(kw.H)}, "
        f"{_p_phrase(kw.p)}, epsilon squared = {fmt(kw.epsilon_sq, 3)}; {text}.")]
    if not sig:
        return kw, pairs, blocks
    rows = pairs.copy()
    rows.insert(0, "adjust", ctx.dunn_adjust or "none")
    rows.insert(0, "metric", metric)
    rows.insert(0, "task", task)
    rows["significant"] = [significant(p, ctx.alpha) for p in rows["p"]]
    for row in rows.to_dict("records"):
        ctx.add("dunn", row)
    how = "Holm-adjusted" if ctx.dunn_adjust else "unadjusted, protected by the Kruskal-Wallis test"
    blocks += [Para(f"Dunn's test of mean ranks ({how}):"),
               table(rows, {"model_a": "model A", "model_b": "model B",
                            "mean_rank_a": "mean rank A", "mean_rank_b": "mean rank B",
                            "p": "p", "significant": "significant"})]
    return kw, pairs, blocks


def _assumption_block(task: str, metric: str, y: np.ndarray, g: np.ndarray,
                      ctx: Context) -> list[Block]:
    res = check_assumptions(y, g)
    equal = not significant(res.levene_p, ctx.alpha) if math.isfinite(res.levene_p) else None
    normal = (not significant(res.normality_p, ctx.alpha)
              if math.isfinite(res.normality_p) else None)
    ctx.add("assumptions", {"task": task, "metric": metric, **res.as_dict(),
                            "equal_variances": equal, "normal_residuals": normal})
    levene = (f"Levene (median-centred) W = {fmt(res.levene_W)}, {_p_phrase(res.levene_p)}"
              if equal is not None else "Levene undefined")
    norm = (f"{res.normality_test} on the residuals {fmt(res.normality_stat)}, "
            f"{_p_phrase(res.normality_p)}, skewness {fmt(res.skew, 3)}, excess kurtosis "
            f"{fmt(res.excess_kurtosis, 3)}" if normal is not None else
            "residual normality undefined")
    doubt = [] if equal is not False and normal is not False else [
        ("unequal variances" if equal is False else "")
        + (" and " if equal is False and normal is False else "")
        + ("non-normal residuals" if normal is False else "")]
    tail = (f" The ANOVA's assumptions are doubtful ({doubt[0]}); the Kruskal-Wallis test does "
            "not rest on them." if doubt else "")
    return [Para(f"Assumptions: {levene}; {norm}.{tail}")]


def _two_way(task: str, metric: str, sub: pd.DataFrame, factors: Sequence[str],
             ctx: Context) -> list[Block]:
    """A model x factor two-way ANOVA for each factor of the task."""
    if not factors:
        return [Para("No extra factor varies in this task: no two-way ANOVA.")]
    rows = []
    for f in factors:
        part = sub[sub[f].notna()]
        res = two_way_anova(part[metric].to_numpy(float), part["model"].to_numpy(),
                            part[f].to_numpy())
        row = {"task": task, "metric": metric, "factor": f, **res}
        ctx.add("two_way", row)
        rows.append(row)
    frame = pd.DataFrame(rows)
    return [Para("Model x factor two-way ANOVA (type II, factor categorical), interaction term:"),
            table(frame, {"factor": "factor", "F_interaction": "F", "df_interaction": "df",
                          "df_resid": "df resid", "p_interaction": "p",
                          "partial_eta_sq_interaction": "partial eta sq",
                          "p_factor": "p (factor)", "note": "note"})]


def _n_top_test(task: str, metric: str, done: pd.DataFrame, ctx: Context) -> list[Block]:
    """Does n_top change the topological results? One-way ANOVA over the n_top levels."""
    topo = done[(done["model"] == TOPO) & done[metric].notna() & done["n_top"].notna()]
    if topo.empty:
        return []
    y = topo[metric].to_numpy(float)
    aov = one_way_anova(y, topo["n_top"].to_numpy(float))
    means = topo.groupby("n_top")[metric].mean()
    means_text = "; ".join(f"{level_label(k)}: {fmt(v)}" for k, v in means.items())
    level_text = ", ".join(level_label(v) for v in means.index)
    note = "" if aov.k >= 2 else "a single n_top level: nothing to compare"
    ctx.add("n_top", {"task": task, "metric": metric, "levels": level_text, "n": aov.n,
                      "F": aov.F, "df_between": aov.df_between, "df_within": aov.df_within,
                      "p": aov.p, "eta_sq": aov.eta_sq,
                      "significant": significant(aov.p, ctx.alpha), "means": means_text,
                      "note": note})
    if aov.k < 2:  # recorded in tables/n_top.csv with its note; nothing to say in the text
        return []
    text = anova_text(aov, ctx.alpha, f"n_top ({level_text}) among {aov.n} topological trials")
    return [Para(f"{text} Means by n_top: {means_text}.")]


def _metric_figures(task: str, metric: str, sub: pd.DataFrame, factors: Sequence[str],
                    left: str, letters: dict[str, str], ctx: Context) -> list[Block]:
    """The overall box plot (with the letters) and one figure per factor."""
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


# --------------------------------------------------------------------------- entry points


def analyse_metric(task: str, metric: str, comp: pd.DataFrame, done: pd.DataFrame,
                   factors: Sequence[str], left: str, ctx: Context) -> list[Block]:
    """Every statistic and figure of one task x metric.

    Parameters
    ----------
    task, metric : str
        The section's task and metric column.
    comp : pandas.DataFrame
        The task's finished trials compared across models (topological at the report's n_top).
    done : pandas.DataFrame
        All the task's finished trials (the n_top test uses every topological one).
    factors : sequence of str
        The task's factor columns.
    left : str
        What was left out, for the captions.
    ctx : Context
        Options and result tables (updated).

    Returns
    -------
    list of Block
        The section, heading first.
    """
    sub = comp[comp[metric].notna()]
    missing = len(comp) - len(sub)
    left_metric = left + (f"; {missing} finished trials without a value" if missing else "")
    blocks: list[Block] = [Heading(3, f"{task}: {metric}")]
    if sub.empty:
        return blocks + [Para(f"No value of {metric} among the compared trials.")]
    y, g = sub[metric].to_numpy(float), sub["model"].to_numpy(str)
    models = [m for m in ctx.models if m in set(g)]
    aov = one_way_anova(y, g)
    ctx.add("anova", {"task": task, "metric": metric, **aov.as_dict(),
                      "significant": significant(aov.p, ctx.alpha)})
    pairs = pairwise(y, g, ctx.posthoc, ctx.alpha, ctx.models)
    means = pd.Series(y).groupby(g).mean().to_dict()
    shown, post = _posthoc_blocks(task, metric, pairs, aov, ctx)
    different = [(a, b) for a, b, p in zip(pairs["model_a"], pairs["model_b"], pairs["p"],
                                           strict=True) if shown and significant(p, ctx.alpha)]
    letters = compact_letters(_ranked(means, metric, models), different)
    desc = _descriptive(task, metric, y, g, letters, ctx)
    blocks.append(Para(f"{len(sub)} trials ({counts_text(g, ctx.models)}); left out: "
                       f"{left_metric}."))
    blocks.append(_descriptive_block(desc, ctx.reference is not None))
    blocks.append(Para(anova_text(aov, ctx.alpha, "the communication model")))
    blocks += post
    kw, rank_pairs, rank = _rank_blocks(task, metric, y, g, ctx)
    blocks += rank
    blocks += _assumption_block(task, metric, y, g, ctx)
    ctx.results[(task, metric)] = MetricResult(desc, aov, pairs, kw, rank_pairs)
    blocks += _two_way(task, metric, sub, factors, ctx)
    blocks += _n_top_test(task, metric, done, ctx)
    blocks += _metric_figures(task, metric, sub, factors, left_metric, letters, ctx)
    return blocks


def effects_figure(task: str, metrics: Sequence[str], ctx: Context) -> list[Block]:
    """The task's effect-size figure: every pair's mean difference with its interval, one
    panel per metric (nothing when no metric has a pair)."""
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
