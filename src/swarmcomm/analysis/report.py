"""The analysis report: statistics, figures and tables of a results table, in one folder.

:func:`analyze_frame` turns a results table (one row per trial) into ``report.md``,
``report.html``, ``figures/*.png`` and ``tables/*.csv``; :func:`analyze` does the same from a
campaign's SQLite database. This module computes the tables and composes the document's
blocks (about 600 lines: one pass per task and metric that fills both, so that each number in
the text is the one in the tables); :mod:`~swarmcomm.analysis.inputs` checks the inputs and
:mod:`~swarmcomm.analysis.write` renders the blocks as Markdown and HTML.

Rules
-----
- Only trials with ``status == "done"`` are analysed; the others are counted, per task and
  status, as left out.
- Model comparisons (descriptives, one-way ANOVA, LSD, two-way ANOVA, box plots,
  recommendation) use the topological model at ``n_top`` only; the n_top test uses every
  topological trial. Topological trials without an ``n_top`` value count as ``n_top``.
- A task's factors are the columns that are neither meta columns nor metrics and take more
  than one (and at most :data:`~swarmcomm.analysis.stats.MAX_FACTOR_LEVELS`) values among its
  finished trials.
- A metric is analysed for a task when it has at least one value there; non-finite values
  count as missing.

Examples
--------
>>> from swarmcomm.analysis import analyze_frame
>>> tables = analyze_frame(results, "report/")  # doctest: +SKIP
>>> tables["recommendation"][["task", "best", "runner_up", "p"]]  # doctest: +SKIP
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from swarmcomm.analysis import plots
from swarmcomm.analysis.format import axis_label as _axis_label
from swarmcomm.analysis.format import counts_text as _counts_text
from swarmcomm.analysis.format import fmt as _fmt
from swarmcomm.analysis.format import fmt_p as _fmt_p
from swarmcomm.analysis.format import glossary as _glossary
from swarmcomm.analysis.format import level_label as _level_label
from swarmcomm.analysis.format import slug as _slug
from swarmcomm.analysis.format import sorted_levels as _sorted_levels
from swarmcomm.analysis.format import table as _table
from swarmcomm.analysis.inputs import (
    PathLike,
    check_dpi,
    check_options,
    figure_formats,
    load_reference,
    prepare,
)
from swarmcomm.analysis.provenance import (
    Provenance,
    from_database,
    provenance_lines,
    write_provenance,
)
from swarmcomm.analysis.stats import (
    META_COLUMNS,
    OneWayResult,
    default_metrics,
    describe_by_model,
    detect_factors,
    higher_is_better,
    lsd_pair,
    lsd_pairwise,
    one_way_anova,
    ordered_models,
    ordered_tasks,
    primary_metrics,
    two_way_anova,
)
from swarmcomm.analysis.write import (
    Block,
    Contents,
    Figure,
    Heading,
    Para,
    Table,
    anchor,
    render_html,
    render_markdown,
    write_report,
)
from swarmcomm.config import ConfigError
from swarmcomm.files import staged_folder
from swarmcomm.tasks.base import metric_catalog

__all__ = ["analyze", "analyze_frame", "load_reference", "render_markdown", "render_html",
           "TABLE_COLUMNS"]


#: Columns of every table :func:`analyze_frame` returns (and writes to ``tables/NAME.csv``).
TABLE_COLUMNS: dict[str, list[str]] = {
    "trials": ["task", "rows", "done", "left_out", "left_out_by_status", "other_n_top",
               "factors", "skipped_columns", "metrics"],
    "descriptive": ["task", "metric", "model", "n", "mean", "sd", "median", "ref_mean", "ref_sd"],
    "anova": ["task", "metric", "n", "k", "F", "df_between", "df_within", "p", "eta_sq", "mse",
              "significant"],
    "lsd": ["task", "metric", "model_a", "model_b", "mean_a", "mean_b", "n_a", "n_b", "diff",
            "se", "t", "df", "p", "significant"],
    "two_way": ["task", "metric", "factor", "n", "n_models", "n_levels", "F_interaction",
                "df_interaction", "df_resid", "p_interaction", "partial_eta_sq_interaction",
                "F_factor", "df_factor", "p_factor", "partial_eta_sq_factor", "F_model",
                "p_model", "note"],
    "n_top": ["task", "metric", "levels", "n", "F", "df_between", "df_within", "p", "eta_sq",
              "significant", "means", "note"],
    "recommendation": ["task", "metric", "best", "best_mean", "best_n", "runner_up",
                       "runner_up_mean", "runner_up_n", "diff", "t", "df", "p", "omnibus_F",
                       "omnibus_p", "omnibus_significant", "significant", "note"],
    "figures": ["task", "metric", "factor", "path", "n", "left_out"],
}

_TOPO = "topological"



# --------------------------------------------------------------------------- accumulation


@dataclass
class _Context:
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
    rows: dict[str, list[dict]] = field(default_factory=lambda: defaultdict(list))
    primary: dict[str, tuple[pd.DataFrame, OneWayResult]] = field(default_factory=dict)

    @property
    def shown(self) -> str:
        """The format the report links (PNG when written: browsers show it everywhere)."""
        return "png" if "png" in self.formats else self.formats[0]

    def add(self, table: str, row: dict) -> None:
        """Append one row to a result table."""
        self.rows[table].append(row)

    def tables(self) -> dict[str, pd.DataFrame]:
        """Return every result table as a DataFrame with its documented columns."""
        return {name: pd.DataFrame(self.rows.get(name, []), columns=cols)
                for name, cols in TABLE_COLUMNS.items()}


def _significant(p: float, alpha: float) -> bool:
    return bool(math.isfinite(p) and p < alpha)


# --------------------------------------------------------------------------- per metric


def _descriptive(task: str, metric: str, y: np.ndarray, g: np.ndarray,
                 ctx: _Context) -> pd.DataFrame:
    """Descriptives per model with the reference values beside them."""
    desc = describe_by_model(y, g, ctx.models)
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
        "n": [_fmt(v) for v in desc["n"]],
        "mean (SD)": [f"{_fmt(m)} ({_fmt(s)})" for m, s in zip(desc["mean"], desc["sd"],
                                                              strict=True)],
        "median": [_fmt(v) for v in desc["median"]],
    }
    if with_ref:
        cells["reference mean (SD)"] = [
            "" if math.isnan(m) else f"{_fmt(m)} ({_fmt(s)})"
            for m, s in zip(desc["ref_mean"], desc["ref_sd"], strict=True)]
    return Table(pd.DataFrame(cells))


def _anova_text(aov: OneWayResult, alpha: float, what: str) -> str:
    verdict = ("significant" if _significant(aov.p, alpha) else "not significant") + \
        f" at alpha = {_fmt(alpha)}"
    if not math.isfinite(aov.F):
        verdict = "undefined (fewer than two groups, no residual df or zero variance)"
    p_text = _fmt_p(aov.p)
    p_text = f"p {p_text}" if p_text.startswith("<") else f"p = {p_text}"
    return (f"One-way ANOVA of {what}: F({_fmt(aov.df_between)}, {_fmt(aov.df_within)}) = "
            f"{_fmt(aov.F)}, {p_text}, eta squared = {_fmt(aov.eta_sq, 3)}; "
            f"{verdict}.")


def _one_way(task: str, metric: str, y: np.ndarray, g: np.ndarray,
             ctx: _Context) -> tuple[OneWayResult, list[Block]]:
    """One-way ANOVA of the model and, where it is significant, Fisher's LSD."""
    aov = one_way_anova(y, g)
    sig = _significant(aov.p, ctx.alpha)
    ctx.add("anova", {"task": task, "metric": metric, **aov.as_dict(), "significant": sig})
    blocks: list[Block] = [Para(_anova_text(aov, ctx.alpha, "the communication model"))]
    if not sig:
        blocks.append(Para("Fisher's LSD not run: the omnibus F test is not significant."))
        return aov, blocks
    lsd = lsd_pairwise(y, g, aov.mse, aov.df_within, ctx.models)
    lsd.insert(0, "metric", metric)
    lsd.insert(0, "task", task)
    lsd["significant"] = [_significant(p, ctx.alpha) for p in lsd["p"]]
    for row in lsd.to_dict("records"):
        ctx.add("lsd", row)
    blocks.append(Para(f"Fisher's LSD on the pooled error term (MSE = {_fmt(aov.mse)}, "
                        f"df = {_fmt(aov.df_within)}):"))
    blocks.append(_table(lsd, {"model_a": "model A", "model_b": "model B", "diff": "A - B",
                               "t": "t", "df": "df", "p": "p", "significant": "significant"}))
    return aov, blocks


def _two_way(task: str, metric: str, sub: pd.DataFrame, factors: Sequence[str],
             ctx: _Context) -> list[Block]:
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
            _table(frame, {"factor": "factor", "F_interaction": "F", "df_interaction": "df",
                           "df_resid": "df resid", "p_interaction": "p",
                           "partial_eta_sq_interaction": "partial eta sq",
                           "p_factor": "p (factor)", "note": "note"})]


def _n_top_test(task: str, metric: str, done: pd.DataFrame, ctx: _Context) -> list[Block]:
    """Does n_top change the topological results? One-way ANOVA over the n_top levels."""
    topo = done[(done["model"] == _TOPO) & done[metric].notna() & done["n_top"].notna()]
    if topo.empty:
        return []
    y = topo[metric].to_numpy(float)
    aov = one_way_anova(y, topo["n_top"].to_numpy(float))
    means = topo.groupby("n_top")[metric].mean()
    means_text = "; ".join(f"{_level_label(k)}: {_fmt(v)}" for k, v in means.items())
    level_text = ", ".join(_level_label(v) for v in means.index)
    note = "" if aov.k >= 2 else "a single n_top level: nothing to compare"
    ctx.add("n_top", {"task": task, "metric": metric, "levels": level_text, "n": aov.n,
                      "F": aov.F, "df_between": aov.df_between, "df_within": aov.df_within,
                      "p": aov.p, "eta_sq": aov.eta_sq,
                      "significant": _significant(aov.p, ctx.alpha), "means": means_text,
                      "note": note})
    if aov.k < 2:  # recorded in tables/n_top.csv with its note; nothing to say in the text
        return []
    text = _anova_text(aov, ctx.alpha, f"n_top ({level_text}) among {aov.n} topological trials")
    return [Para(f"{text} Means by n_top: {means_text}.")]


def _metric_figures(task: str, metric: str, sub: pd.DataFrame, factors: Sequence[str],
                    left: str, ctx: _Context) -> list[Block]:
    """The overall box plot and one box-plot figure per factor; caption with trial counts."""
    models = [m for m in ctx.models if m in set(sub["model"])]
    by_model = {m: grp[metric].to_numpy(float) for m, grp in sub.groupby("model")}
    name = f"{_slug(task)}__{_slug(metric)}"
    rel = f"figures/{name}__all.{ctx.shown}"
    width = plots.plot_overall([by_model[m] for m in models], models, ctx.colors,
                       f"{task}: {metric} by model (n = {len(sub)})", _axis_label(metric),
                       ctx.out_dir / rel,
                       ctx.formats, ctx.dpi)
    caption = (f"{task}, {metric} by model: {len(sub)} trials "
               f"({_counts_text(sub['model'].to_numpy(str), models)}). Left out: {left}.")
    ctx.add("figures", {"task": task, "metric": metric, "factor": "", "path": rel,
                        "n": len(sub), "left_out": left})
    blocks: list[Block] = [Figure(rel, caption, f"{task} {metric} by model", width)]
    for f in factors:
        blocks.append(_factor_figure(task, metric, sub, f, models, left, ctx))
    return blocks


def _factor_figure(task: str, metric: str, sub: pd.DataFrame, factor: str,
                   models: Sequence[str], left: str, ctx: _Context) -> Block:
    """One figure: the metric by model, one panel per level of ``factor``."""
    part = sub[sub[factor].notna()]
    panels = []
    for level in _sorted_levels(part[factor]):
        cell = part[part[factor] == level]
        groups = {m: g[metric].to_numpy(float) for m, g in cell.groupby("model")}
        panels.append((f"{factor} = {_level_label(level)} (n = {len(cell)})",
                       [groups.get(m, np.zeros(0)) for m in models]))
    rel = f"figures/{_slug(task)}__{_slug(metric)}__by_{_slug(factor)}.{ctx.shown}"
    width = plots.plot_by_factor(panels, models, ctx.colors,
                         f"{task}: {metric} by model and {factor} (n = {len(part)})",
                         _axis_label(metric),
                         ctx.out_dir / rel, ctx.formats, ctx.dpi)
    extra = len(sub) - len(part)
    more = f"; {extra} trials without a value of {factor}" if extra else ""
    caption = (f"{task}, {metric} by model, one panel per level of {factor}: {len(part)} trials. "
               f"Left out: {left}{more}.")
    ctx.add("figures", {"task": task, "metric": metric, "factor": factor, "path": rel,
                        "n": len(part), "left_out": left + more})
    return Figure(rel, caption, f"{task} {metric} by model and {factor}", width)


def _analyse_metric(task: str, metric: str, comp: pd.DataFrame, done: pd.DataFrame,
                    factors: Sequence[str], left: str, ctx: _Context) -> list[Block]:
    """Every statistic and figure of one task x metric."""
    sub = comp[comp[metric].notna()]
    missing = len(comp) - len(sub)
    left_metric = left + (f"; {missing} finished trials without a value" if missing else "")
    blocks: list[Block] = [Heading(3, f"{task}: {metric}")]
    if sub.empty:
        return blocks + [Para(f"No value of {metric} among the compared trials.")]
    y, g = sub[metric].to_numpy(float), sub["model"].to_numpy(str)
    desc = _descriptive(task, metric, y, g, ctx)
    blocks.append(Para(f"{len(sub)} trials ({_counts_text(g, ctx.models)}); left out: "
                        f"{left_metric}."))
    blocks.append(_descriptive_block(desc, ctx.reference is not None))
    aov, one = _one_way(task, metric, y, g, ctx)
    ctx.primary[f"{task}\x00{metric}"] = (desc, aov)
    blocks += one
    blocks += _two_way(task, metric, sub, factors, ctx)
    blocks += _n_top_test(task, metric, done, ctx)
    blocks += _metric_figures(task, metric, sub, factors, left_metric, ctx)
    return blocks


# --------------------------------------------------------------------------- per task


def _left_out_text(n_failed: int, by_status: str, other_n_top: int, n_top: int) -> str:
    parts = [f"{n_failed} unfinished trials" + (f" ({by_status})" if by_status else "")]
    if other_n_top:
        parts.append(f"{other_n_top} topological trials at n_top != {n_top}")
    return ", ".join(parts)


def _analyse_task(rows: pd.DataFrame, task: str, ctx: _Context) -> list[Block]:
    """Every metric of one task, with the task's trial counts."""
    done = rows[rows["status"] == "done"]
    failed = rows[rows["status"] != "done"]
    by_status = ", ".join(f"{s}: {c}" for s, c in failed["status"].value_counts().items())
    factors, skipped = detect_factors(done, ctx.excluded)
    other = (done["model"] == _TOPO) & done["n_top"].notna() & (done["n_top"] != ctx.n_top)
    comp = done[~other]
    metrics = [m for m in ctx.metrics if m in done.columns and done[m].notna().any()]
    ctx.add("trials", {"task": task, "rows": len(rows), "done": len(done),
                       "left_out": len(failed), "left_out_by_status": by_status,
                       "other_n_top": int(other.sum()), "factors": ", ".join(factors),
                       "skipped_columns": ", ".join(skipped), "metrics": ", ".join(metrics)})
    left = _left_out_text(len(failed), by_status, int(other.sum()), ctx.n_top)
    blocks: list[Block] = [Heading(2, f"Task: {task}"), Para(_task_summary(
        rows, done, failed, factors, skipped, metrics, int(other.sum()), ctx))]
    if done.empty:
        return blocks + [Para("No finished trial: nothing to analyse.")]
    for metric in metrics:
        blocks += _analyse_metric(task, metric, comp, done, factors, left, ctx)
    return blocks


def _task_summary(rows: pd.DataFrame, done: pd.DataFrame, failed: pd.DataFrame,
                  factors: Sequence[str], skipped: Sequence[str], metrics: Sequence[str],
                  other_n_top: int, ctx: _Context) -> str:
    levels = ", ".join(f"{f} ({', '.join(_level_label(v) for v in _sorted_levels(done[f]))})"
                       for f in factors) or "none"
    text = (f"{len(rows)} trials, {len(done)} finished and analysed, {len(failed)} left out "
            f"(not finished). Model comparisons use the topological model at n_top = "
            f"{ctx.n_top}" + (f" ({other_n_top} topological trials at other n_top are used "
                              "only in the n_top test)" if other_n_top else "") +
            f". Factors: {levels}. Metrics: {', '.join(metrics) or 'none'}.")
    if skipped:
        text += f" Varying columns not treated as factors (too many values): {', '.join(skipped)}."
    return text


# --------------------------------------------------------------------------- recommendation


def _recommend(task: str, desc: pd.DataFrame, aov: OneWayResult, ctx: _Context) -> dict:
    """Best model on the primary metric, the runner-up and the LSD test between them."""
    metric = primary_metrics()[task]
    ranked = desc.sort_values("mean", ascending=not higher_is_better(metric),
                              kind="stable").reset_index(drop=True)
    best = ranked.iloc[0]
    row = {"task": task, "metric": metric, "best": best["model"],
           "best_mean": best["mean"], "best_n": int(best["n"]), "runner_up": None,
           "runner_up_mean": math.nan, "runner_up_n": 0, "diff": math.nan, "t": math.nan,
           "df": aov.df_within, "p": math.nan, "omnibus_F": aov.F, "omnibus_p": aov.p,
           "omnibus_significant": _significant(aov.p, ctx.alpha)}
    if len(ranked) < 2:
        return row | {"significant": False, "note": "a single model: nothing to compare"}
    second = ranked.iloc[1]
    t, p = lsd_pair(best["mean"], best["n"], second["mean"], second["n"], aov.mse,
                    aov.df_within)
    row.update(runner_up=second["model"], runner_up_mean=second["mean"],
               runner_up_n=int(second["n"]), diff=best["mean"] - second["mean"], t=t, p=p)
    note = "" if row["omnibus_significant"] else (
        f"omnibus F not significant at alpha = {_fmt(ctx.alpha)}: unprotected LSD"
        if math.isfinite(aov.F) else "omnibus F undefined (zero variance or no residual df)")
    return row | {"significant": row["omnibus_significant"] and _significant(p, ctx.alpha),
                  "note": note}


def _recommendations(tasks: Sequence[str], ctx: _Context) -> list[Block]:
    """The recommendation table and the list of tasks it skips."""
    skipped = []
    primary = primary_metrics()
    for task in tasks:
        key = f"{task}\x00{primary.get(task, '')}"
        if task not in primary or key not in ctx.primary:
            skipped.append(task if task not in primary else
                           f"{task} ({primary[task]} not recorded)")
            continue
        ctx.add("recommendation", _recommend(task, *ctx.primary[key], ctx))
    rec = pd.DataFrame(ctx.rows.get("recommendation", []),
                       columns=TABLE_COLUMNS["recommendation"])
    blocks: list[Block] = [Heading(2, "Recommendation"), Para(
        "Per task, the best model on its primary metric (higher is better, lower for a "
             "metric declared so), the runner-up "
             "and Fisher's LSD test of their difference on the one-way ANOVA's pooled error "
             "term. The LSD p-value is given even when the omnibus F test is not significant; "
             "the note flags it.")]
    if not rec.empty:
        table = _table(rec, {"task": "task", "metric": "metric", "best": "best",
                             "best_mean": "best mean", "runner_up": "runner-up",
                             "runner_up_mean": "runner-up mean", "diff": "difference",
                             "p": "LSD p", "significant": "significant", "note": "note"})
        # Each row links to its task's section and to the section of its primary metric.
        blocks.append(Table(table.frame, links={
            "task": [anchor(f"Task: {t}") for t in rec["task"]],
            "metric": [anchor(f"{t}: {m}") for t, m in zip(rec["task"], rec["metric"],
                                                           strict=True)]}))
    if skipped:
        blocks.append(Para(f"Not ranked (no primary metric): {', '.join(skipped)}."))
    return blocks


# --------------------------------------------------------------------------- entry points


def _header(frame: pd.DataFrame, ctx: _Context, reference: PathLike | None,
            prov: Provenance) -> list[Block]:
    done = int((frame["status"] == "done").sum())
    ref = f"; reference values from {reference}" if reference is not None else ""
    text = (f"{len(frame)} trials, {done} finished and analysed, {len(frame) - done} left out "
            f"(not finished). Settings: n_top = {ctx.n_top} for the topological model in model "
            f"comparisons, alpha = {_fmt(ctx.alpha)}{ref}. Figures are box plots (box: "
            "quartiles, line: median, whiskers: 1.5 IQR, dots: the trials, jittered, diamond: "
            "mean); each caption gives "
            "the trials it rests on. Tables are in tables/*.csv.")
    blocks: list[Block] = [Heading(1, "swarmcomm analysis report")]
    blocks += [Para(line) for line in provenance_lines(prov)]
    blocks.append(Para(text))
    if "OVL" in frame.columns and done:
        worst = float(frame.loc[frame["status"] == "done", "OVL"].max())
        blocks.append(Para(f"Rigid bodies: the deepest overlap of two bodies (or of a body and a "
                            f"wall or solid) left after contact resolution in any trial is "
                            f"{_fmt(worst)} px (metric OVL; contact tolerance 1e-6 px)."))
    absent = [m for m in ctx.metrics if m not in frame.columns]
    if absent:
        blocks.append(Para(f"Metrics not in the results table: {', '.join(absent)}."))
    if ctx.reference is not None:
        keys = set(zip(frame["task"], frame["model"], strict=True))
        unmatched = sum((t, m) not in keys for t, m in zip(ctx.reference["task"],
                                                            ctx.reference["model"], strict=True))
        if unmatched:
            blocks.append(Para(f"{unmatched} reference rows name a task/model pair absent from "
                                "the results and are not shown."))
    return blocks


def _trials_block(ctx: _Context) -> list[Block]:
    trials = pd.DataFrame(ctx.rows.get("trials", []), columns=TABLE_COLUMNS["trials"])
    return [Heading(2, "Trials"), _table(trials, {
        "task": "task", "rows": "trials", "done": "analysed", "left_out": "left out",
        "left_out_by_status": "left out by status", "other_n_top": "topological, other n_top",
        "factors": "factors"})]


def analyze_frame(df: pd.DataFrame, out_dir: PathLike, *, n_top: int = 7, alpha: float = 0.05,
                  reference: PathLike | None = None, metrics: Sequence[str] | None = None,
                  provenance: Provenance | None = None, formats: str | Sequence[str] = "png",
                  dpi: int = plots.PRINT_DPI,
                  self_contained: bool = False) -> dict[str, pd.DataFrame]:
    """Analyse a results table and write the report folder.

    Parameters
    ----------
    df : pandas.DataFrame
        One row per trial: ``task``, ``model``, ``status`` (required), ``n_top`` and the other
        meta columns, factor columns and metric columns (see the module docstring).
    out_dir : str or os.PathLike
        Folder to write ``report.md``, ``report.html``, ``figures/*.png`` and
        ``tables/*.csv`` into (created if needed; existing files of the same name are
        replaced).
    n_top : int
        The topological model's n_top used in model comparisons (docs/model.md section 3.2: reported at 7).
    alpha : float
        Significance level, in (0, 1).
    reference : str or os.PathLike, optional
        CSV of reference values (task, metric, model, mean, sd), shown beside ours.
    metrics : sequence of str, optional
        Metric columns to analyse; default :func:`~swarmcomm.analysis.stats.default_metrics`.
    provenance : Provenance, optional
        Where the results come from (:func:`swarmcomm.analysis.provenance.from_database`);
        written to ``provenance/`` and stated in the header. Default: this analysis's
        versions only.
    formats : str or sequence of str
        Figure formats, ``"png,pdf,svg"`` or a list; the report links the PNG (else the first).
    dpi : int
        Resolution of raster figures, dots per inch (default 200).
    self_contained : bool
        Embed the figures in report.html (data URIs), so that the page stands alone.

    Returns
    -------
    dict of str to pandas.DataFrame
        The tables ``trials, descriptive, anova, lsd, two_way, n_top, recommendation,
        figures`` (columns in :data:`TABLE_COLUMNS`), also written to ``tables/NAME.csv``.

    Raises
    ------
    swarmcomm.config.ConfigError
        ``alpha`` outside (0, 1), ``n_top`` not a positive integer, a bad reference file or a
        results table without the required columns.
    """
    check_options(n_top, alpha)
    formats = figure_formats(formats)
    dpi = check_dpi(dpi)
    metric_list = list(default_metrics() if metrics is None else
                       [metrics] if isinstance(metrics, str) else metrics)
    ref = load_reference(reference) if reference is not None else None
    frame = prepare(df, metric_list)
    if metrics is not None:
        unknown = [m for m in metric_list if m not in frame.columns]
        if unknown:
            have = [c for c in frame.columns if c in metric_catalog()]
            raise ConfigError(f"unknown metric(s) {', '.join(map(repr, unknown))}: the results "
                              f"hold {', '.join(have)}", field="metrics")
    models = ordered_models(frame["model"].unique().tolist())
    # Built in a hidden folder, then moved in whole, report.md last: a killed run leaves the old
    # report or visibly none, never old tables beside new figures.
    with staged_folder(out_dir, last=("report.html", "report.md")) as staging:
        ctx = _Context(out_dir=staging, n_top=int(n_top), alpha=float(alpha),
                       metrics=[m for m in metric_list if m not in META_COLUMNS],
                       excluded=sorted(set(metric_list) | set(metric_catalog())),
                       reference=ref,
                       models=models, colors=plots.model_colors(models),
                       formats=formats, dpi=dpi)
        tasks = ordered_tasks(frame["task"].unique().tolist())
        body: list[Block] = []
        for task in tasks:
            body += _analyse_task(frame[frame["task"] == task], task, ctx)
        prov = provenance if provenance is not None else Provenance()
        head = (_header(frame, ctx, reference, prov) + [Contents()] + _trials_block(ctx)
                + _recommendations(tasks, ctx))
        body += _glossary([m for m in ctx.metrics if m in frame.columns])
        tables = ctx.tables()
        write_report(ctx.out_dir, head + body, tables, self_contained)
        write_provenance(ctx.out_dir, prov)
    return tables


def analyze(db_path: PathLike, out_dir: PathLike, *, n_top: int = 7, alpha: float = 0.05,
            reference: PathLike | None = None, metrics: Sequence[str] | None = None,
            formats: str | Sequence[str] = "png", dpi: int = plots.PRINT_DPI,
            self_contained: bool = False) -> dict[str, pd.DataFrame]:
    """Analyse a campaign's results database into a report folder.

    Reads the database with :func:`swarmcomm.campaign.store.load_results` and calls
    :func:`analyze_frame`.

    Parameters
    ----------
    db_path : str or os.PathLike
        The campaign's SQLite results database.
    out_dir, n_top, alpha, reference, metrics, formats, dpi, self_contained
        As in :func:`analyze_frame`.

    Returns
    -------
    dict of str to pandas.DataFrame
        As :func:`analyze_frame`.

    Raises
    ------
    swarmcomm.config.ConfigError
        A missing or invalid database, or any error of :func:`analyze_frame`.
    """
    check_options(n_top, alpha)
    figure_formats(formats)
    check_dpi(dpi)
    path = Path(db_path)
    if not path.is_file():
        raise ConfigError(f"results database not found: {path}", "results")
    if reference is not None:
        load_reference(reference)  # fail before reading a large database
    from swarmcomm.campaign.store import load_results

    frame = load_results(path)
    return analyze_frame(frame, out_dir, n_top=n_top, alpha=alpha, reference=reference,
                         metrics=metrics, provenance=from_database(path), formats=formats,
                         dpi=dpi, self_contained=self_contained)
