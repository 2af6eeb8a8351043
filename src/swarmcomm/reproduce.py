"""One-command reproduction of the study: the ``paper`` campaign, then its report."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from swarmcomm.errors import ConfigError

if TYPE_CHECKING:  # pandas is imported when a report is made, not for `swarmcomm -h`
    import pandas as pd

    from swarmcomm.campaign.design import Campaign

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

    _check_inputs(workers, scheduler, reference)  # the quick ones before the design is built
    campaign = load_campaign("paper", trials=trials)
    db, report, tables = run_and_report(campaign, out_dir, workers=workers,
                                        scheduler=scheduler, progress=progress,
                                        reference=reference)
    out = Path(out_dir)
    return Reproduction(db_path=db, report=out / "report.md", tables=tables, done=report.done,
                        failed=report.failed, interrupted=report.interrupted)


def run_and_report(campaign: Campaign, out_dir: str | Path, *, workers: int | None = None,
                   scheduler: str | None = None, batch_size: int | None = None,
                   progress: bool = False, reference: str | Path | None = None,
                   figures: bool = True, plugins: Sequence[str] = (),
                   plugin_path: Sequence[str | Path] = ()) -> tuple[Path, Any, dict]:
    """Run (or resume) ``campaign`` into ``out_dir/results.sqlite`` and, unless interrupted,
    write its report into ``out_dir``: the body of :func:`reproduce` and of
    :func:`swarmcomm.cli_robustness.run_robustness` (their inputs checked first).

    Returns the database's path, the run's :class:`~swarmcomm.campaign.runner.RunReport` and
    the report's tables (empty when interrupted). Every output is checked before the first
    trial; the folder itself is made, never its parents, and removed again when empty if the
    run is refused before its first trial (ConfigError).
    """
    from swarmcomm.campaign.runner import check_campaign_memory, default_workers, run_campaign
    from swarmcomm.files import check_output_folder

    if scheduler is None:  # a Dask cluster's memory is its workers'
        check_campaign_memory(campaign, campaign.batch_size if batch_size is None
                              else batch_size, default_workers() if workers is None else workers)
    check_output_folder(out_dir)
    out = Path(out_dir)
    db = out / "results.sqlite"
    created = not out.exists()
    out.mkdir(exist_ok=True)
    try:
        report = run_campaign(campaign, db, workers=workers, scheduler=scheduler,
                              batch_size=batch_size, progress=progress, plugins=plugins,
                              plugin_path=plugin_path)
    except ConfigError:
        # Refused before the first trial (the scheduler went away since the check ...):
        # leave no empty folder behind.
        if created and not any(out.iterdir()):
            out.rmdir()
        raise
    tables: dict[str, pd.DataFrame] = {}
    if not report.interrupted:  # failed trials are left out of the analysis, and counted
        from swarmcomm.analysis import analyze  # seconds of imports: after the checks

        tables = analyze(db, out, reference=reference, figures=figures)
    return db, report, tables
