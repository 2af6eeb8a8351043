"""simulate --save: a trial's trajectory as Parquet or NetCDF, with what produced it."""

import json
import sys

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest
from scipy.io import netcdf_file

from swarmcomm.cli import main
from swarmcomm.configure import make_config
from swarmcomm.errors import ConfigError
from swarmcomm.simulate import simulate_batch
from swarmcomm.trajectory import load_trajectory, save_trajectory, trajectory_frames


def test_round_trip_positions_headings_links(tmp_path):
    cfg = make_config("follow", model="visual", N=15, steps=20)
    r = simulate_batch(cfg, [3], record=trajectory_frames(20))[0]
    out = save_trajectory(r, tmp_path / "t.parquet")
    d = pd.read_parquet(out)
    assert len(d) == 21 * 15 and list(d.columns) == ["t", "agent", "x", "y", "heading",
                                                     "neighbors"]
    for f in (r.frames[0], r.frames[-1]):
        rows = d[d.t == f.t].sort_values("agent")
        np.testing.assert_array_equal(rows[["x", "y"]].to_numpy(), f.pos)
        np.testing.assert_array_equal(rows["heading"].to_numpy(), f.head)
        edges = sorted((i, int(j)) for i, js in zip(rows.agent, rows.neighbors) for j in js)
        assert edges == sorted(map(tuple, f.edges.tolist()))
    meta = json.loads(pq.read_schema(out).metadata[b"swarmcomm"])
    assert (meta["task"], meta["model"], meta["seed"], meta["N"]) == ("follow", "visual", 3, 15)
    assert meta["config"]["N"] == 15 and len(meta["leader"]) == 21
    assert meta["metrics"]["SSTK"] == r.metrics["SSTK"]
    assert not list(tmp_path.glob(".*tmp"))


def test_cli_save_and_bad_paths(tmp_path, capsys):
    out = tmp_path / "run.parquet"
    assert main(["simulate", "goal", "--N", "10", "--steps", "5", "--save", str(out)]) == 0
    assert pd.read_parquet(out).t.max() == 5
    capsys.readouterr()
    assert main(["simulate", "--steps", "5", "--save", str(tmp_path / "x.csv")]) == 2
    assert ".parquet" in capsys.readouterr().err
    assert main(["simulate", "--save", str(tmp_path / "no" / "x.parquet")]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_no_frames_is_a_clear_error(tmp_path):
    r = simulate_batch(make_config("flock", N=5, steps=3), [1])[0]
    with pytest.raises(Exception, match="recorded no frames"):
        save_trajectory(r, tmp_path / "t.parquet")


def _trial(task):
    cfg = make_config(task, model="visual", N=15, steps=20)
    return simulate_batch(cfg, [3], record=trajectory_frames(20))[0]


@pytest.mark.parametrize("task", ["follow", "goal"])
def test_netcdf_round_trip_equals_parquet(tmp_path, task):
    r = _trial(task)
    pq_file = save_trajectory(r, tmp_path / "t.parquet")
    nc_file = save_trajectory(r, tmp_path / "t.nc")
    a, b = load_trajectory(pq_file), load_trajectory(nc_file)
    pd.testing.assert_frame_equal(a.drop(columns="neighbors"), b.drop(columns="neighbors"))
    pd.testing.assert_frame_equal(a.drop(columns="neighbors"), pd.read_parquet(pq_file)
                                  .drop(columns="neighbors"))
    assert [list(x) for x in a.neighbors] == [list(x) for x in b.neighbors]
    assert {x.dtype for x in b.neighbors} == {x.dtype for x in a.neighbors} == {np.dtype(np.int32)}
    stored = pq.read_schema(pq_file).metadata[b"swarmcomm"].decode()
    with netcdf_file(nc_file, "r", mmap=False) as nc:
        assert nc.swarmcomm.decode() == stored
    assert a.attrs["swarmcomm_json"] == b.attrs["swarmcomm_json"] == stored
    meta = b.attrs["swarmcomm"]
    assert (meta["task"], meta["seed"], meta["N"]) == (task, 3, 15)
    assert (meta["leader"] is not None) == (task == "follow")
    if task == "follow":
        assert len(meta["leader"]) == 21 and max(max(x, default=0) for x in b.neighbors) == 15
    assert not list(tmp_path.glob(".*"))


def test_netcdf_layout(tmp_path):
    r = _trial("follow")
    out = save_trajectory(r, tmp_path / "t.nc")
    with netcdf_file(out, "r", mmap=False) as nc:
        n_links = sum(len(f.edges) for f in r.frames)
        assert nc.dimensions == {"time": 21, "agent": 15, "link": n_links, "time_plus_1": 22}
        v = nc.variables
        assert {k: (v[k].dimensions, v[k].data.dtype.str[1:]) for k in v} == {
            "t": (("time",), "i4"), "x": (("time", "agent"), "f8"),
            "y": (("time", "agent"), "f8"), "heading": (("time", "agent"), "f8"),
            "link_offset": (("time_plus_1",), "i4"),
            "link_source": (("link",), "i4"), "link_target": (("link",), "i4")}
        assert (v["x"].units, v["y"].units, v["heading"].units) == (b"px", b"px", b"rad")
        assert (nc.task, nc.model, nc.seed) == (b"follow", b"visual", b"3")
        assert nc.Conventions == b"CF-1.8" and b"follow" in nc.title
        assert json.loads(nc.swarmcomm)["config"]["N"] == 15
        np.testing.assert_array_equal(v["t"][:], np.arange(21))
        off = v["link_offset"][:]
        assert off[0] == 0 and off[-1] == n_links and np.all(np.diff(off) >= 0)
        frame = r.frames[7]
        k = slice(off[frame.t], off[frame.t + 1])
        assert sorted(zip(v["link_source"][k].tolist(), v["link_target"][k].tolist())) == \
            sorted(map(tuple, frame.edges.tolist()))
        np.testing.assert_array_equal(v["x"][frame.t], frame.pos[:, 0])
        np.testing.assert_array_equal(v["heading"][frame.t], frame.head)


def test_cli_save_netcdf_and_bad_suffix(tmp_path, capsys, monkeypatch):
    out = tmp_path / "run.nc"
    assert main(["simulate", "goal", "--N", "10", "--steps", "5", "--save", str(out)]) == 0
    assert load_trajectory(out).t.max() == 5
    capsys.readouterr()
    def no_trial(*args, **kwargs):
        raise AssertionError("the trial ran before --save was checked")

    monkeypatch.setattr(sys.modules["swarmcomm.simulate"], "simulate_batch", no_trial)
    for name in ("x.netcdf", "x.nc4", "x"):
        assert main(["simulate", "--steps", "5", "--save", str(tmp_path / name)]) == 2
        err = capsys.readouterr().err
        assert ".parquet or .nc" in err and err.count("\n") <= 2
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.nc"]
    with pytest.raises(ConfigError, match=".parquet or .nc"):
        load_trajectory(tmp_path / "x.csv")
