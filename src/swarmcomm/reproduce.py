"""One-command reproduction of the study: the ``paper`` campaign, then its report."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # pandas is imported when a report is made, not for `swarmcomm -h`
    import pandas as pd

__all__ = ["reproduce", "Reproduction"]

#: Replicates per cell of the default reproduction: 4,608 trials, every cell of the design.
DEFAULT_TRIALS = 1


@dataclass
class Reproduction:
    """What :func:`reproduce` produced."""

    db_path: Path
    report: Path
    tables: dict[str, pd.DataFrame]
    done: int
    failed: int
    interrupted: bool


def reproduce(out_dir: str | Path, *, trials: int = DEFAULT_TRIALS, workers: int | None = None,
              scheduler: str | None = None, progress: bool = False,
              reference: str | Path | None = None) -> Reproduction:
    """Run the study's design with ``trials`` replicates per cell and write the report.

    Results go to ``out_dir/results.sqlite`` (resumable: running again runs only what is
    missing) and the report to ``out_dir/report.md`` (and .html, figures/, tables/).

    Parameters
    ----------
    out_dir
        Output folder (created).
    trials
        Replicates per cell (the study used 25).
    workers, scheduler
        Local worker processes, or the address of a Dask scheduler.
    progress
        Show a progress bar.
    reference
        Optional CSV (task, metric, model, mean, sd) shown beside our values.
    """
    from swarmcomm.analysis import analyze
    from swarmcomm.campaign.design import load_campaign
    from swarmcomm.campaign.runner import run_campaign

    campaign = load_campaign("paper", trials=trials)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    db = out / "results.sqlite"
    report = run_campaign(campaign, db, workers=workers, scheduler=scheduler, progress=progress)
    tables: dict[str, pd.DataFrame] = {}
    if not report.interrupted:
        tables = analyze(db, out, reference=reference)
    return Reproduction(db_path=db, report=out / "report.md", tables=tables, done=report.done,
                        failed=report.failed, interrupted=report.interrupted)
