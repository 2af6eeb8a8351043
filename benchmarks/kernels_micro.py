"""Micro-benchmark of the neighbour kernels alone, on realistic swarm states.

A state is the final iteration of ``simulate_batch(make_config('flock', model=M, N=N,
steps=300, width=side, height=side), [1])``, the swarm having moved under that model's own
dynamics, at constant density (arena side 1000 * sqrt(N / 200), so that d_vis, half the arena
diagonal, scales too). States are cached under ``$SWARMCOMM_BENCH_CACHE`` (default
/tmp/swarmcomm_bench_states); the N = 5000 visual state takes minutes to simulate.

Prints the best and mean time of one kernel call (one trial, B = 1, after warm-up) and the
kernel's agent-steps per second (N / best time), one core::

    python benchmarks/kernels_micro.py [--models visual,topological,metric]
                                       [--ns 50,200,1000,5000] [--ref OLD_neighbors.py]

``--ref`` also times the kernels of another copy of ``swarmcomm/kernels/neighbors.py`` (for
example ``git show HEAD:src/swarmcomm/kernels/neighbors.py > /tmp/old.py``), or of
``swarmcomm/kernels/visual.py`` for the visual model, on the same states and checks that both
give the same graphs. Such a copy imports its helpers from the current package; when those
changed too (the visual kernel's are spread over ``cover.py``, ``visual_gather.py``,
``visual_bundles.py``), ``--ref-rev REV`` takes every ``swarmcomm/kernels/*.py`` of a git
revision instead, as a package of their own (``--ref-rev 12c292a``).
"""

from __future__ import annotations

import argparse
import importlib.util
import math
import os
import time
from pathlib import Path

import numpy as np

from swarmcomm.kernels import neighbors as current
from swarmcomm.kernels import visual as current_visual

CACHE = Path(os.environ.get("SWARMCOMM_BENCH_CACHE", "/tmp/swarmcomm_bench_states"))


def state(model: str, n: int, steps: int = 300, seed: int = 1):
    """(pos, head, side) of the last iteration of a flock trial run with ``model``."""
    side = 1000.0 * math.sqrt(n / 200.0)
    f = CACHE / f"{model}_{n}_{steps}_{seed}.npz"
    if f.exists():
        z = np.load(f)
        return z["pos"], z["head"], side
    from swarmcomm.configure import make_config
    from swarmcomm.simulate import simulate_batch

    cfg = make_config("flock", model=model, N=n, steps=steps, width=side, height=side)
    r = simulate_batch(cfg, [seed])[0]
    CACHE.mkdir(parents=True, exist_ok=True)
    np.savez(f, pos=r.pos, head=r.head)
    return r.pos, r.head, side


def load_module(path: str):
    """A copy of the kernels module from a file (numba's on-disk cache off)."""
    src = Path(path).read_text().replace("cache=True", "cache=False")
    spec = importlib.util.spec_from_loader("neighbors_ref", loader=None)
    mod = importlib.util.module_from_spec(spec)
    exec(compile(src, path, "exec"), mod.__dict__)
    return mod


def load_revision(rev: str):
    """The kernels of git revision ``rev`` as a package of their own (numba's on-disk cache
    off): returns its (neighbors, visual) modules."""
    import subprocess
    import sys
    import tempfile

    root = Path(subprocess.run(["git", "rev-parse", "--show-toplevel"], capture_output=True,
                               text=True, check=True).stdout.strip())
    names = subprocess.run(["git", "ls-tree", "--name-only", rev, "src/swarmcomm/kernels/"],
                           capture_output=True, text=True, check=True, cwd=root).stdout.split()
    pkg = f"swarmcomm_ref_{rev.replace('/', '_').replace('~', '_').replace('^', '_')}"
    folder = Path(tempfile.mkdtemp(prefix="kernels_ref_"))
    (folder / pkg).mkdir()
    (folder / pkg / "__init__.py").write_text("")
    for name in names:
        if not name.endswith(".py"):
            continue
        src = subprocess.run(["git", "show", f"{rev}:{name}"], capture_output=True, text=True,
                             check=True, cwd=root).stdout
        src = src.replace("swarmcomm.kernels.", f"{pkg}.").replace("cache=True", "cache=False")
        (folder / pkg / Path(name).name).write_text(src)
    sys.path.insert(0, str(folder))
    return (importlib.import_module(f"{pkg}.neighbors"), importlib.import_module(f"{pkg}.visual"))


def timeit(fn, min_time=1.0, min_reps=5, max_reps=2000):
    fn()  # compile / warm up
    fn()
    best = math.inf
    reps = 0
    t0 = time.perf_counter()
    while True:
        t1 = time.perf_counter()
        fn()
        t2 = time.perf_counter()
        best = min(best, t2 - t1)
        reps += 1
        if reps >= max_reps or (t2 - t0 > min_time and reps >= min_reps):
            break
    return best, (t2 - t0) / reps


def kernel_call(mod, model: str, n: int, pos, head, side):
    """A no-argument function running ``mod``'s kernel on the state, and its outputs."""
    p = np.ascontiguousarray(pos[None])
    h = np.ascontiguousarray(head[None])
    indptr = np.zeros((1, n + 1), np.int64)
    indices = np.zeros((1, 256 * n), np.int32)
    nnz = np.zeros(1, np.int64)
    occ = np.zeros((1, 0, 3))
    no_wit = np.zeros((1, 0, 0), np.int32)  # the same state each call: witnesses would flatter
    d_vis = side * math.sqrt(2.0) / 2.0

    def call():
        if model == "visual":
            vmod = current_visual if mod is current else getattr(mod, "visual_module", mod)
            if "wit" in vmod.visual_batch.py_func.__code__.co_varnames:  # since witnesses
                vmod.visual_batch(p, h, n, occ, 3.0, d_vis, 2 * math.pi / 3, no_wit, indptr,
                                  indices, nnz)
            else:
                vmod.visual_batch(p, h, n, occ, 3.0, d_vis, 2 * math.pi / 3, indptr, indices,
                                  nnz)
        elif model == "topological":
            mod.topological_batch(p, n, 7, indptr, indices, nnz)
        else:
            mod.metric_batch(p, n, 40.0, indptr, indices, nnz)

    return call, (indptr, indices, nnz)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--models", default="visual,topological,metric")
    ap.add_argument("--ns", default="50,200,1000,5000")
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--ref", default=None, help="another neighbors.py to time and compare")
    ap.add_argument("--ref-rev", default=None,
                    help="a git revision whose kernels to time and compare (all of them)")
    ap.add_argument("--min-time", type=float, default=1.0, help="seconds per measurement")
    a = ap.parse_args()
    ref = load_module(a.ref) if a.ref else None
    if a.ref_rev:
        ref, ref_visual = load_revision(a.ref_rev)
        ref.visual_module = ref_visual
    print(f"cores: {os.cpu_count()}; times of one kernel call (B = 1), best of repeats")
    head = f"{'model':12s} {'N':>5s} {'best us':>11s} {'mean us':>11s} {'agent-steps/s':>14s}"
    head += f" {'links':>8s}"
    if ref:
        head += f" {'ref best us':>12s} {'ref steps/s':>12s} {'speed-up':>8s}"
    print(head)
    for model in a.models.split(","):
        for n in map(int, a.ns.split(",")):
            pos, hd, side = state(model, n, a.steps)
            call, (indptr, indices, nnz) = kernel_call(current, model, n, pos, hd, side)
            best, mean = timeit(call, a.min_time)
            line = (f"{model:12s} {n:5d} {best * 1e6:11.1f} {mean * 1e6:11.1f} "
                    f"{n / best / 1e6:12.3f} M {int(nnz[0]):8d}")
            if ref:
                rcall, (rp, ri, rn) = kernel_call(ref, model, n, pos, hd, side)
                rbest, _ = timeit(rcall, a.min_time, min_reps=2)
                same = np.array_equal(rp, indptr) and np.array_equal(
                    ri[0, : int(rn[0])], indices[0, : int(nnz[0])])
                line += (f" {rbest * 1e6:12.1f} {n / rbest / 1e6:10.3f} M {rbest / best:7.2f}x"
                         + ("" if same else "  GRAPHS DIFFER"))
            print(line, flush=True)


if __name__ == "__main__":
    main()
