"""Trajectories of one trial: positions, headings and links per iteration, as Parquet or NetCDF.

``simulate --save FILE`` picks the format by the suffix; :func:`load_trajectory` reads either
back into the Parquet file's long table. Both files hold the same numbers and the same
metadata: a JSON object (key or attribute ``swarmcomm``) with the version, task, model, seed,
every configuration field, the obstacles and the leader's track (where there is one), and the
trial's metrics. Links are those of the model (docs/model.md, after Haque et al., IEEE RA-L
2018): the pair (i, j) means node j is in agent i's neighbourhood N_i; node index N is the
follow task's leader.

``.parquet``
    One row per (iteration, agent): ``t``, ``agent`` (int32), ``x``, ``y`` (float64, px),
    ``heading`` (float64, rad) and ``neighbors`` (list of int32: N_i, in the order the model
    gave the links). The schema metadata holds the JSON under ``swarmcomm``. Read it with
    ``pandas.read_parquet`` (metadata: ``pyarrow.parquet.read_schema(path).metadata[b"swarmcomm"]``).

``.nc``
    NetCDF-3 classic (``scipy.io.netcdf_file``; the 64-bit-offset variant only for a file past
    2 GiB), CF-style::

        dimensions:  time = T (recorded iterations), agent = N, link = L (links over all
                     iterations), time_plus_1 = T + 1
        int    t(time)                   iteration                           long_name
        double x(time, agent)            position, px                        units = "px"
        double y(time, agent)            position, px                        units = "px"
        double heading(time, agent)      heading, rad                        units = "rad"
        int    link_offset(time_plus_1)  links of iteration k: link_offset[k]:link_offset[k+1]
        int    link_source(link)         agent i (0 .. N-1)
        int    link_target(link)         node j in N_i (0 .. N; N is the follow task's leader)
        global attributes: title, task, model, seed (text: the classic format has no 64-bit
                     integer), source, references, Conventions = "CF-1.8", swarmcomm (JSON)

    Within an iteration the links are sorted by source, stably, so a source's targets read in
    the Parquet list's order. Integers are int32 (the classic format has none wider): a trial
    of 2**31 links or more is refused (a Parquet list column has the same bound). A trial with
    no link at all has ``link`` of length 0, which NetCDF-3 reads as the unlimited dimension.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from swarmcomm.errors import ConfigError
from swarmcomm.files import atomic_file

__all__ = ["save_trajectory", "load_trajectory", "trajectory_frames", "check_path"]

SUFFIXES = (".parquet", ".nc")
_INT32_MAX = 2**31 - 1


def check_path(path: str | os.PathLike) -> Path:
    """A path a trajectory can be saved to (``.parquet`` or ``.nc`` in an existing folder), or
    :class:`ConfigError` (checked before the trial runs)."""
    out = Path(path)
    if out.suffix.lower() not in SUFFIXES:
        raise ConfigError(f"cannot save a trajectory to {out.name!r}: use a .parquet or .nc "
                          "file", field="save")
    from swarmcomm.files import check_output_path

    check_output_path(out, "save")  # a folder that exists, a regular file, writable
    return out


def trajectory_frames(steps: int) -> list[int]:
    """The iterations to record for a trajectory: every one, 0 to ``steps``."""
    return list(range(int(steps) + 1))


def _json(x: Any) -> Any:
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.generic):
        return x.item()
    return str(x)


class _Trial(NamedTuple):
    """A trial's recorded frames as arrays, shared by both writers.

    ``t`` (T,) int32 iterations; ``pos`` (T, N, 2) float64 px; ``head`` (T, N) float64 rad;
    ``source``, ``target`` (L,) int32 links, sorted by source within each iteration;
    ``offset`` (T + 1,) int64: the links of iteration k are ``offset[k]:offset[k + 1]``;
    ``meta`` the JSON text of the metadata.
    """

    t: np.ndarray
    pos: np.ndarray
    head: np.ndarray
    source: np.ndarray
    target: np.ndarray
    offset: np.ndarray
    meta: str

    @property
    def row_offset(self) -> np.ndarray:
        """(T * N + 1,) int64: the links of row (k, i) of the long table, as CSR offsets."""
        n_t, n = self.head.shape
        step = np.repeat(np.arange(n_t), np.diff(self.offset))
        counts = np.bincount(step * n + self.source, minlength=n_t * n)
        return np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)


def _metadata(result: Any, frames: list[Any], n: int) -> str:
    """The JSON text both formats store: what produced the trial, and its metrics."""
    from swarmcomm import __version__

    cfg = result.config
    meta = {"version": __version__, "task": result.task, "model": result.model,
            "seed": _json(result.seed) if not isinstance(result.seed, int) else result.seed,
            "config": cfg.flat(), "steps": cfg.steps, "N": n,
            # The obstacles alone: a predator (an occluder that moves) is not one.
            "obstacles": (frames[0].obstacles if frames[0].obstacles is not None
                          else frames[0].occluders).tolist(),
            "leader": ([f.bodies[0].tolist() for f in frames]
                       if frames[0].bodies is not None and len(frames[0].bodies) else None),
            "metrics": result.metrics}
    return json.dumps(meta, default=_json)


def _gather(result: Any) -> _Trial:
    frames = sorted(result.frames, key=lambda f: f.t)
    if not frames:
        raise ConfigError("the trial recorded no frames: simulate(..., "
                          "record=trajectory_frames(steps))", field="save")
    n = len(frames[0].pos)
    edges = [np.asarray(f.edges, dtype=np.int64).reshape(-1, 2) for f in frames]
    edges = [e[np.argsort(e[:, 0], kind="stable")] for e in edges]
    links = np.concatenate(edges) if edges else np.zeros((0, 2), np.int64)
    if len(links) > _INT32_MAX:
        raise ConfigError(f"the trial has {len(links)} links, more than a trajectory file "
                          "holds (2**31 - 1)", field="save")
    offset = np.concatenate([[0], np.cumsum([len(e) for e in edges])]).astype(np.int64)
    return _Trial(t=np.array([f.t for f in frames], dtype=np.int32),
                  pos=np.stack([np.asarray(f.pos, dtype=np.float64) for f in frames]),
                  head=np.stack([np.asarray(f.head, dtype=np.float64) for f in frames]),
                  source=links[:, 0].astype(np.int32), target=links[:, 1].astype(np.int32),
                  offset=offset, meta=_metadata(result, frames, n))


def _write_parquet(trial: _Trial, tmp: Path) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    n_t, n = trial.head.shape
    neighbors = pa.ListArray.from_arrays(pa.array(trial.row_offset, pa.int32()),
                                         pa.array(trial.target, pa.int32()))
    table = pa.table({"t": pa.array(np.repeat(trial.t, n), pa.int32()),
                      "agent": pa.array(np.tile(np.arange(n), n_t), pa.int32()),
                      "x": trial.pos[..., 0].ravel(), "y": trial.pos[..., 1].ravel(),
                      "heading": trial.head.ravel(), "neighbors": neighbors})
    table = table.replace_schema_metadata({"swarmcomm": trial.meta})
    pq.write_table(table, tmp)


def _ascii(text: Any) -> str:
    """``text`` as ASCII (a NetCDF-3 text attribute holds no other character)."""
    return str(text).encode("ascii", "backslashreplace").decode("ascii")


def _write_netcdf(trial: _Trial, tmp: Path) -> None:
    from scipy.io import netcdf_file

    n_t, n = trial.head.shape
    meta = json.loads(trial.meta)
    size = 24 * n_t * n + 8 * len(trial.source) + 8 * n_t + len(trial.meta) + 2**16
    with netcdf_file(tmp, "w", version=1 if size < 2**31 - 2**20 else 2) as nc:
        nc.title = _ascii(f"swarmcomm trajectory: {meta['task']} task, {meta['model']} model, "
                          f"seed {meta['seed']}, N = {n}, {n_t} iterations")
        nc.task, nc.model, nc.seed = _ascii(meta["task"]), _ascii(meta["model"]), str(meta["seed"])
        nc.source = _ascii(f"swarmcomm {meta['version']}")
        nc.references = "Haque et al., IEEE RA-L 2018; docs/model.md"
        nc.Conventions = "CF-1.8"
        nc.swarmcomm = trial.meta  # json.dumps escapes every non-ASCII character
        for name, size_ in (("time", n_t), ("agent", n), ("link", len(trial.source)),
                            ("time_plus_1", n_t + 1)):
            nc.createDimension(name, size_)
        var = nc.createVariable("t", "i4", ("time",))
        var[:], var.long_name = trial.t, "iteration"
        for name, data, long_name, units in (
                ("x", trial.pos[..., 0], "x position", "px"),
                ("y", trial.pos[..., 1], "y position", "px"),
                ("heading", trial.head, "heading", "rad")):
            var = nc.createVariable(name, "f8", ("time", "agent"))
            var[:], var.long_name, var.units = data, long_name, units
        var = nc.createVariable("link_offset", "i4", ("time_plus_1",))
        var[:] = trial.offset.astype(np.int32)
        var.long_name = "links of iteration k: link_offset[k] to link_offset[k + 1]"
        for name, data, long_name in (
                ("link_source", trial.source, "agent i whose neighbourhood holds the link"),
                ("link_target", trial.target, "node j in N_i (index N is the leader)")):
            var = nc.createVariable(name, "i4", ("link",))
            if len(data):
                var[:] = data
            var.long_name = long_name


def save_trajectory(result: Any, path: str | os.PathLike) -> Path:
    """Write a trial's recorded frames (``simulate(..., record=trajectory_frames(steps))``)
    to ``path``, atomically (a temporary file renamed into place).

    Parameters
    ----------
    result : TrialResult
        The trial, with its frames recorded (every iteration, see :func:`trajectory_frames`).
    path : str or os.PathLike
        ``.parquet`` or ``.nc``: the format (see the module's documentation).

    Returns
    -------
    Path
        The path written. :class:`ConfigError` for another suffix, a missing folder, a trial
        that recorded no frame or one with 2**31 links or more.
    """
    out = check_path(path)
    trial = _gather(result)
    write = _write_netcdf if out.suffix.lower() == ".nc" else _write_parquet
    with atomic_file(out, field="save") as tmp:
        write(trial, tmp)
    return out


def _text(value: Any) -> str:
    return value.decode("latin-1") if isinstance(value, bytes) else str(value)


def _read_netcdf(path: Path) -> tuple[dict[str, np.ndarray], str]:
    from scipy.io import netcdf_file

    with netcdf_file(path, "r", mmap=False) as nc:
        v = nc.variables
        t = np.asarray(v["t"][:], dtype=np.int32)
        x = np.asarray(v["x"][:], dtype=np.float64)
        y = np.asarray(v["y"][:], dtype=np.float64)
        head = np.asarray(v["heading"][:], dtype=np.float64)
        offset = np.asarray(v["link_offset"][:], dtype=np.int64)
        source = np.asarray(v["link_source"][:], dtype=np.int32)
        target = np.asarray(v["link_target"][:], dtype=np.int32)
        meta = _text(getattr(nc, "swarmcomm", b"{}"))
    n_t, n = head.shape
    trial = _Trial(t=t, pos=np.stack([x, y], axis=-1), head=head, source=source,
                   target=target, offset=offset, meta=meta)
    bounds = trial.row_offset
    rows = np.repeat(np.arange(n_t), np.diff(offset)) * n + source
    target = target[np.argsort(rows, kind="stable")]  # a no-op for a file saved here
    neighbors = np.empty(n_t * n, dtype=object)
    neighbors[:] = np.split(target, bounds[1:-1])
    return {"t": np.repeat(t, n), "agent": np.tile(np.arange(n, dtype=np.int32), n_t),
            "x": x.ravel(), "y": y.ravel(), "heading": head.ravel(),
            "neighbors": neighbors}, meta


def load_trajectory(path: str | os.PathLike) -> Any:
    """Read a trajectory saved by :func:`save_trajectory`, either format, as the long table.

    Parameters
    ----------
    path : str or os.PathLike
        A ``.parquet`` or ``.nc`` file.

    Returns
    -------
    pandas.DataFrame
        T * N rows, by iteration then agent: ``t``, ``agent`` (int32), ``x``, ``y`` (float64,
        px), ``heading`` (float64, rad), ``neighbors`` (an int32 array per row: N_i). The
        metadata (version, task, model, seed, configuration, obstacles, leader, metrics) is
        in ``DataFrame.attrs["swarmcomm"]`` (a dict) and, as stored, in
        ``DataFrame.attrs["swarmcomm_json"]``.
    """
    import pandas as pd

    src = Path(path)
    suffix = src.suffix.lower()
    if suffix == ".parquet":
        import pyarrow.parquet as pq

        frame = pd.read_parquet(src)
        stored = (pq.read_schema(src).metadata or {}).get(b"swarmcomm", b"{}")
        meta = _text(stored)
    elif suffix == ".nc":
        columns, meta = _read_netcdf(src)
        frame = pd.DataFrame(columns)
    else:
        raise ConfigError(f"cannot read a trajectory from {src.name!r}: use a .parquet or .nc "
                          "file", field="path")
    frame.attrs["swarmcomm_json"] = meta
    frame.attrs["swarmcomm"] = json.loads(meta)
    return frame
