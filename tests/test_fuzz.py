"""Fuzzing the command line: random argument vectors, campaign files, CSVs and databases.

Whatever the input, a command exits 0 or 2, never with a traceback, never hangs past a bound,
leaves no file behind in the working directory when it refuses (exit 2), and prints no NaN when
it succeeds. Every command runs in this process (``swarmcomm.cli.main``), in a fresh folder.
"""

from __future__ import annotations

import contextlib
import io
import os
import signal
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from swarmcomm.cli import main

GOLDEN = Path(__file__).parent / "data" / "golden.sqlite"

#: Seconds any one command may take before the test calls it a hang.
BOUND = 60

#: Values that break naive parsers: signs, zero, huge, non-finite, text, empty, 2**63.
NASTY = ["-1", "0", "1", "3", "0.5", "50", "1e9", "1e308", "-1e308", "inf", "-inf", "nan",
         "abc", "", "9223372036854775808", "1e-320", "[1]", "{a: 1}", "None", "true"]

SIMULATE = ["--model", "--seed", "--N", "--r-r", "--r-o", "--r-a", "--width", "--height",
            "--speed", "--noise-sigma", "--max-turn", "--n-top", "--d-vis", "--d-met",
            "--phi", "--p-drop", "--metric-stride", "--body-radius", "--N-o", "--N-t",
            "--p-i", "--g", "--s", "--goal-radius", "--rigid-bodies", "--swarming",
            "--contact-sweeps", "--at", "--bogus", "--n_top"]
TASKS = ["flock", "targets", "goal", "rally", "disperse", "avoid", "follow", "nosuch"]


class Hang(Exception):
    pass


def _alarm(signum, frame):
    raise Hang(f"a command ran longer than {BOUND} s")


def run(argv: list[str], cwd: Path) -> tuple[int, str, str]:
    """(exit code, stdout, stderr) of ``swarmcomm argv`` run in ``cwd``; raises on a hang."""
    out, err = io.StringIO(), io.StringIO()
    old = os.getcwd()
    previous = signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(BOUND)
    try:
        os.chdir(cwd)
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = main(argv)
            except SystemExit as exc:  # argparse's usage errors
                code = exc.code if isinstance(exc.code, int) else 2
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)
        os.chdir(old)
    return code, out.getvalue(), err.getvalue()


def check(argv: list[str], folder: Path, allowed=(0, 2)) -> int:
    before = set(folder.iterdir())
    code, out, err = run(argv, folder)
    assert code in allowed, (argv, code, err[-2000:])
    assert "Traceback" not in err and "Traceback" not in out, (argv, err[-2000:])
    if code == 2:
        left = set(folder.iterdir()) - before
        assert not left, (argv, sorted(p.name for p in left))
        assert err.strip(), argv  # it said why
    else:
        assert "NaN" not in out, (argv, out[-2000:])
    return code


def _folder(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("fuzz")


SETTINGS = settings(max_examples=60, deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.function_scoped_fixture,
                                           HealthCheck.too_slow])


@SETTINGS
@given(task=st.sampled_from(TASKS + [None]),
       options=st.lists(st.tuples(st.sampled_from(SIMULATE), st.sampled_from(NASTY)),
                        max_size=4),
       json=st.booleans())
def test_random_simulate_arguments(tmp_path_factory, task, options, json):
    argv = ["simulate"] + ([task] if task else [])
    for name, value in options:
        argv += [name, value]
    argv += ["--steps", "3", "--N", "12"] if not any(n == "--N" for n, _ in options) else \
        ["--steps", "3"]
    if json:
        argv.append("--json")
    check(argv, _folder(tmp_path_factory))


@SETTINGS
@given(command=st.sampled_from([["export"], ["analyze"], ["campaign", "status"],
                                ["campaign", "plan"], ["figure", "series"], ["network"]]),
       words=st.lists(st.sampled_from(NASTY + ["--out", "--format", "--db", "--metrics",
                                               "--alpha", "--n-top", "csv", "parquet",
                                               "paper", "x.csv", "out/", "--series"]),
                      max_size=5))
def test_random_arguments_of_the_reading_commands(tmp_path_factory, command, words):
    check(command + words, _folder(tmp_path_factory))


def _campaign_documents():
    scalars = st.sampled_from([0, 1, -1, 3, 2**63, 1.5, float("inf"), "x", "", None, True,
                               [1, 2], {"a": 1}])
    levels = st.one_of(st.lists(st.sampled_from([10, 12, 20, 0, -5, "a", None, 1e9]),
                                max_size=3), scalars)
    factors = st.dictionaries(st.sampled_from(["N", "r_r", "r_o", "speed", "N_o", "bogus",
                                               "model", "steps", "p_drop"]), levels,
                              max_size=3)
    task = st.one_of(st.none(), st.fixed_dictionaries(
        {}, optional={"steps": scalars, "factors": factors, "fixed": factors}), scalars)
    return st.fixed_dictionaries({}, optional={
        "name": scalars, "seed": scalars, "trials": scalars, "batch_size": scalars,
        "tasks": st.one_of(st.dictionaries(st.sampled_from(TASKS), task, max_size=2),
                           st.lists(st.sampled_from(TASKS), max_size=3), scalars),
        "models": st.one_of(st.lists(st.sampled_from(
            ["metric", "visual", "nosuch", {"topological": {"n_top": [3, 0]}}, 5]),
            max_size=3), scalars),
        "common": st.one_of(st.fixed_dictionaries({}, optional={"factors": factors,
                                                              "fixed": factors}), scalars),
        "series": scalars, "plugins": st.one_of(st.lists(st.sampled_from(["os", "nosuch.mod",
                                                                        ""]), max_size=2),
                                                scalars),
        "unknown": scalars,
    })


@SETTINGS
@given(doc=_campaign_documents(), mutate=st.sampled_from(["none", "truncate", "tab",
                                                         "duplicate", "alias"]))
def test_random_campaign_files(tmp_path_factory, doc, mutate):
    folder = _folder(tmp_path_factory)
    text = yaml.safe_dump(doc, sort_keys=False)
    if mutate == "truncate":
        text = text[: len(text) // 2]
    elif mutate == "tab":
        text = text.replace("  ", "\t", 1)
    elif mutate == "duplicate":
        text += text.splitlines()[0] + "\n" if text.strip() else "a: 1\na: 2\n"
    elif mutate == "alias":
        text = "x: &x [1, 2, 3]\ny: [*x, *x]\n" + text
    path = folder.parent / f"{folder.name}.yaml"  # outside the watched folder
    path.write_text(text)
    check(["campaign", "plan", str(path)], folder)


@settings(max_examples=40, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(rows=st.lists(st.lists(st.sampled_from(NASTY + ["x", "y", "heading", "1,2", "\x00",
                                                       "\ufeffx", '"', "10", "20"]),
                              min_size=0, max_size=4), max_size=6),
       header=st.booleans(), model=st.sampled_from(["metric", "topological", "visual"]))
def test_random_csv_files(tmp_path_factory, rows, header, model):
    folder = _folder(tmp_path_factory)
    lines = (["x,y,heading"] if header else []) + [",".join(r) for r in rows]
    path = folder.parent / f"{folder.name}.csv"
    path.write_text("\n".join(lines) + "\n")
    check(["network", str(path), "--model", model], folder)


DAMAGED = st.one_of(st.binary(max_size=4096),
                    st.builds(lambda k, b: (k, b), st.integers(0, 200_000), st.binary(
                        min_size=1, max_size=64)))


@settings(max_examples=20, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=DAMAGED, command=st.sampled_from([["campaign", "status"],
                                              ["export", "--out", "x.csv"]]))
def test_random_bytes_as_a_database(tmp_path_factory, data, command):
    _damaged_database(tmp_path_factory, data, command)


# A database that survives its damage gets a report: one metric at a low resolution keeps
# each example to seconds (the reading of the database is what is fuzzed).
@settings(max_examples=10, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=DAMAGED)
def test_random_bytes_as_a_database_to_analyze(tmp_path_factory, data):
    _damaged_database(tmp_path_factory, data, ["analyze", "--out", "rep", "--metrics", "PF",
                                                "--dpi", "40"])


def _damaged_database(tmp_path_factory, data, command):
    folder = _folder(tmp_path_factory)
    db = folder.parent / f"{folder.name}.sqlite"
    if isinstance(data, tuple):  # a real database with bytes overwritten somewhere
        offset, patch = data
        raw = bytearray(GOLDEN.read_bytes())
        offset %= len(raw)
        raw[offset:offset + len(patch)] = patch
        db.write_bytes(bytes(raw[:len(GOLDEN.read_bytes())]))
    else:
        db.write_bytes(data)
    argv = command[:1] + ([command[1]] if command[0] == "campaign" else []) + [str(db)]
    argv += command[1:] if command[0] != "campaign" else []
    code = check(argv, folder)
    if code == 0:  # an overwrite that spared every page read: the output is whole
        assert command[0] != "export" or (folder / "x.csv").stat().st_size > 0


@pytest.mark.parametrize("argv", [["--version"], ["-h"], ["simulate", "-h"]])
def test_help_and_version_exit_0(tmp_path, argv):
    assert check(argv, tmp_path) == 0


# ----------------------------------------------------------------------------- output paths
#: Output paths a hostile user gives: the input itself (by name, link or hard link), its
#: companions, links to files, to nothing and to devices, FIFOs, folders, missing or file
#: folders, /proc and /sys, empty and odd names.
OUTPUT_KINDS = ["input", "input-wal", "input-link", "input-hardlink", "series-folder",
                "link-to-file", "dangling-link", "link-to-fifo", "link-to-null", "fifo",
                "/dev/null", "folder", "missing-folder", "file-as-folder", "/proc", "/sys",
                "empty", "existing-file", "new-file", "-", " ", "link-to-stdout", "/dev/stdout",
                "/proc/self/fd/1"]
OUTPUT_COMMANDS = {
    "export": (["export", "{db}", "--format", "csv", "--out"], ".csv"),
    "export-parquet": (["export", "{db}", "--format", "parquet", "--out"], ".parquet"),
    "network": (["network", "{csv}", "--out"], ".csv"),
    "render": (["simulate", "--steps", "2", "--N", "6", "--render"], ".png"),
    "save": (["simulate", "--steps", "2", "--N", "6", "--save"], ".parquet"),
    "view": (["view", "--N", "6", "--steps", "2", "--out"], ".html"),
    "figure-series": (["figure", "series", "{db}", "--out"], ".png"),
}


def _output_path(kind: str, folder: Path, suffix: str, db: Path) -> str:
    """Make what ``kind`` names inside ``folder`` and return the path to give."""
    if kind == "input":
        return str(db)
    if kind == "input-wal":
        (folder / f"{db.name}-wal").write_bytes(b"")
        return str(folder / f"{db.name}-wal")
    if kind == "input-link":
        (folder / f"l{suffix}").symlink_to(db)
        return str(folder / f"l{suffix}")
    if kind == "input-hardlink":
        os.link(db, folder / f"h{suffix}")
        return str(folder / f"h{suffix}")
    if kind == "series-folder":
        (folder / f"{db.name}.series").mkdir(exist_ok=True)
        return str(folder / f"{db.name}.series" / f"p{suffix}")
    if kind == "link-to-file":
        (folder / f"t{suffix}").write_text("old")
        (folder / f"l{suffix}").symlink_to(f"t{suffix}")
        return str(folder / f"l{suffix}")
    if kind == "dangling-link":
        (folder / f"l{suffix}").symlink_to(f"nothing{suffix}")
        return str(folder / f"l{suffix}")
    if kind == "link-to-fifo":
        os.mkfifo(folder / "pipe")
        (folder / f"l{suffix}").symlink_to("pipe")
        return str(folder / f"l{suffix}")
    if kind == "link-to-stdout":
        (folder / f"l{suffix}").symlink_to("/dev/stdout")
        return str(folder / f"l{suffix}")
    if kind == "link-to-null":
        (folder / f"l{suffix}").symlink_to("/dev/null")
        return str(folder / f"l{suffix}")
    if kind == "fifo":
        os.mkfifo(folder / f"f{suffix}")
        return str(folder / f"f{suffix}")
    if kind == "folder":
        (folder / f"d{suffix}").mkdir()
        return str(folder / f"d{suffix}")
    if kind == "missing-folder":
        return str(folder / "missing" / f"x{suffix}")
    if kind == "file-as-folder":
        (folder / "file.txt").write_text("x")
        return str(folder / "file.txt" / f"x{suffix}")
    if kind in ("/proc", "/sys"):
        return f"{kind}/swarmcomm-fuzz{suffix}"
    if kind == "empty":
        return ""
    if kind == "existing-file":
        (folder / f"e{suffix}").write_text("old")
        return str(folder / f"e{suffix}")
    if kind == "new-file":
        return str(folder / f"n{suffix}")
    return kind  # "-", " ", "/dev/null": as they are


def _listing(folder: Path) -> dict[str, tuple[int, str]]:
    """Every entry below ``folder``: its type and, for a file, its content's digest."""
    import hashlib
    import stat as st

    out = {}
    for p in sorted(folder.rglob("*")):
        mode = os.lstat(p).st_mode
        digest = hashlib.sha256(p.read_bytes()).hexdigest() if st.S_ISREG(mode) else ""
        out[str(p.relative_to(folder))] = (st.S_IFMT(mode), digest)
    return out


@settings(max_examples=60, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(kind=st.sampled_from(OUTPUT_KINDS), command=st.sampled_from(sorted(OUTPUT_COMMANDS)))
def test_random_output_paths_never_destroy_anything(tmp_path_factory, kind, command):
    import shutil
    import stat as st

    from swarmcomm.files import is_temporary

    base = tmp_path_factory.mktemp("outputs")
    inputs = base / "inputs"
    inputs.mkdir()
    db = inputs / "X.sqlite"
    shutil.copy(GOLDEN, db)
    (inputs / "tracks.csv").write_text("x,y,heading\n0,0,0\n10,0,0\n")
    words, suffix = OUTPUT_COMMANDS[command]
    argv = [w.format(db=db, csv=inputs / "tracks.csv") for w in words]
    target = _output_path(kind, inputs, suffix, db)
    before = _listing(inputs)
    work = base / "work"  # the current folder: nothing may appear there on a refusal
    work.mkdir()
    code, out, err = run(argv + [target], work)
    assert code in (0, 2), (argv, target, code, err[-2000:])
    assert "Traceback" not in err, (argv, target, err[-2000:])
    after = _listing(inputs)
    assert not [p for p in after if is_temporary(Path(p).name)], after  # nothing left over
    for name, (kind_before, digest) in before.items():
        assert name in after, (target, name)  # nothing removed: links, FIFOs, folders stay
        assert after[name][0] == kind_before, (target, name)  # a link is still a link
        if name in ("X.sqlite", "tracks.csv"):
            assert after[name][1] == digest, (target, name)  # the inputs are untouched
    if code == 2:
        assert err.strip() and len(err.strip().splitlines()) == 1, err
        assert after == before and not list(work.iterdir())
    else:
        written = Path(os.path.realpath(target)) if target not in ("-",) else None
        if written is not None and target.strip():
            assert st.S_ISREG(os.stat(written).st_mode), target


@settings(max_examples=25, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(plugins=st.lists(st.sampled_from(["fuzz_marker_plugin", "os", "nosuch.mod", "json",
                                         "fuzz_marker_plugin.sub", "yaml"]), max_size=3),
       models=st.lists(st.sampled_from(["metric", "nearest1", "visual"]), min_size=1,
                       max_size=2),
       task=st.sampled_from(["flock", "drift", "goal+drift"]))
def test_planning_a_campaign_never_imports_its_plugins(tmp_path_factory, plugins, models, task):
    # The folder a downloaded campaign file is planned in, on the import path as under
    # ``python -m``: a plugin there must never run (README, security notes).
    import sys

    folder = _folder(tmp_path_factory)
    marker = folder.parent / f"{folder.name}.marker"
    (folder / "fuzz_marker_plugin.py").write_text(f"open({str(marker)!r}, 'w').close()\n")
    doc = {"plugins": plugins, "tasks": {task: {"fixed": {"N": 12}}}, "models": models}
    path = folder.parent / f"{folder.name}.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    sys.path.insert(0, str(folder))
    try:
        check(["campaign", "plan", str(path)], folder)
        check(["campaign", "plan", str(path), "--json"], folder)
    finally:
        sys.path.remove(str(folder))
        sys.modules.pop("fuzz_marker_plugin", None)
    assert not marker.exists()


# ----------------------------------------------------------------------------- damaged values
def _stored_columns() -> list[tuple[str, str]]:
    """(table, column) of every column of the golden database's campaign, cells, trials and
    runs tables (read with ``immutable=1``: nothing is created beside the test data)."""
    import sqlite3

    with contextlib.closing(sqlite3.connect(f"{GOLDEN.resolve().as_uri()}?immutable=1",
                                            uri=True)) as conn:
        return [(table, r[1]) for table in ("campaign", "cells", "trials", "runs")
                for r in conn.execute(f"PRAGMA table_info({table})")]


#: A text that is not UTF-8, written by SQL (Python cannot pass one).
NOT_UTF8 = "<not utf-8>"
#: Values of the wrong storage class or form for some column: text, numbers, JSON that is
#: not the expected JSON, blobs, NULL.
WRONG = ["abc", "", "{", "[", "[1]", '{"a": 1}', '["nosuch"]', '["N", "N"]', "null", "1.5",
         "-1", "done ", 1.5, -1, 0, 2**63 - 1, float("inf"), b"", b"\x00\xff", None, NOT_UTF8]


def _write_wrong_value(db: Path, table: str, column: str, row: int, value) -> None:
    """Write ``value`` into one row of ``table.column``, past CHECK constraints and, by
    rewriting the schema as a damaged page would, NOT NULL."""
    import sqlite3

    for attempt in range(2):
        with contextlib.closing(sqlite3.connect(db)) as conn:
            conn.execute("PRAGMA ignore_check_constraints = ON")
            rowids = [r[0] for r in conn.execute(f"SELECT rowid FROM {table} ORDER BY rowid")]
            target = rowids[row % len(rowids)]
            expr, params = ("CAST(X'FF80' AS TEXT)", ()) if value == NOT_UTF8 else ("?", (value,))
            try:
                conn.execute(f'UPDATE {table} SET "{column}" = {expr} WHERE rowid = ?',
                             (*params, target))
                conn.commit()
                return
            except sqlite3.IntegrityError as err:
                if "NOT NULL" not in str(err) or attempt:
                    value = -1  # an INTEGER PRIMARY KEY holds integers only
                    continue
                conn.execute("PRAGMA writable_schema = ON")
                conn.execute("UPDATE sqlite_master SET sql = replace(sql, ' NOT NULL', '') "
                             "WHERE name = ?", (table,))
                conn.commit()
    with contextlib.closing(sqlite3.connect(db)) as conn:
        conn.execute(f'UPDATE {table} SET "{column}" = ? WHERE rowid = (SELECT MIN(rowid) '
                     f'FROM {table})', (value,))
        conn.commit()


# The real database with one value made wrong, in any column of any table: a reading command
# refuses it (exit 2, one line, nothing written) or reads it whole; it never leaves a -wal or
# -shm beside it.
@settings(max_examples=80, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(column=st.sampled_from(_stored_columns()), value=st.sampled_from(WRONG),
       row=st.integers(0, 10**6),
       command=st.sampled_from([["campaign", "status", "{db}", "--failed"],
                                ["export", "{db}", "--out", "x.csv"],
                                ["analyze", "{db}", "--out", "rep", "--metrics", "PF",
                                 "--dpi", "40"]]))
def test_wrong_values_in_every_stored_column(tmp_path_factory, column, value, row, command):
    import shutil

    from hypothesis import event

    folder = _folder(tmp_path_factory)
    db = folder.parent / f"{folder.name}.sqlite"
    shutil.copy(GOLDEN, db)
    _write_wrong_value(db, *column, row, value)
    code = check([a.format(db=db) for a in command], folder)
    assert not db.with_name(db.name + "-wal").exists()
    assert not db.with_name(db.name + "-shm").exists()
    event(f"{command[0]} exit {code}")


# ----------------------------------------------------------------------------- bounds (issue 22)
#: Every option that takes a count, size or real outside a configuration field, and the task
#: factors and lengths with geometric bounds: each gets NASTY values.
BOUNDED_SIMULATE = ["--wall-margin", "--start-spacing", "--body-radius", "--N-t",
                    "--detect-radius", "--g", "--reach-radius", "--pack-spacing", "--N-o",
                    "--goal-radius", "--predator-start", "--leader-speed", "--wander-sigma"]
BOUNDED_TASKS = ["targets", "rally", "disperse", "goal", "avoid", "follow", "goal+rally"]


def _exit_event(code: int) -> None:
    """Count the exit codes (--hypothesis-show-statistics): both kinds must occur."""
    from hypothesis import event

    event(f"exit {code}")


@SETTINGS
@given(task=st.sampled_from(BOUNDED_TASKS),
       options=st.lists(st.tuples(st.sampled_from(BOUNDED_SIMULATE), st.sampled_from(NASTY)),
                        min_size=1, max_size=3),
       set_name=st.sampled_from([None, "task", "seed", "model", "N_t", "g"]))
def test_random_bounded_simulate_values(tmp_path_factory, task, options, set_name):
    argv = ["simulate", task, "--steps", "3", "--N", "12"]
    for name, value in options:
        argv += [name, value]
    if set_name is not None:
        argv += ["--set", f"{set_name}=3"]
    _exit_event(check(argv, _folder(tmp_path_factory)))


@settings(max_examples=30, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(options=st.lists(st.tuples(st.sampled_from(["--seconds", "--sizes", "--every",
                                                   "--workers", "--trials"]),
                                  st.sampled_from(NASTY)), min_size=1, max_size=3),
       campaign=st.booleans())
def test_random_bench_options(tmp_path_factory, options, campaign):
    import swarmcomm.bench as bench

    # The options are what is fuzzed: valid ones would start minutes of measurement.
    original = bench.run_bench, bench.campaign_throughput
    bench.run_bench = bench.campaign_throughput = lambda *a, **k: None
    try:
        argv = ["bench", "--models", "metric"] + (["--campaign"] if campaign else [])
        for name, value in options:
            argv += [name, value]
        _exit_event(check(argv, _folder(tmp_path_factory)))
    finally:
        bench.run_bench, bench.campaign_throughput = original


@settings(max_examples=20, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(kind=st.sampled_from(["tasks", "models"]),
       options=st.lists(st.tuples(st.sampled_from(["--at", "--N", "--seed", "--dpi"]),
                                  st.sampled_from(NASTY)), min_size=1, max_size=2))
def test_random_figure_options(tmp_path_factory, kind, options):
    argv = ["figure", kind, "--models", "metric", "--dpi", "30", "--out", "f.png"]
    argv += ["--tasks", "flock"] if kind == "tasks" else []
    for name, value in options:
        argv += [name, value]
    _exit_event(check(argv, _folder(tmp_path_factory)))


@settings(max_examples=40, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(options=st.lists(st.tuples(st.sampled_from(["--d-met", "--d-vis", "--n-top", "--phi",
                                                   "--body-radius"]),
                                  st.sampled_from(NASTY)), min_size=1, max_size=3),
       model=st.sampled_from(["metric", "topological", "visual"]),
       heading=st.sampled_from(["0", "1e308", "-1e7", "3.1"]),
       duplicate=st.booleans())
def test_random_network_options(tmp_path_factory, options, model, heading, duplicate):
    folder = _folder(tmp_path_factory)
    path = folder.parent / f"{folder.name}.csv"
    head = "x,y,heading" + (",y" if duplicate else "")
    rows = [f"0,0,{heading}", "10,0,0"]
    path.write_text("\n".join([head] + [r + (",1" if duplicate else "") for r in rows]) + "\n")
    argv = ["network", str(path), "--model", model]
    for name, value in options:
        argv += [name, value]
    _exit_event(check(argv, folder))


@settings(max_examples=20, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(options=st.lists(st.tuples(st.sampled_from(["--workers", "--trials", "--reference"]),
                                  st.sampled_from(NASTY + ["missing.csv"])), max_size=3),
       scheduler=st.sampled_from(["nonsense://x", "tcp://127.0.0.1:1", "tcp://", "", "x:y:z"]))
def test_random_reproduce_options(tmp_path_factory, options, scheduler):
    # A bad scheduler always: whatever else is valid, no campaign may start.
    argv = ["reproduce", "--out", "study", "--scheduler", scheduler]
    for name, value in options:
        argv += [name, value]
    assert check(argv, _folder(tmp_path_factory)) == 2
