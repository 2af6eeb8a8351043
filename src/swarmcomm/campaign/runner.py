"""Running a campaign: batches of trials on a local process pool, in process, or on Dask.

The driver (the process that calls :func:`run_campaign`) plans the trials that are not yet
stored as done, groups the replicates of each cell into batches of at most ``batch_size``
(one :func:`swarmcomm.simulate.simulate_batch` call each), hands them to a backend and writes
every finished batch to the results database in one transaction. Only the driver writes.

Backends
    ``workers=0``: in the driver's process (debugging, tests). ``workers=W`` (default: the
    usable cores): a ``concurrent.futures.ProcessPoolExecutor`` of W processes
    (``forkserver`` where available, else ``spawn``), each importing swarmcomm once, so the
    numba kernels are loaded (from their on-disk cache, ``cache=True``) once per process, not
    per trial. ``scheduler="tcp://HOST:PORT"``: an existing Dask cluster
    (``dask.distributed``); batches are submitted as tasks, a worker that dies has its batch
    re-run elsewhere by the scheduler, and an exception is retried (``retries``).

Results never depend on the backend, the number of workers, the batching or the order: each
trial's numbers are a function of its configuration and seed alone. A batch whose
simulation raises is re-run trial by trial, so one bad trial is stored as failed (with its
error) and its neighbours as done; failed trials run again on the next resume.

Ctrl-C stops the run: the batches finished so far are in the database, those in flight are
dropped (their workers terminated), and the same command resumes.
"""

from __future__ import annotations

import contextlib
import time
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from swarmcomm.campaign.backends import WorkerLost, default_workers, make_backend
from swarmcomm.campaign.design import Campaign, Cell, Trial, trial_seed
from swarmcomm.campaign.design import cell_config_json as _cell_json
from swarmcomm.campaign.progress import Meter, progress_bar
from swarmcomm.campaign.store import PathLike, ResultStore
from swarmcomm.campaign.work import (
    BatchJob,
    BatchResult,
    error_text,
    failed_outcomes,
    run_batch,
)
from swarmcomm.config import ConfigError
from swarmcomm.metrics.base import metric_plugins
from swarmcomm.provenance import code_fingerprint
from swarmcomm.registry import load_plugins

__all__ = ["BatchJob", "Batch", "RunReport", "run_batch", "plan_batches", "run_campaign",
           "default_workers"]

#: A batch lost with its worker process this many times is stored as failed.
MAX_LOST = 3

class Batch:
    """A batch in the driver: some replicates of one cell, and how often it was lost.

    Its trials (keys and seeds) and its job are built when first asked for, so that planning
    a large campaign costs little and seeds are derived as batches are handed out.
    """

    def __init__(self, campaign: Campaign, cell: Cell, replicates: Sequence[int],
                 config: str, plugins: tuple[str, ...] = (),
                 plugin_path: tuple[str, ...] = ()) -> None:
        self.campaign_seed = campaign.seed
        self.cell = cell
        self.replicates = tuple(replicates)
        self.config = config
        self.plugins = plugins
        self.plugin_path = plugin_path
        self.series = campaign.series
        self.lost = 0

    def __len__(self) -> int:
        return len(self.replicates)

    @property
    def cost(self) -> int:
        """Agent-steps of the batch (N x steps per trial): what the ETA is weighted by."""
        return len(self) * cell_cost(self.cell)

    @cached_property
    def trials(self) -> list[Trial]:
        """The batch's trials, with their seeds."""
        keys = [self.cell.trial_key(r) for r in self.replicates]
        return [Trial(k, self.cell, r, trial_seed(self.campaign_seed, k))
                for k, r in zip(keys, self.replicates, strict=True)]

    @cached_property
    def job(self) -> BatchJob:
        """What a worker receives."""
        return BatchJob(self.config, tuple(t.key for t in self.trials),
                        tuple(t.seed for t in self.trials), self.plugins, self.series,
                        self.plugin_path, code_fingerprint())


def cell_cost(cell: Cell) -> int:
    """Agent-steps of one trial of a cell (N x steps)."""
    return int(cell.config.swarm.N) * int(cell.config.steps)


def plan_batches(campaign: Campaign, done: set[str], batch_size: int,
                 plugins: tuple[str, ...] = (), plugin_path: tuple[str, ...] = ()
                 ) -> list[Batch]:
    """The batches of every trial not in ``done``, in a shuffled but reproducible order.

    Parameters
    ----------
    campaign : Campaign
        The campaign.
    done : set of str
        Keys already stored as done.
    batch_size : int
        Most trials per batch (the replicates of a cell are split into chunks).
    plugins : tuple of str
        Plugin modules every batch's worker imports first.
    plugin_path : tuple of str
        The folders (``--plugin-path``) the workers import them from first.

    Returns
    -------
    list of Batch
        Shuffled with the campaign seed, so that progress and its ETA are representative of
        the whole campaign from the start.
    """
    batches: list[Batch] = []
    for cell in campaign.cells:
        todo = [r for r in range(campaign.trials) if cell.trial_key(r) not in done]
        if not todo:
            continue
        text = _cell_json(cell.config)
        for lo in range(0, len(todo), batch_size):
            batches.append(Batch(campaign, cell, todo[lo:lo + batch_size], text, plugins,
                                 plugin_path))
    order = np.random.default_rng(campaign.seed).permutation(len(batches))
    return [batches[i] for i in order]



# ----------------------------------------------------------------------------- the driver
@dataclass
class RunReport:
    """What a run did.

    Attributes
    ----------
    planned : int
        Trials of the campaign.
    skipped : int
        Trials already done before this run.
    done, failed : int
        Trials of this run stored as done / failed.
    remaining : int
        Trials of the campaign not done after this run (failed ones included).
    interrupted : bool
        Stopped by Ctrl-C.
    elapsed : float
        Seconds.
    backend : str
        ``inline``, ``local`` or ``dask``.
    workers : int
        Worker processes (local) or threads (dask).
    refused : list of str
        Workers whose results were refused (other code than the driver's); their batches
        ran elsewhere.
    """

    planned: int
    skipped: int
    done: int = 0
    failed: int = 0
    remaining: int = 0
    interrupted: bool = False
    elapsed: float = 0.0
    backend: str = ""
    workers: int = 0
    failures: list[tuple[str, str]] = field(default_factory=list)
    refused: list[str] = field(default_factory=list)

    @property
    def rate(self) -> float:
        """Trials per second of this run."""
        ran = self.done + self.failed
        return ran / self.elapsed if self.elapsed > 0 else 0.0


class _Lock:
    """An exclusive lock, so that only one driver writes a database.

    Taken on a lock file beside the database's real path (a symlink leads to the same one)
    and on the database file itself (a hard link is the same
    inode, so the same lock). SQLite's own locks are POSIX record locks, which BSD ``flock``
    locks do not touch.
    """

    def __init__(self, db_path: Path) -> None:
        real = db_path.resolve()
        self.path = real.with_name(real.name + ".lock")
        self.db = real
        self._held: list[Any] = []

    def _take(self, path: Path, mode: str) -> None:
        import fcntl

        try:
            fh = open(path, mode)  # noqa: SIM115 - held until __exit__
        except OSError as err:
            raise ConfigError(f"cannot write beside the database: {err}", field="db") from None
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            fh.close()
            self.__exit__()
            raise ConfigError(f"another campaign driver is writing {self.db.name} "
                              f"(lock {path} is held)", field="db") from None
        self._held.append(fh)

    def __enter__(self) -> _Lock:
        try:
            import fcntl  # noqa: F401
        except ImportError:  # pragma: no cover - not POSIX: no guard
            return self
        self._take(self.path, "a")
        # The database file itself too (an empty file is an empty SQLite database, which the
        # store then creates): a second driver through a hard link finds it locked.
        self._take(self.db, "ab")
        return self

    def __exit__(self, *exc: Any) -> None:
        if self._held:
            with contextlib.suppress(OSError):
                self.path.unlink()
        for fh in self._held:
            fh.close()
        self._held = []


def _drive(backend: Any, batches: list[Batch], store: ResultStore, report: RunReport,
           advance: Callable[[int, int, int], None]) -> None:
    """Keep the backend busy; store each finished batch; re-queue batches lost with a worker."""
    queue = deque(batches)
    inflight: dict[Any, Batch] = {}
    while queue or inflight:
        while queue and len(inflight) < backend.capacity():
            batch = queue.popleft()
            inflight[backend.submit(batch.job)] = batch
        for handle, result in backend.wait(list(inflight)):
            batch = inflight.pop(handle)
            if isinstance(result, BatchResult):
                if result.fingerprint != code_fingerprint():
                    # Another code computed it: store none of it, and run it elsewhere.
                    if result.worker not in report.refused:
                        report.refused.append(result.worker)
                    backend.refuse(result.worker, _other_code(result))
                    queue.appendleft(batch)
                    continue
                result = result.outcomes
            if isinstance(result, WorkerLost):
                batch.lost += 1
                if batch.lost < MAX_LOST:
                    queue.appendleft(batch)
                    continue
            if isinstance(result, BaseException):
                result = failed_outcomes(batch.job.keys, error_text(result))
            store.write(batch.trials, result)
            n_failed = sum(o.status == "failed" for o in result)
            report.done += len(result) - n_failed
            report.failed += n_failed
            report.failures += [(o.key, o.error or "") for o in result if o.status == "failed"]
            advance(len(result), n_failed, batch.cost)



def run_campaign(campaign: Campaign, db_path: PathLike, *, workers: int | None = None,
                 scheduler: str | None = None, batch_size: int | None = None,
                 progress: bool = False, plugins: Sequence[str] = (),
                 plugin_path: Sequence[str | Path] = ()) -> RunReport:
    """Run or resume a campaign into a results database.

    Parameters
    ----------
    campaign : Campaign
        The validated campaign (:func:`swarmcomm.campaign.design.load_campaign`).
    db_path : str or os.PathLike
        The SQLite results database: created when missing; when it exists it must hold the
        same campaign, and only the trials it lacks (or holds as failed) run.
    workers : int, optional
        Local worker processes (default: the usable cores); 0 runs in this process.
    scheduler : str, optional
        Address of a Dask scheduler (``tcp://HOST:PORT``); overrides ``workers``.
    batch_size : int, optional
        Most trials per ``simulate_batch`` call (default: the campaign's).
    progress : bool
        Show a progress bar on standard error.
    plugins : sequence of str
        Plugin modules (beside the campaign's own ``plugins``) that this process and every
        worker import first; the workers are checked to know every model and task before
        anything is written.
    plugin_path : sequence of path-like
        Folders (``--plugin-path``) to import those and the campaign's plugins from, here and
        on the workers (the same paths must exist there); the current folder only when named.

    Returns
    -------
    RunReport
        Counts of this run; ``interrupted`` when stopped by Ctrl-C (what finished is saved).

    Raises
    ------
    ConfigError
        Invalid arguments, a database holding another campaign, an unreachable scheduler;
        nothing is written then.
    """
    from swarmcomm.bounds import MAX_INT, check_count, max_workers

    if workers is not None:  # a pool of more processes than that only shares the same cores
        check_count(workers, "--workers", 0, max_workers())
    size = check_count(campaign.batch_size if batch_size is None else batch_size,
                       "--batch-size", 1, MAX_INT)
    # The plugins first, then every name they provide is checked, before the cells are used
    # or anything is written (installed packages or --plugin-path folders, never the current
    # folder; the workers alike).
    extra = load_plugins(plugins, plugin_path)
    folders = tuple(str(Path(p).resolve()) for p in plugin_path)
    modules = tuple(dict.fromkeys((*campaign.import_plugins(folders), *extra)))
    if scheduler is None:  # a Dask cluster's memory is its workers', not this machine's
        check_campaign_memory(campaign, size, default_workers() if workers is None else workers)
    from swarmcomm.campaign.store import check_same_campaign, check_series_folder

    path = Path(db_path)
    if not path.parent.is_dir():
        raise ConfigError(f"directory of --db does not exist: {path.parent}", field="db")
    # read-only: refuse before writing anything
    check_series_folder(path, check_same_campaign(path, campaign))
    start = time.perf_counter()
    backend = make_backend(workers, scheduler)  # reach the scheduler before writing anything
    try:
        check_workers(backend, campaign, modules, folders)
    except BaseException:
        backend.close(terminate=True)
        raise
    report = RunReport(planned=campaign.total_trials, skipped=0, backend=backend.name,
                       workers=backend.workers)
    stopped = True  # by an error: workers still busy are stopped, not awaited
    try:
        with _Lock(path):
            store = ResultStore(path, campaign)
            try:
                _run(campaign, store, backend, report, size, progress, modules, folders)
            finally:
                # Finished or interrupted, every result goes into the database file itself:
                # another name of the file (a hard link) or a copy of it alone is then whole.
                try:
                    store.checkpoint()
                finally:
                    store.close()
        stopped = report.interrupted
    finally:
        backend.close(terminate=stopped)
        report.elapsed = time.perf_counter() - start
    return report


def check_campaign_memory(campaign: Campaign, batch_size: int, workers: int) -> None:
    """:class:`ConfigError` before anything is written when the campaign's most demanding
    batch, run by every local worker at once (one batch per process; 0 workers: this
    process), would not fit this machine's memory
    (:func:`swarmcomm.stepper.check_batch_memory`)."""
    from swarmcomm.stepper import check_batch_memory, memory_estimate

    cells = campaign.cells
    if not cells:
        return
    batch = max(1, min(batch_size, campaign.trials))
    worst = max(cells, key=lambda c: memory_estimate(c.config, batch)[0])
    try:
        check_batch_memory(worst.config, batch, copies=max(1, workers))
    except ConfigError as err:
        raise ConfigError(f"cell {worst.key}: {err}", field=err.field) from None


def _other_code(result: BatchResult) -> str:
    return (f"worker {result.worker} runs other code than this driver (code fingerprint "
            f"{result.fingerprint}, the driver's {code_fingerprint()}): install the same "
            "swarmcomm, numba and numpy everywhere")


def check_workers(backend: Any, campaign: Campaign, plugins: tuple[str, ...],
                  plugin_path: tuple[str, ...] = ()) -> None:
    """Refuse, before anything is written, a campaign whose workers lack one of its models,
    tasks or metric plugins (one defined in a notebook or a script's ``__main__`` exists only
    there: its column would be missing from the workers' results)."""
    models = sorted({m.model for m in campaign.models})
    tasks = sorted({d.task for d in campaign.tasks})
    metrics = sorted({m.name for t in tasks for m in metric_plugins(t)})
    for where, got in backend.probe(plugins, models, tasks, metrics, plugin_path).items():
        if got.get("fingerprint") != code_fingerprint():
            raise ConfigError(f"{where} runs other code than this driver (code fingerprint "
                              f"{got.get('fingerprint')}, the driver's {code_fingerprint()}): "
                              "install the same swarmcomm, numba and numpy everywhere",
                              field="scheduler")
        if got["error"]:
            raise ConfigError(f"{where}: {got['error']}", field="plugin")
        if got["missing"]:
            raise ConfigError(
                f"{where} does not know {', '.join(got['missing'])}: define it in an importable "
                "module and name it with --plugin MODULE (or under plugins: in the campaign "
                "file), or run the campaign in this process with --workers 0",
                field="plugin")


def _run(campaign: Campaign, store: ResultStore, backend: Any, report: RunReport, size: int,
         progress: bool, plugins: tuple[str, ...], plugin_path: tuple[str, ...] = ()
         ) -> None:
    batches = plan_batches(campaign, store.finished_keys(), size, plugins, plugin_path)
    report.skipped = report.planned - sum(len(b) for b in batches)
    run_id = store.start_run(backend.name, backend.workers, code_fingerprint())
    try:
        cost = campaign.trials * sum(cell_cost(c) for c in campaign.cells)
        meter = Meter(campaign.name, report.planned, cost, report.skipped,
                       cost - sum(b.cost for b in batches))
        with progress_bar(progress, meter) as advance:
            _drive(backend, batches, store, report, advance)
    except KeyboardInterrupt:
        report.interrupted = True
        backend.cancel()
    finally:
        report.remaining = report.planned - report.skipped - report.done
        store.finish_run(run_id, report.done, report.failed, report.interrupted)
