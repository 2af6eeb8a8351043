"""The per-iteration series of a campaign (``series: true``), as a Parquet side table.

The series live beside the results database, in the folder ``DB.series/`` (for
``results.sqlite``, ``results.sqlite.series/``): one Parquet part per stored batch, one row per
trial and series, columns ``key`` (the trial key), ``series`` (NCC, SCC, I, DEG, POL, MIL) and
``values`` (float32 list, one value per recorded iteration: t = i x metric_stride). Read it
with :func:`swarmcomm.campaign.store.load_series` (or ``swarmcomm export DB --series``): the
series of the finished trials, each once, with the trials' factors beside each value.

Nothing is lost or counted twice when a run is killed: a part is written whole (renamed into
place) before its batch's rows are committed, so a committed trial always has its series; a
part whose batch was never committed holds keys that are not done, and a re-run batch writes
its series again, identical (the same seed gives the same numbers). Readers keep the series of
done trials only, once each. The folder read raw (``pandas.read_parquet(folder)``) holds such
an orphan part until the next run of the campaign removes it (:func:`prune_parts`), and, while
a run is writing, the part of the batch it is about to commit.
"""

from __future__ import annotations

import os
import time
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from swarmcomm.errors import ConfigError
from swarmcomm.files import atomic_file

__all__ = ["SUFFIX", "side_folder", "write_part", "read_parts", "prune_parts"]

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
    db = folder.with_name(folder.name[:-len(SUFFIX)])
    with atomic_file(path, database=db) as tmp:  # the one output allowed beside a database
        pq.write_table(table, tmp, compression="zstd")
    return path


def parts(folder: Path) -> list[Path]:
    """The folder's parts in the order they were written (none when it does not exist)."""
    return sorted(folder.glob("part-*.parquet")) if folder.is_dir() else []


def _damaged(part: Path, what: str) -> ConfigError:
    return ConfigError(f"the results database is damaged: its series part {part.name} (in "
                       f"{part.parent}) {what}: restore the folder from a copy, or start a "
                       "new --db", field="db")


def _read(part: Path, columns: list[str] | None = None) -> pd.DataFrame:
    """One part, checked: a Parquet table of ``key`` and ``series`` (text) and ``values`` (a
    list of floats) per row; anything else is damage."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        table = pq.read_table(part, columns=columns)
    except (OSError, ValueError, KeyError, pa.ArrowException) as err:
        raise _damaged(part, f"is not a readable Parquet table ({err})") from None
    for name in columns or ("key", "series", "values"):
        if name not in table.column_names:
            raise _damaged(part, f"has no column {name}")
        kind = table.schema.field(name).type
        if name == "values":
            ok = (pa.types.is_list(kind) or pa.types.is_large_list(kind)) and \
                pa.types.is_floating(kind.value_type)
        else:
            ok = pa.types.is_string(kind) or pa.types.is_large_string(kind)
        if not ok:
            raise _damaged(part, f"holds {name} as {kind} (expected "
                           f"{'a list of float32' if name == 'values' else 'text'})")
        if table.column(name).null_count:
            raise _damaged(part, f"holds a null {name}")
    return table.to_pandas()


def read_parts(folder: Path, done: Iterable[str]) -> pd.DataFrame:
    """Every series of the ``done`` trial keys, once each (the last part written wins; a
    re-run writes the same values).

    Returns
    -------
    pandas.DataFrame
        Columns ``key, series, values`` (float32 arrays).

    Raises
    ------
    ConfigError
        A part that is not such a Parquet table.
    """
    files = parts(folder)
    if not files:
        return pd.DataFrame(columns=["key", "series", "values"])
    frame = pd.concat([_read(f) for f in files], ignore_index=True)
    frame = frame[frame["key"].isin(set(done))]
    return frame.drop_duplicates(["key", "series"], keep="last").reset_index(drop=True)


def prune_parts(folder: Path, done: set[str]) -> list[Path]:
    """Remove what killed runs left in a series folder, so that the folder read raw holds the
    series of the ``done`` trials, each once.

    That is: the hidden temporary of a part being written (``.part-...``), and every row of a
    part whose batch was never committed, whose keys are not done or whose series a later part
    holds again (a re-run batch writes them anew). A part is removed whole when none of its
    rows stays, and written again with the rows that stay otherwise (damage only: a batch
    commits all its trials or none).

    Only the campaign driver calls it, holding the database's lock and before it writes a part:
    nothing else writes the folder then.

    Returns
    -------
    list of Path
        What was removed.

    Raises
    ------
    ConfigError
        A part that is not a readable Parquet table (nothing is removed then).
    """
    if not folder.is_dir():
        return []
    removed = []
    for entry in sorted(folder.iterdir()):
        if entry.name.startswith(".part-") and entry.is_file() and not entry.is_symlink():
            entry.unlink(missing_ok=True)
            removed.append(entry)
    files = parts(folder)
    frames = [_read(f, ["key", "series"]) for f in files]  # every part checked first
    later: set[tuple[str, str]] = set()
    for part, frame in reversed(list(zip(files, frames, strict=True))):
        pairs = list(zip(frame["key"], frame["series"], strict=True))
        keep = [k in done and (k, s) not in later for k, s in pairs]
        later.update(pair for pair, kept in zip(pairs, keep, strict=True) if kept)
        if all(keep):
            continue
        if any(keep):
            whole = _read(part)
            rows = [(k, s, v) for (k, s, v), kept in
                    zip(zip(whole["key"], whole["series"], whole["values"], strict=True), keep,
                        strict=True) if kept]
            write_part(folder, rows)  # before the old part goes: a crash leaves duplicates
        part.unlink(missing_ok=True)
        removed.append(part)
    return removed
