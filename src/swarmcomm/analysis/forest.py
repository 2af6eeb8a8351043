"""Forest plots of pairwise mean differences: one panel per metric, one row per pair of models,
the difference as a dot and its confidence interval as a bar (matplotlib, Agg canvas).
"""

from __future__ import annotations

import math
import textwrap
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from swarmcomm.analysis.plots import DPI, PRINT_DPI, save_figure

__all__ = ["plot_effects"]

_COLS = 3
# Panel layout, inches: width, height per pair row, gaps, margins (room for the pair labels).
_W, _ROW, _WGAP, _HGAP = 2.2, 0.28, 0.35, 0.85
_LEFT, _RIGHT, _TOP, _BOTTOM = 1.45, 0.15, 0.75, 0.25


def plot_effects(panels: Sequence[tuple[str, pd.DataFrame, Sequence[bool]]], title: str,
                 path: Path, formats: Sequence[str] = ("png",), dpi: int = PRINT_DPI) -> float:
    """Write a figure of pairwise differences, one panel per metric.

    Parameters
    ----------
    panels : sequence of (str, pandas.DataFrame, sequence of bool)
        Per metric: the x-axis label, the pairs (columns ``model_a, model_b, diff, ci_low,
        ci_high``, as :func:`swarmcomm.analysis.posthoc.pairwise` returns) and whether each
        pair is significant (filled dot) or not (hollow).
    title : str
        Figure title.
    path : pathlib.Path
        File to write, once per format with its suffix replaced.
    formats : sequence of str
        ``png``, ``pdf``, ``svg``.
    dpi : int
        Resolution of raster formats, dots per inch.

    Returns
    -------
    float
        The figure's width, inches.
    """
    ncols = min(len(panels), _COLS)
    nrows = math.ceil(len(panels) / ncols)
    k = max(len(p) for _, p, _ in panels)
    ax_h = _ROW * k + 0.3
    width = _LEFT + ncols * _W + (ncols - 1) * _WGAP + _RIGHT
    height = _TOP + nrows * ax_h + (nrows - 1) * _HGAP + _BOTTOM + 0.25
    fig = Figure(figsize=(width, height), dpi=DPI)
    for i, (label, pairs, sig) in enumerate(panels):
        r, c = divmod(i, ncols)
        left = _LEFT + c * (_W + _WGAP)
        bottom = height - _TOP - (r + 1) * ax_h - r * _HGAP
        ax = fig.add_axes((left / width, bottom / height, _W / width, ax_h / height))
        _draw_panel(ax, pairs, sig, label, show_names=c == 0)
    fig.suptitle(title, fontsize=8.5, y=1 - 0.08 / height, va="top")
    return save_figure(fig, path, formats, dpi)


def _draw_panel(ax, pairs: pd.DataFrame, sig: Sequence[bool], label: str,
                show_names: bool) -> None:
    n = len(pairs)
    ys = np.arange(n)[::-1].astype(float)
    diff = pairs["diff"].to_numpy(float)
    lo, hi = pairs["ci_low"].to_numpy(float), pairs["ci_high"].to_numpy(float)
    has_ci = np.isfinite(lo) & np.isfinite(hi)
    ax.hlines(ys[has_ci], lo[has_ci], hi[has_ci], colors="0.15", linewidths=1.2)
    filled = np.asarray(sig, dtype=bool)
    ax.plot(diff[filled], ys[filled], "o", color="0.1", markersize=4.2, linestyle="none")
    ax.plot(diff[~filled], ys[~filled], "o", markerfacecolor="white", markeredgecolor="0.1",
            markersize=4.2, markeredgewidth=0.9, linestyle="none")
    ax.axvline(0.0, color="0.45", linestyle=":", linewidth=0.9)
    values = np.concatenate([diff[np.isfinite(diff)], lo[has_ci], hi[has_ci], [0.0]])
    span = float(values.max() - values.min()) or 1.0
    ax.set_xlim(values.min() - 0.08 * span, values.max() + 0.08 * span)
    ax.set_ylim(-0.6, n - 0.4)
    ax.set_yticks(ys)
    names = [f"{a} - {b}" for a, b in zip(pairs["model_a"], pairs["model_b"], strict=True)]
    ax.set_yticklabels(names if show_names else [""] * n, fontsize=7)
    ax.tick_params(axis="x", labelsize=7)
    ax.tick_params(axis="y", length=0 if not show_names else 2)
    ax.set_title(textwrap.fill(label, 40), fontsize=7.5)  # two lines fit above a panel
    ax.grid(axis="x", color="0.92", linewidth=0.6)
    ax.set_axisbelow(True)
