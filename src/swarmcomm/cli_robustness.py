"""``swarmcomm robustness``: the study's design under every open reading, and its report.

Usage::

    swarmcomm robustness [--trials K] [--out DIR] [--workers W | --scheduler tcp://HOST:PORT]
                         [--readings R1,R2] [--tasks T1,T2] [--design paper|FILE.yaml]
                         [--fix NAME=VALUE ...] [--plan] [--reference CSV] [--no-progress]
                         [--no-figures]

The design is that of ``swarmcomm reproduce`` (the ``paper`` preset, K trials per cell), run
once under the defaults and once under each reading of docs/model.md section 8, in one
resumable database (``DIR/results.sqlite``); the report (``DIR/report.md``) has the section
"Robustness of the recommendations". Exit codes as ``reproduce``: 0, 1 when some trials
failed (run again to retry them), 130 when interrupted (run again to resume), 2 for bad input.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from swarmcomm.config import ConfigError

if TYPE_CHECKING:  # pandas and the design are imported when the command runs
    import pandas as pd

    from swarmcomm.campaign.robustness import RobustnessCampaign

__all__ = ["add_robustness", "cmd_robustness", "run_robustness", "RobustnessRun"]


@dataclass
class RobustnessRun:
    """What :func:`run_robustness` produced."""

    db_path: Path
    report: Path
    tables: dict[str, pd.DataFrame]
    planned: int
    done: int
    failed: int
    interrupted: bool


def run_robustness(out_dir: str | Path, campaign: RobustnessCampaign, *,
                   workers: int | None = None, scheduler: str | None = None,
                   batch_size: int | None = None, progress: bool = False,
                   reference: str | Path | None = None, figures: bool = True,
                   plugins: Sequence[str] = (), plugin_path: Sequence[str | Path] = ()
                   ) -> RobustnessRun:
    """Run (or resume) the study into ``out_dir/results.sqlite`` and write its report.

    The database is an ordinary campaign database: killed at any moment, the same call runs
    only what is missing (and retries failed trials). When the run is not interrupted, the
    report goes to ``out_dir/report.md``
    (and .html, figures/, tables/), with its section "Robustness of the recommendations".

    Parameters
    ----------
    out_dir : str or Path
        Output folder (created; not its parents).
    campaign : RobustnessCampaign
        The study (:func:`swarmcomm.campaign.robustness.robustness_campaign`).
    workers, scheduler, batch_size, progress, plugins, plugin_path
        As :func:`swarmcomm.campaign.runner.run_campaign`.
    reference : str or Path, optional
        CSV of reference values shown beside ours in the report.
    figures : bool
        Draw the report's figures (False: its statistics, text and tables only; faster).

    Returns
    -------
    RobustnessRun

    Raises
    ------
    ConfigError
        A bad input, found before the first trial and before ``out_dir`` is created.
    """
    from swarmcomm.reproduce import _check_inputs, run_and_report

    _check_inputs(workers, scheduler, reference)  # the checks of `reproduce`, the same inputs
    db, report, tables = run_and_report(campaign, out_dir, workers=workers, scheduler=scheduler,
                                        batch_size=batch_size, progress=progress,
                                        reference=reference, figures=figures, plugins=plugins,
                                        plugin_path=plugin_path)
    out = Path(out_dir)
    return RobustnessRun(db_path=db, report=out / "report.md", tables=tables,
                         planned=report.planned, done=report.done, failed=report.failed,
                         interrupted=report.interrupted)


# ----------------------------------------------------------------------------- the command


def _list(text: str | None) -> list[str] | None:
    if text is None:
        return None
    items = [t.strip() for t in text.split(",") if t.strip()]
    return items


def _fixed(items: list[str]) -> dict[str, Any]:
    """``--fix NAME=VALUE`` options as overrides (values as a campaign file writes them)."""
    from swarmcomm.campaign.robustness import parse_value

    out: dict[str, Any] = {}
    for item in items:
        name, eq, value = item.partition("=")
        if not eq or not name.strip().isidentifier() or not value.strip():
            raise ConfigError(f"--fix takes NAME=VALUE, got {item!r}", field="fix")
        out[name.strip()] = parse_value(value.strip(), f"--fix {item}")
    return out


def cmd_robustness(args: argparse.Namespace) -> int:
    """Run or resume the robustness study and write its report (or print its plan)."""
    from swarmcomm.campaign.robustness import robustness_campaign

    if args.trials < 1:
        raise ConfigError(f"--trials must be at least 1, got {args.trials}", field="trials")
    if args.workers is not None and args.workers < 0:
        raise ConfigError(f"--workers must be >= 0, got {args.workers}", field="workers")
    readings = _list(args.readings)
    if readings is not None and not readings:
        raise ConfigError("--readings names no reading", field="reading")
    study = robustness_campaign(args.design, trials=args.trials, readings=readings,
                                tasks=_list(args.tasks), fix=_fixed(args.fix))
    if args.plan:
        counts = study.counts()
        print(f"{study.name}: {study.trials} trials per cell, readings "
              f"{', '.join(study.readings)}")
        for task, (cells, trials) in counts.items():
            print(f"  {task}: {cells:,} cells, {trials:,} trials; readings "
                  f"{', '.join(study.applicable[task])}")
        print(f"total: {study.total_trials:,} trials")
        return 0
    r = run_robustness(args.out, study, workers=args.workers, scheduler=args.scheduler,
                       progress=not args.no_progress, reference=args.reference,
                       figures=not args.no_figures,
                       plugins=getattr(args, "plugin", ()),
                       plugin_path=getattr(args, "plugin_path", ()))
    print(f"{r.done} trials run, {r.failed} failed -> {r.db_path}")
    if r.interrupted:
        print("interrupted: run the same command again to resume")
        return 130
    print(f"report: {r.report}")
    return 1 if r.failed else 0


def add_robustness(sub: Any) -> None:
    """Add the ``robustness`` subcommand to the main CLI's subparsers."""
    from swarmcomm.campaign.robustness import READINGS

    p = sub.add_parser(
        "robustness", allow_abbrev=False,
        help="the study's design under each open reading, and the report (resumable)",
        description="The design of `swarmcomm reproduce` (K trials per cell) run once under "
        "the defaults and once under each reading of docs/model.md section 8, changed one at "
        "a time, in one resumable database; seeds are paired (every reading of a cell and "
        "replicate runs with the default's seed). The report adds the section 'Robustness of "
        "the recommendations'.")
    p.add_argument("--trials", type=int, default=1,
                   help="trials per cell (the study: 25) [default: 1]")
    p.add_argument("--out", default="robustness", help="output folder [robustness]")
    p.add_argument("--readings", default=None, metavar="R1,R2",
                   help="the readings beside 'default', option=value each (several options "
                   f"joined by +) [all: {', '.join(r for r in READINGS if r != 'default')}]")
    p.add_argument("--tasks", default=None, metavar="T1,T2",
                   help="only these tasks of the design [all]")
    p.add_argument("--design", default="paper", metavar="paper|FILE.yaml",
                   help="the base design: a preset or a campaign file [paper]")
    p.add_argument("--fix", action="append", default=[], metavar="NAME=VALUE",
                   help="set a configuration field to one value in every task (a factor of "
                   "that name is dropped), e.g. --fix N=50; repeatable")
    p.add_argument("--plan", action="store_true",
                   help="print the cells and trials per task and run nothing")
    p.add_argument("--workers", type=int, default=None, help="local worker processes, at "
                   "most 4 per usable core [all cores]")
    p.add_argument("--scheduler", default=None, help="Dask scheduler address tcp://HOST:PORT, "
                   "reached before anything is written")
    p.add_argument("--reference", default=None, help="CSV of reference values (task, metric, "
                   "model, mean, sd)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--no-figures", action="store_true",
                   help="a report without figures (its statistics, text and tables; faster)")
    p.set_defaults(func=cmd_robustness)
