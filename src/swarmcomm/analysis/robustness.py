"""The report's section "Robustness of the recommendations" (docs/model.md section 8).

In a results table with a ``reading`` column (a robustness study,
:mod:`swarmcomm.campaign.robustness`), the ordinary model comparisons use the ``default``
reading (:func:`swarmcomm.analysis.inputs.prepare`); this section repeats the recommendation
under every reading: per task and reading, the trials of that reading alone go through the
same statistics and the same choice (:func:`swarmcomm.analysis.compute.compute` and
:func:`swarmcomm.analysis.recommend.recommend_all`, on the task's primary metric), which give the
recommended model, its mean, the runner-up and the p-value of the report's post-hoc test
(Fisher's LSD by default) between them. A reading *changes* a task's recommendation when its
best model differs from the best under ``default``. A reading that does not apply to a task
(no trial of it for that task) is shown as not applicable.

The figure draws tasks (rows) by readings (columns), each cell in the recommended model's
colour (the report's model colours), hatched and labelled "ns" where the best and the
runner-up do not differ significantly, outlined where the recommendation changes, grey where
the reading does not apply.
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import pandas as pd

from swarmcomm.analysis.context import Context
from swarmcomm.analysis.format import fmt, fmt_p
from swarmcomm.analysis.inputs import DEFAULT_READING, READING
from swarmcomm.analysis.posthoc import POSTHOC_NAMES
from swarmcomm.analysis.stats import ordered_tasks, primary_metrics
from swarmcomm.analysis.write import Block, Figure, Heading, Para, Table

__all__ = ["HEADING", "COLUMNS", "Robustness", "has_readings", "reading_levels",
           "compute_robustness", "robustness_blocks", "plot_robustness", "robustness_section",
           "readings_note"]

#: The section's title (its anchor is ``robustness-of-the-recommendations``).
HEADING = "Robustness of the recommendations"

#: Columns of the section's tables (``tables/robustness.csv``, ``tables/robustness_verdict.csv``).
COLUMNS: dict[str, list[str]] = {
    "robustness": ["task", "reading", "metric", "posthoc", "best", "best_mean", "best_n",
                   "runner_up", "runner_up_mean", "runner_up_n", "p", "significant",
                   "changes", "note"],
    "robustness_verdict": ["task", "metric", "best", "readings", "not_applicable", "changed",
                           "verdict"],
}

_NA_COLOUR = "#EDEDED"
_NO_RESULT_COLOUR = "#FFFFFF"


@dataclass(frozen=True)
class Robustness:
    """The section computed: its two tables, readings in order, and its blocks."""

    readings: list[str]
    tasks: list[str]
    table: pd.DataFrame
    verdicts: pd.DataFrame
    blocks: list[Block] = field(default_factory=list)

    @property
    def tables(self) -> dict[str, pd.DataFrame]:
        """The tables to write beside the report's own."""
        return {"robustness": self.table, "robustness_verdict": self.verdicts}


def has_readings(frame: pd.DataFrame) -> bool:
    """Whether a results table is a robustness study's (a ``reading`` column)."""
    return READING in frame.columns and frame[READING].notna().any()


def reading_levels(frame: pd.DataFrame) -> list[str]:
    """The readings of a table: ``default`` first, the others in order of appearance (the
    plan's order when read from a database)."""
    seen = list(dict.fromkeys(frame[READING].dropna().astype(str)))
    return [DEFAULT_READING] + [r for r in seen if r != DEFAULT_READING]


def compute_robustness(full: pd.DataFrame, ctx: Context, default: pd.DataFrame | None = None
                       ) -> Robustness:
    """The recommendation per task under every reading, and each task's verdict.

    Parameters
    ----------
    full : pandas.DataFrame
        Every trial of the study, prepared with every reading
        (``prepare(df, metrics, reading=None)``).
    ctx : Context
        The report's context (options, models, primary metrics). When the report has already
        computed the ``default`` reading's recommendation there, it is taken from ``ctx``.
    default : pandas.DataFrame, optional
        The recommendation table under ``default`` (default: ``ctx``'s, or computed).

    Returns
    -------
    Robustness
        Without blocks (:func:`robustness_blocks`).
    """
    from swarmcomm.analysis.compute import compute

    readings = reading_levels(full)
    tasks = ordered_tasks(full["task"].astype(str).unique().tolist())
    primary = primary_metrics(ctx.primary)
    metrics = [m for m in ctx.metrics if m in set(primary.values())]
    recs: dict[str, pd.DataFrame] = {}
    for reading in readings:
        if reading == DEFAULT_READING and default is not None:
            recs[reading] = default
            continue
        sub = full[full[READING].astype(str) == reading]
        # The report's statistics and choice, on this reading's trials alone.
        rctx = replace(ctx, metrics=metrics, reference=None, figures=False,
                       rows=defaultdict(list), results={})
        compute(sub, rctx)
        recs[reading] = rctx.frame("recommendation")
    present = {(str(t), str(r)) for t, r in zip(full["task"], full[READING], strict=True)}
    rows, verdicts = [], []
    for task in tasks:
        base = _row(recs[DEFAULT_READING], task)
        metric = base["metric"] if base is not None else primary.get(task, "")
        changed, absent, missing = [], [], []
        for reading in readings:
            if (task, reading) not in present:
                absent.append(reading)
                continue
            rec = _row(recs[reading], task)
            row = {"task": task, "reading": reading, "metric": metric, "posthoc": ctx.posthoc,
                   "best": None, "best_mean": math.nan, "best_n": 0, "runner_up": None,
                   "runner_up_mean": math.nan, "runner_up_n": 0, "p": math.nan,
                   "significant": False, "changes": False, "note": ""}
            if rec is None:
                row["note"] = "no recommendation (no finished trial with the primary metric)"
                missing.append(reading)
            else:
                row.update({k: rec[k] for k in ("best", "best_mean", "best_n", "runner_up",
                                                "runner_up_mean", "runner_up_n", "p",
                                                "significant", "note")})
                row["changes"] = base is not None and rec["best"] != base["best"]
                if row["changes"]:
                    changed.append(reading)
            rows.append(row)
        if base is None:
            verdict = "no recommendation under the default reading"
        elif changed:
            verdict = "changes under: " + ", ".join(changed)
        else:
            verdict = "holds under every reading"
        if missing and base is not None:
            verdict += "; no result under: " + ", ".join(missing)
        run = [r for r in readings if r not in absent]
        verdicts.append({"task": task, "metric": metric,
                         "best": base["best"] if base is not None else None,
                         "readings": ", ".join(run), "not_applicable": ", ".join(absent),
                         "changed": ", ".join(changed), "verdict": verdict})
    return Robustness(readings=readings, tasks=tasks,
                      table=pd.DataFrame(rows, columns=COLUMNS["robustness"]),
                      verdicts=pd.DataFrame(verdicts, columns=COLUMNS["robustness_verdict"]))


def _row(rec: pd.DataFrame, task: str) -> dict | None:
    hit = rec[rec["task"] == task]
    return hit.iloc[0].to_dict() if len(hit) else None


def readings_note(frame: pd.DataFrame) -> list[Block]:
    """The header's sentence for a robustness study (none for another table)."""
    if not has_readings(frame):
        return []
    others = [r for r in reading_levels(frame) if r != DEFAULT_READING]
    return [Para(f"This is a robustness study: its trials run under the readings "
                 f"{', '.join([DEFAULT_READING, *others])} (docs/model.md section 8). The "
                 "comparisons use the default reading; the other readings appear in section "
                 f"{HEADING}.")]


def robustness_blocks(rob: Robustness, ctx: Context, figure: Figure | None = None
                      ) -> list[Block]:
    """The section's heading, text, verdict table, figure and per-reading table."""
    name = POSTHOC_NAMES.get(ctx.posthoc, ctx.posthoc)
    blocks: list[Block] = [Heading(2, HEADING), Para(
        "The comparisons above use the default reading. Here each task's recommendation is "
        "made again under every reading, from that reading's trials alone, as in section "
        f"Recommendation: the best model on the task's primary metric, the runner-up and "
        f"{name} between them. A reading changes the recommendation when its best model "
        "differs from the best under the default reading. Readings that do not apply to a "
        "task were not run for it (n/a).")]
    if rob.verdicts.empty:
        return blocks + [Para("No task has a primary metric to rank models on.")]
    blocks.append(Table(pd.DataFrame({
        "task": rob.verdicts["task"], "metric": rob.verdicts["metric"],
        "best (default)": [fmt(v) for v in rob.verdicts["best"]],
        "verdict": rob.verdicts["verdict"],
        "n/a": [v or "-" for v in rob.verdicts["not_applicable"]]})))
    if figure is not None:
        blocks.append(figure)
    t = rob.table
    blocks.append(Table(pd.DataFrame({
        "task": t["task"], "reading": t["reading"], "best": [fmt(v) for v in t["best"]],
        "best mean": [fmt(v) for v in t["best_mean"]],
        "runner-up": [fmt(v) for v in t["runner_up"]],
        "runner-up mean": [fmt(v) for v in t["runner_up_mean"]],
        "p": [fmt_p(v) for v in t["p"]], "significant": [fmt(bool(v)) for v in t["significant"]],
        "changes": [fmt(bool(v)) for v in t["changes"]], "note": t["note"]})))
    return blocks


def plot_robustness(rob: Robustness, colors: dict[str, str], path: Path,
                    formats: Sequence[str] = ("png",), dpi: int = 200) -> float:
    """Draw the tasks x readings chart of the recommended models.

    Parameters
    ----------
    rob : Robustness
        The computed section.
    colors : dict of str to str
        Colour per model (the report's, :func:`swarmcomm.analysis.plots.model_colors`).
    path : pathlib.Path
        File to write (suffix replaced per format).
    formats : sequence of str
        ``png``, ``pdf``, ``svg``.
    dpi : int
        Resolution of raster formats.

    Returns
    -------
    float
        The figure's width, inches.
    """
    from matplotlib.figure import Figure as MplFigure
    from matplotlib.patches import Patch, Rectangle

    from swarmcomm.analysis.plots import DPI, save_figure

    readings, tasks = rob.readings, list(rob.verdicts["task"])
    cell = {(r["task"], r["reading"]): r for r in rob.table.to_dict("records")}
    n_legend = len({str(r["best"]) for r in cell.values() if isinstance(r["best"], str)}) + 3
    cw, ch, left = 1.0, 0.42, 0.9
    longest = max(len(r) for r in readings)
    top = 0.25 + 0.06 * longest * 0.57 + 0.1  # the slanted labels: sin 35 of their length
    right = max(0.2, 0.06 * longest * 0.82 - 0.5 * cw)
    width = max(left + cw * len(readings) + right, 5.0)
    ncol = 2 if width < 7.5 else 3
    bottom = 0.3 + 0.2 * math.ceil(n_legend / ncol)
    height = top + ch * len(tasks) + bottom
    fig = MplFigure(figsize=(width, height), dpi=DPI)
    ax = fig.add_axes((left / width, bottom / height, cw * len(readings) / width,
                       ch * len(tasks) / height))
    ax.set_xlim(0, len(readings))
    ax.set_ylim(len(tasks), 0)
    ax.set_xticks([i + 0.5 for i in range(len(readings))])
    ax.set_xticklabels(readings, rotation=35, ha="left", fontsize=7.5)
    ax.xaxis.tick_top()
    ax.set_yticks([j + 0.5 for j in range(len(tasks))])
    ax.set_yticklabels(tasks, fontsize=8)
    ax.tick_params(length=0)
    for s in ax.spines.values():
        s.set_visible(False)
    used: list[str] = []
    for j, task in enumerate(tasks):
        for i, reading in enumerate(readings):
            row = cell.get((task, reading))
            x, y = i + 0.04, j + 0.06
            w, h = 0.92, 0.88
            if row is None:
                ax.add_patch(Rectangle((x, y), w, h, facecolor=_NA_COLOUR, edgecolor="none"))
                ax.text(i + 0.5, j + 0.5, "n/a", ha="center", va="center", fontsize=7,
                        color="#888888")
                continue
            best = row["best"]
            if best is None or (isinstance(best, float) and math.isnan(best)):
                ax.add_patch(Rectangle((x, y), w, h, facecolor=_NO_RESULT_COLOUR,
                                       edgecolor="#BBBBBB", linestyle=":"))
                ax.text(i + 0.5, j + 0.5, "no result", ha="center", va="center", fontsize=6.5,
                        color="#888888")
                continue
            best = str(best)
            if best not in used:
                used.append(best)
            ns = not bool(row["significant"])
            ax.add_patch(Rectangle((x, y), w, h, facecolor=colors.get(best, "#999999"),
                                   edgecolor="white", hatch="////" if ns else None,
                                   linewidth=0))
            if row["changes"]:
                ax.add_patch(Rectangle((x, y), w, h, facecolor="none", edgecolor="black",
                                       linewidth=1.6))
            label = best + ("\nns" if ns else "")
            ax.text(i + 0.5, j + 0.5, label, ha="center", va="center", fontsize=6.5,
                    color="black", bbox={"boxstyle": "round,pad=0.15", "facecolor": "white",
                                         "edgecolor": "none", "alpha": 0.75})
    order = list(colors)
    used.sort(key=lambda m: (order.index(m) if m in order else len(order), m))
    handles = [Patch(facecolor=colors.get(m, "#999999"), label=m) for m in used]
    handles += [Patch(facecolor="white", edgecolor="#555555", hatch="////",
                      label="ns: best vs runner-up not significant"),
                Patch(facecolor="white", edgecolor="black", linewidth=1.6,
                      label="best differs from default"),
                Patch(facecolor=_NA_COLOUR, label="n/a: reading not run for the task")]
    fig.legend(handles=handles, loc="lower left", ncol=ncol, fontsize=6.5, frameon=False,
               bbox_to_anchor=(0.1 / width, 0.05 / height))
    return save_figure(fig, path, formats, dpi)


def robustness_section(df: pd.DataFrame, metrics: Sequence[str], ctx: Context
                       ) -> Robustness | None:
    """The whole section for the report (None for a table without readings): the tables,
    the figure (when ``ctx.figures``, with its row in the figures table) and the blocks.

    Parameters
    ----------
    df : pandas.DataFrame
        The results table as given to the report (every reading).
    metrics : sequence of str
        The report's metric columns (prepared as the report prepares them).
    ctx : Context
        The report's context, after its statistics are computed (the default reading's
        recommendation is taken from it).
    """
    from swarmcomm.analysis.inputs import prepare

    if not has_readings(df):
        return None
    full = prepare(df, metrics, reading=None)
    rob = compute_robustness(full, ctx, default=ctx.frame("recommendation"))
    figure = None
    if ctx.figures and not rob.verdicts.empty:
        rel = "figures/robustness.png" if ctx.shown == "png" else f"figures/robustness.{ctx.shown}"
        width = plot_robustness(rob, ctx.colors, ctx.out_dir / "figures" / "robustness.png",
                                ctx.formats, ctx.dpi)
        n = int((full["status"] == "done").sum())
        ctx.add("figures", {"task": "", "metric": "", "kind": "robustness", "factor": READING,
                            "path": rel, "n": n, "left_out": len(full) - n})
        figure = Figure(rel, "Recommended model per task (rows) under each reading (columns): "
                        "the cell's colour is the best model on the task's primary metric; "
                        "hatched and 'ns' where it does not differ significantly from the "
                        "runner-up; outlined where it differs from the default reading's best; "
                        f"grey where the reading does not apply. {n} finished trials.",
                        "recommended model per task and reading", width)
    return replace(rob, blocks=robustness_blocks(rob, ctx, figure))
