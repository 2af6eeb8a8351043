import json
import subprocess
import sys

import numpy as np
import pytest

from swarmcomm.cli import main


def run(*args):
    return subprocess.run([sys.executable, "-m", "swarmcomm.cli", *args], capture_output=True,
                          text=True, timeout=300)


def test_simulate_json(capsys):
    assert main(["simulate", "--model", "visual", "--N", "40", "--steps", "30", "--seed", "1",
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["model"] == "visual" and out["N"] == 40 and out["steps"] == 30
    for key in ("NCC", "SCC", "I", "D"):
        assert key in out


@pytest.mark.parametrize("task,extra", [("targets", ["--N-o", "3", "--N-t", "5"]),
                                        ("rally", ["--p-i", "0.24", "--g", "2"]),
                                        ("follow", [])])
def test_simulate_tasks(task, extra, capsys):
    assert main(["simulate", task, "--model", "topological", "--n-top", "5", "--N", "30",
                 "--steps", "20", "--json", *extra]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["task"] == task


@pytest.mark.parametrize("args,needle", [
    (["simulate", "--N", "0"], "'N'"),
    (["simulate", "--r-r", "-3"], "'r_r'"),
    (["simulate", "--model", "nope"], "unknown communication model"),
    (["simulate", "nope"], "unknown task"),
    (["simulate", "goal", "--N-t", "4"], "N_t"),
    (["network", "missing.csv"], "no such file"),
])
def test_bad_input_exit_2(args, needle):
    r = run(*args)
    assert r.returncode == 2, r.stderr
    assert needle in r.stderr
    assert r.stderr.count("error") == 1


def test_unknown_option_exit_2():
    r = run("simulate", "--bogus-field", "3")
    assert r.returncode == 2


def test_network_csv(tmp_path):
    rng = np.random.default_rng(1)
    pos = rng.uniform(0, 100, (25, 2))
    head = rng.uniform(-np.pi, np.pi, 25)
    src = tmp_path / "tracks.csv"
    src.write_text("x,y,heading\n" + "\n".join(f"{x},{y},{h}" for (x, y), h in zip(pos, head)))
    out = tmp_path / "edges.csv"
    assert main(["network", str(src), "--model", "visual", "--out", str(out)]) == 0
    lines = out.read_text().strip().splitlines()
    assert lines[0] == "i,j"
    edges = {tuple(map(int, line.split(","))) for line in lines[1:]}
    from swarmcomm import neighbor_graph

    A = neighbor_graph("visual", pos, head)
    assert edges == set(zip(*A.nonzero()))


def test_network_missing_column(tmp_path):
    src = tmp_path / "bad.csv"
    src.write_text("x,y\n1,2\n")
    r = run("network", str(src))
    assert r.returncode == 2 and "heading" in r.stderr


def test_did_you_mean_and_underscore_options(capsys):
    assert main(["simulate", "--model", "visul", "--steps", "3"]) == 2
    assert "did you mean 'visual'?" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exit_:
        main(["simulate", "--n-topp", "5", "--steps", "3"])
    assert exit_.value.code == 2
    assert "did you mean --n-top?" in capsys.readouterr().err
    # an option of another command is not suggested as itself: the suggestions are the
    # options of the command given
    with pytest.raises(SystemExit):
        main(["analyze", "x.sqlite", "--no-figures"])
    err = capsys.readouterr().err
    assert "unrecognized arguments: --no-figures" in err and "did you mean" not in err
    assert main(["simulate", "--model", "topological", "--n_top", "5", "--N", "10",
                 "--steps", "3", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["model"] == "topological"


def test_unknown_plugin_exits_2(capsys):
    assert main(["simulate", "--plugin", "no_such_module_here"]) == 2
    assert "no_such_module_here" in capsys.readouterr().err


@pytest.mark.parametrize("args, named", [
    (["--width", "inf"], "width"),          # used to reach the kernels (negative dimensions)
    (["--noise-sigma", "inf"], "noise_sigma"),  # used to give NaN positions, exit 0
    (["--phi", "nan"], "phi"),
    (["--seed", "-1"], "seed"),             # used to end in a traceback
    (["--seed", str(2**63)], "seed"),       # beyond what the results database holds
    (["--speed", "1e300"], "speed"),         # physical upper bounds
    (["--width", "1e200"], "width"),
    (["goal", "--goal-radius", "inf"], "goal_radius"),  # a task's own parameter
])
def test_non_finite_fields_and_bad_seeds_are_one_line_and_exit_2(args, named):
    r = run("simulate", *args, "--steps", "3")
    assert r.returncode == 2
    assert "Traceback" not in r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and named in lines[0], r.stderr


@pytest.mark.parametrize("content, options, named", [
    (b"x,y,heading\n0,0,0\n10,0,0\n", ["--phi", "nan"], "phi"),
    (b"x,y,heading\n0,0,0\n10,0,0\n", ["--model", "topological", "--n-top", "0"], "n_top"),
    (b"x,y,heading\n0,0,0\n10,0,0\n", ["--model", "metric", "--d-met", "-1"], "d_met"),
    (b"x,y,heading\n1e154,0,0\n10,0,0\n", [], "positions"),  # squares overflowed: a crash
    (bytes(range(256)) * 2, [], "CSV"),                        # binary: a traceback
])
def test_network_validates_like_simulate(tmp_path, content, options, named):
    f = tmp_path / "tracks.csv"
    f.write_bytes(content)
    r = run("network", str(f), *options)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and named in lines[0], r.stderr


def test_network_refuses_obstacles_of_absurd_size(tmp_path):
    tracks = tmp_path / "tracks.csv"
    tracks.write_text("x,y,heading\n0,0,0\n10,0,0\n")
    obstacles = tmp_path / "obstacles.csv"
    obstacles.write_text("x,y,radius\n5,5,1e308\n")  # used to crash the visual kernel
    r = run("network", str(tracks), "--obstacles", str(obstacles))
    assert r.returncode == 2 and "obstacles" in r.stderr and "Traceback" not in r.stderr


def test_network_reads_a_csv_with_a_byte_order_mark(tmp_path):
    f = tmp_path / "tracks.csv"
    f.write_bytes(b"\xef\xbb\xbfx,y,heading\n0,0,0\n10,0,0\n")
    r = run("network", str(f), "--model", "metric", "--d-met", "20")
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines() == ["i,j", "0,1", "1,0"]


def test_set_reaches_a_combinations_prefixed_factors(capsys):
    assert main(["simulate", "goal+avoid", "--N", "12", "--steps", "5", "--set",
                 "avoid.weight=0", "--set", "goal.weight=2", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["config"]["avoid.weight"] == 0.0 and out["config"]["goal.weight"] == 2.0
    assert "goal.PR" in out and "avoid.CAUGHT" in out


@pytest.mark.parametrize("item", ["avoid.weight", "=3", "no_such_factor=1"])
def test_bad_set_exits_2(item, capsys):
    assert main(["simulate", "goal+avoid", "--steps", "3", "--set", item]) == 2
    assert "error" in capsys.readouterr().err
