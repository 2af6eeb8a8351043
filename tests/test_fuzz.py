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
