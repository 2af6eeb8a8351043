"""The analysis report: statistics, figures and tables of a results table, in one folder.

:func:`analyze_frame` turns a results table (one row per trial) into ``report.md``,
``report.html``, ``figures/*.png`` and ``tables/*.csv``; :func:`analyze` does the same from a
campaign's SQLite database, in three stages:

1. compute (:mod:`~swarmcomm.analysis.compute`, :mod:`~swarmcomm.analysis.recommend`): every
   statistic, as plain tables, no file and no text;
2. document (:mod:`~swarmcomm.analysis.document`, and the header here): typed blocks phrased
   from those values, and the figures they show;
3. write (:mod:`~swarmcomm.analysis.write`, :mod:`~swarmcomm.analysis.latex`): Markdown, HTML
   and the tables as CSV and LaTeX.

:mod:`~swarmcomm.analysis.inputs` checks the inputs first.

Rules
-----
- Only trials with ``status == "done"`` are analysed; the others are counted, per task and
  status, as left out.
- Model comparisons (descriptives, one-way ANOVA, post-hoc tests, Kruskal-Wallis and Dunn,
  assumption checks, two-way ANOVA, box plots, effect sizes, recommendation) use the topological model at ``n_top`` only; the n_top test uses every
  topological trial. Topological trials without an ``n_top`` value count as ``n_top``.
- In a robustness study (a ``reading`` column), comparisons use the default reading; the
  other readings appear in section "Robustness of the recommendations"
  (:mod:`~swarmcomm.analysis.robustness`).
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

from collections.abc import Mapping, Sequence
from pathlib import Path

import pandas as pd

from swarmcomm.analysis import plots
from swarmcomm.analysis.compute import compute
from swarmcomm.analysis.context import TABLE_COLUMNS, Context
from swarmcomm.analysis.document import assumptions_blocks, recommendation_blocks, task_blocks
from swarmcomm.analysis.format import fmt as _fmt
from swarmcomm.analysis.format import glossary as _glossary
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
from swarmcomm.analysis.robustness import readings_note, robustness_section
from swarmcomm.analysis.stats import (
    META_COLUMNS,
    default_metrics,
    ordered_models,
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
from swarmcomm.files import check_output_folder, staged_folder
from swarmcomm.tasks.base import known_tasks, metric_catalog

__all__ = ["analyze", "analyze_frame", "load_reference", "render_markdown", "render_html",
           "TABLE_COLUMNS"]


# --------------------------------------------------------------------------- per task


# --------------------------------------------------------------------------- entry points


def _header(frame: pd.DataFrame, ctx: Context, reference: PathLike | None,
            prov: Provenance) -> list[Block]:
    done = int((frame["status"] == "done").sum())
    ref = f"; reference values from {reference}" if reference is not None else ""
    text = (f"{len(frame)} trials, {done} finished and analysed, {len(frame) - done} left out "
            f"(not finished). Settings: n_top = {ctx.n_top} for the topological model in model "
            f"comparisons, alpha = {_fmt(ctx.alpha)}, post-hoc test "
            f"{POSTHOC_NAMES[ctx.posthoc]}{ref}; each ANOVA has a non-parametric companion "
            "(Kruskal-Wallis, Dunn) and its assumption checks; a metric that is a time "
            "censored at the trial length (such as L and TCAP) gets Kaplan-Meier curves, "
            "median times and log-rank tests instead of an ANOVA. A dash marks a statistic "
            "that cannot be computed. "
            + ("Figures are box plots (box: quartiles, line: median, whiskers: 1.5 IQR, dots: "
               "the trials, jittered, diamond: mean, letters: models sharing one do not "
               "differ) and, per task, the pairwise differences with their intervals; each "
               "caption gives the trials it rests on. " if ctx.figures else
               "No figures were drawn (figures=False). ")
            + "Tables are in tables/*.csv, the main ones also as LaTeX (tables/*.tex).")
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


def _check_primary(primary: Mapping[str, str] | None) -> dict[str, str]:
    """A task -> metric mapping of names (ConfigError otherwise)."""
    if primary is None:
        return {}
    if not isinstance(primary, Mapping) or not all(
            isinstance(k, str) and isinstance(v, str) for k, v in primary.items()):
        raise ConfigError(f"primary must map task names to metric names, got {primary!r}",
                          field="primary")
    return dict(primary)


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
                  posthoc: str = "lsd", primary: Mapping[str, str] | None = None,
                  figures: bool = True) -> dict[str, pd.DataFrame]:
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
    primary : mapping of str to str, optional
        Task -> the metric its recommendation ranks models on, replacing the declared one (a
        campaign file's choice; a combination's ``goal.PR``, docs/model.md section 5.8).
    figures : bool
        Draw the figures (default). False writes the same statistics, text and tables without
        any figure: no ``figures/`` folder, no figure in the report, an empty ``figures``
        table (faster, for runs that only need the numbers).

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
    chosen = _check_primary(primary)
    if isinstance(df, pd.DataFrame) and "task" in df.columns:
        known_tasks(df["task"].unique())  # a combination's metrics join the catalogue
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
                      formats=formats, dpi=dpi, posthoc=posthoc, primary=chosen,
                      figures=bool(figures))
        results = compute(frame, ctx)  # every table first; then the document from them
        tasks = [r.task for r in results]
        body: list[Block] = []
        for result in results:
            body += task_blocks(result, ctx)
        prov = provenance if provenance is not None else Provenance()
        # A robustness study: the comparisons above used the default reading; every reading's
        # recommendation in its own section (docs/model.md section 8).
        robust = robustness_section(df, metric_list, ctx)
        head = (_header(frame, ctx, reference, prov) + readings_note(df) + [Contents()]
                + _trials_block(ctx) + recommendation_blocks(tasks, ctx)
                + (robust.blocks if robust is not None else []) + assumptions_blocks(ctx))
        body += _glossary([m for m in ctx.metrics if m in frame.columns])
        tables = ctx.tables() | (robust.tables if robust is not None else {})
        write_report(ctx.out_dir, head + body, tables, self_contained)
        write_latex(ctx.out_dir / "tables", tables)
        write_provenance(ctx.out_dir, prov)
    return tables


def analyze(db_path: PathLike, out_dir: PathLike, *, n_top: int = 7, alpha: float = 0.05,
            reference: PathLike | None = None, metrics: Sequence[str] | None = None,
            formats: str | Sequence[str] = "png", dpi: int = plots.PRINT_DPI,
            self_contained: bool = False, posthoc: str = "lsd",
            figures: bool = True) -> dict[str, pd.DataFrame]:
    """Analyse a campaign's results database into a report folder.

    Reads the database with :func:`swarmcomm.campaign.store.load_results` and calls
    :func:`analyze_frame`, with the primary metrics the campaign file chose (``primary`` of a
    task entry, kept in the stored campaign definition).

    Parameters
    ----------
    db_path : str or os.PathLike
        The campaign's SQLite results database.
    out_dir, n_top, alpha, reference, metrics, formats, dpi, self_contained, posthoc, figures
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
    check_output_folder(out_dir, inputs=[path])  # before reading a large database
    if reference is not None:
        load_reference(reference)  # fail before reading a large database
    from swarmcomm.analysis.survival import with_trial_lengths
    from swarmcomm.campaign.store import cell_configs, load_results, read_campaign

    # Each trial's length (steps), where its censored times are censored (docs/model.md 7.1).
    frame = with_trial_lengths(load_results(path), cell_configs(path))
    # The primary metrics the campaign file chose (its definition, stored in the database).
    tasks = read_campaign(path).definition.get("tasks", {})
    chosen = {t: s["primary"] for t, s in tasks.items() if isinstance(s, dict) and s.get("primary")}
    return analyze_frame(frame, out_dir, n_top=n_top, alpha=alpha, reference=reference,
                         metrics=metrics, provenance=from_database(path), formats=formats,
                         dpi=dpi, self_contained=self_contained, posthoc=posthoc,
                         primary=chosen, figures=figures)
