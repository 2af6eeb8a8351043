"""Environment steps per second: swarmcomm's vector environment against VMAS, in one run.

Both sides step B sub-environments of N agents on the CPU, in this one process, with the
same N and B, after a warm-up (numba kernels compiled, torch initialised) that no clock
counts:

- swarmcomm: :class:`swarmcomm.env.SwarmVectorEnv` on ``flock`` under the metric model and
  on ``goal`` under the visual model (exact occlusion), every agent acting (weight action);
- VMAS (Bettini et al. 2022, https://github.com/proroklab/VectorizedMultiAgentSimulator):
  its ``flocking`` (with its 5 obstacles, lidar and target) and ``navigation`` (spawn square
  grown with sqrt(N / 4) so that N agents and goals fit at the default's density) scenarios,
  ``device="cpu"``, continuous actions, zero actions, torch limited to ``--torch-threads``
  threads (default 1: our kernels use one core).

An env-step is one step of one sub-environment (all N agents); agent-steps are env-steps x N.
VMAS and torch are not swarmcomm dependencies: install them in a separate virtual environment
with swarmcomm itself, e.g.::

    python3 -m venv /tmp/vmas-venv
    /tmp/vmas-venv/bin/pip install torch==2.13.0 vmas      # a CPU build of torch
    /tmp/vmas-venv/bin/pip install -e ".[rl]"
    /tmp/vmas-venv/bin/python benchmarks/env_vmas.py --agents 20,50 --batch 32

Without VMAS the script measures swarmcomm alone and says why VMAS was skipped.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np


def _rate(step, seconds: float, max_steps: int) -> tuple[float, int]:
    """Calls of ``step`` per second over about ``seconds`` (at most ``max_steps`` calls)."""
    done, start = 0, time.perf_counter()
    while done < max_steps:
        step()
        done += 1
        if time.perf_counter() - start >= seconds:
            break
    return done / (time.perf_counter() - start), done


def ours(task: str, model: str, n: int, batch: int, seconds: float) -> tuple[float, int]:
    from swarmcomm.env import SwarmVectorEnv

    env = SwarmVectorEnv(task, num_envs=batch, model=model,
                         config={"N": n, "steps": 1_000_000})
    env.reset(seed=0)
    act = np.random.default_rng(0).uniform(0, 1, env.action_space.shape).astype(np.float32)
    for _ in range(5):
        env.step(act)
    rate, done = _rate(lambda: env.step(act), seconds, 100_000)
    return rate * batch, done


def vmas_rate(scenario: str, n: int, batch: int, seconds: float,
              threads: int) -> tuple[float, int]:
    import torch
    import vmas

    torch.set_num_threads(threads)
    extra = {}
    if scenario == "navigation":  # its default spawn square fits 4 agents: keep that density
        side = max(1.0, math.sqrt(n / 4))
        extra = {"world_spawning_x": side, "world_spawning_y": side}
    env = vmas.make_env(scenario=scenario, num_envs=batch, device="cpu",
                        continuous_actions=True, seed=0, n_agents=n, **extra)
    env.reset()
    act = [torch.zeros(batch, 2) for _ in range(n)]
    for _ in range(5):
        env.step(act)
    rate, done = _rate(lambda: env.step(act), seconds, 100_000)
    return rate * batch, done


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--agents", default="20,50", help="agent counts N, comma-separated")
    ap.add_argument("--batch", default="32", help="sub-environments B, comma-separated")
    ap.add_argument("--seconds", type=float, default=3.0, help="timing per measurement")
    ap.add_argument("--torch-threads", type=int, default=1)
    args = ap.parse_args()
    try:
        import torch
        import vmas

        why = None
        versions = f"vmas {vmas.__version__}, torch {torch.__version__}"
    except ImportError as err:
        why = f"VMAS skipped: {err}"
        versions = ""
    import swarmcomm

    print(f"swarmcomm {swarmcomm.__version__}; {versions or why}; CPU")
    print(f"{'side':<36} {'N':>4} {'B':>5} {'env-steps/s':>12} {'agent-steps/s':>14} "
          f"{'steps':>6}")
    for b in (int(x) for x in args.batch.split(",")):
        for n in (int(x) for x in args.agents.split(",")):
            rows = [("swarmcomm flock / metric", ours, ("flock", "metric", n, b, args.seconds)),
                    ("swarmcomm goal / visual", ours, ("goal", "visual", n, b, args.seconds))]
            if why is None:
                rows += [(f"VMAS {s} (torch {args.torch_threads} thr.)", vmas_rate,
                          (s, n, b, args.seconds, args.torch_threads))
                         for s in ("flocking", "navigation")]
            for label, fn, fn_args in rows:
                rate, done = fn(*fn_args)
                print(f"{label:<36} {n:>4} {b:>5} {rate:>12.0f} {rate * n:>14.0f} {done:>6}",
                      flush=True)


if __name__ == "__main__":
    main()
