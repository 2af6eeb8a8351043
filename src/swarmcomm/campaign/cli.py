"""The ``campaign`` and ``export`` subcommands.

Usage::

    swarmcomm campaign plan   FILE.yaml|paper [--trials K] [--json]
    swarmcomm campaign run    FILE.yaml|paper --db results.sqlite [--workers W] [--trials K]
                              [--scheduler tcp://HOST:PORT] [--batch-size B] [--no-progress]
    swarmcomm campaign status results.sqlite [--failed]          (or --db results.sqlite)
    swarmcomm export          results.sqlite --format csv|parquet --out FILE

The main CLI calls :func:`add_parsers` with its subparsers; each parsed namespace carries its
handler as ``func`` (``handler(args) -> exit code``). Bad input raises
:class:`swarmcomm.config.ConfigError`, which the main CLI prints as ``swarmcomm: error: ...``
with exit code 2. ``campaign run`` exits with 0 when every trial is done, 1 when some failed
(run it again to retry them) and 130 when interrupted (run it again to resume).
:func:`main` is a stand-alone entry point (``python -m swarmcomm.campaign.cli``).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from swarmcomm.cli_args import add_db, db_of
from swarmcomm.config import ConfigError
from swarmcomm.files import atomic_file, check_database_path, check_output_path

__all__ = ["add_parsers", "cmd_plan", "cmd_run", "cmd_status", "cmd_export"]

EXIT_FAILED_TRIALS = 1
EXIT_INTERRUPTED = 130


def _console(stderr: bool = False):
    from rich.console import Console

    return Console(stderr=stderr, highlight=False, soft_wrap=True)


def _count(n: int) -> str:
    return f"{n:,}"


# ----------------------------------------------------------------------------- plan
def cmd_plan(args: argparse.Namespace) -> int:
    """Print the cells and trials per task of a campaign and its total."""
    from swarmcomm.campaign.design import load_campaign

    campaign = load_campaign(args.campaign, trials=args.trials)  # never imports its plugins
    counts = campaign.counts()
    pending = campaign.pending_plugins
    tasks, models = campaign.unresolved() if pending else ([], [])
    if args.json:
        print(json.dumps({"name": campaign.name, "seed": campaign.seed,
                          "trials_per_cell": campaign.trials,
                          "models": [m.label for m in campaign.models],
                          "tasks": {t: {"cells": c, "trials": n} for t, (c, n) in counts.items()},
                          "total_cells": sum(c for c, _ in counts.values()),
                          "total_trials": campaign.total_trials,
                          "plugins": list(campaign.plugins),
                          "unchecked": {"tasks": tasks, "models": models}}, indent=2))
        return 0
    from rich.table import Table

    table = Table(title=f"campaign {campaign.name}: {campaign.trials} trials per cell, "
                        f"models {', '.join(m.label for m in campaign.models)}")
    for col in ("task", "steps", "factors", "cells", "trials"):
        table.add_column(col, justify="right" if col in ("steps", "cells", "trials") else "left")
    for design in campaign.tasks:
        cells, trials = counts[design.task]
        steps = "?" if design.task in tasks else _steps(design)
        factors = "; ".join(f"{f.name}" + (f" = {f.times} x" if f.times else "")
                            + " {" + ", ".join(str(v) for v in f.levels) + "}"
                            for f in design.factors) or "-"
        table.add_row(design.task, str(steps), factors, _count(cells), _count(trials))
    total_cells = sum(c for c, _ in counts.values())
    table.add_row("total", "", "", _count(total_cells), _count(campaign.total_trials),
                  style="bold")
    console = _console()
    console.print(table)
    console.print(f"total: {_count(campaign.total_trials)} trials in {_count(total_cells)} cells")
    if tasks or models:
        names = [f"task {t}" for t in tasks] + [f"model {m}" for m in models]
        console.print(f"{', '.join(names)}: provided by plugin {', '.join(pending)} (not "
                      "imported: planning never imports code; `campaign run` imports it and "
                      "checks these names before any trial)")
    return 0


def _steps(design) -> str:
    """A task's trial length as shown by ``plan``."""
    from swarmcomm.tasks import get_task

    if any(f.name == "steps" for f in design.factors):
        return "factor"
    return str(dict(design.fixed).get("steps", get_task(design.task).default_steps))


# ----------------------------------------------------------------------------- run
def cmd_run(args: argparse.Namespace) -> int:
    """Run or resume a campaign into ``--db``."""
    from swarmcomm.bounds import MAX_INT, max_workers
    from swarmcomm.campaign.design import load_campaign
    from swarmcomm.campaign.runner import run_campaign

    _check_count(args.workers, "--workers", 0, max_workers())
    _check_count(args.batch_size, "--batch-size", 1, MAX_INT)  # the campaign file's bounds
    check_database_path(args.db)  # a regular file or none, in a folder that exists
    campaign = load_campaign(args.campaign, trials=args.trials)
    report = run_campaign(campaign, args.db, workers=args.workers, scheduler=args.scheduler,
                          batch_size=args.batch_size, progress=not args.no_progress,
                          plugins=getattr(args, "plugin", ()),
                          plugin_path=getattr(args, "plugin_path", ()))
    console = _console()
    where = (f"Dask cluster {args.scheduler} ({report.workers} threads)" if args.scheduler
             else "this process" if report.backend == "inline"
             else f"{report.workers} local worker process" + ("es" if report.workers > 1 else ""))
    console.print(f"{campaign.name}: {_count(report.done)} trials done, "
                  f"{_count(report.failed)} failed in {report.elapsed:.1f} s "
                  f"({report.rate:.2f} trials/s on {where}); {_count(report.skipped)} were "
                  f"already done, {_count(report.remaining)} remain -> {args.db}")
    for worker in report.refused:
        console.print(f"refused the results of worker {worker}: it runs other code than this "
                      "driver; its batches ran on other workers")
    if report.interrupted:
        console.print("interrupted: everything finished so far is saved; run the same command "
                      "to resume")
        return EXIT_INTERRUPTED
    if report.failed:
        for key, error in report.failures[:5]:
            console.print(f"  failed {key}: {error}")
        console.print(f"{_count(report.failed)} trials failed (see `swarmcomm campaign status "
                      f"--db {args.db} --failed`); run the same command to retry them")
        return EXIT_FAILED_TRIALS
    return 0


def _check_count(value: int | None, option: str, minimum: int, maximum: int) -> None:
    field = option.lstrip("-").replace("-", "_")
    if value is not None and value < minimum:
        raise ConfigError(f"{option} must be at least {minimum}, got {value}", field=field)
    if value is not None and value > maximum:
        raise ConfigError(f"{option} must be at most {maximum:,}, got {value}", field=field)


# ----------------------------------------------------------------------------- status
def cmd_status(args: argparse.Namespace) -> int:
    """Show done, failed and remaining trials per task of a results database."""
    from rich.table import Table

    from swarmcomm.campaign.store import (
        campaign_status,
        failed_trials,
        read_campaign,
        renamed_notice,
        run_history,
    )

    db = db_of(args)
    stored = read_campaign(db)
    status = campaign_status(db)
    console = _console()
    if notice := renamed_notice(stored):  # a database of schema 1 (store.RENAMED_METRICS)
        console.print(f"note: {notice}", markup=False)
    table = Table(title=f"campaign {stored.name} (seed {stored.seed}, {stored.trials} trials "
                        f"per cell, swarmcomm {stored.version}, started {stored.started})")
    table.add_column("task")
    for col in ("trials", "done", "failed", "remaining"):
        table.add_column(col, justify="right")
    for task, row in status.iterrows():
        table.add_row(str(task), *(_count(int(row[c])) for c in ("trials", "done", "failed",
                                                                 "remaining")))
    total = status.sum()
    table.add_row("total", *(_count(int(total[c])) for c in ("trials", "done", "failed",
                                                             "remaining")), style="bold")
    console.print(table)
    runs = Table(title="runs (code: the fingerprint of the code that computed the results)")
    for col in ("run", "started", "finished", "swarmcomm", "code", "backend", "done", "failed"):
        runs.add_column(col, justify="right" if col in ("run", "done", "failed") else "left")
    for r in run_history(db).itertuples():
        where = r.backend + (f" x{int(r.workers)}" if r.workers == r.workers and r.workers
                             else "")
        state = " (interrupted)" if r.interrupted == 1 else ""
        runs.add_row(str(r.id), str(r.started), (r.finished or "-") + state, str(r.version),
                     r.code or "-", where, _count(int(r.done)), _count(int(r.failed)))
    console.print(runs)
    if args.failed:
        for key, error in failed_trials(db):
            console.print(f"failed {key}: {error}")
    return 0


# ----------------------------------------------------------------------------- export
def cmd_export(args: argparse.Namespace) -> int:
    """Write one row per trial (the columns of ``load_results``, then ``config``: the cell's
    full configuration as JSON) as CSV or Parquet; Parquet also carries the campaign
    definition, the run history and the versions in its metadata (and ``renamed_columns``
    for a database of schema 1, whose columns are written under today's names, said once on
    stderr: :data:`swarmcomm.campaign.store.RENAMED_METRICS`)."""
    import json

    from swarmcomm.campaign.store import (
        cell_configs,
        load_results,
        read_campaign,
        renamed_notice,
        run_history,
    )
    from swarmcomm.provenance import versions

    db = db_of(args)
    check_output_path(args.out, inputs=[db])  # before reading a large database
    out = Path(args.out)
    fmt = args.format or {".csv": "csv", ".parquet": "parquet"}.get(out.suffix.lower())
    if fmt is None:
        raise ConfigError(f"cannot tell the format of {out}: give --format csv or parquet",
                          field="format")
    stored = read_campaign(db)
    if notice := renamed_notice(stored):  # on stderr: the data's output stays as it is
        _console(stderr=True).print(f"note: {notice}", markup=False)
    if args.series:
        from swarmcomm.campaign.store import load_series

        frame = load_series(db)
    else:
        frame = load_results(db)
        configs = cell_configs(db)
        frame["config"] = [configs.get(k.rpartition("/")[0]) for k in frame["key"]]
    with atomic_file(out, inputs=[db]) as tmp:  # a killed export leaves the old file, or none
        if fmt == "csv":
            frame.to_csv(tmp, index=False)
        else:
            import pyarrow as pa
            import pyarrow.parquet as pq

            table = pa.Table.from_pandas(frame, preserve_index=False)
            meta = {"campaign": stored.definition, "seed": stored.seed,
                    "runs": json.loads(run_history(db).to_json(orient="records")),
                    "exported_by": versions(),
                    **({"renamed_columns": stored.renamed} if stored.renamed else {})}
            table = table.replace_schema_metadata({**(table.schema.metadata or {}),
                                                   b"swarmcomm": json.dumps(meta).encode()})
            pq.write_table(table, tmp)
    print(f"{_count(len(frame))} trials -> {out}")
    return 0


# ----------------------------------------------------------------------------- parsers
def _add_campaign_arg(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("campaign", metavar="FILE.yaml|paper",
                        help="a campaign file, or a preset name (paper: the study's design, Haque et al. 2018)")
    parser.add_argument("--trials", type=int, default=None, metavar="K",
                        help="replicates per cell, replacing the campaign's")


def add_parsers(subparsers: argparse._SubParsersAction) -> None:
    """Add ``campaign`` (plan, run, status) and ``export`` to a CLI.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        What :meth:`argparse.ArgumentParser.add_subparsers` returned; each leaf parser's
        defaults set ``func`` to its handler (``handler(args) -> int``).
    """
    campaign = subparsers.add_parser(
        "campaign", allow_abbrev=False, help="plan, run or resume a campaign, show its status",
        description="Full-factorial campaigns of trials into a SQLite results database.")
    sub = campaign.add_subparsers(dest="campaign_command", required=True, metavar="ACTION")

    plan = sub.add_parser("plan", allow_abbrev=False, help="cells and trials per task",
                          description="Validate a campaign and print its cells and trials "
                                      "per task and in total.")
    _add_campaign_arg(plan)
    plan.add_argument("--json", action="store_true", help="print a JSON object")
    plan.set_defaults(func=cmd_plan)

    run = sub.add_parser("run", allow_abbrev=False, help="run or resume a campaign",
                         description="Run the trials of a campaign that the database does not "
                                     "hold as done (a resume retries failed trials).")
    _add_campaign_arg(run)
    run.add_argument("--db", required=True, metavar="results.sqlite",
                     help="the results database (created when missing)")
    run.add_argument("--workers", type=int, default=None, metavar="W",
                     help="local worker processes, at most 4 per usable core (default: every "
                          "usable core; 0: this process)")
    run.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                     help="run on an existing Dask cluster instead of local processes")
    run.add_argument("--batch-size", type=int, default=None, dest="batch_size", metavar="B",
                     help="most trials per simulation batch (default: the campaign's, 32)")
    run.add_argument("--no-progress", action="store_true", dest="no_progress",
                     help="no progress bar")
    run.set_defaults(func=cmd_run)

    status = sub.add_parser("status", allow_abbrev=False, help="done, failed, remaining",
                            description="Trials done, failed and remaining per task.")
    add_db(status)
    status.add_argument("--failed", action="store_true", help="list failed trials and errors")
    status.set_defaults(func=cmd_status)

    export = subparsers.add_parser(
        "export", allow_abbrev=False, help="results as CSV or Parquet, one row per trial",
        description="Write one row per trial: key, task, model, n_top, the factors, replicate, "
                    "seed, status, wall_time, error and every metric (by today's name: a database "
                    "written when PR counted the agents at the end, schema 1, has its "
                    "PR_ever and PR written as PR and PR_end).")
    add_db(export)
    export.add_argument("--format", choices=("csv", "parquet"), default=None,
                        help="default: from the extension of --out")
    export.add_argument("--out", required=True, metavar="FILE")
    export.add_argument("--series", action="store_true", help="the per-iteration series "
                        "instead (campaigns with series: true), one row per trial, series and "
                        "recorded iteration")
    export.set_defaults(func=cmd_export)
