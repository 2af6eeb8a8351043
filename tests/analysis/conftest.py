"""Synthetic results tables shaped like a small campaign (docs/model.md section 7), for the analysis tests."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

#: A small real campaign (every built-in task x metric, visual, topological; 168 trials).
GOLDEN = Path(__file__).resolve().parents[1] / "data" / "golden.sqlite"

TASK_FACTORS: dict[str, dict[str, list[float]]] = {
    "targets": {"N_o": [3, 6], "N_t": [10, 20]},
    "goal": {"N_o": [3, 6]},
    "rally": {"p_i": [0.08, 0.16], "g": [1, 2]},
    "disperse": {"N_o": [3, 6], "s": [0.45, 0.9]},
    "avoid": {},
    "follow": {},
}
TASK_METRICS: dict[str, list[str]] = {
    "targets": ["PF"],
    "goal": ["PR", "L", "DINF"],
    "rally": ["PR"],
    "disperse": ["D"],
    "avoid": ["D"],
    "follow": ["SSTK", "ASTK", "INF"],
}
COMMON = {"N": [50, 100], "r_r": [10.0, 20.0]}
MODELS = ["metric", "visual", "topological", "delaunay"]
ALL_METRICS = ["PF", "NCC", "L", "SCC", "PR", "DINF", "D", "I", "ASTK", "SSTK", "INF", "POL"]


def make_campaign(replicates: int = 3, effects: dict[str, dict[str, float]] | None = None,
                  fail_rate: float = 0.03, seed: int = 0,
                  tasks: list[str] | None = None, n_top_slope: float = 0.0) -> pd.DataFrame:
    """A results table: every task x cell x model (topological at n_top 5-8) x replicate.

    ``effects[task][model]`` is added to the task's primary metric (default: a planted
    advantage for one model per task); all metrics have unit-scale noise. ``n_top_slope``
    adds ``n_top_slope * (n_top - 5)`` to the topological rows' primary metric.
    """
    rng = np.random.default_rng(seed)
    if effects is None:
        effects = {"targets": {"visual": 3.0}, "goal": {"metric": 3.0}, "rally": {"delaunay": 3.0},
                   "disperse": {"topological": 3.0}, "avoid": {"visual": 3.0},
                   "follow": {"metric": 3.0}}
    rows = []
    for task in tasks or list(TASK_FACTORS):
        factors = COMMON | TASK_FACTORS[task]
        names = list(factors)
        for cell in itertools.product(*factors.values()):
            for model in MODELS:
                for n_top in ([5, 6, 7, 8] if model == "topological" else [None]):
                    for rep in range(replicates):
                        row = {"key": f"{task}/{cell}/{model}/{n_top}/{rep}", "task": task,
                               "model": model, "n_top": n_top, "replicate": rep,
                               "seed": int(rng.integers(2**31)), "status": "done",
                               "wall_time": float(rng.uniform(0.1, 1)), "error": None,
                               "iterations": 200}
                        row.update(dict(zip(names, cell, strict=True)))
                        for m in ALL_METRICS:
                            row[m] = np.nan
                        for m in TASK_METRICS[task] + ["NCC", "SCC", "I", "POL"]:
                            row[m] = 10.0 + rng.normal()
                        primary = TASK_METRICS[task][0]
                        row[primary] += effects.get(task, {}).get(model, 0.0)
                        if n_top is not None:
                            row[primary] += n_top_slope * (n_top - 5)
                        row["NCC"] += 0.05 * row["N"]  # a factor effect
                        if rng.random() < fail_rate:
                            row.update({m: np.nan for m in ALL_METRICS})
                            row.update(status="failed", error="RuntimeError: boom")
                        rows.append(row)
    return pd.DataFrame(rows)


@pytest.fixture(scope="session")
def campaign_factory():
    """The :func:`make_campaign` function."""
    return make_campaign


@pytest.fixture(scope="session")
def golden_report(tmp_path_factory):
    """``make(**options)``: the report of tests/data/golden.sqlite by
    :func:`swarmcomm.analysis.analyze` with these options, written once per set of options in
    the session and shared (the tests read it, none may modify it). Returns
    ``(folder, tables)``."""
    from swarmcomm.analysis import analyze

    made: dict[str, tuple[Path, dict[str, pd.DataFrame]]] = {}

    def make(**options):
        key = repr(sorted(options.items()))
        if key not in made:
            out = tmp_path_factory.mktemp("golden_report") / "rep"
            made[key] = out, analyze(GOLDEN, out, **options)
        return made[key]

    return make


@pytest.fixture(scope="session")
def golden_numbers(golden_report):
    """The golden report at the default options without figures, ``(folder, tables)``: for the
    tests that check its numbers, text and files, not its figures."""
    return golden_report(figures=False)
