"""The inputs of an analysis: its options, the results table, and reference values."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from swarmcomm.config import ConfigError

__all__ = ["load_reference", "check_options", "prepare", "PathLike"]

PathLike = str | os.PathLike

_REQUIRED_COLUMNS = ("task", "model", "status")
_REFERENCE_COLUMNS = ("task", "metric", "model", "mean", "sd")

def check_options(n_top: int, alpha: float) -> None:
    """Reject an alpha outside (0, 1) or an n_top outside the bounds of the configuration
    field n_top."""
    if not isinstance(alpha, int | float) or not 0.0 < float(alpha) < 1.0:
        raise ConfigError(f"alpha must lie strictly between 0 and 1, got {alpha!r}", "alpha")
    from swarmcomm.bounds import field_limits
    from swarmcomm.config import CommConfig

    top = int(field_limits(CommConfig, "n_top")[1])  # the configuration field's bound
    if isinstance(n_top, bool) or not isinstance(n_top, int | np.integer) \
            or not 1 <= n_top <= top:
        raise ConfigError(f"n_top must be an integer from 1 to {top:,}, got {n_top!r}",
                          "n_top")


def check_posthoc(method: str) -> str:
    """A post-hoc method of :data:`swarmcomm.analysis.methods.POSTHOC_METHODS`."""
    from swarmcomm.analysis.methods import POSTHOC_METHODS

    if not isinstance(method, str) or method.strip().lower() not in POSTHOC_METHODS:
        raise ConfigError(f"unknown post-hoc method {method!r}: choose from "
                          f"{', '.join(POSTHOC_METHODS)}", "posthoc")
    return method.strip().lower()


#: Figure formats a report or figure command can write, and the print resolution's bounds.
FIGURE_FORMATS = ("png", "pdf", "svg")
DPI_RANGE = (30, 1200)


def figure_formats(formats: str | Sequence[str]) -> tuple[str, ...]:
    """``"png,pdf"`` or ``["png", "pdf"]`` as a tuple of known formats (order kept)."""
    items = formats.split(",") if isinstance(formats, str) else list(formats)
    out = tuple(dict.fromkeys(f.strip().lower().lstrip(".") for f in items if f.strip()))
    bad = [f for f in out if f not in FIGURE_FORMATS]
    if bad or not out:
        raise ConfigError(f"figure format(s) {', '.join(bad) or 'none'}: choose from "
                          f"{', '.join(FIGURE_FORMATS)}", "format")
    return out


def check_dpi(dpi: int) -> int:
    """A print resolution in dots per inch, within :data:`DPI_RANGE`."""
    lo, hi = DPI_RANGE
    if isinstance(dpi, bool) or not isinstance(dpi, int | np.integer) or not lo <= dpi <= hi:
        raise ConfigError(f"dpi must be an integer from {lo} to {hi}, got {dpi!r}", "dpi")
    return int(dpi)


def load_reference(path: PathLike) -> pd.DataFrame:
    """Read a table of reference values (CSV with columns task, metric, model, mean, sd).

    Parameters
    ----------
    path : str or os.PathLike
        CSV file; ``sd`` may be empty, other columns are ignored.

    Returns
    -------
    pandas.DataFrame
        Columns ``task, metric, model, ref_mean, ref_sd``.

    Raises
    ------
    swarmcomm.config.ConfigError
        The file is missing or unreadable, lacks a column, has a non-numeric mean or sd, or
        repeats a (task, metric, model).
    """
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"reference file not found: {p}", "reference")
    try:
        ref = pd.read_csv(p, dtype={"task": str, "metric": str, "model": str})
    except (OSError, ValueError, pd.errors.ParserError) as exc:
        raise ConfigError(f"reference file {p} is not a readable CSV: {exc}", "reference") from exc
    missing = [c for c in _REFERENCE_COLUMNS if c not in ref.columns]
    if missing:
        raise ConfigError(f"reference file {p} lacks column(s): {', '.join(missing)} "
                          f"(needs {', '.join(_REFERENCE_COLUMNS)})", "reference")
    out = ref[list(_REFERENCE_COLUMNS)].copy()
    for col in ("mean", "sd"):
        num = pd.to_numeric(out[col], errors="coerce")
        bad = num.isna() if col == "mean" else num.isna() & out[col].notna()
        if bad.any():
            line = int(np.flatnonzero(bad.to_numpy())[0]) + 2
            raise ConfigError(f"reference file {p}, line {line}: column {col!r} must be a "
                              "number", "reference")
        out[col] = num.astype(float)
    for col in ("task", "metric", "model"):
        out[col] = out[col].astype(str).str.strip()
    dup = out.duplicated(["task", "metric", "model"])
    if dup.any():
        r = out[dup].iloc[0]
        raise ConfigError(f"reference file {p} repeats task={r.task}, metric={r.metric}, "
                          f"model={r.model}", "reference")
    return out.rename(columns={"mean": "ref_mean", "sd": "ref_sd"})


#: A robustness study's reading column and the level the model comparisons use (docs/model.md
#: section 8; :mod:`swarmcomm.campaign.robustness`).
READING, DEFAULT_READING = "reading", "default"


def prepare(df: pd.DataFrame, metrics: Sequence[str],
            reading: str | None = DEFAULT_READING) -> pd.DataFrame:
    """Check the required columns; coerce metrics to float (non-finite -> NaN); in a table
    with a ``reading`` column, keep the trials of ``reading`` only (None: every trial)."""
    if not isinstance(df, pd.DataFrame):
        raise ConfigError(f"results must be a pandas DataFrame, got {type(df).__name__}")
    missing = [c for c in _REQUIRED_COLUMNS if c not in df.columns]
    if missing:
        raise ConfigError(f"results table lacks column(s): {', '.join(missing)}")
    frame = df.copy()
    for col in ("task", "model", "status"):
        frame[col] = frame[col].astype(str)
    if "n_top" not in frame.columns:
        frame["n_top"] = np.nan
    frame["n_top"] = pd.to_numeric(frame["n_top"], errors="coerce")
    for m in metrics:
        if m in frame.columns:
            values = pd.to_numeric(frame[m], errors="coerce").astype(float)
            frame[m] = values.where(np.isfinite(values))
    if reading is not None and READING in frame.columns:
        frame = frame[frame[READING].astype(str) == reading]
    return frame
