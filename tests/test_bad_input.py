"""Bad input of every kind gets one message naming the problem, exit code 2, nothing
half-written and no traceback, before any expensive allocation or the first trial (issue 22).

Every command runs in this process through the fuzz suite's helpers (``check``: exit 0 or 2, no
traceback, no file left on exit 2, a message said); each case here must exit 2 and name what
is wrong.
"""

from __future__ import annotations

import socket
import subprocess
import sys
from pathlib import Path

import pytest

from swarmcomm import bounds
from swarmcomm.analysis.write import Heading, Para, Table, render_markdown
from tests.test_fuzz import check, run


def refused(argv: list[str], folder: Path, *needles: str) -> str:
    """Run ``argv`` in ``folder``: exit 2, no traceback, nothing left behind, nothing on
    standard output, and one message that names each of ``needles``; the message."""
    before = set(folder.iterdir())
    code, out, err = run(argv, folder)
    assert code == 2, (argv, code, err[-2000:])
    assert "Traceback" not in err + out, (argv, err[-2000:])
    assert set(folder.iterdir()) == before, (argv, sorted(p.name for p in folder.iterdir()))
    assert not out.strip(), (argv, out[-2000:])  # refused before any output
    lines = [ln for ln in err.strip().splitlines() if not ln.startswith("swarmcomm: compiling")]
    assert len(lines) == 1 and lines[0].startswith("swarmcomm: error: "), (argv, err)
    for needle in needles:
        assert needle in lines[0], (argv, lines[0])
    return lines[0]


def free_port() -> int:
    """A port on 127.0.0.1 that nothing listens on (bound, then released)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def little_memory(monkeypatch):
    """This machine has 4 GiB available: memory refusals do not depend on the test machine."""
    monkeypatch.setattr(bounds, "available_memory", lambda: 4 * 2**30)


# ----------------------------------------------------------------------------- simulate --set
@pytest.mark.parametrize("name,hint", [("task", "first argument"), ("seed", "--seed"),
                                       ("model", "--model")])
def test_set_refuses_the_names_that_are_arguments(tmp_path, name, hint):
    refused(["simulate", "--set", f"{name}=goal", "--steps", "3"], tmp_path, name, hint)


# ----------------------------------------------------------------------------- counts
def test_targets_beyond_the_field_bound_are_refused_before_allocating(tmp_path):
    refused(["simulate", "targets", "--N-t", "1000000000", "--steps", "3"], tmp_path, "N_t")


def test_targets_that_do_not_fit_the_arena_are_refused(tmp_path):
    # within N_t's bound, but 9000 targets 10 px apart cover 70 % of the arena
    refused(["simulate", "targets", "--N-t", "9000", "--steps", "3"], tmp_path, "N_t",
            "cannot be placed")


def test_detect_radius_too_large_for_the_arena_is_refused(tmp_path):
    refused(["simulate", "targets", "--detect-radius", "5000", "--steps", "3"], tmp_path,
            "N_t", "do not fit")


@pytest.mark.parametrize("extra,named", [(["--g", "1000000"], "'g'"),
                                         (["--g", "150", "--N", "100"], "g=150"),
                                         (["--g", "500", "--N", "1000"], "g=500"),
                                         (["--reach-radius", "600"], "reach_radius")])
def test_rally_groups_are_checked_before_building(tmp_path, extra, named):
    refused(["simulate", "rally", *extra, "--steps", "3"], tmp_path, named)


@pytest.mark.parametrize("spacing,why", [("0.001", "start disk"), ("100000", "diameter")])
def test_disperse_pack_spacing_must_fit(tmp_path, spacing, why):
    refused(["simulate", "disperse", "--pack-spacing", spacing, "--steps", "3"], tmp_path,
            "pack_spacing", why)


def test_a_combination_checks_each_component(tmp_path):
    refused(["simulate", "goal+rally", "--g", "200", "--steps", "3"], tmp_path,
            "component rally", "g=200")


@pytest.mark.parametrize("option,value", [("--wall-margin", "1e308"), ("--wall-margin", "inf"),
                                          ("--body-radius", "1e308"),
                                          ("--start-spacing", "1e308")])
def test_lengths_have_the_bounds_of_their_fields(tmp_path, option, value):
    refused(["simulate", option, value, "--steps", "3"], tmp_path,
            option[2:].replace("-", "_"))


def test_goal_start_disk_must_fit_within_the_wall_margin(tmp_path):
    # wall_margin 600 px leaves no room for the start disk: was numpy's "high - low < 0"
    refused(["simulate", "goal", "--wall-margin", "600", "--steps", "3"], tmp_path,
            "wall_margin")


# ----------------------------------------------------------------------------- memory
def test_save_that_would_exhaust_memory_is_refused_before_the_trial(tmp_path, little_memory):
    refused(["simulate", "--N", "2000", "--steps", "1000000", "--save", "t.parquet"],
            tmp_path, "memory", "steps")


def test_a_trial_too_large_for_memory_is_refused(tmp_path, little_memory):
    # N = 40000 holds 6 GiB of pairwise distances (the dispersion metric D)
    refused(["simulate", "--N", "40000", "--width", "20000", "--height", "20000",
             "--steps", "3"], tmp_path, "memory", "lower N")


def test_a_campaign_too_large_for_memory_is_refused_before_the_database(tmp_path,
                                                                          little_memory):
    design = tmp_path.parent / f"{tmp_path.name}-big.yaml"
    design.write_text("name: big\ntrials: 32\ntasks:\n  flock: {steps: 10000000}\n"
                      "models: [metric]\n")
    refused(["campaign", "run", str(design), "--db", "r.sqlite", "--workers", "1"],
            tmp_path, "memory", "steps")


# ----------------------------------------------------------------------------- figure
@pytest.mark.parametrize("at", ["1000000000", "-5"])
def test_figure_tasks_at_is_bounded_by_the_rows_trials(tmp_path, at):
    refused(["figure", "tasks", "--at", at, "--out", "t.png"], tmp_path, "at must be")


def test_figure_models_at_is_bounded(tmp_path):
    refused(["figure", "models", "--at", "1000000000", "--out", "m.png"], tmp_path,
            "at must be")


# ----------------------------------------------------------------------------- bench
@pytest.mark.parametrize("argv,named", [
    (["--seconds", "-1"], "--seconds"), (["--seconds", "nan"], "--seconds"),
    (["--seconds", "inf"], "--seconds"), (["--sizes", "-5"], "--sizes"),
    (["--sizes", "9223372036854775808"], "--sizes"),
    (["--campaign", "--every", "0"], "--every"),
    (["--campaign", "--no-models", "--workers", "-1"], "--workers"),
    (["--campaign", "--no-models", "--workers", "100000"], "--workers"),
    (["--campaign", "--no-models", "--trials", "0"], "--trials"),
])
def test_bench_options_are_bounded_before_any_measurement(tmp_path, argv, named):
    refused(["bench", *argv], tmp_path, named)  # nothing printed: no table was started


# ----------------------------------------------------------------------------- network
TRACKS = "x,y,heading\n0,0,0\n10,0,0\n"


@pytest.mark.parametrize("options,named", [
    (["--d-met", "inf"], "d_met"), (["--d-met", "1e308"], "d_met"),
    (["--d-vis", "inf"], "d_vis"), (["--body-radius", "1e308"], "body_radius"),
    (["--model", "topological", "--n-top", "9223372036854775808"], "n_top"),
    (["--model", "topological", "--n-top", "100001"], "n_top"),
])
def test_network_options_have_the_bounds_of_their_fields(tmp_path, options, named):
    tracks = tmp_path.parent / f"{tmp_path.name}.csv"
    tracks.write_text(TRACKS)
    refused(["network", str(tracks), *options], tmp_path, named)


@pytest.mark.parametrize("text,named", [
    ("x,y,heading,x\n0,0,0,1\n10,0,0,2\n", "more than once"),
    ("x,y,heading\n0,0,1e308\n10,0,0\n", "headings"),
    ("x,y,heading\n0,0,0\n1e308,0,0\n", "positions"),
])
def test_network_csv_with_duplicate_columns_or_absurd_values(tmp_path, text, named):
    tracks = tmp_path.parent / f"{tmp_path.name}.csv"
    tracks.write_text(text)
    refused(["network", str(tracks), "--out", "edges.csv"], tmp_path, named)


@pytest.mark.parametrize("command", [["figure", "series"], ["analyze", "--out", "rep"]])
def test_n_top_beyond_int64_is_refused(tmp_path, command):
    golden = Path(__file__).parent / "data" / "golden.sqlite"
    refused([*command, str(golden), "--n-top", "9223372036854775808"], tmp_path,
            "top must be an integer")


# ----------------------------------------------------------------------------- reproduce
def test_reproduce_checks_the_reference_before_the_first_trial(tmp_path):
    refused(["reproduce", "--trials", "1", "--reference", "missing.csv", "--out", "study"],
            tmp_path, "missing.csv")
    assert not (tmp_path / "study").exists()


def test_reproduce_checks_a_reference_that_does_not_parse(tmp_path):
    (tmp_path.parent / f"{tmp_path.name}-ref.csv").write_text("a,b\n1,2\n")
    refused(["reproduce", "--reference", str(tmp_path.parent / f"{tmp_path.name}-ref.csv"),
             "--out", "study"], tmp_path, "lacks column")


@pytest.mark.parametrize("command", [["reproduce", "--out", "study"],
                                     ["campaign", "run", "paper", "--db", "r.sqlite"]])
@pytest.mark.parametrize("address", ["nonsense://x", "127.0.0.1:{port}", "tcp://127.0.0.1:{port}",
                                     "tcp://127.0.0.1:99999", "tcp://"])
def test_a_bad_scheduler_is_refused_at_once_and_leaves_nothing(tmp_path, command, address):
    refused([*command, "--scheduler", address.format(port=free_port())], tmp_path,
            "scheduler")


def test_a_server_that_is_no_scheduler_is_refused_within_the_probe_timeout(tmp_path,
                                                                           monkeypatch):
    # It accepts the connection and never answers: the client's handshake waited for ever.
    from swarmcomm.campaign import backends

    monkeypatch.setattr(backends, "DASK_PROBE_TIMEOUT", 0.5)
    with socket.socket() as server:
        server.bind(("127.0.0.1", 0))
        server.listen()
        address = f"tcp://127.0.0.1:{server.getsockname()[1]}"
        refused(["campaign", "run", "paper", "--db", "r.sqlite", "--scheduler", address],
                tmp_path, "not answer as a Dask scheduler")


def test_a_bad_scheduler_prints_one_line_and_no_exception_at_exit(tmp_path):
    # A subprocess: "Exception ignored in Client.__del__" came at garbage collection and exit.
    r = subprocess.run([sys.executable, "-m", "swarmcomm", "reproduce", "--scheduler",
                        "nonsense://x"], cwd=tmp_path, capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 2, r.stderr
    assert "Exception ignored" not in r.stderr and "Traceback" not in r.stderr, r.stderr
    assert r.stderr.strip().count("\n") == 0 and "nonsense" in r.stderr
    assert not (tmp_path / "study").exists()


@pytest.mark.parametrize("argv,named", [(["--workers", "9223372036854775808"], "--workers"),
                                        (["--workers", "100000"], "--workers")])
def test_reproduce_and_run_bound_the_workers(tmp_path, argv, named):
    refused(["reproduce", "--out", "study", *argv], tmp_path, named)
    refused(["campaign", "run", "paper", "--db", "r.sqlite", *argv], tmp_path, named)


# ----------------------------------------------------------------------------- names
def test_markdown_makes_html_in_names_inert():
    import pandas as pd

    name = "<script>alert(1)</script>"
    md = render_markdown([Heading(1, f"campaign {name}"), Para(f"Campaign: {name}; p < 0.05"),
                          Table(pd.DataFrame({"task": [name], "<b>model</b>": ["<!-- x"]}))])
    assert "<script" not in md and "</script" not in md and "<b>" not in md
    assert "<!--" not in md
    assert "&lt;script>alert(1)&lt;/script>" in md
    assert "p < 0.05" in md  # a comparison is no tag: left as written


def test_a_campaign_named_like_html_is_inert_in_both_reports(tmp_path):
    design = tmp_path.parent / f"{tmp_path.name}-xss.yaml"
    design.write_text('name: "<script>alert(1)</script>"\ntrials: 2\ncommon:\n  fixed: {N: 10}\n'
                      "tasks:\n  flock: {steps: 5}\nmodels: [metric, visual]\n")
    assert check(["campaign", "run", str(design), "--db", "r.sqlite", "--workers", "0",
                  "--no-progress"], tmp_path) == 0
    assert check(["analyze", "r.sqlite", "--out", "rep", "--metrics", "POL", "--dpi", "40"],
                 tmp_path) == 0
    for page in ("report.md", "report.html"):
        text = (tmp_path / "rep" / page).read_text()
        assert "<script>alert" not in text, page
        assert "alert(1)" in text, page
