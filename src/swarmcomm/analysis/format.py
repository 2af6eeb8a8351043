"""Formatting for the report: numbers, p-values, factor levels, tables, the glossary.

Pure functions from values to text or blocks; :mod:`swarmcomm.analysis.report` composes them.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence

import numpy as np
import pandas as pd

from swarmcomm.analysis.write import Block, Heading, Para, Table
from swarmcomm.tasks.base import metric_catalog

__all__ = ["fmt", "fmt_p", "level_label", "slug", "sorted_levels", "counts_text", "axis_label",
           "glossary", "is_p_value", "table", "DASH", "has_dash", "dash_note", "fmt_time"]


#: What the report shows for a statistic that cannot be computed (an en dash; a note below
#: the table gives the reason). The CSV tables keep such a cell empty.
DASH = "\u2013"


def fmt(x: object, digits: int = 4) -> str:
    """Format a number for the report (NaN or None -> :data:`DASH`, integers without a
    decimal point)."""
    if x is None or x is pd.NA:
        return DASH
    if isinstance(x, bool | np.bool_):
        return "yes" if x else "no"
    if isinstance(x, int | np.integer):
        return str(int(x))
    if isinstance(x, float | np.floating):
        if math.isnan(x):
            return DASH
        if math.isinf(x):
            return "inf" if x > 0 else "-inf"
        if float(x).is_integer() and abs(x) < 1e9:
            return str(int(x))
        return f"{x:.{digits}g}"
    return str(x)


def fmt_p(p: float) -> str:
    """Format a p-value: two significant digits, '< 0.001' below that (APA style),
    :data:`DASH` when undefined. The tables under tables/ keep the exact values."""
    if p is None or p is pd.NA or not math.isfinite(p):
        return DASH
    return "< 0.001" if p < 0.001 else f"{p:.2g}"


def level_label(value: object) -> str:
    """Label of a factor level (50.0 -> '50', 0.08 -> '0.08')."""
    if isinstance(value, float | np.floating) and float(value).is_integer():
        return str(int(value))
    if isinstance(value, float | np.floating):
        return f"{value:g}"
    return str(value)


def slug(text: str) -> str:
    """A file-name-safe version of ``text``."""
    return re.sub(r"[^A-Za-z0-9_.-]+", "-", str(text)).strip("-") or "x"


def sorted_levels(values: pd.Series) -> list[object]:
    """The distinct non-null values of a column, sorted (numerically when possible)."""
    levels = values.dropna().unique().tolist()
    try:
        return sorted(levels)
    except TypeError:
        return sorted(levels, key=str)


def counts_text(groups: np.ndarray, models: Sequence[str]) -> str:
    """'metric 80, visual 80, ...' for the models present in ``groups``."""
    names, counts = np.unique(groups, return_counts=True)
    by = dict(zip(names.tolist(), counts.tolist(), strict=True))
    return ", ".join(f"{m} {by[m]}" for m in models if m in by)


def axis_label(metric: str, prefix: str = "") -> str:
    """``PR: agents within reach (%)``: the metric, its declared full name and unit (its
    definition is in the glossary); ``prefix`` goes before the name (``"difference in "``)."""
    m = metric_catalog().get(metric)
    if m is None:
        return prefix + metric
    name = f"{metric}: {prefix}{m.title}" if m.title else prefix + metric
    return f"{name} ({m.unit})" if m.unit else name


def glossary(metrics: Sequence[str]) -> list[Block]:
    """Every analysed metric: its definition, unit and the direction that is better."""
    catalog = metric_catalog()
    rows = []
    for name in metrics:
        m = catalog.get(name)
        if m is None:
            continue
        better = {True: "higher", False: "lower", None: "-"}[m.higher_is_better]
        rows.append({"metric": name, "definition": m.definition, "unit": m.unit or "-",
                     "better": better})
    if not rows:
        return []
    return [Heading(2, "Glossary of metrics"),
            Table(pd.DataFrame(rows, columns=["metric", "definition", "unit", "better"]))]


def is_p_value(column: str) -> bool:
    return column == "p" or column.startswith("p_") or column.endswith("_p")


def table(frame: pd.DataFrame, columns: dict[str, str]) -> Block:
    """A table block: the chosen columns of ``frame``, renamed and formatted (p-values as in
    the text: '< 0.001' below that; :data:`DASH` where a statistic is undefined)."""
    out = pd.DataFrame({label: [fmt_p(v) if is_p_value(col) else fmt(v)
                                for v in frame[col]] for col, label in columns.items()})
    return Table(out)


def has_dash(block: Block) -> bool:
    """Whether a table block shows :data:`DASH` in a cell (alone or inside the cell's text,
    ``12 (–)``)."""
    return isinstance(block, Table) and any(
        DASH in str(v) for col in block.frame.columns for v in block.frame[col])


def dash_note(block: Block, reason: str) -> list[Block]:
    """The note below a table that shows :data:`DASH`: why those statistics are undefined
    (nothing when no cell is a dash)."""
    return [Para(f"{DASH}: not computable ({reason}).")] if has_dash(block) else []


def fmt_time(value: float, horizon: float, reached: bool | None = None) -> str:
    """A time of a censored metric, iterations: 'not reached (> T)' when it is NaN or inf
    (beyond the longest follow-up ``horizon``) or ``reached`` is False."""
    if reached is False or value is None or not math.isfinite(value):
        return f"not reached (> {fmt(horizon)})"
    return fmt(value)
