"""Trajectories of one trial as a Parquet table: positions, headings and links per iteration.

One row per (iteration, agent): ``t``, ``agent``, ``x``, ``y`` (px), ``heading`` (rad) and
``neighbors`` (the node indices of N_i, a list; index N is the follow task's leader). The
file's schema metadata holds what produced it under the key ``swarmcomm``: the version, task,
model, seed, every configuration field, the obstacles and the leader's track (where there is
one), and the trial's metrics. Read it with ``pandas.read_parquet`` (metadata:
``pyarrow.parquet.read_schema(path).metadata[b"swarmcomm"]``).
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from swarmcomm.errors import ConfigError
from swarmcomm.files import atomic_file

__all__ = ["save_trajectory", "trajectory_frames", "check_path"]


def check_path(path: str | os.PathLike) -> Path:
    """A path a trajectory can be saved to (``.parquet`` in an existing folder), or
    :class:`ConfigError` (checked before the trial runs)."""
    out = Path(path)
    if out.suffix.lower() != ".parquet":
        raise ConfigError(f"cannot save a trajectory to {out.name!r}: use a .parquet file",
                          field="save")
    if not out.parent.is_dir():
        raise ConfigError(f"directory of --save does not exist: {out.parent}", field="save")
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


def save_trajectory(result: Any, path: str | os.PathLike) -> Path:
    """Write a trial's recorded frames (``simulate(..., record=trajectory_frames(steps))``)
    to ``path`` (``.parquet``), atomically (a temporary file renamed into place).

    Returns the path; :class:`ConfigError` for another suffix, a missing folder or a trial
    that recorded no frame.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    out = check_path(path)
    frames: Sequence[Any] = sorted(result.frames, key=lambda f: f.t)
    if not frames:
        raise ConfigError("the trial recorded no frames: simulate(..., "
                          "record=trajectory_frames(steps))", field="save")
    n = len(frames[0].pos)
    t = np.repeat([f.t for f in frames], n)
    agent = np.tile(np.arange(n), len(frames))
    pos = np.concatenate([f.pos for f in frames])
    head = np.concatenate([f.head for f in frames])
    links = []
    for f in frames:
        rows: list[list[int]] = [[] for _ in range(n)]
        for i, j in f.edges:
            rows[int(i)].append(int(j))
        links += rows
    from swarmcomm import __version__

    cfg = result.config
    meta = {"version": __version__, "task": result.task, "model": result.model,
            "seed": _json(result.seed) if not isinstance(result.seed, int) else result.seed,
            "config": cfg.flat(), "steps": cfg.steps, "N": n,
            "obstacles": frames[0].occluders.tolist() if result.task != "avoid" else [],
            "leader": ([f.bodies[0].tolist() for f in frames]
                       if frames[0].bodies is not None and len(frames[0].bodies) else None),
            "metrics": result.metrics}
    table = pa.table({"t": pa.array(t, pa.int32()), "agent": pa.array(agent, pa.int32()),
                      "x": pos[:, 0], "y": pos[:, 1], "heading": head,
                      "neighbors": pa.array(links, pa.list_(pa.int32()))})
    table = table.replace_schema_metadata({"swarmcomm": json.dumps(meta, default=_json)})
    with atomic_file(out, field="save") as tmp:
        pq.write_table(table, tmp)
    return out
