"""One batch of trials: the step loop.

:func:`simulate_batch` runs B trials of one configuration (different seeds) together: every
array is ``[B, N, ...]`` and every compiled kernel loops over the batch, so per-call overheads
are paid once per iteration for the whole batch. A trial's numbers depend only on its
configuration and seed, never on the batch it ran in (tests prove it). The iteration itself,
and its order, is :class:`swarmcomm.stepper.Stepper`'s.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numba.core import event as numba_event

from swarmcomm.config import TrialConfig
from swarmcomm.configure import make_config
from swarmcomm.provenance import versions
from swarmcomm.stepper import (  # noqa: F401  (re-exported: the names users import from here)
    CONTACT_TOL,
    SERIES,
    Frame,
    Stepper,
    check_batch_memory,
    comm_params,
    seed_sequence,
    solid_disks,
)

__all__ = ["TrialResult", "Frame", "simulate", "simulate_batch", "seed_sequence"]


@dataclass
class TrialResult:
    """The outcome of one trial.

    Attributes
    ----------
    metrics : dict of str to float
        Every metric recorded for the task (docs/model.md section 6).
    series : dict of str to ndarray [T]
        Per-iteration metrics (NCC, SCC, I, DEG, POL, MIL), T = ceil(steps / stride).
    pos : ndarray [N, 2], head : ndarray [N]
        Final state.
    frames : list of Frame
        Recorded iterations (empty unless ``record`` was given).
    """

    task: str
    model: str
    seed: Any
    config: TrialConfig
    metrics: dict[str, float]
    series: dict[str, np.ndarray]
    pos: np.ndarray
    head: np.ndarray
    wall_time: float
    frames: list[Frame] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary: task, model, seed, metrics, the per-iteration series, the full
        resolved configuration (every parameter by its flat name) and the versions that
        computed it (:func:`swarmcomm.provenance.versions`)."""
        return {
            "task": self.task,
            "model": self.model,
            "seed": self.seed if isinstance(self.seed, int) else str(self.seed),
            "steps": self.config.steps,
            "N": self.config.swarm.N,
            "wall_time": self.wall_time,
            **{k: _json_float(v) for k, v in self.metrics.items()},
            "series": {k: [_json_float(x) for x in v] for k, v in self.series.items()},
            "config": {k: _json_float(v) if isinstance(v, float) else v
                       for k, v in self.config.flat().items()},
            "provenance": versions(),
        }


def _json_float(x: float) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None


def simulate_batch(cfg: TrialConfig, seeds: Sequence[int | np.random.SeedSequence], *,
                   record: Sequence[int] | None = None) -> list[TrialResult]:
    """Run B trials of one configuration, one per seed, stepping them together.

    Parameters
    ----------
    cfg
        The validated configuration (see :func:`swarmcomm.configure.make_config`).
    seeds
        One seed per trial: an int or a ``numpy.random.SeedSequence``.
    record
        Iterations to record as :class:`Frame` (for rendering); ``steps`` records the final
        state.

    Returns
    -------
    list of TrialResult, in the order of ``seeds``.

    A trial's ``wall_time`` is its share of the batch's time less the time spent compiling or
    loading kernels (the first call in a process).
    """
    clock = _CompileClock()
    with numba_event.install_listener("numba:compiler_lock", clock):
        return _simulate_batch(cfg, seeds, record, clock)


class _CompileClock(numba_event.Listener):
    """Seconds spent holding numba's compiler lock (compiling or loading cached kernels)."""

    def __init__(self) -> None:
        self.depth = 0
        self.since = 0.0
        self.seconds = 0.0

    def on_start(self, event) -> None:
        if self.depth == 0:
            self.since = time.perf_counter()
        self.depth += 1

    def on_end(self, event) -> None:
        self.depth -= 1
        if self.depth == 0:
            self.seconds += time.perf_counter() - self.since


def _simulate_batch(cfg: TrialConfig, seeds: Sequence[int | np.random.SeedSequence],
                    record: Sequence[int] | None, clock: _CompileClock) -> list[TrialResult]:
    start = time.perf_counter()
    if record:  # the frames too, before the first array (--save records every iteration)
        check_batch_memory(cfg, len(seeds), frames=len(set(record)))
    run = Stepper(cfg, seeds)
    recorded: set[int] = set(record or ())
    frames: list[list[Frame]] = [[] for _ in range(run.n_b)]

    def snapshot(st: Stepper) -> None:
        if st.t in recorded:
            for b, fr in enumerate(st.frames()):
                frames[b].append(fr)

    # The final state's graph is computed only to be recorded.
    run.run(snapshot if recorded else None, final_graph=cfg.steps in recorded)

    common = run.finish()
    wall = max(time.perf_counter() - start - clock.seconds, 0.0) / run.n_b
    return [
        TrialResult(task=cfg.task, model=cfg.comm.model, seed=seeds[b], config=cfg,
                    metrics={k: float(v[b]) for k, v in common.items()},
                    series={k: v[b].copy() for k, v in run.series.items()},
                    pos=run.pos[b].copy(), head=run.head[b].copy(), wall_time=wall,
                    frames=frames[b])
        for b in range(run.n_b)
    ]


def simulate(task: str | None = None, *, model: str | None = None, seed: int = 0,
             config: TrialConfig | None = None, record: Sequence[int] | None = None,
             **factors: Any) -> TrialResult:
    """Run one trial of a task and return every metric.

    Parameters
    ----------
    task
        Registered task (``swarmcomm.tasks.names()``): targets, goal, rally, disperse, avoid,
        follow or flock; default ``config``'s task, else flock.
    model
        Registered communication model (``swarmcomm.comm.names()``); default ``config``'s
        model, else metric.
    seed
        The trial's seed (its SeedSequence entropy).
    config
        A configuration to start from (its task must be ``task``), else the defaults.
    record
        Iterations to keep as frames for rendering.
    **factors
        Any configuration parameter or task factor by its flat name (``N=200, r_r=20,
        n_top=5, N_o=6, steps=300``); unknown names raise ``ConfigError``.

    Examples
    --------
    >>> import swarmcomm
    >>> r = swarmcomm.simulate("flock", model="topological", seed=1, N=20, steps=50)
    >>> sorted(r.metrics)[:3]
    ['D', 'DEG', 'I']
    """
    if task is None:
        task = config.task if config is not None else "flock"
    if model is not None:
        factors["model"] = model
    cfg = make_config(task, base=config, **factors)
    return simulate_batch(cfg, [seed], record=record)[0]
