"""The figure of tasks: one row per task, one column per communication model, as in the study.

``swarmcomm figure tasks``. Every panel of a row shows the same iteration of that task's trial
under each model (same seed), zoomed on the row's region of interest; below each row, a legend
strip names everything the row shows (:mod:`swarmcomm.legend`), so no legend covers a swarm.
The study's figure of tasks is Haque et al., IEEE RA-L 2018; the tasks are those of
docs/model.md section 5.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from swarmcomm import legend
from swarmcomm.config import ConfigError
from swarmcomm.files import atomic_file, check_output_path
from swarmcomm.render import _status, draw_frame, view_of
from swarmcomm.tasks.base import get_task

__all__ = ["figure_tasks", "FORMATS"]

#: Formats the sheets are written in.
FORMATS = ("png", "pdf", "svg")

#: Layout resolution: panel sizes are pixels at this many dots per inch.
_LAYOUT_DPI = 100
#: Height above each panel for its two-line 9 pt title, layout px.
_TITLE_PX = 44
#: Legend labels, pt.
_LEGEND_PT = 8.0


def check_formats(out: Path, formats: Sequence[str] | None, what: str,
                  inputs: Sequence[str | Path] = ()) -> tuple[str, ...]:
    """The formats to write (default: ``out``'s suffix); :class:`ConfigError` for any but
    :data:`FORMATS`, or for a file of them that cannot be written
    (:func:`swarmcomm.files.check_output_path`, never over one of ``inputs``)."""
    formats = tuple(formats) if formats else (out.suffix.lower().lstrip(".") or "png",)
    bad = [f for f in formats if f not in FORMATS]
    if bad:
        raise ConfigError(f"cannot draw {what} as {', '.join(bad)}: use png, pdf or svg",
                          field="format")
    for fmt in formats:  # every file it will write, before the drawing starts
        check_output_path(out.with_suffix(f".{fmt}"), inputs=inputs)
    return formats


def write_figure(fig: Any, out: Path, formats: Sequence[str], dpi: int) -> Path:
    """Save ``fig`` as ``out`` with each format's suffix, each file atomically
    (:func:`swarmcomm.files.atomic_file`); the path of the first format."""
    for fmt in formats:
        with atomic_file(out.with_suffix(f".{fmt}")) as tmp:
            fig.savefig(tmp, dpi=dpi, facecolor="white")
    return out.with_suffix(f".{formats[0]}")


def figure_tasks(out: str | Path, *, models: Sequence[str] = ("metric", "topological",
                                                              "visual"),
                 tasks: Sequence[str] | None = None,
                 N: int = 50, at: int | None = None, seed: int = 1, steps: int | None = None,
                 panel: int = 400, links: bool = True, formats: Sequence[str] | None = None,
                 dpi: int = 100, **factors: Any) -> Path:
    """Write a sheet like the study's figure of tasks: rows = tasks, columns = models.

    Each task's trial is run for every model with the same seed and shortened length
    (``steps``, default the task's ``sheet_steps``) and every panel of a row shows the same
    iteration (``at``, default a telling one per task: ``Task.sheet_at``), zoomed on the region
    of interest (the swarm over that row's panels and the task's entities). Below each row, a
    legend names every glyph, agent colour and link style the row shows.

    Parameters
    ----------
    out
        PNG path to write.
    models, tasks
        Columns and rows (default tasks: every registered task with a primary metric, in
        their declared order: the study's six).
    N, seed, steps, **factors
        Passed to :func:`swarmcomm.simulate.simulate`.
    at
        The iteration shown in every panel, from 0 to the longest row's ``steps`` (a shorter
        row shows its last iteration).
    panel
        Panel size (title included), pixels at 100 dpi: the sheet is ``panel * len(models)``
        wide and ``(panel + strip) * len(tasks)`` high, ``strip`` the height of the tallest
        row legend (about 30 px for one line of labels); ``dpi / 100`` times that in a raster
        file.
    links
        Draw the neighbour links.
    formats
        Formats to write (``png``, ``pdf``, ``svg``), each as ``out`` with its suffix replaced;
        default: ``out``'s suffix.
    dpi
        Resolution of raster files, dots per inch.

    Returns
    -------
    The path written (of the first format).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from swarmcomm.configure import make_config
    from swarmcomm.simulate import simulate

    out = Path(out)
    if out.suffix.lower() != ".png":
        raise ConfigError(f"figure_tasks writes a .png, got {out.name!r}")
    if tasks is None:  # every task with a primary metric: the study's six and plugins
        from swarmcomm.tasks.base import names, task_order

        tasks = task_order(t for t in names() if get_task(t).primary)
    models, tasks = list(models), list(tasks)
    if not models or not tasks:
        raise ConfigError("figure_tasks needs at least one model and one task")
    panel = int(panel)
    if not 100 <= panel <= 10_000:  # a sheet of 10,000 px panels is already 30,000 px wide
        raise ConfigError(f"panel must be from 100 to 10,000 px, got {panel}", field="panel")
    formats = check_formats(out, formats, "the figure of tasks")
    lengths = [int(steps) if steps is not None else get_task(t).sheet_steps for t in tasks]
    if at is not None:
        # One iteration for every row: a shorter row shows its last, none may be past all.
        if isinstance(at, bool) or int(at) != at or not 0 <= at <= max(lengths):
            raise ConfigError(f"at must be an integer from 0 to {max(lengths)} (the longest "
                              f"row's trial), got {at}", field="at")

    rows = []  # per task: (results, frames, view)
    for task, n_steps in zip(tasks, lengths, strict=True):
        spec = get_task(task)
        cfg = make_config(task, model=models[0], N=N, steps=n_steps, **factors)
        t = spec.sheet_at(cfg, n_steps) if at is None else min(int(at), n_steps)
        results = [simulate(task, model=m, seed=seed, N=N, steps=n_steps, record=[t],
                            **factors) for m in models]
        frames = [r.frames[0] for r in results]
        rows.append((results, frames, view_of(frames, cfg)))

    width = panel * len(models)
    fig = Figure(figsize=(width / _LAYOUT_DPI, panel / _LAYOUT_DPI), dpi=_LAYOUT_DPI,
                 facecolor="white")
    FigureCanvasAgg(fig)
    # one legend per row, as many columns as fit the sheet's width; the tallest sets the strip
    legends = [legend.add_legend(
        fig, legend.merge(*(legend.frame_entries(f, r.config, links=links)
                            for r, f in zip(results, frames, strict=True))),
        width=0.98 * width, fontsize=_LEGEND_PT, loc="upper center", frameon=False,
        borderaxespad=0.0) for results, frames, _ in rows]
    renderer = fig.canvas.get_renderer()
    strip = max((math.ceil(leg.get_window_extent(renderer).height) for leg in legends
                 if leg is not None), default=0) + 8
    block = panel + strip
    height = block * len(tasks)
    fig.set_size_inches(width / _LAYOUT_DPI, height / _LAYOUT_DPI)
    side = panel - _TITLE_PX - 2  # square axes below the title
    for row, ((results, frames, view), leg) in enumerate(zip(rows, legends, strict=True)):
        top = height - row * block  # of this row's block, px from the bottom
        for col, (res, frame) in enumerate(zip(results, frames, strict=True)):
            ax = fig.add_axes(((col * panel + (panel - side) / 2) / width,
                               (top - _TITLE_PX - side) / height, side / width, side / height))
            note = _status(frame, res.config)
            title = f"{res.config.task} · {res.config.comm.model} · t={frame.t}" + (
                f"\n{note}" if note else "")
            draw_frame(ax, frame, res.config, links=links, view=view, ticks=False,
                       title=title)
        if leg is not None:
            leg.set_bbox_to_anchor((0.5, (top - panel - 2) / height), transform=fig.transFigure)
    return write_figure(fig, out, formats, dpi)
