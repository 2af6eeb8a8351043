"""Statistical equivalence: the reduced study on the code of a git revision and on this tree.

Issue 23 allows one change of results, floating-point detail only: rounding noise in chaotic
dynamics changes single trials but not their distribution. This script shows it. It runs the
reduced study (every cell of the ``paper`` preset, ``--trials`` replicates each, the seeds of
the campaign, so the same seed for the same trial on both sides) twice, each side in its own
process through the real campaign machinery
(:func:`swarmcomm.campaign.runner.run_campaign`, the code behind ``swarmcomm campaign run``):
once on the code of ``--rev`` (default 70a5931, the last commit before the speed work of
issue 23; its ``src`` exported with ``git archive``, imported through ``PYTHONPATH``, in the
same virtual environment) and once on this tree. Each side writes a results database in
``--out``, named by the revision and, for this tree, by its code fingerprint
(:func:`swarmcomm.provenance.code_fingerprint`); a database that already holds every trial
is reused, so a rerun only analyses, and an edited tree runs anew into a file of its own.

It then prints, per task, model level and metric, both means with their 95 % t intervals, a
Welch test (``scipy.stats.ttest_ind(equal_var=False)``) with Holm's correction over all of
them (``statsmodels``' ``multipletests(method="holm")``), the number of differences that
survive Holm at ``--alpha``, and both recommendation tables, computed by the project's
analysis (:func:`swarmcomm.analysis.analyze`, its ``recommendation`` table: docs/model.md
section 7.1) on each database, and whether they are the same. A group whose values are all
missing on both sides is a metric the task does not record (left out); one with fewer than
two values on a side, or constant on both sides, has no test and is listed as such (constant
and unequal, or recorded on one side only, counts as a difference). ``--out-md FILE`` writes
the same as a Markdown section for docs/model.md's results.

Issue 23's condition: no difference survives Holm at 0.05, and the recommendations are the
same. The full run is 4,608 cells x 2 trials per side (15 to 30 minutes of CPU per side on 2
cores); ``--every K`` samples about one cell in K of each task and model level
(:func:`swarmcomm.bench.sample_cells`, seeded, the same cells on both sides) to try it::

    python benchmarks/equivalence.py --out /tmp/eq --every 200        # minutes
    python benchmarks/equivalence.py --out eq --out-md eq.md          # the full reduced study
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

#: The last commit before issue 23's speed work.
DEFAULT_REV = "70a5931"

#: Runs one side's campaign in that side's own process (its own swarmcomm on PYTHONPATH):
#: the paper preset with the requested replicates, restricted to the requested cells when
#: they are a sample. Uses only APIs both sides have. The cells' trial keys, and so their
#: seeds, are the campaign's (trial_seed of the campaign seed and the key).
DRIVER = r"""
import json, sys
from pathlib import Path
spec = json.loads(sys.stdin.read())
import swarmcomm
here = Path(swarmcomm.__file__).resolve()
if Path(spec["src"]).resolve() not in here.parents:
    sys.exit(f"equivalence: imported {here}, not the side's {spec['src']}")
from swarmcomm.campaign.design import load_campaign
from swarmcomm.campaign.runner import run_campaign
from swarmcomm.provenance import code_fingerprint

campaign = load_campaign("paper", trials=spec["trials"])
keys = spec["keys"]
have = {c.key for c in campaign.cells}
missing = [k for k in keys if k not in have]
if missing:
    sys.exit(f"equivalence: {len(missing)} cells of this tree are not in this side's paper "
             f"preset, e.g. {missing[0]}")
if len(keys) < len(campaign.cells):  # a sample: the campaign of those cells alone
    wanted = set(keys)
    cells = tuple(c for c in campaign.cells if c.key in wanted)
    counts = {}
    for c in cells:
        n, t = counts.get(c.task, (0, 0))
        counts[c.task] = (n + 1, t + campaign.trials)
    campaign.__dict__["cells"] = cells  # cached properties: the cells, then the fingerprint
    campaign.__dict__.pop("fingerprint", None)
    campaign.counts = lambda: dict(counts)
report = run_campaign(campaign, spec["db"], workers=spec["workers"], progress=False)
print(json.dumps({"done": report.done, "failed": report.failed, "skipped": report.skipped,
                  "interrupted": report.interrupted, "elapsed": report.elapsed,
                  "code": code_fingerprint()}))
"""


@dataclass
class Side:
    """One side of the comparison: where its package is and where its results go."""

    name: str  # "before" or "after"
    label: str  # the revision, or "this tree"
    src: Path  # the folder holding its swarmcomm package
    db: Path


# --------------------------------------------------------------------------- the two runs
def export_revision(rev: str, out: Path) -> tuple[Path, str]:
    """``src`` of ``rev`` exported once into ``out/src-<sha>`` (kept: its kernel cache
    beside it, so a rerun does not compile again); the folder and the full commit id."""
    sha = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--verify", f"{rev}^{{commit}}"],
                         capture_output=True, text=True, check=True).stdout.strip()
    folder = out / f"src-{sha[:12]}"
    done = folder / ".exported"
    if not done.exists():
        folder.mkdir(parents=True, exist_ok=True)
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", sha, "src"],
                                 capture_output=True, check=True).stdout
        subprocess.run(["tar", "-x", "-C", str(folder), "--strip-components", "1"],
                       input=archive, check=True)
        done.write_text(sha + "\n")
    return folder, sha


def expected_keys(cells: Sequence, trials: int) -> set[str]:
    """Every trial key of ``cells`` with ``trials`` replicates."""
    return {c.trial_key(r) for c in cells for r in range(trials)}


def complete(db: Path, keys: set[str]) -> bool:
    """Whether ``db`` holds every trial of ``keys`` as done."""
    if not db.is_file():
        return False
    from swarmcomm.campaign.store import load_results

    frame = load_results(db)
    return keys <= set(frame.loc[frame["status"] == "done", "key"])


def stale_code(db: Path) -> list[str]:
    """Code fingerprints, other than this tree's, of the runs that stored results in ``db``."""
    from swarmcomm.campaign.store import run_history
    from swarmcomm.provenance import code_fingerprint

    runs = run_history(db)
    mine = code_fingerprint()
    return sorted({c for c, n in zip(runs["code"], runs["done"]) if n and c != mine})


def run_side(side: Side, keys: list[str], trials: int, workers: int | None,
             log: Callable[[str], None]) -> dict:
    """Run (or resume) one side's campaign in its own process; its report."""
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "NUMBA_CPU_NAME", "NUMBA_CPU_FEATURES")}
    env["PYTHONPATH"] = str(side.src)
    spec = {"src": str(side.src), "db": str(side.db), "keys": keys, "trials": trials,
            "workers": workers}
    log(f"{side.name} ({side.label}): running {len(keys)} cells x {trials} trials into "
        f"{side.db} ...")
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-c", DRIVER], input=json.dumps(spec), env=env,
                          cwd=side.db.parent, stdout=subprocess.PIPE, text=True)
    if proc.returncode != 0:
        raise SystemExit(f"equivalence: the {side.name} side's campaign stopped with exit "
                         f"code {proc.returncode} (its error is above)")
    report = json.loads(proc.stdout.strip().splitlines()[-1])
    log(f"{side.name}: {report['done']} trials done, {report['failed']} failed in "
        f"{report['elapsed']:.0f} s ({time.perf_counter() - t0:.0f} s with start-up)")
    if report["failed"] or report["interrupted"]:
        raise SystemExit(f"equivalence: the {side.name} side has failed or unfinished trials; "
                         "run again to retry them")
    return report


# --------------------------------------------------------------------------- the statistics
#: Columns of the comparison table (one row per task, model level and metric).
COLUMNS = ["task", "model", "metric", "n_before", "mean_before", "lo_before", "hi_before",
           "n_after", "mean_after", "lo_after", "hi_after", "t", "df", "p", "p_holm",
           "verdict"]


def model_level(frame) -> list[str]:
    """The model level of every trial: the model, with ``n_top`` for the topological one
    (as in the campaign's cell keys)."""
    return [m if m != "topological" or not math.isfinite(n) else f"{m},n_top={int(n)}"
            for m, n in zip(frame["model"], frame["n_top"])]


def metric_columns(frame) -> list[str]:
    """The metric columns of a :func:`~swarmcomm.campaign.store.load_results` table: those
    after ``error``, as its docstring orders them."""
    cols = list(frame.columns)
    return cols[cols.index("error") + 1:]


def mean_interval(x, level: float = 0.95) -> tuple[float, float, float]:
    """Mean and the t-based ``level`` confidence interval of the values ``x`` (NaN bounds
    for fewer than two values; the mean itself for zero variance)."""
    import numpy as np
    from scipy import stats

    x = np.asarray(x, dtype=float)
    if len(x) == 0:
        return math.nan, math.nan, math.nan
    m = float(x.mean())
    if len(x) < 2:
        return m, math.nan, math.nan
    half = float(stats.t.ppf(0.5 + level / 2, len(x) - 1) * x.std(ddof=1) / math.sqrt(len(x)))
    return m, m - half, m + half


def compare_groups(before, after, alpha: float = 0.05):
    """The comparison table: per task, model level and metric, both means with their 95 %
    intervals, Welch's t test and Holm's correction over every test.

    Parameters
    ----------
    before, after : pandas.DataFrame
        Finished trials, as :func:`~swarmcomm.campaign.store.load_results` gives them.
    alpha : float
        The family-wise level of Holm's procedure.

    Returns
    -------
    pandas.DataFrame
        Columns :data:`COLUMNS`. ``verdict`` is ``same`` (Holm-adjusted p >= alpha),
        ``DIFFERENT`` (it survives Holm), or why there is no test: ``no test: constant,
        equal``, ``no test: constant, UNEQUAL``, ``no test: fewer than 2 values``, ``no test:
        recorded on one side only``. Groups without any value on either side (a metric the
        task does not record) are left out.
    """
    import numpy as np
    import pandas as pd
    from scipy import stats
    from statsmodels.stats.multitest import multipletests

    metrics = [m for m in metric_columns(after) if m in set(metric_columns(before))]
    b, a = before.assign(level=model_level(before)), after.assign(level=model_level(after))
    rows = []
    groups_b = dict(tuple(b.groupby(["task", "level"], sort=False)))
    for (task, level), ga in a.groupby(["task", "level"], sort=False):
        gb = groups_b.get((task, level), b.iloc[:0])
        for metric in metrics:
            xb = gb[metric].to_numpy(float)
            xa = ga[metric].to_numpy(float)
            xb, xa = xb[np.isfinite(xb)], xa[np.isfinite(xa)]
            if len(xb) == 0 and len(xa) == 0:
                continue  # not recorded by this task
            row = {"task": task, "model": level, "metric": metric, "n_before": len(xb),
                   "n_after": len(xa), "t": math.nan, "df": math.nan, "p": math.nan,
                   "p_holm": math.nan}
            for name, x in (("before", xb), ("after", xa)):
                row[f"mean_{name}"], row[f"lo_{name}"], row[f"hi_{name}"] = mean_interval(x)
            if len(xb) == 0 or len(xa) == 0:
                row["verdict"] = "no test: recorded on one side only"
            elif len(xb) < 2 or len(xa) < 2:
                row["verdict"] = "no test: fewer than 2 values"
            elif np.ptp(xb) == 0 and np.ptp(xa) == 0:
                row["verdict"] = ("no test: constant, equal" if xb[0] == xa[0] else
                                  "no test: constant, UNEQUAL")
            else:
                with warnings.catch_warnings():  # nearly equal values (OVL ~ 1e-14)
                    warnings.simplefilter("ignore", RuntimeWarning)
                    res = stats.ttest_ind(xb, xa, equal_var=False)
                row.update(t=float(res.statistic), df=float(res.df), p=float(res.pvalue),
                           verdict="")
            rows.append(row)
    table = pd.DataFrame(rows, columns=COLUMNS)
    tested = table["verdict"] == ""
    if tested.any():
        reject, p_holm, _, _ = multipletests(table.loc[tested, "p"].to_numpy(), alpha=alpha,
                                             method="holm")
        table.loc[tested, "p_holm"] = p_holm
        table.loc[tested, "verdict"] = np.where(reject, "DIFFERENT", "same")
    return table


#: Verdicts that count as a difference: a test surviving Holm, a metric one side lacks.
DIFFERENT = ("DIFFERENT", "no test: recorded on one side only")


def differences(table) -> int:
    """Differences found: tests surviving Holm and metrics recorded on one side only
    (groups constant on each side with unequal values have no test: listed, not counted)."""
    return int(table["verdict"].isin(DIFFERENT).sum())


#: Recommendation columns shown, and those that must agree for the tables to be the same.
REC_SHOWN = ["task", "metric", "best", "best_mean", "runner_up", "runner_up_mean", "p",
             "significant", "rank_best", "rank_significant"]
REC_SAME = ["task", "metric", "best", "significant", "rank_best", "rank_significant"]


def recommendations(db: Path, out: Path):
    """The project's recommendation table of one database (:func:`swarmcomm.analysis.analyze`
    with its defaults, no figures; its report folder is ``out``)."""
    from swarmcomm.analysis import analyze

    return analyze(db, out, figures=False)["recommendation"]


def same_recommendations(before, after) -> tuple[bool, list[str]]:
    """Whether two recommendation tables agree on :data:`REC_SAME` for every task; the tasks
    that do not (or that one table lacks)."""
    kb = {r["task"]: tuple(r[c] for c in REC_SAME) for _, r in before.iterrows()}
    ka = {r["task"]: tuple(r[c] for c in REC_SAME) for _, r in after.iterrows()}
    diff = sorted(t for t in set(kb) | set(ka) if kb.get(t) != ka.get(t))
    return not diff, diff


# --------------------------------------------------------------------------- the text
def _num(x: float) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    return f"{x:.4g}"


def _p(x: float) -> str:
    if not math.isfinite(x):
        return "-"
    return f"{x:.3g}" if x >= 1e-3 else f"{x:.1e}"


def _interval(m: float, lo: float, hi: float) -> str:
    return f"{_num(m)} [{_num(lo)}, {_num(hi)}]"


def comparison_rows(table) -> list[list[str]]:
    """The comparison table as text cells (header first)."""
    rows = [["task", "model", "metric", "n", "before: mean [95 % CI]", "after: mean [95 % CI]",
             "Welch t", "p", "p (Holm)", "verdict"]]
    for _, r in table.iterrows():
        n = (str(r["n_before"]) if r["n_before"] == r["n_after"]
             else f"{r['n_before']}/{r['n_after']}")
        rows.append([r["task"], r["model"], r["metric"], n,
                     _interval(r["mean_before"], r["lo_before"], r["hi_before"]),
                     _interval(r["mean_after"], r["lo_after"], r["hi_after"]),
                     _num(r["t"]), _p(r["p"]), _p(r["p_holm"]), r["verdict"]])
    return rows


def recommendation_rows(rec) -> list[list[str]]:
    """A recommendation table's :data:`REC_SHOWN` columns as text cells (header first)."""
    rows = [REC_SHOWN]
    for _, r in rec.iterrows():
        rows.append([_num(r[c]) if isinstance(r[c], float) and c != "p" else
                     _p(r[c]) if c == "p" else str(r[c]) for c in REC_SHOWN])
    return rows


def plain(rows: list[list[str]]) -> str:
    """Text cells as aligned columns."""
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    return "\n".join("  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in rows)


def markdown(rows: list[list[str]]) -> str:
    """Text cells as a Markdown table."""
    def line(r):
        return "| " + " | ".join(c.replace("|", "\\|") for c in r) + " |"
    return "\n".join([line(rows[0]), "|" + "|".join("---" for _ in rows[0]) + "|"]
                     + [line(r) for r in rows[1:]])


def summary(table, alpha: float, same: bool, diff_tasks: list[str]) -> list[str]:
    """The verdict in sentences."""
    tested = int(table["verdict"].isin(["same", "DIFFERENT"]).sum())
    survive = int((table["verdict"] == "DIFFERENT").sum())
    untested = table[~table["verdict"].isin(["same", "DIFFERENT"])]
    lines = [f"{len(table)} (task, model level, metric) groups; {tested} Welch tests, "
             f"{survive} difference(s) surviving Holm's correction at {alpha:g}."]
    for kind, n in untested["verdict"].value_counts().items():
        rows = untested[untested["verdict"] == kind]
        named = kind in ("no test: constant, UNEQUAL", "no test: recorded on one side only")
        lines.append(f"Without a test, {kind.removeprefix('no test: ')}: {n} group(s)"
                     + (": " + ", ".join(f"{r.task}/{r.model}/{r.metric} ({_num(r.mean_before)}"
                                         f" before, {_num(r.mean_after)} after)"
                                         for r in rows.itertuples()) if named else "") + ".")
    smallest = table.loc[table["verdict"].isin(["same", "DIFFERENT"])].nsmallest(1, "p")
    if len(smallest):
        r = smallest.iloc[0]
        lines.append(f"Smallest p: {_p(r['p'])} ({r['task']}/{r['model']}/{r['metric']}), "
                     f"{_p(r['p_holm'])} after Holm.")
    lines.append("Recommendations: " + ("the same for every task." if same else
                                        "DIFFERENT for " + ", ".join(diff_tasks) + "."))
    ok = differences(table) == 0 and same
    unequal = int((table["verdict"] == "no test: constant, UNEQUAL").sum())
    lines.append(f"Issue 23's condition (no difference surviving Holm at {alpha:g}, the same "
                 f"recommendations): {'met' if ok else 'MISSED'}"
                 + (f" ({unequal} group(s) constant on each side but unequal, without a test: "
                    "see above)" if unequal else "") + ".")
    return lines


# --------------------------------------------------------------------------- main
def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rev", default=DEFAULT_REV, help=f"the 'before' git revision [{DEFAULT_REV}]")
    ap.add_argument("--out", type=Path, default=Path("equivalence"),
                    help="folder for both sides' databases, reports and the exported "
                    "revision (created; reused) [equivalence]")
    ap.add_argument("--every", type=int, default=1, help="sample about one cell in K of each "
                    "task and model level (seeded; 1: every cell) [1]")
    ap.add_argument("--trials", type=int, default=2, help="replicates per cell [2]")
    ap.add_argument("--workers", type=int, default=None, help="worker processes per side "
                    "[the usable cores]")
    ap.add_argument("--alpha", type=float, default=0.05, help="Holm's family-wise level [0.05]")
    ap.add_argument("--out-md", type=Path, default=None, help="also write the result as a "
                    "Markdown section to this file")
    args = ap.parse_args(argv)
    if args.every < 1 or args.trials < 2 or not 0 < args.alpha < 1:
        ap.error("--every must be >= 1, --trials >= 2 and --alpha in (0, 1)")

    sys.path.insert(0, str(ROOT / "src"))  # this tree's swarmcomm, for the analysis too
    from swarmcomm.bench import sample_cells
    from swarmcomm.campaign.design import load_campaign
    from swarmcomm.campaign.store import load_results
    from swarmcomm.provenance import code_fingerprint

    log = print
    out = args.out.resolve()
    out.mkdir(parents=True, exist_ok=True)
    full = load_campaign("paper")
    cells = list(full.cells) if args.every == 1 else sample_cells(full.cells, args.every)
    tag = ("" if args.every == 1 else f"-every{args.every}") + \
        ("" if args.trials == 2 else f"-trials{args.trials}")
    src, sha = export_revision(args.rev, out)
    code = code_fingerprint()
    sides = [Side("before", f"commit {sha[:7]}", src, out / f"before-{sha[:12]}{tag}.sqlite"),
             Side("after", "this tree", ROOT / "src", out / f"after-{code}{tag}.sqlite")]
    keys = expected_keys(cells, args.trials)
    log(f"equivalence: {len(cells)} of the paper's {len(full.cells):,} cells x {args.trials} "
        f"trials per side; before: commit {sha[:7]}, after: this tree (code {code})")
    for side in sides:
        if complete(side.db, keys):
            log(f"{side.name} ({side.label}): {side.db} holds every trial: reused")
        else:
            run_side(side, [c.key for c in cells], args.trials, args.workers, log)
    stale = stale_code(sides[1].db)
    if stale:  # the side's process fingerprints the code it imports
        raise SystemExit(f"equivalence: {sides[1].db} holds results of other code "
                         f"({', '.join(stale)}) than this tree's ({code}): the tree was edited "
                         "while it ran; run again")

    frames = []
    for side in sides:
        frame = load_results(side.db)
        frame = frame[frame["key"].isin(keys) & (frame["status"] == "done")]
        frames.append(frame.sort_values("key").reset_index(drop=True))
    before, after = frames
    if list(before["key"]) != list(after["key"]):
        raise SystemExit("equivalence: the two databases hold different trials")
    if list(before["seed"]) != list(after["seed"]):
        raise SystemExit("equivalence: the two sides gave the same trial different seeds")
    identical = sum(bool(((b == a) | (b.isna() & a.isna())).all())
                    for m in metric_columns(after) if m in before.columns
                    for b, a in [(before[m], after[m])])

    table = compare_groups(before, after, args.alpha)
    recs = [recommendations(side.db, out / f"report-{side.name}{tag}") for side in sides]
    same, diff_tasks = same_recommendations(*recs)
    lines = summary(table, args.alpha, same, diff_tasks)
    header = (f"Reduced study: {len(cells):,} of the paper preset's {len(full.cells):,} cells "
              f"x {args.trials} trials, the campaign's seeds (the same on both sides), "
              f"{len(before):,} trials per side; before: commit {sha[:7]}, after: code "
              f"{code}. Means with 95 % t intervals per task, model level and "
              f"metric; Welch's t test, Holm's correction over all tests. "
              f"{identical} of {len(metric_columns(after))} metrics are equal trial by trial.")
    log("")
    log(header)
    log("")
    log(plain(comparison_rows(table)))
    for side, rec in zip(sides, recs):
        log("")
        log(f"recommendation, {side.name} ({side.label}):")
        log(plain(recommendation_rows(rec)))
    log("")
    for line in lines:
        log(line)
    if args.out_md is not None:
        md = [f"### Statistical equivalence with commit {sha[:7]} (issue 23)", "",
              "Written by `benchmarks/equivalence.py"
              + (f" --every {args.every}" if args.every > 1 else "")
              + (f" --trials {args.trials}" if args.trials != 2 else "") + "`. " + header, "",
              *[f"- {line}" for line in lines], "",
              "Recommendation before (the project's analysis, docs/model.md section 7.1):", "",
              markdown(recommendation_rows(recs[0])), "",
              "Recommendation after:", "", markdown(recommendation_rows(recs[1])), "",
              "Every group:", "", markdown(comparison_rows(table)), ""]
        args.out_md.write_text("\n".join(md))
        log(f"Markdown written to {args.out_md}")
    return 0 if differences(table) == 0 and same else 1


if __name__ == "__main__":
    sys.exit(main())
