"""Before and after, on the same machine in one run: the code of a git revision against this one.

For each side, in its own process (kernels compiled and warmed before any clock starts):

- agent-steps per second per model at N = 200 (``swarmcomm.bench.measure``, flock task, one
  core);
- the time of one fixed, stratified sample of the paper campaign's cells (the same cells on
  both sides, ``--trials`` replicates each in one batch, as a campaign runs them), on one core,
  projected to the full 115,200-trial campaign on 2 cores.

The revision defaults to 52390b6, the last commit before the speed work. Its tree is exported
with ``git archive`` to a temporary folder and imported from there::

    python benchmarks/compare.py [--rev 52390b6] [--every 48] [--trials 4] [--seconds 1]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

# Runs inside each side's process: only APIs that both sides have.
PROBE = r"""
import json, sys, time
from swarmcomm.bench import measure
from swarmcomm.campaign.design import load_campaign
from swarmcomm.configure import make_config
from swarmcomm.simulate import simulate_batch

indices, trials, seconds = json.loads(sys.argv[1]), int(sys.argv[2]), float(sys.argv[3])
rates = {m: measure(m, 200, seconds) for m in ("metric", "topological", "visual")}
full = load_campaign("paper")
cells = [full.cells[i] for i in indices]
for task in {c.task for c in cells}:
    for model in ("metric", "topological", "visual"):
        simulate_batch(make_config(task, model=model, N=10, steps=2), [0])
cost = {}
for cell in cells:
    t0 = time.perf_counter()
    simulate_batch(cell.config, list(range(trials)))
    key = (cell.task, cell.key.split("/")[1])
    cost.setdefault(key, []).append((time.perf_counter() - t0) / trials)
counts = {}
for cell in full.cells:
    key = (cell.task, cell.key.split("/")[1])
    counts[key] = counts.get(key, 0) + full.trials
core_s = sum(n * sum(cost[k]) / len(cost[k]) for k, n in counts.items())
print(json.dumps({"rates": rates, "sample_s": sum(sum(v) for v in cost.values()) * trials,
                  "hours_2_cores": core_s / 2 / 3600}))
"""


def _side(src: Path, indices: list[int], trials: int, seconds: float) -> dict:
    env = {"PYTHONPATH": str(src), "PATH": "/usr/bin:/bin"}
    out = subprocess.run([sys.executable, "-c", PROBE, json.dumps(indices), str(trials),
                          str(seconds)], env=env, capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rev", default="52390b6", help="the 'before' git revision [52390b6]")
    ap.add_argument("--every", type=int, default=48, help="sample one cell in k of each task "
                    "and model level [48]")
    ap.add_argument("--trials", type=int, default=4, help="replicates per sampled cell [4]")
    ap.add_argument("--seconds", type=float, default=1.0, help="per model-rate measurement")
    args = ap.parse_args()

    sys.path.insert(0, str(ROOT / "src"))
    from swarmcomm.bench import sample_cells
    from swarmcomm.campaign.design import load_campaign

    cells = load_campaign("paper").cells
    indices = [c.index for c in sample_cells(cells, args.every)]
    with tempfile.TemporaryDirectory() as tmp:
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", args.rev, "src"],
                                 capture_output=True, check=True).stdout
        subprocess.run(["tar", "-x", "-C", tmp], input=archive, check=True)
        print(f"before: {args.rev} (compiling its kernels first, about a minute) ...",
              flush=True)
        before = _side(Path(tmp) / "src", indices, args.trials, args.seconds)
    after = _side(ROOT / "src", indices, args.trials, args.seconds)
    print(f"{len(indices)} sampled cells x {args.trials} trials; one core each side")
    print(f"{'':>28} {'before':>10} {'after':>10} {'speed-up':>9}")
    for model in ("metric", "topological", "visual"):
        b, a = before["rates"][model], after["rates"][model]
        print(f"{model + ' @ N=200 (M/s)':>28} {b / 1e6:10.3f} {a / 1e6:10.3f} {a / b:8.2f}x")
    b, a = before["sample_s"], after["sample_s"]
    print(f"{'campaign sample (s)':>28} {b:10.1f} {a:10.1f} {b / a:8.2f}x")
    b, a = before["hours_2_cores"], after["hours_2_cores"]
    print(f"{'full campaign, 2 cores (h)':>28} {b:10.2f} {a:10.2f} {b / a:8.2f}x")


if __name__ == "__main__":
    main()
