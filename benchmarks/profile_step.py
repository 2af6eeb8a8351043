"""Where a trial's time goes, per part of the step, and the floor the motion update sets.

For each (task, model) it runs one trial through :class:`swarmcomm.stepper.Stepper`, after the
kernels are compiled, and times every part of every iteration on one core:

- ``comm``: the neighbour sets N_i (the model's kernel, link faults);
- ``series``: the per-iteration series: graph metrics (NCC, SCC, I, DEG), polarisation and
  milling (POL, MIL), one compiled call (:func:`swarmcomm.metrics.series.record_series`);
- ``advance``: the motion kernel (swarming, task force, environment, noise, turn limit, walls);
- ``contact``: the rigid-body contact resolution;
- ``other``: the rest (task events and force, metric plugins, the loop in Python).

It prints microseconds per iteration and nanoseconds per agent-step for each part, and the
rate of the whole step in agent-steps per second.

It then measures the *floor* of the motion update: a compiled loop that does, per agent, only
the elementary functions the model's arithmetic needs for results that are equal bit for bit
(docs/model.md section 4): cosine and sine of the heading, the arc tangent of the desired
direction, the heading noise (two counter-based uniforms, SplitMix64, and Box-Muller: a
logarithm, a square root and a cosine), cosine and sine of the new heading and the angle
wraps. No faster update gives the same numbers with the same libm; the rate it allows, with
every other part of the step free, is printed beside the targets::

    python benchmarks/profile_step.py [--N 200] [--steps 400] [--cases flock:metric ...]
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
from numba import njit

import swarmcomm.stepper as stepper_module
from swarmcomm.bench import TARGETS
from swarmcomm.configure import make_config
from swarmcomm.kernels.dynamics import wrap_angle
from swarmcomm.kernels.rng import NOISE, normal
from swarmcomm.stepper import Stepper

CASES = ["flock:metric", "flock:topological", "flock:visual", "targets:metric",
         "targets:topological", "targets:visual", "rally:visual"]
PARTS = ("comm", "series", "advance", "contact", "other")


def _config(task: str, model: str, n: int, steps: int):
    if task == "flock":  # the bench's constant density
        side = 1000.0 * math.sqrt(n / 200.0)
        return make_config(task, model=model, N=n, steps=steps, width=side, height=side)
    return make_config(task, model=model, N=n, steps=steps)


def profile(task: str, model: str, n: int, steps: int) -> dict[str, float]:
    """Seconds per part over one trial of ``steps`` iterations (kernels compiled first)."""
    spent = dict.fromkeys(PARTS, 0.0)
    names = {"advance_batch": "advance", "resolve_batch": "contact", "record_series": "series"}
    saved = {name: getattr(stepper_module, name) for name in names}

    def timed(part, fn):
        def call(*args, **kwargs):
            t0 = time.perf_counter()
            out = fn(*args, **kwargs)
            spent[part] += time.perf_counter() - t0
            return out
        return call

    Stepper(_config(task, model, n, 5), [0]).run()
    for name, part in names.items():
        setattr(stepper_module, name, timed(part, saved[name]))
    try:
        st = Stepper(_config(task, model, n, steps), [1])
        st.model.compute = timed("comm", st.model.compute)
        for part in spent:
            spent[part] = 0.0
        t0 = time.perf_counter()
        st.run(final_graph=False)
        total = time.perf_counter() - t0
    finally:
        for name, fn in saved.items():
            setattr(stepper_module, name, fn)
    spent["other"] = total - sum(v for k, v in spent.items() if k != "other")
    return spent


@njit(cache=True)
def _motion_floor(head, key, t, out):
    """The elementary functions of one motion update per agent (see the module docstring)."""
    for i in range(head.shape[0]):
        h = head[i]
        c = math.cos(h)
        s = math.sin(h)
        target = math.atan2(s + 0.25, c + 0.5)
        target += 0.1 * normal(key, NOISE, t, i)
        theta = h + min(max(wrap_angle(target - h), -0.5), 0.5)
        out[i] = wrap_angle(theta) + math.cos(theta) * math.sin(theta)


def motion_floor(n: int = 20_000, repeats: int = 200) -> float:
    """Nanoseconds per agent of :func:`_motion_floor` (one core)."""
    head = np.random.default_rng(0).uniform(-math.pi, math.pi, n)
    out = np.empty(n)
    key = np.uint64(0x1234ABCD)
    _motion_floor(head, key, 0, out)
    t0 = time.perf_counter()
    for t in range(repeats):
        _motion_floor(head, key, t, out)
    return 1e9 * (time.perf_counter() - t0) / (repeats * n)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--N", type=int, default=200)
    ap.add_argument("--steps", type=int, default=400)
    ap.add_argument("--cases", nargs="+", default=CASES, help="task:model pairs")
    args = ap.parse_args()
    n, steps = args.N, args.steps
    print(f"one trial of {steps} iterations at N = {n}, one core; ns per agent-step by part")
    print(f"{'case':>22} " + " ".join(f"{p:>8}" for p in PARTS) + f" {'total':>8} {'M/s':>7}")
    for case in args.cases:
        task, model = case.split(":")
        spent = profile(task, model, n, steps)
        per = {k: 1e9 * v / (n * steps) for k, v in spent.items()}
        total = sum(per.values())
        print(f"{case:>22} " + " ".join(f"{per[p]:8.0f}" for p in PARTS)
              + f" {total:8.0f} {1e3 / total:7.3f}")
    floor = motion_floor()
    print(f"\nmotion-update floor (elementary functions only): {floor:.0f} ns per agent-step, "
          f"at most {1e3 / floor:.2f} M agent-steps/s with every other part free")
    for model, target in TARGETS.items():
        budget = 1e9 / target
        print(f"  {model:>12}: target {target / 1e6:.1f} M/s = {budget:.0f} ns per agent-step; "
              f"the floor takes {100 * floor / budget:.0f} % of it")


if __name__ == "__main__":
    main()
