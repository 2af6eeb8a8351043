"""What a campaign worker runs: a batch of trials of one cell, and the probe of what it knows.

This module is all a worker process imports (the local pool preloads it); it never touches the
results database.
"""

from __future__ import annotations

import dataclasses
import traceback
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from swarmcomm.campaign.design import config_from_json
from swarmcomm.campaign.store import TrialOutcome
from swarmcomm.config import ConfigError
from swarmcomm.provenance import code_fingerprint, process_label
from swarmcomm.registry import load_plugins
from swarmcomm.simulate import simulate_batch

__all__ = ["BatchJob", "BatchResult", "run_batch", "probe_worker", "failed_outcomes",
           "error_text"]

@dataclass(frozen=True)
class BatchJob:
    """What a worker receives: one cell's configuration and some of its trials.

    Attributes
    ----------
    config : str
        The cell's configuration as JSON (``TrialConfig.flat()``).
    keys, seeds : tuple
        The trials' keys and seeds.
    plugins : tuple of str
        Plugin modules the worker imports first (they register models and tasks).
    series : bool
        Return every trial's per-iteration series too.
    plugin_path : tuple of str
        The ``--plugin-path`` folders the plugins are imported from first: the driver's rule
        (:func:`swarmcomm.registry.load_plugins`: never the worker's current folder).
    fingerprint : str
        The driver's code fingerprint: a worker whose code differs runs nothing and answers
        with its own fingerprint, so that the driver refuses it at once ("" runs anyway).
    """

    config: str
    keys: tuple[str, ...]
    seeds: tuple[int, ...]
    plugins: tuple[str, ...] = ()
    series: bool = False
    plugin_path: tuple[str, ...] = ()
    fingerprint: str = ""


@dataclass(frozen=True)
class BatchResult:
    """What a worker returns: the batch's outcomes, the fingerprint of the code that computed
    them (:func:`swarmcomm.provenance.code_fingerprint`) and where it ran."""

    outcomes: list[TrialOutcome]
    fingerprint: str
    worker: str


def probe_worker(plugins: Sequence[str], models: Sequence[str], tasks: Sequence[str],
                 metrics: Sequence[str] = (), plugin_path: Sequence[str] = ()
                 ) -> dict[str, Any]:
    """What a worker knows: its swarmcomm version, and the models, tasks and metric plugins it
    lacks after importing ``plugins`` from ``plugin_path`` and the installed packages
    (``error`` when a plugin cannot be imported there)."""
    import swarmcomm
    from swarmcomm.comm.base import MODELS
    from swarmcomm.metrics.base import METRICS
    from swarmcomm.tasks.base import TASKS

    out: dict[str, Any] = {"version": swarmcomm.__version__, "error": "", "missing": [],
                           "fingerprint": code_fingerprint()}
    try:
        load_plugins(plugins, plugin_path)
    except ConfigError as err:
        out["error"] = str(err)
        return out
    out["missing"] = ([f"communication model {m!r}" for m in models if m not in MODELS]
                      + [f"task {t!r}" for t in tasks if t not in TASKS]
                      + [f"metric {m!r}" for m in metrics if m not in METRICS])
    return out


def error_text(err: BaseException) -> str:
    """``Type: message (at file:line in function)`` of an exception."""
    text = f"{type(err).__name__}: {err}"
    frames = traceback.extract_tb(err.__traceback__)
    if frames:
        last = frames[-1]
        text += f" (at {Path(last.filename).name}:{last.lineno} in {last.name})"
    return text


def failed_outcomes(keys: Sequence[str], error: str) -> list[TrialOutcome]:
    return [TrialOutcome(k, "failed", {}, 0.0, error) for k in keys]


def run_batch(job: BatchJob) -> BatchResult:
    """Run one batch; never raises for a failing trial.

    Returns the outcomes (one per key, in order) with this process's code fingerprint and
    label: the driver stores them only if the fingerprint is its own. A worker whose code is
    not the driver's (``job.fingerprint``) returns no outcome: the batch would be thrown away,
    so it is not run (nor are kernels compiled for it).
    """
    own = code_fingerprint()
    if job.fingerprint and job.fingerprint != own:
        return BatchResult([], own, process_label())
    return BatchResult(_outcomes(job), own, process_label())


def _outcomes(job: BatchJob) -> list[TrialOutcome]:
    """The outcomes of one batch.

    The trials run together in one :func:`simulate_batch` call; if that raises, each trial is
    run alone so that only the failing ones are stored as failed.

    Parameters
    ----------
    job : BatchJob
        The configuration and the trials.

    Returns
    -------
    list of TrialOutcome
        One per key, in order.
    """
    try:
        load_plugins(job.plugins, job.plugin_path)
        cfg = config_from_json(job.config)
    except Exception as err:  # a worker with another swarmcomm: nothing can run
        return failed_outcomes(job.keys, error_text(err))
    try:
        results = simulate_batch(cfg, list(job.seeds))
    except Exception as err:
        if len(job.keys) == 1:
            return failed_outcomes(job.keys, error_text(err))
        return [out for k, s in zip(job.keys, job.seeds, strict=True)
                for out in _outcomes(dataclasses.replace(job, keys=(k,), seeds=(s,)))]
    return [TrialOutcome(k, "done", dict(r.metrics), float(r.wall_time),
                         series=dict(r.series) if job.series else None)
            for k, r in zip(job.keys, results, strict=True)]
