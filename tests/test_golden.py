"""The golden campaign reproduces exactly, bit for bit.

``tests/data/golden.sqlite`` holds every built-in task x model (metric, visual, topological),
at N = 25 and 130, additive and priority swarming, with and without link faults
(``tests/data/golden.yaml``), as stored after issue 23's one allowed change of results (the
motion update's formulation and noise sampler, docs/model.md section 4.4); it replaced the
campaign stored by the plain kernels of commit 52390b6. Every later change must leave every
number unchanged: each stored trial is re-run from the database alone and compared with ``==``.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from swarmcomm.campaign.store import load_results, rerun

DB = Path(__file__).parent / "data" / "golden.sqlite"
NON_METRICS = {"key", "task", "model", "n_top", "replicate", "seed", "status", "wall_time",
               "error", "N", "swarming", "p_drop", "steps"}
#: Metrics added after the golden database was stored (docs/model.md section 5.5: the avoid
#: task's captures and largest component); every other metric must have been stored then.
ADDED_AFTER_GOLDEN = ("CAPTURED", "TCAP", "LCC")


def _stored() -> list[dict]:
    frame = load_results(DB)
    return frame.to_dict("records")


def _same(a: float, b: float) -> bool:
    return (math.isnan(a) and math.isnan(b)) or a == b


@pytest.mark.slow
def test_every_stored_trial_reproduces_bit_for_bit():
    rows = _stored()
    assert len(rows) == 7 * 3 * 8
    assert {r["task"] for r in rows} >= {"targets", "goal", "rally", "disperse", "avoid",
                                        "follow", "flock"}
    differ = []
    for row in rows:
        got = rerun(DB, row["key"]).metrics
        for name, value in row.items():
            if name in NON_METRICS or name not in got:
                continue
            if isinstance(value, float) and not math.isnan(value):
                if not _same(float(got[name]), value):
                    differ.append(f"{row['key']} {name}: stored {value!r}, now {got[name]!r}")
        # Every metric the task records now was stored then (nothing silently renamed).
        assert all(name in row or name in ADDED_AFTER_GOLDEN for name in got), row["key"]
    assert not differ, "\n".join(differ[:20])


def test_cli_rerun_of_a_stored_trial_matches():
    row = next(r for r in _stored() if r["task"] == "follow" and r["model"] == "visual"
               and r["N"] == 130)
    out = subprocess.run([sys.executable, "-m", "swarmcomm", "simulate", "--from-db", str(DB),
                          "--key", row["key"], "--json"], capture_output=True, text=True,
                         check=True).stdout
    got = json.loads(out)
    for name in ("NCC", "SCC", "I", "DEG", "POL", "MIL", "D", "OVL", "PR"):
        if name in got and isinstance(row.get(name), float) and not math.isnan(row[name]):
            assert got[name] == row[name], name
