"""One-command reproduction of the study: the ``paper`` campaign, then its report."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from swarmcomm.errors import ConfigError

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


def _check_inputs(workers: int | None, scheduler: str | None,
                  reference: str | Path | None) -> None:
    """The inputs of :func:`reproduce` besides the design and the output folder, before
    anything is created or run: a reference file that does not parse is no news after hours
    of trials."""
    from swarmcomm.analysis.inputs import load_reference
    from swarmcomm.bounds import check_count, max_workers
    from swarmcomm.campaign.backends import check_scheduler

    if workers is not None:
        check_count(workers, "--workers", 0, max_workers())
    if reference is not None:
        load_reference(reference)
    if scheduler is not None:
        check_scheduler(scheduler)  # the form, and that something listens there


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

    Raises
    ------
    ConfigError
        A bad input, found before the first trial and before ``out_dir`` is created: the
        design's ``trials``, ``workers``, an unreadable ``reference``, an unreachable
        ``scheduler``, an ``out_dir`` that cannot be written, a design too large for this
        machine's memory.
    """
    from swarmcomm.campaign.design import load_campaign
    from swarmcomm.campaign.runner import run_campaign

    _check_inputs(workers, scheduler, reference)  # the quick ones before the design is built
    campaign = load_campaign("paper", trials=trials)
    if scheduler is None:  # a Dask cluster's memory is its workers'
        from swarmcomm.campaign.runner import check_campaign_memory, default_workers

        check_campaign_memory(campaign, campaign.batch_size,
                              default_workers() if workers is None else workers)
    from swarmcomm.files import check_output_folder

    # Every output checked before the first trial; the folder itself is made, never its parents.
    check_output_folder(out_dir)
    out = Path(out_dir)
    db = out / "results.sqlite"
    created = not out.exists()
    out.mkdir(exist_ok=True)
    try:
        report = run_campaign(campaign, db, workers=workers, scheduler=scheduler,
                              progress=progress)
    except ConfigError:
        # Refused before the first trial (the scheduler went away since the check ...):
        # leave no empty folder behind.
        if created and not any(out.iterdir()):
            out.rmdir()
        raise
    tables: dict[str, pd.DataFrame] = {}
    if not report.interrupted:
        from swarmcomm.analysis import analyze  # seconds of imports: after the checks

        tables = analyze(db, out, reference=reference)
    return Reproduction(db_path=db, report=out / "report.md", tables=tables, done=report.done,
                        failed=report.failed, interrupted=report.interrupted)
