"""Speed measurement: agent-steps per second of whole trials, per model and swarm size.

Measured on one core (numba kernels are single-threaded), kernels compiled before timing, at
constant density: the arena side grows with sqrt(N) from 1000 px at N = 200. A trial here is
the ``flock`` task (no task force), so the figure is the cost of the neighbour sets, the
swarming update, contact and the per-iteration graph metrics (NCC, SCC, I) together.

Both tables end with a projection of the full 115,200-trial paper campaign on this machine's
cores: :func:`run_bench` from the per-model rates (every trial's N x steps agent-steps at the
rate measured for its model at the nearest swarm size), :func:`campaign_throughput` from real
trials of a stratified random sample of the paper's cells (the better estimate).

Each ends with issue 23's targets beside the measured figures (:func:`rate_targets`,
:func:`campaign_targets`): the ratio measured / target and whether it is met. At N = 200 on
one core: metric >= 1 M, topological >= 3 M, visual (exact occlusion) >= 0.5 M agent-steps/s
(:data:`TARGETS`); visual >= 60 k at N = 5000 (:data:`LARGE_TARGETS`); metric and topological
within log N of their N = 200 rate as N grows to 5000 at constant density
(:data:`LOG_N_MODELS`: the rate at N at least the N = 200 rate x log 200 / log N); the full
paper campaign in at most 1 h on 2 cores (:data:`CAMPAIGN_HOURS`) in under 2 GB
(:data:`CAMPAIGN_BYTES`: the peak resident set sizes of the workers and the driver, added).
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from swarmcomm.bounds import MAX_INT
from swarmcomm.configure import make_config
from swarmcomm.errors import ConfigError
from swarmcomm.simulate import simulate_batch
from swarmcomm.stepper import check_batch_memory

__all__ = ["measure", "run_bench", "campaign_throughput", "sample_cells", "project_from_rates",
           "check_bench", "check_throughput", "rate_targets", "campaign_targets",
           "format_targets", "peak_memory", "Target", "TARGETS", "LARGE_TARGETS", "LOG_N_MODELS",
           "LOG_N_UP_TO", "CAMPAIGN_HOURS", "CAMPAIGN_CORES", "CAMPAIGN_BYTES"]

#: The project's speed targets at N = 200, agent-steps per second on one core (issue 23).
TARGETS = {"metric": 1e6, "topological": 3e6, "visual": 0.5e6}
#: Targets at other swarm sizes: (model, N) -> agent-steps per second on one core.
LARGE_TARGETS = {("visual", 5000): 60e3}
#: Models whose cost per agent-step may grow no faster than log N from N = 200 ...
LOG_N_MODELS = ("metric", "topological")
#: ... up to this swarm size (constant density).
LOG_N_UP_TO = 5000
#: The full paper campaign: at most this many hours on ``CAMPAIGN_CORES`` cores ...
CAMPAIGN_HOURS = 1.0
CAMPAIGN_CORES = 2
#: ... in less than this much memory, bytes (2 GB).
CAMPAIGN_BYTES = 2e9


@dataclass(frozen=True)
class Target:
    """One target beside its measured figure.

    Attributes
    ----------
    name : str
        What is measured (``"metric @ N=200"``).
    measured : float or None
        The measured figure, in ``unit``; None when not measured (a size or model left out).
    target : float
        The target, in ``unit``.
    unit : str
        ``"agent-steps/s"``, ``"h"`` or ``"bytes"``.
    at_least : bool
        True for a floor (a rate), False for a ceiling (a time, a memory size).
    """

    name: str
    measured: float | None
    target: float
    unit: str
    at_least: bool = True

    @property
    def ratio(self) -> float | None:
        """measured / target (above 1 is better for a floor, worse for a ceiling)."""
        return None if self.measured is None else self.measured / self.target

    @property
    def met(self) -> bool | None:
        """Whether the target is met; None when not measured."""
        if self.measured is None:
            return None
        return self.measured >= self.target if self.at_least else self.measured <= self.target


def rate_targets(rates: dict[tuple[str, int], float]) -> list[Target]:
    """Issue 23's per-model targets beside the rates measured by :func:`run_bench`.

    Parameters
    ----------
    rates : dict of (str, int) to float
        Agent-steps per second per (model, N).

    Returns
    -------
    list of Target
        For every model of :data:`TARGETS` measured at any size: its N = 200 target; every
        target of :data:`LARGE_TARGETS` of a measured model; and for the models of
        :data:`LOG_N_MODELS` the log N bound at every measured N in (200, LOG_N_UP_TO]
        (the N = 200 rate x log 200 / log N; not measured without the N = 200 rate), at
        least the one at LOG_N_UP_TO.
    """
    models = list(dict.fromkeys(m for m, _ in rates))
    out: list[Target] = []
    for model in models:
        if model in TARGETS:
            out.append(Target(f"{model} @ N=200", rates.get((model, 200)), TARGETS[model],
                              "agent-steps/s"))
        for (m, n), target in LARGE_TARGETS.items():
            if m == model:
                out.append(Target(f"{model} @ N={n}", rates.get((model, n)), target,
                                  "agent-steps/s"))
        if model in LOG_N_MODELS:
            base = rates.get((model, 200))
            sizes = sorted({n for m, n in rates if m == model and 200 < n <= LOG_N_UP_TO}
                           | {LOG_N_UP_TO})
            for n in sizes:
                bound = base * math.log(200) / math.log(n) if base else math.nan
                measured = rates.get((model, n)) if base else None
                out.append(Target(f"{model} @ N={n}, within log N of N=200", measured,
                                  bound, "agent-steps/s"))
    return out


def campaign_targets(hours: float | None, peak_bytes: float | None) -> list[Target]:
    """The campaign's targets: ``hours`` of the full paper campaign on
    :data:`CAMPAIGN_CORES` cores against :data:`CAMPAIGN_HOURS`, and the peak memory (bytes;
    None: not measured) against :data:`CAMPAIGN_BYTES`."""
    return [Target(f"full paper campaign on {CAMPAIGN_CORES} cores", hours, CAMPAIGN_HOURS,
                   "h", at_least=False),
            Target("peak memory of the campaign's processes", peak_bytes, CAMPAIGN_BYTES,
                   "bytes", at_least=False)]


def _figure(x: float | None, unit: str) -> str:
    if x is None or not math.isfinite(x):
        return "-"
    if unit == "agent-steps/s":
        return f"{x / 1e6:.3g} M/s" if x >= 1e6 else f"{x / 1e3:.3g} k/s"
    if unit == "bytes":
        return f"{x / 1e9:.3g} GB" if x >= 1e9 else f"{x / 1e6:.3g} MB"
    return f"{x:.3g} {unit}"


def format_targets(targets: Sequence[Target]) -> list[str]:
    """Lines of a table: each target, its measured figure, the ratio measured / target and
    ``met``, ``missed`` or ``not measured``."""
    width = max([len(t.name) for t in targets] + [6])
    lines = [f"  {'target':<{width}} {'measured':>11} {'target':>13} {'ratio':>7}"]
    for t in targets:
        bound = (">= " if t.at_least else "<= ") + _figure(t.target, t.unit)
        ratio = "-" if t.ratio is None or not math.isfinite(t.ratio) else f"{t.ratio:.2f}"
        verdict = ("not measured" if t.met is None or not math.isfinite(t.target) else
                   "met" if t.met else "missed")
        lines.append(f"  {t.name:<{width}} {_figure(t.measured, t.unit):>11} {bound:>13} "
                     f"{ratio:>7}  {verdict}")
    return lines


def _config(model: str, n: int, steps: int):
    side = 1000.0 * math.sqrt(n / 200.0)
    return make_config("flock", model=model, N=n, steps=steps, width=side, height=side)


def measure(model: str, n: int, seconds: float = 1.0, seed: int = 1) -> float:
    """Agent-steps per second of a ``model`` trial with ``n`` agents (after compilation)."""
    simulate_batch(_config(model, n, 5), [seed])  # compile / load kernels
    steps = 20
    while True:
        t0 = time.perf_counter()
        simulate_batch(_config(model, n, steps), [seed])
        dt = time.perf_counter() - t0
        if dt >= seconds or steps >= 100_000:
            return n * steps / dt
        steps = int(steps * max(2.0, 1.2 * seconds / max(dt, 1e-3)))


#: Most seconds one measurement may take (``--seconds``).
MAX_SECONDS = 3600.0


def check_bench(models: Sequence[str], sizes: Sequence[int], seconds: float) -> None:
    """:class:`ConfigError` for a bad ``--models``, ``--sizes`` or ``--seconds``, before any
    output: every (model, size) must make a configuration (N within its field's bounds, the
    arena side within width's) and the time budget must be finite and in (0, 3600] s."""
    from swarmcomm.bounds import check_count, check_real, field_limits
    from swarmcomm.config import SwarmConfig

    check_real(seconds, "--seconds", 0.0, MAX_SECONDS, lo_open=True)
    if not models or not sizes:
        raise ConfigError("bench needs at least one model and one size",
                          field="models" if not models else "sizes")
    lo, hi, _ = field_limits(SwarmConfig, "N")
    for n in sizes:
        check_count(n, "--sizes", int(lo), int(hi))
    for model in models:
        for n in sizes:
            try:
                check_batch_memory(_config(model, n, 5), 1)
            except ConfigError as err:
                raise ConfigError(f"--models {model} --sizes {n}: {err}", field=err.field) \
                    from None


def run_bench(models: Sequence[str], sizes: Sequence[int], seconds: float = 1.0,
              out: Callable[[str], None] = print) -> dict[tuple[str, int], float]:
    """Print and return agent-steps/s per (model, N), then issue 23's targets beside them
    (:func:`rate_targets`, and the campaign's time projected from the rates on
    :data:`CAMPAIGN_CORES` cores).

    Raises
    ------
    ConfigError
        A bad model, size or time budget (:func:`check_bench`), before anything is printed.
    """
    check_bench(models, sizes, seconds)
    out(f"swarmcomm bench: {os.cpu_count()} cores on this machine; one core used; "
        f"flock task, constant density (side = 1000 px * sqrt(N / 200))")
    out("agent-steps per second (M = 10^6), graph metrics included")
    out(f"{'model':>12} " + " ".join(f"{'N=' + str(n):>10}" for n in sizes))
    results: dict[tuple[str, int], float] = {}
    for model in models:
        row = []
        for n in sizes:
            rate = measure(model, n, seconds)
            results[(model, n)] = rate
            row.append(f"{rate / 1e6:>9.3g}M")
        out(f"{model:>12} " + " ".join(row))
    hours = project_from_rates(results)
    if hours is not None:
        cores = os.cpu_count() or 1
        out(f"projected full paper campaign (115,200 trials) from these rates: "
            f"{hours * 3600 / cores / 3600:.2f} h on this machine's {cores} cores "
            f"({hours:.2f} core-hours; `bench --campaign` measures real trials)")
    targets = rate_targets(results)
    if hours is not None:
        targets.append(Target(f"full paper campaign on {CAMPAIGN_CORES} cores (from the rates)",
                              hours / CAMPAIGN_CORES, CAMPAIGN_HOURS, "h", at_least=False))
    if targets:
        out("targets (issue 23), one core; ratio = measured / target:")
        for line in format_targets(targets):
            out(line)
    return results


def project_from_rates(rates: dict[tuple[str, int], float]) -> float | None:
    """Core-hours of the paper campaign from agent-steps/s per (model, N).

    Each cell's trials cost N x steps agent-steps at the rate of its model at the measured size
    nearest to its N (on a log scale); None unless metric, topological and visual were all
    measured.
    """
    from swarmcomm.campaign.design import load_campaign

    models = {m for m, _ in rates}
    if not {"metric", "topological", "visual"} <= models:
        return None
    campaign = load_campaign("paper")
    seconds = 0.0
    for cell in campaign.cells:
        cfg = cell.config
        n = cfg.swarm.N
        model = cfg.comm.model
        sizes = [size for m, size in rates if m == model]
        size = min(sizes, key=lambda x: abs(math.log(x / n)))
        seconds += campaign.trials * n * cfg.steps / rates[(model, size)]
    return seconds / 3600


def sample_cells(cells: Sequence, every: int, seed: int = 0) -> list:
    """A stratified random sample: about one cell in ``every`` of each (task, model level).

    A plain stride would be biased: the model is the fastest-varying factor of the paper's
    cells, so every 6th (or 24th) cell is the same model.
    """
    groups: dict[tuple[str, str], list] = {}
    for cell in cells:
        groups.setdefault((cell.task, cell.key.split("/")[1]), []).append(cell)
    rng = np.random.default_rng(seed)
    picked = []
    for key in sorted(groups):
        group = groups[key]
        k = max(1, math.ceil(len(group) / every))
        picked += [group[i] for i in sorted(rng.choice(len(group), k, replace=False))]
    return picked


def _peak_rss() -> int:
    """This process's peak resident set size so far, bytes (``getrusage``; 0 where there is
    none)."""
    try:
        import resource
    except ImportError:  # pragma: no cover - not POSIX
        return 0
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return int(peak) * (1 if os.uname().sysname == "Darwin" else 1024)  # Linux: KiB


def _run_cell(args: tuple) -> tuple[tuple[str, str], float, int, int, int]:
    """One batch in a worker: (task, model), seconds, trials, the worker's pid and its peak
    resident set size so far (bytes)."""
    cfg, seeds = args
    t0 = time.perf_counter()
    simulate_batch(cfg, seeds)
    return ((cfg.task, cfg.comm.model), time.perf_counter() - t0, len(seeds), os.getpid(),
            _peak_rss())


def peak_memory(reports: Sequence[tuple[int, int]], driver: int = 0) -> int:
    """The peak memory of a pool: the largest peak resident set size each worker reported
    (``(pid, bytes)`` pairs), added over the workers, plus the driver's ``driver`` bytes (an
    upper bound: the peaks need not coincide)."""
    peaks: dict[int, int] = {}
    for pid, rss in reports:
        peaks[pid] = max(peaks.get(pid, 0), rss)
    return sum(peaks.values()) + driver


def check_throughput(every: int, workers: int, trials: int) -> Any:
    """The sampled campaign of :func:`campaign_throughput` (``paper`` with ``trials``
    replicates), after checking its arguments: :class:`ConfigError` for ``every`` below 1,
    ``workers`` outside [1, :func:`swarmcomm.bounds.max_workers`] or ``trials`` the design
    refuses, before any pool starts."""
    from swarmcomm.bounds import check_count, max_workers
    from swarmcomm.campaign.design import load_campaign

    check_count(every, "--every", 1, MAX_INT)
    check_count(workers, "--workers", 1, max_workers())
    return load_campaign("paper", trials=trials)


def campaign_throughput(every: int = 48, workers: int = 2, trials: int = 25,
                        out: Callable[[str], None] = print) -> dict[str, float]:
    """Trials per second on a stratified sample of the paper preset's cells.

    About one cell in ``every`` of each (task, model level) of ``paper`` (:func:`sample_cells`),
    ``trials`` replicates each in one batch as a campaign runs them, on ``workers`` processes;
    the full 115,200-trial campaign is projected from the sampled mean trial cost per (task,
    model level), weighted by its share of the campaign, and printed beside the campaign's
    targets (:func:`campaign_targets`: the time on :data:`CAMPAIGN_CORES` cores, the peak
    memory of the workers and the driver, :func:`peak_memory`). A real campaign runs a cell's
    replicates in batches of up to its ``batch_size`` (25 for the paper's): ``trials`` below
    that measures smaller batches, and less memory, than it uses.

    Returns
    -------
    dict of str to float
        ``rate`` (trials/s), ``projected_hours`` (on ``workers`` cores),
        ``hours_on_target_cores`` (on :data:`CAMPAIGN_CORES`) and ``peak_bytes``.

    Raises
    ------
    ConfigError
        A bad ``every``, ``workers`` or ``trials`` (:func:`check_throughput`), before any
        process starts.
    """
    from concurrent.futures import ProcessPoolExecutor

    from swarmcomm.campaign.design import load_campaign

    campaign = check_throughput(every, workers, trials)
    cells = sample_cells(campaign.cells, every)
    jobs = [(c.config, list(range(trials))) for c in cells]
    # Warm every worker's kernels (numba's on-disk cache) before the clock starts.
    warm = [(make_config(t, model=m, N=10, steps=2), [0])
            for t in {c.task for c in cells} for m in ("metric", "topological", "visual")]
    with ProcessPoolExecutor(workers) as pool:
        warmed = list(pool.map(_run_cell, warm * workers))
        t0 = time.perf_counter()
        results = list(pool.map(_run_cell, jobs))
        wall = time.perf_counter() - t0
    peak = peak_memory([(r[3], r[4]) for r in warmed + results], _peak_rss())
    n_trials = sum(r[2] for r in results)
    cost: dict[tuple[str, str], list[float]] = {}
    for group, dt, k, _, _ in results:
        cost.setdefault(group, []).append(dt / k)
    mean = {g: sum(v) / len(v) for g, v in cost.items()}
    full = load_campaign("paper")
    counts: dict[tuple[str, str], int] = {}
    for cell in full.cells:
        g = (cell.task, cell.config.comm.model)
        counts[g] = counts.get(g, 0) + full.trials
    cpu = sum(counts[g] * mean[g] for g in counts)
    rate = n_trials / wall
    out(f"campaign throughput: {n_trials} trials (a stratified sample of {len(cells)} of the "
        f"paper's {len(full.cells):,} cells, {trials} trial(s) each) in {wall:.1f} s on "
        f"{workers} workers = {rate:.2f} trials/s")
    for task in dict.fromkeys(t for t, _ in counts):
        n_task = sum(c for (t, _), c in counts.items() if t == task)
        per = sum(counts[g] * mean[g] for g in counts if g[0] == task) / n_task
        out(f"  {task:>9}: {1e3 * per:8.1f} ms per trial (one core), "
            f"{n_task:,} trials in the full campaign")
    for model in dict.fromkeys(m for _, m in counts):
        share = sum(counts[g] * mean[g] for g in counts if g[1] == model) / cpu
        out(f"  {model:>11}: {100 * share:5.1f} % of the campaign's time")
    cores = os.cpu_count() or 1
    out(f"projected full paper campaign (115,200 trials): {cpu / 3600:.2f} core-hours = "
        f"{cpu / workers / 3600:.2f} h on {workers} cores, {cpu / cores / 3600:.2f} h on this "
        f"machine's {cores}")
    real = min(full.trials, full.batch_size)
    out(f"peak memory: {_figure(peak, 'bytes')} (the peak resident set sizes of the "
        f"{workers} workers and the driver, added); batches of {trials} trial(s)"
        + (f", a real campaign's hold {real} (--trials {real} measures those)"
           if trials != real else ", as a real campaign's"))
    out("targets (issue 23); ratio = measured / target:")
    for line in format_targets(campaign_targets(cpu / CAMPAIGN_CORES / 3600, peak)):
        out(line)
    return {"rate": rate, "projected_hours": cpu / workers / 3600,
            "hours_on_target_cores": cpu / CAMPAIGN_CORES / 3600, "peak_bytes": float(peak)}
