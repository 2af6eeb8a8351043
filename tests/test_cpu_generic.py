"""The same bits on every x86-64 CPU: kernels compiled for a generic target equal the host's.

Issue 23's determinism rule: the same seed, configuration and code give the same numbers on
every CPU. numba compiles for the host's instruction set (AVX2, FMA ...), so a kernel whose
result depends on it (a contracted multiply-add, a vectorised elementary function, a
reduction whose order follows the vector width) would give a Dask driver results from two
kinds of CPU in one campaign. Two processes run whole trials of every
built-in task and every built-in model (rigid bodies on), one with the kernels compiled for
the generic x86-64 target (``NUMBA_CPU_NAME=generic``, no extra features, its own cache
folder) and one for the host, and every metric, every per-iteration series and the final
positions and headings must agree bit for bit (exchanged as ``float.hex`` and raw bytes).

The generic kernels are cached under a persistent per-user temporary folder
(:func:`generic_cache`), so a second run of the suite loads them instead of compiling; the
host's use the ordinary cache (:mod:`swarmcomm.kernel_cache`).
"""

from __future__ import annotations

import json
import os
import platform
import struct
import subprocess
import sys
import tempfile
import textwrap
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parent.parent / "src"

#: Small trials: every kernel is exercised, none for long (agents, iterations, seeds).
N, STEPS, SEEDS = 24, 40, (3, 11)

#: Whole trials of every task and model; prints one JSON object (``case -> trial -> field ->
#: hex``) as its last line. Swarming rule and link loss alternate over the cases, so both
#: swarming kernels and the lossy-link path are compiled for each target too.
WORKER = textwrap.dedent('''
    import json, sys
    import numpy as np
    from numba.core import config
    import swarmcomm.comm, swarmcomm.tasks
    from swarmcomm.configure import make_config
    from swarmcomm.simulate import simulate_batch

    n, steps, seeds = json.loads(sys.argv[1])
    out = {"cpu": config.CPU_NAME or "host", "cases": {}}
    i = 0
    for task in swarmcomm.tasks.names():
        for model in swarmcomm.comm.names():
            swarming = ("additive", "priority")[i % 2]
            p_drop = (0.0, 0.1)[(i // 2) % 2]
            i += 1
            cfg = make_config(task, model=model, N=n, steps=steps, rigid_bodies=True,
                              swarming=swarming, p_drop=p_drop)
            trials = {}
            for seed, r in zip(seeds, simulate_batch(cfg, list(seeds))):
                row = {"metric " + k: float(v).hex() for k, v in sorted(r.metrics.items())}
                row.update({"series " + k: np.ascontiguousarray(v, np.float64).tobytes().hex()
                            for k, v in sorted(r.series.items())})
                row["pos"] = np.ascontiguousarray(r.pos, np.float64).tobytes().hex()
                row["head"] = np.ascontiguousarray(r.head, np.float64).tobytes().hex()
                trials[str(seed)] = row
            out["cases"][f"{task}/{model}/{swarming}/p_drop={p_drop}"] = trials
    print(json.dumps(out))
''')


def generic_cache() -> Path:
    """The generic target's ``NUMBA_CACHE_DIR``: kept between runs, private to this user."""
    folder = Path(tempfile.gettempdir()) / f"swarmcomm-cpu-generic-{os.getuid()}"
    folder.mkdir(mode=0o700, exist_ok=True)
    return folder


def _env(generic: bool, src: Path) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items()
           if k not in ("NUMBA_CPU_NAME", "NUMBA_CPU_FEATURES", "PYTHONPATH")}
    env["PYTHONPATH"] = str(src)
    if generic:  # numba then compiles with no CPU features beyond x86-64's baseline
        env.update(NUMBA_CPU_NAME="generic", NUMBA_CACHE_DIR=str(generic_cache()))
    return env


def run_both(src: Path = SRC, n: int = N, steps: int = STEPS,
             seeds: tuple[int, ...] = SEEDS) -> tuple[dict, dict]:
    """The worker's answers for the generic target and for the host, run side by side.

    ``src`` is the folder holding the ``swarmcomm`` package (a modified copy, to see that a
    difference is found).
    """
    args = [sys.executable, "-c", WORKER, json.dumps([n, steps, list(seeds)])]
    procs = [subprocess.Popen(args, env=_env(g, src), cwd=src, text=True,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE)
             for g in (True, False)]
    answers = []
    try:
        for proc in procs:
            out, err = proc.communicate(timeout=3600)  # compiling every kernel, under load
            assert proc.returncode == 0, err[-4000:]
            answers.append(json.loads(out.strip().splitlines()[-1]))
    finally:
        for proc in procs:  # none left running after a failure
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    return answers[0], answers[1]


def _show(text: str | None, field: str, at: int) -> str:
    """One side's value of a field: its hex float, or element ``at`` of its array."""
    if text is None:
        return "absent"
    if field.startswith("metric "):
        return text
    data = bytes.fromhex(text)
    if 8 * at + 8 > len(data):
        return f"{len(data) // 8} values"
    return float(struct.unpack_from("<d", data, 8 * at)[0]).hex()


def differences(generic: dict, host: dict) -> list[str]:
    """Every (case, seed, field) whose bits differ, or that one side lacks; for an array,
    its first differing element."""
    diffs = []
    for case in sorted(set(generic["cases"]) | set(host["cases"])):
        a, b = generic["cases"].get(case, {}), host["cases"].get(case, {})
        for seed in sorted(set(a) | set(b)):
            ra, rb = a.get(seed, {}), b.get(seed, {})
            for field in sorted(set(ra) | set(rb)):
                va, vb = ra.get(field), rb.get(field)
                if va == vb:
                    continue
                at = 0
                if va is not None and vb is not None and not field.startswith("metric "):
                    at = next((i for i in range(0, min(len(va), len(vb)), 16)
                               if va[i:i + 16] != vb[i:i + 16]), min(len(va), len(vb))) // 16
                where = "" if field.startswith("metric ") else f"[{at}]"
                diffs.append(f"{case} seed {seed}: {field}{where} (generic "
                             f"{_show(va, field, at)}, host {_show(vb, field, at)})")
    return diffs


@pytest.mark.slow
@pytest.mark.timeout(3600)  # two processes compiling every kernel, on a loaded machine
@pytest.mark.skipif(platform.machine().lower() not in ("x86_64", "amd64"),
                    reason="the generic target compared is x86-64's")
def test_generic_x86_64_kernels_give_the_hosts_bits_for_every_task_and_model():
    import swarmcomm.comm
    import swarmcomm.tasks

    generic, host = run_both()
    assert generic["cpu"] == "generic" and host["cpu"] == "host"
    tasks, models = swarmcomm.tasks.names(), swarmcomm.comm.names()
    assert len(host["cases"]) == len(tasks) * len(models)
    assert {c.split("/")[0] for c in host["cases"]} == set(tasks)
    assert {c.split("/")[1] for c in host["cases"]} == set(models)
    diffs = differences(generic, host)
    assert not diffs, (f"{len(diffs)} results differ between the generic x86-64 and the host "
                       "kernels (a fast path depends on the instruction set):\n"
                       + "\n".join(diffs[:40]))


def test_a_difference_of_one_bit_is_found():
    # The comparison itself, on made-up answers: one ulp in one field of one trial.
    row = {"metric POL": (0.5).hex(), "pos": (b"\x00" * 16).hex()}
    host = {"cpu": "host", "cases": {"flock/metric": {"3": dict(row)}}}
    generic = {"cpu": "generic", "cases": {"flock/metric": {"3": dict(row)}}}
    assert differences(generic, host) == []
    generic["cases"]["flock/metric"]["3"]["metric POL"] = (0.5 + 2 ** -53).hex()
    assert differences(generic, host) == [
        f"flock/metric seed 3: metric POL (generic {(0.5 + 2 ** -53).hex()}, host {(0.5).hex()})"]
    generic["cases"]["flock/metric"]["3"]["metric POL"] = (0.5).hex()
    generic["cases"]["flock/metric"]["3"]["pos"] = struct.pack("<2d", 0.0, 1.0).hex()
    assert differences(generic, host) == [
        f"flock/metric seed 3: pos[1] (generic {(1.0).hex()}, host {(0.0).hex()})"]
    del generic["cases"]["flock/metric"]
    assert len(differences(generic, host)) == 2  # a whole trial missing: each field named
