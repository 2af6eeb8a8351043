"""Per-iteration series over time, per task and model: the mean and its spread across trials.

Reads the long table of :func:`swarmcomm.campaign.store.load_series` (campaigns with
``series: true``) and draws one row of panels per task, one panel per series (NCC, POL, MIL,
DEG by default), one line per communication model (the mean over trials) with a band from the
25th to the 75th percentile.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from swarmcomm.analysis.plots import model_colors
from swarmcomm.analysis.stats import ordered_models, ordered_tasks
from swarmcomm.errors import ConfigError
from swarmcomm.files import atomic_file
from swarmcomm.tasks.base import metric_catalog

__all__ = ["summarise_series", "plot_series", "DEFAULT_SERIES"]

DEFAULT_SERIES: tuple[str, ...] = ("NCC", "POL", "MIL", "DEG")


def summarise_series(long: pd.DataFrame, n_top: int = 7) -> pd.DataFrame:
    """Mean, 25th and 75th percentile and n over trials, per task, model, series and recorded
    iteration (topological at ``n_top`` only, as in the report's model comparisons)."""
    df = long[(long["model"] != "topological") | (long["n_top"] == n_top)]
    g = df.groupby(["task", "model", "series", "i"])["value"]
    out = g.agg(mean="mean", n="count").reset_index()
    out["q25"] = g.quantile(0.25).to_numpy()
    out["q75"] = g.quantile(0.75).to_numpy()
    return out


def plot_series(long: pd.DataFrame, path: str | os.PathLike, *,
                series: Sequence[str] = DEFAULT_SERIES, n_top: int = 7, dpi: int = 150,
                formats: Sequence[str] | None = None) -> Path:
    """Draw :func:`summarise_series` of ``long`` to ``path`` (PNG, PDF or SVG by suffix, or
    once per format of ``formats`` with the suffix replaced)."""
    if long.empty:
        raise ConfigError("the database holds no per-iteration series: run the campaign with "
                          "`series: true` in its file", field="db")
    missing = [s for s in series if s not in set(long["series"])]
    if missing:
        raise ConfigError(f"series not stored: {', '.join(missing)} (stored: "
                          f"{', '.join(sorted(set(long['series'])))})", field="series")
    summary = summarise_series(long, n_top)
    tasks = ordered_tasks(summary["task"].unique().tolist())
    models = ordered_models(summary["model"].unique().tolist())
    colors = model_colors(models)
    names = metric_catalog()
    fig = Figure(figsize=(3.2 * len(series), 2.4 * len(tasks) + 0.6), layout="constrained")
    FigureCanvasAgg(fig)
    axes = np.atleast_2d(fig.subplots(len(tasks), len(series), squeeze=False))
    for r, task in enumerate(tasks):
        for c, name in enumerate(series):
            ax = axes[r, c]
            for model in models:
                d = summary[(summary.task == task) & (summary.model == model)
                            & (summary.series == name)]
                if d.empty:
                    continue
                label = f"topological ({n_top})" if model == "topological" else model
                ax.fill_between(d["i"], d["q25"], d["q75"], color=colors[model], alpha=0.2,
                                linewidth=0)
                ax.plot(d["i"], d["mean"], color=colors[model], linewidth=1.4, label=label)
            unit = names[name].unit if name in names else ""
            ax.set_title(f"{task}: {name}", fontsize=9)
            ax.set_ylabel(f"{name} ({unit})" if unit else name, fontsize=8)
            ax.set_xlabel("recorded iteration", fontsize=8)
            ax.tick_params(labelsize=7)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    if handles:
        fig.legend(handles, labels, loc="outside lower center", ncols=len(handles), fontsize=8,
                   title="mean over trials; band: 25th-75th percentile", title_fontsize=8)
    out = Path(path)
    suffixes = [f".{f}" for f in formats] if formats else [out.suffix.lower()]
    if any(x not in (".png", ".pdf", ".svg") for x in suffixes):
        raise ConfigError(f"cannot draw to {out.name!r} as {', '.join(suffixes)}: use png, "
                          "pdf or svg", field="out")
    for suffix in suffixes:
        with atomic_file(out.with_suffix(suffix)) as tmp:
            fig.savefig(tmp, dpi=dpi)
    return out.with_suffix(suffixes[0])
