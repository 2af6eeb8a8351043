"""Micro-benchmark of the contact resolution (rigid bodies) on states from real trials.

For each (task, model) it runs one trial at N agents, keeps the agents' positions just before
each contact step (after the synchronous move) and then times :func:`resolve_batch` alone on
copies of those states, in trial order and with one :class:`ContactCache` kept from state to
state as a trial keeps it: microseconds per call (one trial, B = 1) and nanoseconds per agent,
on one core. Each state is timed in every one of ``--passes`` passes and its fastest time is
kept, so that a loaded machine (the figures vary by 2x during a day) disturbs the figure less;
``fresh`` is the same with a new cache at every call (the superset rebuilt each time). A dense
metric cluster (additive swarming packs it at contact) is the hard case; a spread-out
topological or visual swarm shows the cost when little touches::

    python benchmarks/contact.py [--N 200] [--steps 400] [--passes 5]
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

import swarmcomm  # noqa: F401  (loads the package, so that the module below is the real one)
from swarmcomm.configure import make_config
from swarmcomm.kernels.contact import ContactCache, resolve_batch
from swarmcomm.simulate import simulate_batch

CASES = [("flock", "metric"), ("avoid", "metric"), ("flock", "topological"),
         ("flock", "visual"), ("targets", "visual")]


def capture(task: str, model: str, n: int, steps: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """(pos [1, N, 2], solids [1, K, 3]) before every contact step of one trial."""
    sim = sys.modules["swarmcomm.stepper"]  # the module whose step calls the kernel
    states: list[tuple[np.ndarray, np.ndarray]] = []

    def spy(pos, solids, *args, **kept):
        states.append((pos.copy(), solids.copy()))
        resolve_batch(pos, solids, *args, **kept)

    sim.resolve_batch = spy
    try:
        simulate_batch(make_config(task, model=model, N=n, steps=steps), [3])
    finally:
        sim.resolve_batch = resolve_batch
    return states[steps // 4:]  # past the start-up transient


def time_states(states, cfg, passes: int = 5, kept: bool = True) -> float:
    """Mean over the states of each state's fastest resolve_batch call, microseconds."""
    a, s = cfg.arena, cfg.swarm
    best = np.full(len(states), np.inf)
    for _ in range(passes):
        cache = ContactCache(1, cfg.swarm.N) if kept else None
        for k, (pos, solids) in enumerate(states):
            p = pos.copy()
            start = time.perf_counter()
            resolve_batch(p, solids, a.width, a.height, s.body_radius, s.contact_sweeps, 1e-6,
                          np.zeros(1), cache)
            best[k] = min(best[k], time.perf_counter() - start)
    return 1e6 * float(best.mean())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--N", type=int, default=200)
    ap.add_argument("--steps", type=int, default=400)
    ap.add_argument("--passes", type=int, default=5)
    args = ap.parse_args()
    print(f"{'case':>20} {'us / call':>10} {'ns / agent':>11} {'fresh ns / agent':>17}")
    for task, model in CASES:
        cfg = make_config(task, model=model, N=args.N, steps=args.steps)
        states = capture(task, model, args.N, args.steps)
        us = time_states(states, cfg, args.passes)
        fresh = time_states(states, cfg, args.passes, kept=False)
        print(f"{task + '-' + model:>20} {us:10.1f} {1e3 * us / args.N:11.1f} "
              f"{1e3 * fresh / args.N:17.1f}")


if __name__ == "__main__":
    main()
