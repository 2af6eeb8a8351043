"""Before and after, on the same machine in one run: the code of a git revision against this one.

Each side runs in its own persistent process (kernels compiled and warmed before any clock
starts), and the two are driven *in alternation*, one measurement at a time, so that a change
in the machine's load during the run falls on both sides alike. Times are CPU seconds of the
side's process (``time.process_time``), each the best of ``--repeats`` runs:

- agent-steps per second per model at N = 200 (the flock task of ``swarmcomm bench``, a fixed
  number of iterations, one core);
- the time of one fixed, stratified sample of the paper campaign's cells (the same cells on
  both sides, ``--trials`` replicates each in one batch, as a campaign runs them), on one core,
  projected to the full 115,200-trial campaign on 2 cores.

The revision defaults to 52390b6, the last commit before the speed work. Its tree is exported
with ``git archive`` to a temporary folder and imported from there::

    python benchmarks/compare.py [--rev 52390b6] [--every 48] [--trials 4] [--repeats 2]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

# Runs inside each side's process: only APIs that both sides have. One JSON request per line
# on stdin, one JSON answer per line on stdout.
WORKER = r"""
import json, math, sys, time
from swarmcomm.campaign.design import load_campaign
from swarmcomm.configure import make_config
from swarmcomm.simulate import simulate_batch

full = load_campaign("paper")
for task in {c.task for c in full.cells}:
    for model in ("metric", "topological", "visual"):
        simulate_batch(make_config(task, model=model, N=10, steps=2), [0])
print(json.dumps("ready"), flush=True)
for line in sys.stdin:
    req = json.loads(line)
    if req[0] == "rate":
        model, steps = req[1], req[2]
        side = 1000.0
        cfg = make_config("flock", model=model, N=200, steps=steps, width=side, height=side)
        t0 = time.process_time()
        simulate_batch(cfg, [1])
        print(json.dumps(200 * steps / (time.process_time() - t0)), flush=True)
    else:
        cell, trials = full.cells[req[1]], req[2]
        t0 = time.process_time()
        simulate_batch(cell.config, list(range(trials)))
        print(json.dumps((time.process_time() - t0) / trials), flush=True)
"""

STEPS = {"metric": 300, "topological": 1000, "visual": 150}


class Side:
    """One side's worker process."""

    def __init__(self, src: Path) -> None:
        env = {"PYTHONPATH": str(src), "PATH": "/usr/bin:/bin"}
        self.proc = subprocess.Popen([sys.executable, "-c", WORKER], env=env, text=True,
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE)
        assert self._read() == "ready"

    def _read(self):
        line = self.proc.stdout.readline()
        if not line:
            raise RuntimeError("a benchmark worker stopped (its error is above)")
        return json.loads(line)

    def ask(self, *req):
        self.proc.stdin.write(json.dumps(req) + "\n")
        self.proc.stdin.flush()
        return self._read()

    def close(self) -> None:
        self.proc.stdin.close()
        self.proc.wait()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rev", default="52390b6", help="the 'before' git revision [52390b6]")
    ap.add_argument("--every", type=int, default=48, help="sample one cell in k of each task "
                    "and model level [48]")
    ap.add_argument("--trials", type=int, default=4, help="replicates per sampled cell [4]")
    ap.add_argument("--repeats", type=int, default=2, help="runs of each measurement; the "
                    "best counts [2]")
    args = ap.parse_args()

    sys.path.insert(0, str(ROOT / "src"))
    from swarmcomm.bench import sample_cells
    from swarmcomm.campaign.design import load_campaign

    full = load_campaign("paper")
    cells = sample_cells(full.cells, args.every)
    with tempfile.TemporaryDirectory() as tmp:
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", args.rev, "src"],
                                 capture_output=True, check=True).stdout
        subprocess.run(["tar", "-x", "-C", tmp], input=archive, check=True)
        print(f"before: {args.rev}; after: this tree (compiling both sides' kernels first) ...",
              flush=True)
        sides = [Side(Path(tmp) / "src"), Side(ROOT / "src")]
        try:
            rates = [{}, {}]
            for model, steps in STEPS.items():
                for r in range(args.repeats):
                    for s in (r % 2, 1 - r % 2):  # alternate which side goes first
                        rate = sides[s].ask("rate", model, steps)
                        rates[s][model] = max(rates[s].get(model, 0.0), rate)
            cost: list[dict[tuple[str, str], list[float]]] = [{}, {}]
            for q, cell in enumerate(cells):
                best = [float("inf"), float("inf")]
                for r in range(args.repeats):
                    for s in ((q + r) % 2, 1 - (q + r) % 2):
                        best[s] = min(best[s], sides[s].ask("cell", cell.index, args.trials))
                key = (cell.task, cell.key.split("/")[1])
                for s in (0, 1):
                    cost[s].setdefault(key, []).append(best[s])
        finally:
            for side in sides:
                side.close()
    counts: dict[tuple[str, str], int] = {}
    for cell in full.cells:
        key = (cell.task, cell.key.split("/")[1])
        counts[key] = counts.get(key, 0) + full.trials
    hours = [sum(n * sum(c[k]) / len(c[k]) for k, n in counts.items()) / 2 / 3600 for c in cost]
    sample = [sum(sum(v) for v in c.values()) * args.trials for c in cost]
    print(f"{len(cells)} sampled cells x {args.trials} trials, best of {args.repeats}; one core "
          f"each side, CPU seconds, the sides in alternation")
    print(f"{'':>28} {'before':>10} {'after':>10} {'speed-up':>9}")
    for model in STEPS:
        b, a = rates[0][model], rates[1][model]
        print(f"{model + ' @ N=200 (M/s)':>28} {b / 1e6:10.3f} {a / 1e6:10.3f} {a / b:8.2f}x")
    print(f"{'campaign sample (s)':>28} {sample[0]:10.1f} {sample[1]:10.1f} "
          f"{sample[0] / sample[1]:8.2f}x")
    print(f"{'full campaign, 2 cores (h)':>28} {hours[0]:10.2f} {hours[1]:10.2f} "
          f"{hours[0] / hours[1]:8.2f}x")
    by_task: dict[str, list[float]] = {}
    for s in (0, 1):
        for (task, _), v in cost[s].items():
            by_task.setdefault(task, [0.0, 0.0])[s] += sum(v) / len(v)
    for task, (b, a) in sorted(by_task.items()):
        print(f"{task + ' (s per trial, summed)':>28} {b:10.3f} {a:10.3f} {b / a:8.2f}x")


if __name__ == "__main__":
    main()
