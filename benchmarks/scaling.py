"""Cost per agent-step against N at constant density (target: no faster growth than log N).

Whole steps of a flock trial (:func:`swarmcomm.bench.measure`, one core), the arena side
growing as sqrt(N) so that the density stays that of N = 200 in a 1000 px arena. Issue 23 asks
metric and topological to stay within log N / log 200 of their N = 200 cost up to N = 5000::

    python benchmarks/scaling.py [--models metric,topological,visual] [--sizes 50,...,5000]
                                 [--seconds 1.0]

Visual runs only up to N = 1000 unless ``--sizes`` names larger swarms.
"""

from __future__ import annotations

import argparse
import math

from swarmcomm.bench import measure

SIZES = [50, 100, 200, 500, 1000, 2000, 5000]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--models", default="metric,topological,visual")
    ap.add_argument("--sizes", default=None, help="comma-separated N (default: 50 to 5000)")
    ap.add_argument("--seconds", type=float, default=1.0, help="seconds per measurement")
    a = ap.parse_args()
    sizes = [int(s) for s in a.sizes.split(",")] if a.sizes else SIZES
    print(f"{'model':>12} {'N':>6} {'ns/agent-step':>14} {'ratio to N=200':>15} "
          f"{'log N ratio':>12}")
    for model in a.models.split(","):
        base = None
        for n in sizes:
            if model == "visual" and n > 1000 and not a.sizes:
                continue
            ns = 1e9 / measure(model, n, seconds=a.seconds)
            base = ns if n == 200 else base
            ratio = ns / base if base else float("nan")
            print(f"{model:>12} {n:>6} {ns:>14.1f} {ratio:>15.2f} "
                  f"{math.log(n) / math.log(200):>12.2f}", flush=True)


if __name__ == "__main__":
    main()
