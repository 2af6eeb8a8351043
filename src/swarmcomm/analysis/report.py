"""The analysis report: statistics, figures and tables of a results table, in one folder.

:func:`analyze_frame` turns a results table (one row per trial) into ``report.md``,
``report.html``, ``figures/*.png`` and ``tables/*.csv``; :func:`analyze` does the same from a
campaign's SQLite database. This module composes the document: its header, one section per
task (each metric's section by :mod:`~swarmcomm.analysis.sections`, which fills the tables and
the text from the same values), the recommendation (:mod:`~swarmcomm.analysis.recommend`), the
assumptions summary and the glossary; :mod:`~swarmcomm.analysis.inputs` checks the inputs and
:mod:`~swarmcomm.analysis.write` renders the blocks as Markdown, HTML and LaTeX tables.

Rules
-----
- Only trials with ``status == "done"`` are analysed; the others are counted, per task and
  status, as left out.
- Model comparisons (descriptives, one-way ANOVA, post-hoc tests, Kruskal-Wallis and Dunn,
  assumption checks, two-way ANOVA, box plots, effect sizes, recommendation) use the topological model at ``n_top`` only; the n_top test uses every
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

from collections.abc import Sequence
from pathlib import Path

import pandas as pd

from swarmcomm.analysis import plots
from swarmcomm.analysis.context import TABLE_COLUMNS, Context
from swarmcomm.analysis.format import fmt as _fmt
from swarmcomm.analysis.format import glossary as _glossary
from swarmcomm.analysis.format import level_label as _level_label
from swarmcomm.analysis.format import sorted_levels as _sorted_levels
from swarmcomm.analysis.format import table as _table
from swarmcomm.analysis.inputs import (
    PathLike,
    check_dpi,
    check_options,
    check_posthoc,
    figure_formats,
    load_reference,
    prepare,
)
from swarmcomm.analysis.latex import write_latex
from swarmcomm.analysis.posthoc import POSTHOC_NAMES
from swarmcomm.analysis.provenance import (
    Provenance,
    from_database,
    provenance_lines,
    write_provenance,
)
from swarmcomm.analysis.recommend import recommendations
from swarmcomm.analysis.sections import TOPO, analyse_metric, effects_figure
from swarmcomm.analysis.stats import (
    META_COLUMNS,
    default_metrics,
    detect_factors,
    ordered_models,
    ordered_tasks,
)
from swarmcomm.analysis.write import (
    Block,
    Contents,
    Heading,
    Para,
    render_html,
    render_markdown,
    write_report,
)
from swarmcomm.config import ConfigError
from swarmcomm.files import staged_folder
from swarmcomm.tasks.base import metric_catalog

__all__ = ["analyze", "analyze_frame", "load_reference", "render_markdown", "render_html",
           "TABLE_COLUMNS"]


# --------------------------------------------------------------------------- per task


def _left_out_text(n_failed: int, by_status: str, other_n_top: int, n_top: int) -> str:
    parts = [f"{n_failed} unfinished trials" + (f" ({by_status})" if by_status else "")]
    if other_n_top:
        parts.append(f"{other_n_top} topological trials at n_top != {n_top}")
    return ", ".join(parts)


def _analyse_task(rows: pd.DataFrame, task: str, ctx: Context) -> list[Block]:
    """Every metric of one task, with the task's trial counts."""
    done = rows[rows["status"] == "done"]
    failed = rows[rows["status"] != "done"]
    by_status = ", ".join(f"{s}: {c}" for s, c in failed["status"].value_counts().items())
    factors, skipped = detect_factors(done, ctx.excluded)
    other = (done["model"] == TOPO) & done["n_top"].notna() & (done["n_top"] != ctx.n_top)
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
        blocks += analyse_metric(task, metric, comp, done, factors, left, ctx)
    return blocks + effects_figure(task, metrics, ctx)


def _task_summary(rows: pd.DataFrame, done: pd.DataFrame, failed: pd.DataFrame,
                  factors: Sequence[str], skipped: Sequence[str], metrics: Sequence[str],
                  other_n_top: int, ctx: Context) -> str:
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


# --------------------------------------------------------------------------- entry points


def _header(frame: pd.DataFrame, ctx: Context, reference: PathLike | None,
            prov: Provenance) -> list[Block]:
    done = int((frame["status"] == "done").sum())
    ref = f"; reference values from {reference}" if reference is not None else ""
    text = (f"{len(frame)} trials, {done} finished and analysed, {len(frame) - done} left out "
            f"(not finished). Settings: n_top = {ctx.n_top} for the topological model in model "
            f"comparisons, alpha = {_fmt(ctx.alpha)}, post-hoc test "
            f"{POSTHOC_NAMES[ctx.posthoc]}{ref}; each ANOVA has a non-parametric companion "
            "(Kruskal-Wallis, Dunn) and its assumption checks. Figures are box plots (box: "
            "quartiles, line: median, whiskers: 1.5 IQR, dots: the trials, jittered, diamond: "
            "mean, letters: models sharing one do not differ) and, per task, the pairwise "
            "differences with their intervals; each caption gives the trials it rests on. "
            "Tables are in tables/*.csv, the main ones also as LaTeX (tables/*.tex).")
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


def _assumptions_block(ctx: Context) -> list[Block]:
    """Every ANOVA's assumption checks in one table, and how many fail."""
    checks = ctx.frame("assumptions")
    if checks.empty:
        return []
    unequal = int((checks["equal_variances"] == False).sum())  # noqa: E712 (None: undefined)
    skewed = int((checks["normal_residuals"] == False).sum())  # noqa: E712
    text = (f"Of {len(checks)} one-way ANOVAs, {unequal} show unequal variances (Levene, "
            f"median-centred) and {skewed} non-normal residuals (Shapiro-Wilk up to 5,000 "
            "trials, D'Agostino-Pearson beyond) at alpha = "
            f"{_fmt(ctx.alpha)}. With many trials these tests flag small departures; the "
            "skewness and excess kurtosis (0 for normal errors) say how large they are. Where "
            "an assumption fails, read the Kruskal-Wallis test and Dunn's test beside the "
            "ANOVA; the recommendation says where their conclusions differ.")
    return [Heading(2, "Assumptions of the ANOVA"), Para(text), _table(checks, {
        "task": "task", "metric": "metric", "n": "n", "levene_W": "Levene W",
        "levene_p": "Levene p", "normality_test": "normality test",
        "normality_stat": "statistic", "normality_p": "p", "skew": "skewness",
        "excess_kurtosis": "excess kurtosis"})]


def _trials_block(ctx: Context) -> list[Block]:
    trials = pd.DataFrame(ctx.rows.get("trials", []), columns=TABLE_COLUMNS["trials"])
    return [Heading(2, "Trials"), _table(trials, {
        "task": "task", "rows": "trials", "done": "analysed", "left_out": "left out",
        "left_out_by_status": "left out by status", "other_n_top": "topological, other n_top",
        "factors": "factors"})]


def analyze_frame(df: pd.DataFrame, out_dir: PathLike, *, n_top: int = 7, alpha: float = 0.05,
                  reference: PathLike | None = None, metrics: Sequence[str] | None = None,
                  provenance: Provenance | None = None, formats: str | Sequence[str] = "png",
                  dpi: int = plots.PRINT_DPI, self_contained: bool = False,
                  posthoc: str = "lsd") -> dict[str, pd.DataFrame]:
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
    posthoc : {"lsd", "tukey", "holm", "games-howell"}
        The pairwise test after the ANOVA (:mod:`swarmcomm.analysis.posthoc`); Fisher's LSD,
        the study's, by default.

    Returns
    -------
    dict of str to pandas.DataFrame
        The tables ``trials, descriptive, anova, posthoc, kruskal, dunn, assumptions,
        two_way, n_top, recommendation, figures`` (columns in :data:`TABLE_COLUMNS`), also
        written to ``tables/NAME.csv``.

    Raises
    ------
    swarmcomm.config.ConfigError
        ``alpha`` outside (0, 1), ``n_top`` not a positive integer, an unknown post-hoc
        method, a bad reference file or a results table without the required columns.
    """
    check_options(n_top, alpha)
    posthoc = check_posthoc(posthoc)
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
        ctx = Context(out_dir=staging, n_top=int(n_top), alpha=float(alpha),
                      metrics=[m for m in metric_list if m not in META_COLUMNS],
                      excluded=sorted(set(metric_list) | set(metric_catalog())),
                      reference=ref, models=models, colors=plots.model_colors(models),
                      formats=formats, dpi=dpi, posthoc=posthoc)
        tasks = ordered_tasks(frame["task"].unique().tolist())
        body: list[Block] = []
        for task in tasks:
            body += _analyse_task(frame[frame["task"] == task], task, ctx)
        prov = provenance if provenance is not None else Provenance()
        head = (_header(frame, ctx, reference, prov) + [Contents()] + _trials_block(ctx)
                + recommendations(tasks, ctx) + _assumptions_block(ctx))
        body += _glossary([m for m in ctx.metrics if m in frame.columns])
        tables = ctx.tables()
        write_report(ctx.out_dir, head + body, tables, self_contained)
        write_latex(ctx.out_dir / "tables", tables)
        write_provenance(ctx.out_dir, prov)
    return tables


def analyze(db_path: PathLike, out_dir: PathLike, *, n_top: int = 7, alpha: float = 0.05,
            reference: PathLike | None = None, metrics: Sequence[str] | None = None,
            formats: str | Sequence[str] = "png", dpi: int = plots.PRINT_DPI,
            self_contained: bool = False, posthoc: str = "lsd") -> dict[str, pd.DataFrame]:
    """Analyse a campaign's results database into a report folder.

    Reads the database with :func:`swarmcomm.campaign.store.load_results` and calls
    :func:`analyze_frame`.

    Parameters
    ----------
    db_path : str or os.PathLike
        The campaign's SQLite results database.
    out_dir, n_top, alpha, reference, metrics, formats, dpi, self_contained, posthoc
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
    check_posthoc(posthoc)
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
                         dpi=dpi, self_contained=self_contained, posthoc=posthoc)
