"""The per-iteration series of a campaign (``series: true``), as a Parquet side table.

The series live beside the results database, in the folder ``DB.series/`` (for
``results.sqlite``, ``results.sqlite.series/``): one Parquet part per stored batch, one row per
trial and series, columns ``key`` (the trial key), ``series`` (NCC, SCC, I, DEG, POL, MIL) and
``values`` (float32 list, one value per recorded iteration: t = i x metric_stride). Read the
folder with ``pandas.read_parquet(folder)`` or, with the trials' factors beside each value,
:func:`swarmcomm.campaign.store.load_series`.

Nothing is lost or counted twice when a run is killed: a part is written whole (renamed into
place) before its batch's rows are committed, so a committed trial always has its series; a
part whose batch was never committed holds keys that are not done, and a re-run batch writes
its series again, identical (the same seed gives the same numbers). Readers keep the series of
done trials only, once each.
"""

from __future__ import annotations

import os
import time
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from swarmcomm.files import atomic_file

__all__ = ["SUFFIX", "side_folder", "write_part", "read_parts"]

SUFFIX = ".series"


def side_folder(db_path: str | os.PathLike) -> Path:
    """The series folder of a results database: ``DB.series/`` beside it."""
    db = Path(db_path)
    return db.with_name(db.name + SUFFIX)


def write_part(folder: Path, rows: Sequence[tuple[str, str, np.ndarray]]) -> Path:
    """Write one part: ``rows`` of (trial key, series name, values [T]) as float32.

    Returns the part's path (``part-<nanoseconds>-<pid>.parquet``: parts sort in the order
    they were written).
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    folder.mkdir(exist_ok=True)
    table = pa.table({
        "key": pa.array([r[0] for r in rows], pa.string()),
        "series": pa.array([r[1] for r in rows], pa.string()),
        "values": pa.array([np.asarray(r[2], "<f4") for r in rows], pa.list_(pa.float32())),
    })
    path = folder / f"part-{time.time_ns():020d}-{os.getpid()}.parquet"
    with atomic_file(path) as tmp:
        pq.write_table(table, tmp, compression="zstd")
    return path


def parts(folder: Path) -> list[Path]:
    """The folder's parts in the order they were written (none when it does not exist)."""
    return sorted(folder.glob("part-*.parquet")) if folder.is_dir() else []


def read_parts(folder: Path, done: Iterable[str]) -> pd.DataFrame:
    """Every series of the ``done`` trial keys, once each (the last part written wins; a
    re-run writes the same values).

    Returns
    -------
    pandas.DataFrame
        Columns ``key, series, values`` (float32 arrays).
    """
    files = parts(folder)
    if not files:
        return pd.DataFrame(columns=["key", "series", "values"])
    frame = pd.concat([pd.read_parquet(f) for f in files], ignore_index=True)
    frame = frame[frame["key"].isin(set(done))]
    return frame.drop_duplicates(["key", "series"], keep="last").reset_index(drop=True)
