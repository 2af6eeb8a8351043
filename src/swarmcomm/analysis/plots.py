"""Box plots of a metric by communication model (matplotlib, Agg canvas, small PNGs).

The boxes are drawn with a few collections per panel instead of :meth:`Axes.boxplot`'s many
artists, so that a full campaign's hundred-odd figures render in seconds. A box spans the
quartiles, the line inside is the median, the whiskers reach the most extreme observation
within 1.5 IQR of the box (Tukey) and the dots beyond them are the outliers.
"""

from __future__ import annotations

import math
import textwrap
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection, PolyCollection
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

__all__ = ["DPI", "model_colors", "box_stats", "draw_boxes", "plot_overall", "plot_by_factor",
           "save_figure"]

#: Resolution of the PNG figures (small figures, readable at 100 %).
DPI: int = 90
#: Most trials drawn as dots over one box (beyond, an even thinning).
MAX_POINTS = 300

#: Default resolution of the written figures (print quality), dots per inch.
PRINT_DPI: int = 200

_PALETTE: tuple[str, ...] = (
    "#4C72B0", "#DD8452", "#55A868", "#C44E52", "#8172B3",
    "#937860", "#DA8BC3", "#8C8C8C", "#CCB974", "#64B5CD",
)
_MAX_COLS = 4
# Panel layout of the by-factor figures, inches: axes size, gaps and figure margins.
_PANEL_W, _PANEL_H, _WGAP, _HGAP = 1.6, 1.5, 0.12, 0.9
_LEFT, _RIGHT, _TOP, _BOTTOM = 0.6, 0.1, 0.5, 0.7


def model_colors(models: Sequence[str]) -> dict[str, str]:
    """Assign each model a fixed colour (the same in every figure of a report).

    Parameters
    ----------
    models : sequence of str
        Models in display order.

    Returns
    -------
    dict of str to str
        Hex colour per model (the palette repeats after ten models).
    """
    return {m: _PALETTE[i % len(_PALETTE)] for i, m in enumerate(models)}


def box_stats(x: np.ndarray) -> tuple[float, float, float, float, float, np.ndarray]:
    """Tukey box-plot statistics of one sample.

    Parameters
    ----------
    x : ndarray of float
        A non-empty sample (finite values).

    Returns
    -------
    (q1, median, q3, low, high, outliers)
        Quartiles, whisker ends (most extreme data within 1.5 IQR of the box) and the
        observations beyond the whiskers.
    """
    q1, med, q3 = np.percentile(x, [25.0, 50.0, 75.0])
    iqr = q3 - q1
    inside = x[(x >= q1 - 1.5 * iqr) & (x <= q3 + 1.5 * iqr)]
    low, high = (float(inside.min()), float(inside.max())) if inside.size else (q1, q3)
    outliers = x[(x < low) | (x > high)]
    return float(q1), float(med), float(q3), low, high, outliers


def _box_artists(data: Sequence[np.ndarray], offset: float, colors: Sequence[str],
                 art: dict[str, list]) -> None:
    """Add the boxes of one panel (x = offset + 1, offset + 2, ...) to the artist lists."""
    half, cap = 0.3, 0.15
    for i, (x, color) in enumerate(zip(data, colors, strict=True), start=1):
        if x.size == 0:
            continue
        pos = offset + i
        q1, med, q3, low, high, _ = box_stats(x)  # every trial is drawn as a dot anyway
        art["polys"].append([(pos - half, q1), (pos + half, q1), (pos + half, q3),
                             (pos - half, q3)])
        art["faces"].append(color)
        art["meds"].append([(pos - half, med), (pos + half, med)])
        art["lines"] += [[(pos, q1), (pos, low)], [(pos, q3), (pos, high)],
                         [(pos - cap, low), (pos + cap, low)], [(pos - cap, high), (pos + cap, high)]]


def _tick_labels(ax: Axes, xs: Sequence[float], labels: Sequence[str], y: float) -> None:
    """Rotated box labels with short tick marks, drawn as plain artists.

    Cheaper than matplotlib ticks (each tick is five artists), which dominate drawing time.
    """
    trans = ax.get_xaxis_transform()
    ax.add_collection(LineCollection([[(x, 0.0), (x, -0.025)] for x in xs], colors="black",
                                     linewidths=0.8, transform=trans, clip_on=False))
    for x, label in zip(xs, labels, strict=True):
        ax.text(x + 0.15, -0.04, label, transform=trans, rotation=35, ha="right", va="top",
                fontsize=7, rotation_mode="anchor")


def draw_boxes(ax: Axes, panels: Sequence[tuple[str, Sequence[np.ndarray]]],
               labels: Sequence[str], colors: Sequence[str], ylim: tuple[float, float],
               gap: float) -> None:
    """Draw a row of framed panels of boxes in one axes, sharing the y axis.

    Each panel holds one box per sample at x = offset + 1, 2, ... (an empty sample leaves
    a gap) inside its own frame; the panels are ``gap`` x-units apart. The trials are drawn
    over their box as jittered dots (at most :data:`MAX_POINTS` per box, an even thinning
    beyond), and the mean as a white diamond. The jitter is seeded: the same data give the
    same picture. One axes per row keeps a figure cheap to draw (ticks and axes dominate
    matplotlib's cost).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Target axes (its spines are hidden; each panel draws its own frame).
    panels : sequence of (str, sequence of ndarray)
        Panel title ('' for none) and one sample per box.
    labels : sequence of str
        Tick label per box (the same in every panel).
    colors : sequence of str
        Face colour per box.
    ylim : (float, float)
        Common y limits.
    gap : float
        Space between two panels' frames, in x-units (one box is one unit).
    """
    k = len(labels)
    step = k + 0.2 + gap
    art: dict[str, list] = {"polys": [], "faces": [], "lines": [], "meds": []}
    lo, hi = ylim
    ticks = [t for t in MaxNLocator(nbins=4).tick_values(lo, hi) if lo <= t <= hi]
    frames, grid, xticks = [], [], []
    rng = np.random.default_rng(0)
    px: list[np.ndarray] = []
    py: list[np.ndarray] = []
    mx: list[float] = []
    my: list[float] = []
    for j, (title, samples) in enumerate(panels):
        offset = j * step
        _box_artists(samples, offset, colors, art)
        for i, sample in enumerate(samples, start=1):
            values = np.asarray(sample, float)
            values = values[np.isfinite(values)]
            if not values.size:
                continue
            mx.append(offset + i)
            my.append(float(values.mean()))
            if values.size > MAX_POINTS:
                values = values[np.linspace(0, values.size - 1, MAX_POINTS).astype(int)]
            px.append(offset + i + rng.uniform(-0.2, 0.2, values.size))
            py.append(values)
        left, right = offset + 0.4, offset + k + 0.6
        frames.append([(left, lo), (right, lo), (right, hi), (left, hi)])
        grid += [[(left, t), (right, t)] for t in ticks]
        xticks += [offset + i for i in range(1, k + 1)]
        if title:
            ax.text((left + right) / 2, 1.02, title, transform=ax.get_xaxis_transform(),
                    ha="center", va="bottom", fontsize=7.5)
    ax.add_collection(LineCollection(grid, colors="0.9", linewidths=0.6, zorder=0.5))
    ax.add_collection(PolyCollection(art["polys"], facecolors=art["faces"], edgecolors="0.2",
                                     linewidths=0.7, alpha=0.85, zorder=2))
    ax.add_collection(LineCollection(art["lines"], colors="0.2", linewidths=0.7, zorder=2))
    ax.add_collection(LineCollection(art["meds"], colors="black", linewidths=1.4, zorder=3))
    ax.add_collection(PolyCollection(frames, facecolors="none", edgecolors="black",
                                     linewidths=0.8, zorder=4, clip_on=False))
    if px:
        ax.plot(np.concatenate(px), np.concatenate(py), linestyle="none", marker="o",
                markersize=2.4, color="0.05", alpha=0.6, zorder=3.5, markeredgewidth=0)
    if mx:
        ax.plot(mx, my, linestyle="none", marker="D", markersize=3.2, markerfacecolor="white",
                markeredgecolor="black", markeredgewidth=0.7, zorder=5)
    ax.set_xlim(0.4, (len(panels) - 1) * step + k + 0.6)
    ax.set_ylim(lo, hi)
    ax.set_xticks([])
    _tick_labels(ax, xticks, list(labels) * len(panels), lo)
    ax.set_yticks(ticks)
    ax.tick_params(axis="y", labelsize=7)
    for spine in ax.spines.values():
        spine.set_visible(False)


def _limits(samples: Sequence[np.ndarray]) -> tuple[float, float]:
    """Common y limits of a figure's panels, with a 6 % margin."""
    filled = [s for s in samples if s.size]
    if not filled:
        return 0.0, 1.0
    lo = min(float(s.min()) for s in filled)
    hi = max(float(s.max()) for s in filled)
    pad = 0.06 * (hi - lo) if hi > lo else max(abs(hi) * 0.1, 0.5)
    return lo - pad, hi + pad


def save_figure(fig: Figure, path: Path, formats: Sequence[str], dpi: int) -> float:
    """Write ``path`` in every format (its suffix replaced), at ``dpi`` for rasters; returns
    the figure's width in inches (what a page should show it at, whatever the dpi)."""
    FigureCanvasAgg(fig)
    path.parent.mkdir(parents=True, exist_ok=True)
    for fmt in formats:
        fig.savefig(path.with_suffix(f".{fmt}"), dpi=dpi)
    return float(fig.get_size_inches()[0])


def _panel_width(models: Sequence[str]) -> float:
    """Width of one panel, inches."""
    return max(_PANEL_W, 0.4 * len(models))


def plot_overall(samples: Sequence[np.ndarray], models: Sequence[str], colors: dict[str, str],
                 title: str, ylabel: str, path: Path, formats: Sequence[str] = ("png",),
                 dpi: int = PRINT_DPI, letters: Sequence[str] | None = None) -> float:
    """Write one box plot of a metric by model.

    Parameters
    ----------
    samples : sequence of ndarray
        The metric's values per model, in the order of ``models``.
    models : sequence of str
        Model names (tick labels).
    colors : dict of str to str
        Colour per model (:func:`model_colors`).
    title, ylabel : str
        Figure title and y-axis label.
    path : pathlib.Path
        File to write (its folder is created), once per format with its suffix replaced.
    formats : sequence of str
        ``png``, ``pdf``, ``svg``.
    dpi : int
        Resolution of raster formats, dots per inch.
    letters : sequence of str, optional
        The compact letter display, one entry per model, written above its box (none when
        every model shares one letter: nothing differs).

    Returns
    -------
    float
        The figure's width, inches.
    """
    ax_w = _panel_width(models) + 0.4
    width, height = _LEFT + ax_w + _RIGHT, _TOP + _PANEL_H + 0.3 + _BOTTOM
    fig = Figure(figsize=(width, height), dpi=DPI)
    ax = fig.add_axes((_LEFT / width, _BOTTOM / height, ax_w / width,
                       (_PANEL_H + 0.3) / height))
    draw_boxes(ax, [("", samples)], models, [colors[m] for m in models], _limits(samples), 0.0)
    if letters is not None and len(set(letters)) > 1:
        for i, text in enumerate(letters, start=1):
            ax.text(i, 1.01, text, transform=ax.get_xaxis_transform(), ha="center",
                    va="bottom", fontsize=7.5, fontweight="bold")
    ax.set_ylabel(textwrap.fill(ylabel, 34), fontsize=8)  # long names: two lines
    ax.set_title(title, fontsize=8, y=1.0 if letters is None or len(set(letters)) < 2
                 else 1.07)
    return save_figure(fig, path, formats, dpi)


def plot_by_factor(panels: Sequence[tuple[str, Sequence[np.ndarray]]], models: Sequence[str],
                   colors: dict[str, str], title: str, ylabel: str, path: Path,
                   formats: Sequence[str] = ("png",), dpi: int = PRINT_DPI) -> float:
    """Write box plots of a metric by model, one panel per level of a factor.

    Up to four panels per row; every panel shares the y axis.

    Parameters
    ----------
    panels : sequence of (str, sequence of ndarray)
        Panel title (the level, with its trial count) and the metric's values per model.
    models : sequence of str
        Model names (tick labels), in the order of each panel's samples.
    colors : dict of str to str
        Colour per model.
    title, ylabel : str
        Figure title and y-axis label.
    path, formats, dpi
        As in :func:`plot_overall`.
    """
    ncols = min(len(panels), _MAX_COLS)
    nrows = math.ceil(len(panels) / ncols)
    ax_w = _panel_width(models)
    width = _LEFT + ncols * ax_w + (ncols - 1) * _WGAP + _RIGHT
    height = _TOP + nrows * _PANEL_H + (nrows - 1) * _HGAP + _BOTTOM
    fig = Figure(figsize=(width, height), dpi=DPI)
    ylim = _limits([s for _, samples in panels for s in samples])
    face = [colors[m] for m in models]
    gap = _WGAP * (len(models) + 0.2) / ax_w
    for r in range(nrows):
        row = panels[r * ncols:(r + 1) * ncols]
        row_w = len(row) * ax_w + (len(row) - 1) * _WGAP
        bottom = height - _TOP - (r + 1) * _PANEL_H - r * _HGAP
        ax = fig.add_axes((_LEFT / width, bottom / height, row_w / width, _PANEL_H / height))
        draw_boxes(ax, row, models, face, ylim, gap)
        ax.set_ylabel(textwrap.fill(ylabel, 34), fontsize=8)  # long names: two lines
    fig.suptitle(title, fontsize=8.5, y=1 - 0.06 / height, va="top")
    return save_figure(fig, path, formats, dpi)
