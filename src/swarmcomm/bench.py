"""Speed measurement: agent-steps per second of whole trials, per model and swarm size.

Measured on one core (numba kernels are single-threaded), kernels compiled before timing, at
constant density: the arena side grows with sqrt(N) from 1000 px at N = 200. A trial here is
the ``flock`` task (no task force), so the figure is the cost of the neighbour sets, the
swarming update, contact and the per-iteration graph metrics (NCC, SCC, I) together.

Both tables end with a projection of the full 115,200-trial paper campaign on this machine's
cores: :func:`run_bench` from the per-model rates (every trial's N x steps agent-steps at the
rate measured for its model at the nearest swarm size), :func:`campaign_throughput` from real
trials of a stratified random sample of the paper's cells (the better estimate).
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from swarmcomm.bounds import MAX_INT
from swarmcomm.configure import make_config
from swarmcomm.errors import ConfigError
from swarmcomm.simulate import simulate_batch
from swarmcomm.stepper import check_batch_memory

__all__ = ["measure", "run_bench", "campaign_throughput", "sample_cells", "project_from_rates",
           "check_bench", "check_throughput", "TARGETS"]

#: The project's speed targets at N = 200, agent-steps per second on one core.
TARGETS = {"metric": 5e6, "topological": 2e6, "visual": 0.5e6}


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
    """Print and return agent-steps/s per (model, N).

    Raises
    ------
    ConfigError
        A bad model, size or time budget (:func:`check_bench`), before anything is printed.
    """
    check_bench(models, sizes, seconds)
    out(f"swarmcomm bench: {os.cpu_count()} cores on this machine; one core used; "
        f"flock task, constant density (side = 1000 px * sqrt(N / 200))")
    out("agent-steps per second (M = 10^6), graph metrics included")
    out(f"{'model':>12} " + " ".join(f"{'N=' + str(n):>10}" for n in sizes) + "  target @200")
    results: dict[tuple[str, int], float] = {}
    for model in models:
        row = []
        for n in sizes:
            rate = measure(model, n, seconds)
            results[(model, n)] = rate
            row.append(f"{rate / 1e6:>9.3g}M")
        target = TARGETS.get(model)
        note = f"   >= {target / 1e6:.1f}M" if target else ""
        out(f"{model:>12} " + " ".join(row) + note)
    hours = project_from_rates(results)
    if hours is not None:
        cores = os.cpu_count() or 1
        out(f"projected full paper campaign (115,200 trials) from these rates: "
            f"{hours * 3600 / cores / 3600:.2f} h on this machine's {cores} cores "
            f"({hours:.2f} core-hours; target: 1 h on 2 cores; `bench --campaign` measures "
            f"real trials)")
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


def _run_cell(args: tuple) -> tuple[tuple[str, str], float, int]:
    cfg, seeds = args
    t0 = time.perf_counter()
    simulate_batch(cfg, seeds)
    return (cfg.task, cfg.comm.model), time.perf_counter() - t0, len(seeds)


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


def campaign_throughput(every: int = 24, workers: int = 2, trials: int = 1,
                        out: Callable[[str], None] = print) -> dict[str, float]:
    """Trials per second on a stratified sample of the paper preset's cells.

    About one cell in ``every`` of each (task, model level) of ``paper`` (:func:`sample_cells`),
    ``trials`` replicates each in one batch as a campaign runs them, on ``workers`` processes;
    the full 115,200-trial campaign is projected from the sampled mean trial cost per (task,
    model level), weighted by its share of the campaign.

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
        list(pool.map(_run_cell, warm * workers))
        t0 = time.perf_counter()
        results = list(pool.map(_run_cell, jobs))
        wall = time.perf_counter() - t0
    n_trials = sum(r[2] for r in results)
    cost: dict[tuple[str, str], list[float]] = {}
    for group, dt, k in results:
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
        f"machine's {cores} (target: 1 h on 2 cores)")
    return {"rate": rate, "projected_hours": cpu / workers / 3600}
