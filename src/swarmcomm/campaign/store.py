"""The results database of a campaign: one SQLite file, written only by the driver.

One concern in about 1250 lines: the schema, and writing and reading it (trials, runs, the
series through their Parquet side table in :mod:`swarmcomm.campaign.series`, the integrity,
validation and read-only checks), which a split would leave sharing every helper.

Tables
------
``campaign``
    One row: name, seed, replicates, fingerprint (see
    :attr:`swarmcomm.campaign.design.Campaign.fingerprint`), the resolved definition as JSON,
    the result columns of its factors, the package version and the start time.
``cells``
    One row per cell: its key, plan index, task, model and full configuration as JSON
    (``TrialConfig.flat()``), from which any trial is re-run (:func:`rerun`).
``trials``
    One row per finished trial, keyed by its trial key: task, model, ``n_top``, every factor as
    a column, replicate, seed, status (``done`` or ``failed``), wall time, error text and every
    metric as a column. A failed trial is replaced when it is retried.
``runs``
    One row per invocation of the driver (start, end, backend, workers, trials done).

Schema versions: 2 names the study's percent reached (the agents that reached the goal or
rally area at least once) ``PR`` and the end state ``PR_end``; 1 named them ``PR_ever`` and
``PR``. A database of schema 1 is read with its columns under the names of today
(:data:`RENAMED_METRICS`, :attr:`StoredCampaign.renamed`) and resumed under its own
(:class:`ResultStore` writes a new trial's ``PR`` to its ``PR_ever`` column), so no column ever
holds two meanings and the file is never rewritten.

The database is in WAL mode and every write is one transaction (the campaign's creation, each
batch of results), so a process killed at any moment leaves a consistent file: a batch is in
it entirely or not at all, and a resume runs what is missing. Readers (``campaign status``,
:func:`load_results`) may open it while a campaign runs.

Every open checks the whole file: its structure (``PRAGMA quick_check``), then every value a
command reads against the schema (:func:`validate`: storage classes, JSON, known columns, each
trial's cell), so that a damaged value is refused as ``the results database is damaged:
<table>.<column> of <row> holds <value> (expected <what>)`` instead of being misread. A reader
leaves no ``-wal`` or ``-shm`` file behind (:func:`_connect_readonly`); a run folds its log into
the file when it ends or is interrupted (:meth:`ResultStore.checkpoint`), and no command uses
a file through a second name (a hard link) while the first name's log holds results
(:func:`check_links`).
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import json
import math
import os
import sqlite3
import zlib
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from swarmcomm.campaign.series import (
    parts,
    prune_parts,
    read_parts,
    side_folder,
    write_part,
)
from swarmcomm.config import ConfigError

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

    from swarmcomm.campaign.design import Campaign, Cell, Trial
    from swarmcomm.simulate import TrialResult

__all__ = [
    "SCHEMA_VERSION",
    "RENAMED_METRICS",
    "renamed_notice",
    "TrialOutcome",
    "StoredCampaign",
    "ResultStore",
    "read_campaign",
    "check_same_campaign",
    "load_results",
    "load_series",
    "encode_series",
    "decode_series",
    "campaign_status",
    "failed_trials",
    "rerun",
]

SCHEMA_VERSION = 2

#: Metrics that a database of schema 1 stored under another name (its name -> today's), the
#: same under a combination's prefix (``goal.PR_ever`` -> ``goal.PR``): there ``PR`` counted
#: the agents within reach at the end, today's ``PR_end``, and ``PR_ever`` the agents that were
#: within reach at least once, today's ``PR`` (the study's percent reached, docs/model.md
#: section 6).
RENAMED_METRICS: dict[str, str] = {"PR_ever": "PR", "PR": "PR_end"}
#: The last schema that used the names of :data:`RENAMED_METRICS`'s keys.
_OLD_NAMES_UNTIL = 1

#: Leading columns of a results table, before the factors.
HEAD_COLUMNS = ("key", "task", "model", "n_top")
#: Columns after the factors, before the metrics.
TRIAL_COLUMNS = ("replicate", "seed", "status", "wall_time", "error")

PathLike = str | os.PathLike


@dataclass(frozen=True)
class TrialOutcome:
    """What a worker returns for one trial (the driver adds the cell's columns).

    Attributes
    ----------
    key : str
        The trial key.
    status : str
        ``done`` or ``failed``.
    metrics : dict of str to float
        Every metric (empty when failed).
    wall_time : float
        Seconds of simulation attributed to the trial.
    error : str or None
        ``Type: message`` of the exception when failed.
    series : dict of str to ndarray, optional
        Per-iteration series, when the campaign stores them.
    """

    key: str
    status: str
    metrics: dict[str, float]
    wall_time: float
    error: str | None = None
    series: dict[str, Any] | None = None


@dataclass(frozen=True)
class StoredCampaign:
    """The ``campaign`` row of a results database.

    ``renamed`` maps each metric column that the database names otherwise than this version
    to the name it is read as (empty for a database of the current schema): a database of
    schema 1 stores ``PR_ever`` and ``PR``, read as ``PR`` and ``PR_end``
    (:data:`RENAMED_METRICS`). ``definition`` names a chosen primary metric by today's name.
    """

    name: str
    seed: int
    trials: int
    fingerprint: str
    definition: dict[str, Any]
    factor_columns: list[str]
    version: str
    started: str
    schema_version: int
    renamed: dict[str, str] = field(default_factory=dict)


def _old_naming(schema_version: int) -> bool:
    """Whether a database of this schema names metrics as :data:`RENAMED_METRICS`'s keys."""
    return schema_version <= _OLD_NAMES_UNTIL


def _today(name: str) -> str | None:
    """The name of today of a metric stored as ``name`` under the old naming, or None when
    it is unchanged (``goal.PR_ever`` -> ``goal.PR``)."""
    prefix, dot, base = name.rpartition(".")
    return f"{prefix}{dot}{RENAMED_METRICS[base]}" if base in RENAMED_METRICS else None


def _stored_as(name: str) -> str:
    """The column under the old naming of a metric named ``name`` today (the inverse of
    :func:`_today`; ``goal.PR`` -> ``goal.PR_ever``)."""
    prefix, dot, base = name.rpartition(".")
    old = {new: old for old, new in RENAMED_METRICS.items()}
    return f"{prefix}{dot}{old[base]}" if base in old else name


def renamed_notice(stored: StoredCampaign) -> str:
    """One sentence saying that a database names PR as before the study's definition was
    adopted and how its columns are read; empty when it names them as this version does."""
    if not stored.renamed:
        return ""
    return f"this database (schema {stored.schema_version}) " + renamed_sentence(stored.renamed)


def renamed_sentence(renamed: Mapping[str, str]) -> str:
    """``was written when PR counted ...: its columns are read renamed, ...`` for a mapping
    old -> new name of metric columns (:data:`RENAMED_METRICS`)."""
    pairs = " and ".join(f"{old} as {new}" for old, new in renamed.items())
    return ("was written when PR counted the agents within reach at the end; its columns are "
            f"read renamed, {pairs}: PR now counts the agents that reached the area at least "
            "once (the study's percent reached), PR_end those within reach at the end "
            "(docs/model.md section 6)")


#: Per-iteration series as databases before the Parquet side table stored them (read only):
#: one row per trial and series, the values as zlib-compressed little-endian float32.
SERIES_TABLE = ("CREATE TABLE IF NOT EXISTS series (key TEXT NOT NULL REFERENCES trials(key), "
                "name TEXT NOT NULL, data BLOB NOT NULL, PRIMARY KEY (key, name))")


def encode_series(values: Any) -> bytes:
    """A series as stored: float32, little-endian, zlib."""
    return zlib.compress(np.asarray(values, "<f4").tobytes(), 6)


def decode_series(data: bytes) -> np.ndarray:
    """The inverse of :func:`encode_series` -> float64 [T]."""
    return np.frombuffer(zlib.decompress(data), "<f4").astype(np.float64)


def load_series(db_path: PathLike) -> pd.DataFrame:
    """Every stored per-iteration series, long: one row per trial, series and recorded
    iteration, with the trial's task, model, n_top and factor columns.

    The series are read from the database's Parquet side table (:mod:`swarmcomm.campaign.series`,
    the folder ``DB.series/``) and, for a database written before it, from its ``series``
    table; only finished trials count, each series once.

    Columns: key, task, model, n_top, the factors, replicate, series, i (the index of the
    recorded iteration: t = i x metric_stride), value. Empty when the campaign stored none.
    """
    import pandas as pd

    results = load_results(db_path)
    done = set(results.loc[results["status"] == "done", "key"])
    with _reading(db_path) as (conn, stored):
        has = conn.execute("SELECT 1 FROM sqlite_master WHERE name = 'series'").fetchone()
        rows = conn.execute("SELECT key, name, data FROM series ORDER BY key, name").fetchall() \
            if has else []
    pairs = []
    for key, name, data in rows:
        if key in done:
            try:
                pairs.append((key, name, decode_series(data)))
            except (zlib.error, ValueError):
                raise _damaged(db_path, f"series.data of series '{key} {name}' is not a "
                               "compressed series (expected zlib-compressed float32)") from None
    side = read_parts(side_folder(db_path), done)
    pairs += [(k, n, np.asarray(v, np.float64)) for k, n, v in
              zip(side["key"], side["series"], side["values"], strict=True)]
    seen: set[tuple[str, str]] = set()
    frames = []
    for key, name, v in reversed(pairs):  # the side table, written last, wins
        if (key, name) in seen:
            continue
        seen.add((key, name))
        frames.append(pd.DataFrame({"key": key, "series": name, "i": np.arange(len(v)),
                                    "value": v}))
    if not frames:
        return pd.DataFrame(columns=["key", "task", "model", "n_top", "replicate", "series",
                                     "i", "value"])
    long = pd.concat(frames[::-1], ignore_index=True).sort_values(
        ["key", "series", "i"], kind="stable", ignore_index=True)
    meta = results.drop(columns=[c for c in results.columns if c in ("seed", "status",
                                                                     "wall_time", "error")])
    keep = [c for c in meta.columns if c in ("key", "task", "model", "n_top", "replicate")
            or c in stored.factor_columns]
    return long.merge(meta[keep], on="key", how="left")[
        [*keep, "series", "i", "value"]]


def _now() -> str:
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")


def _quote(name: str) -> str:
    return '"' + name.replace('"', '""') + '"'


def _metric_names() -> list[str]:
    from swarmcomm.tasks.base import metric_catalog

    return list(metric_catalog())


# ----------------------------------------------------------------------------- reading
def _header(p: Path) -> bytes:
    """The first 100 bytes of a file (SQLite's database header); empty when unreadable."""
    try:
        with open(p, "rb") as fh:
            return fh.read(100)
    except OSError:
        return b""


def _in_wal_mode(p: Path) -> bool:
    """Whether the header says WAL mode (read and write format versions 2)."""
    head = _header(p)
    return head[:16] == b"SQLite format 3\x00" and head[18:20] == b"\x02\x02"


def _companion(p: Path, suffix: str) -> Path:
    return p.with_name(p.name + suffix)


def _connect_readonly(p: Path) -> sqlite3.Connection:
    """A connection that only reads, by a URI quoted by ``Path.as_uri`` (``#``, ``?`` and
    ``%`` in a path are then file-name characters).

    A read-only connection to a WAL database makes SQLite create its ``-wal`` and ``-shm``
    files, which it then cannot remove. So when the database has no write-ahead log with
    content beside it (no run is writing it, none was killed mid-run) and this process may
    write the file and its folder, the connection is opened read-write with ``query_only``:
    SQL cannot write through it, and as the last connection to close SQLite removes the
    (empty) log files itself, with its own locking, so a writer that started meanwhile keeps
    its own. Otherwise (a run writing, a log left by a killed run) it is opened ``mode=ro``
    and the files it finds stay as they were. On a read-only filesystem or folder, where
    SQLite cannot create the shared-memory file, it falls back to ``immutable=1`` (nothing
    writes the file there).
    """
    real = p.resolve()
    uri = real.as_uri()
    wal = _companion(real, "-wal")
    writable = os.access(real.parent, os.W_OK) and os.access(real, os.W_OK)
    if writable and _in_wal_mode(real) and (not wal.exists() or wal.stat().st_size == 0):
        conn = sqlite3.connect(f"{uri}?mode=rw", uri=True, timeout=30)
        conn.text_factory = _text
        try:
            conn.execute("PRAGMA query_only = ON")
            conn.execute("SELECT COUNT(*) FROM sqlite_master").fetchone()
            return conn
        except UnicodeDecodeError:
            conn.close()
            raise sqlite3.DatabaseError("malformed database schema (not UTF-8 text)") from None
        except BaseException:
            conn.close()
            raise
    conn = sqlite3.connect(f"{uri}?mode=ro", uri=True, timeout=30)
    conn.text_factory = _text
    try:
        conn.execute("SELECT COUNT(*) FROM sqlite_master").fetchone()
        return conn
    except sqlite3.OperationalError:
        conn.close()
        if writable:
            raise
        conn = sqlite3.connect(f"{uri}?immutable=1", uri=True, timeout=30)
        conn.text_factory = _text
        return conn
    except UnicodeDecodeError:  # SQLite's own message quotes a damaged schema's bytes
        conn.close()
        raise sqlite3.DatabaseError("malformed database schema (not UTF-8 text)") from None


def _text(raw: bytes) -> str:
    """A stored text value; bytes that are not UTF-8 mean the file was damaged."""
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError:
        raise ConfigError(f"{DAMAGED}a text value is not UTF-8: restore it from a copy, or "
                          "start a new --db", field="db") from None


def check_integrity(conn: sqlite3.Connection, p: Path) -> None:
    """Refuse a damaged database (``PRAGMA quick_check``) with :class:`ConfigError`."""
    try:
        verdict = conn.execute("PRAGMA quick_check(1)").fetchone()[0]
    except sqlite3.DatabaseError as err:
        verdict = str(err)
    if verdict != "ok":
        verdict = " ".join(verdict.replace("*** in database main ***", "").split())
        raise _damaged(p, f"its structure fails SQLite's check ({verdict})")


def other_names(path: PathLike) -> tuple[list[Path], bool]:
    """The other names (hard links) of a database file that its folder holds, and whether
    they are all of its names.

    SQLite names its write-ahead log after the name a database was opened by, so the results
    of a run killed while writing through one name sit in that name's ``-wal``, invisible
    through any other name.
    """
    real = Path(path).resolve()
    try:
        st = real.stat()
    except OSError:
        return [], True
    if st.st_nlink <= 1:
        return [], True
    found = []
    with contextlib.suppress(OSError), os.scandir(real.parent) as entries:
        for entry in entries:
            if entry.name == real.name:
                continue
            with contextlib.suppress(OSError):
                other = entry.stat(follow_symlinks=False)
                if (other.st_ino, other.st_dev) == (st.st_ino, st.st_dev):
                    found.append(Path(entry.path))
    return sorted(found), len(found) + 1 >= st.st_nlink


def check_links(path: PathLike, writing: bool = False) -> None:
    """Refuse a database file that is also another name whose write-ahead log holds results
    not yet in the file (read through this name, it would look older, or empty).

    Parameters
    ----------
    path : str or os.PathLike
        The database as given.
    writing : bool
        For a campaign run: also refuse a file with names outside its folder, whose logs
        cannot be checked (writing through this name while another name's log holds results
        would leave the database inconsistent).

    Raises
    ------
    ConfigError
        With the other name, or the count of names.
    """
    p = Path(path)
    names, complete = other_names(p)
    for other in names:
        wal = _companion(other, "-wal")
        with contextlib.suppress(OSError):
            if wal.stat().st_size > 0:
                raise ConfigError(
                    f"{p} is another name (a hard link) of {other}, whose write-ahead log "
                    f"{wal.name} holds results not yet in the file: use the database by the "
                    f"name {other} (a `campaign run --db {other}` resumes it and folds the log "
                    "into the file)", field="db")
    if writing and not complete:
        links = Path(p).resolve().stat().st_nlink
        raise ConfigError(
            f"{p} has {links} names (hard links), some outside its folder: a run through one "
            "name cannot see the write-ahead log of another (where a killed run leaves its "
            "last results); run the campaign on a copy with one name (cp), or through the "
            "name it was created with", field="db")


@contextlib.contextmanager
def _reading(path: PathLike) -> Iterator[tuple[sqlite3.Connection, StoredCampaign]]:
    """A connection that only reads an existing campaign database, and its campaign row;
    closed at the end of the block (:func:`_open`)."""
    conn, stored = _open(path)
    try:
        yield conn, stored
    finally:
        conn.close()


def _open(path: PathLike) -> tuple[sqlite3.Connection, StoredCampaign]:
    """Open an existing campaign database to read it; :class:`ConfigError` otherwise.

    The database is checked whole on every open: its other names (:func:`check_links`), its
    structure (:func:`check_integrity`), then every stored value against the schema
    (:func:`validate`).
    """
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"results database not found: {p}", field="db")
    check_links(p)
    try:
        conn = _connect_readonly(p)
        tables = {r[0] for r in conn.execute("SELECT name FROM sqlite_master WHERE type='table'")}
    except sqlite3.DatabaseError as err:
        raise ConfigError(f"{p} is not a swarmcomm campaign database ({err})", field="db") from None
    if not {"campaign", "cells", "trials"} <= tables:
        conn.close()
        raise ConfigError(f"{p} is not a swarmcomm campaign database (no campaign table)",
                          field="db")
    try:
        try:
            check_integrity(conn, p)
        except ConfigError as err:
            if "constraint" in str(err) or "NULL value" in str(err):
                validate(conn, p)  # a value, not the structure: name the row that holds it
            raise
        stored = validate(conn, p)
    except ConfigError:
        conn.close()
        raise
    except sqlite3.DatabaseError as err:  # SQLite itself fails while reading a value
        conn.close()
        raise _damaged(p, f"SQLite cannot read it ({err})") from None
    return conn, stored


# ----------------------------------------------------------------------------- validation
#: Every message about a damaged database starts so.
DAMAGED = "the results database is damaged: "

#: What a stored value may be: a SQL condition on the column ``{c}`` true when a value is not
#: of the kind (the cheapest SQLite evaluates: ``{c} >= ''`` holds for text and blobs alone,
#: which sort after every number), and how a message says the kind.
_KINDS: dict[str, tuple[str, str]] = {
    "integer": ("typeof({c}) != 'integer'", "an integer"),
    "integer?": ("typeof({c}) IN ('real', 'text', 'blob')", "an integer or NULL"),
    "number?": ("{c} >= ''", "a number or NULL"),
    "text": ("typeof({c}) != 'text'", "text"),
    "text?": ("typeof({c}) IN ('integer', 'real', 'blob')", "text or NULL"),
    "level": ("typeof({c}) = 'blob'", "a number, text or NULL"),
    "blob": ("typeof({c}) != 'blob'", "a blob"),
}
#: Kinds whose text must be UTF-8.
_TEXTS = {"text", "text?", "level"}

#: The kind of every column a command reads, by table (``trials``: besides its factors, which
#: are levels, and its metrics, which are numbers or NULL; ``runs.code``: since 0.2).
_COLUMNS: dict[str, dict[str, str]] = {
    "campaign": {"id": "integer", "schema_version": "integer", "name": "text",
                 "seed": "integer", "trials": "integer", "fingerprint": "text",
                 "definition": "text", "factor_columns": "text", "version": "text",
                 "started": "text"},
    "cells": {"cell": "text", "idx": "integer", "task": "text", "model": "text",
              "config": "text"},
    "trials": {"key": "text", "cell": "text", "task": "text", "model": "text",
               "n_top": "integer?", "replicate": "integer", "seed": "integer",
               "status": "text", "wall_time": "number?", "error": "text?"},
    "runs": {"id": "integer", "started": "text", "finished": "text?", "version": "text",
             "backend": "text", "workers": "integer?", "done": "integer", "failed": "integer",
             "interrupted": "integer?", "code": "text?"},
    "series": {"key": "text", "name": "text", "data": "blob"},
}
_OPTIONAL = {("runs", "code")}

#: How a message names a row: a SQL expression of the row (``t``), and its noun.
_LABELS = {"cells": ("t.cell", "cell"), "trials": ("t.key", "trial"), "runs": ("t.id", "run"),
           "series": ("t.key || ' ' || t.name", "series")}


def _damaged(p: PathLike, what: str) -> ConfigError:
    return ConfigError(f"{DAMAGED}{what}: restore {p} from a copy, or start a new --db",
                       field="db")


def _where(conn: sqlite3.Connection, table: str, column: str, rowid: int) -> tuple[str, str]:
    """``table.column of <row>`` and the value it holds, for a message."""
    kind, literal = conn.execute(
        f"SELECT typeof(t.{_quote(column)}), CAST(quote(t.{_quote(column)}) AS BLOB) "
        f"FROM {table} t WHERE t.rowid = ?", (rowid,)).fetchone()
    literal = (literal or b"NULL").decode("utf-8", "replace")
    literal = literal if len(literal) <= 60 else literal[:57] + "..."
    held = "NULL" if kind == "null" else \
        f"the {'number' if kind == 'real' else kind} {literal}"
    where = f"{table}.{column}"
    if table in _LABELS:
        expr, noun = _LABELS[table]
        label = conn.execute(f"SELECT CAST({expr} AS BLOB) FROM {table} t WHERE t.rowid = ?",
                             (rowid,)).fetchone()[0]
        label = label.decode("utf-8", "replace") if isinstance(label, bytes) else None
        quote = "" if table == "runs" else "'"
        where += f" of {noun} {quote}{label}{quote}" if label else \
            f" of the {noun} in row {rowid}"
    return where, held


def _first_bad(conn: sqlite3.Connection, p: PathLike, table: str, kinds: dict[str, str],
               checks: Sequence[tuple[str, str, str]] = (), join: str = "",
               texts: Sequence[str] | None = None) -> None:
    """Refuse the first row of ``table`` whose value of a column is not of its kind, or that
    fails one of ``checks`` (SQL condition on the row ``t``, column, what was expected), or
    holds text that is not UTF-8 in one of ``texts`` (default: every text column): one scan,
    stopped at the first such row.

    UTF-8 is checked in Python, on the rows SQL finds with a byte above 127 (SQLite's
    ``length`` counts characters, not the continuation bytes of one): only rows with
    non-ASCII text are read.
    """
    whens, reasons = [], []
    for column, kind in kinds.items():
        condition, expected = _KINDS[kind]
        whens.append(f"WHEN {condition.format(c=f't.{_quote(column)}')} THEN {len(reasons)}")
        reasons.append((column, expected))
    for condition, column, expected in checks:
        whens.append(f"WHEN {condition} THEN {len(reasons)}")
        reasons.append((column, expected))
    texts = [c for c, kind in kinds.items() if kind in _TEXTS] if texts is None else texts
    if texts:
        wide = " OR ".join(f"length(CAST(t.{_quote(c)} AS BLOB)) != length(t.{_quote(c)})"
                           for c in texts)
        whens.append(f"WHEN {wide} THEN -1")
    rows = conn.execute(f"SELECT r, why FROM (SELECT t.rowid AS r, CASE {' '.join(whens)} END "
                        f"AS why FROM {table} t {join}) WHERE why IS NOT NULL")
    for rowid, why in rows:  # the first damaged row ends the scan
        if why >= 0:
            column, expected = reasons[why]
            where, held = _where(conn, table, column, rowid)
            raise _damaged(p, f"{where} holds {held} (expected {expected})")
        values = conn.execute(f"SELECT {', '.join(f'CAST({_quote(c)} AS BLOB)' for c in texts)} "
                              f"FROM {table} WHERE rowid = ?", (rowid,)).fetchone()
        for column, raw in zip(texts, values, strict=True):
            try:
                if raw is not None:
                    raw.decode("utf-8")
            except UnicodeDecodeError:
                where, held = _where(conn, table, column, rowid)
                raise _damaged(p, f"{where} holds {held}, which is not UTF-8 text (expected "
                               f"{_KINDS[kinds[column]][1]})") from None


def _columns(conn: sqlite3.Connection, table: str) -> list[str]:
    return [r[1] for r in conn.execute(f"PRAGMA table_info({table})")]


def _json(p: PathLike, where: str, text: str, expected: str) -> Any:
    try:
        return json.loads(text)
    except ValueError:
        shown = text if len(text) <= 60 else text[:57] + "..."
        raise _damaged(p, f"{where} holds the text {shown!r}, which is not JSON (expected "
                       f"{expected})") from None


def _check_definition(p: PathLike, definition: Any) -> None:
    """The parts of a stored definition that commands read: an object, its ``tasks`` an
    object of task entries (objects or null) whose ``primary`` is a metric name."""
    where = "campaign.definition"
    if not isinstance(definition, dict):
        raise _damaged(p, f"{where} holds {_type_name(definition)} (expected a JSON object)")
    tasks = definition.get("tasks", {})
    if not isinstance(tasks, dict):
        raise _damaged(p, f"{where} has tasks as {_type_name(tasks)} (expected an object)")
    for task, entry in tasks.items():
        if entry is not None and not isinstance(entry, dict):
            raise _damaged(p, f"{where} has tasks.{task} as {_type_name(entry)} (expected an "
                           "object)")
        primary = (entry or {}).get("primary")
        if primary is not None and not isinstance(primary, str):
            raise _damaged(p, f"{where} has tasks.{task}.primary as {_type_name(primary)} "
                           "(expected a metric name)")


def _type_name(value: Any) -> str:
    return {dict: "an object", list: "a list", str: "a string", bool: "a boolean",
            int: "a number", float: "a number", type(None): "null"}.get(type(value), "a value")


def _check_factor_columns(p: PathLike, factors: Any, trial_columns: list[str]) -> list[str]:
    where = "campaign.factor_columns"
    if not isinstance(factors, list) or not all(isinstance(f, str) for f in factors):
        raise _damaged(p, f"{where} holds {_type_name(factors)} (expected a list of the trials "
                       "table's factor columns)")
    reserved = {*HEAD_COLUMNS, *TRIAL_COLUMNS, "cell"}
    seen: set[str] = set()
    for name in factors:
        if name in reserved or name in seen:
            raise _damaged(p, f"{where} names the column '{name}' "
                           f"{'twice' if name in seen else 'that is not a factor'} (expected "
                           "each factor column once)")
        if name not in trial_columns:
            raise _damaged(p, f"{where} names the column '{name}', which the trials table "
                           "lacks (expected its factor columns)")
        seen.add(name)
    return factors


def _check_levels(conn: sqlite3.Connection, p: PathLike, factors: list[str]) -> None:
    """A factor column holds numbers or text, not both: a level stored in the other class
    (``'25'`` among integers) is damage. One scan for every factor."""
    if not factors:
        return
    sums = ", ".join(f"total(t.{_quote(f)} >= ''), total(t.{_quote(f)} < '')" for f in factors)
    counts = conn.execute(f"SELECT {sums} FROM trials t").fetchone()
    for i, name in enumerate(factors):
        texts, numbers = int(counts[2 * i]), int(counts[2 * i + 1])
        if texts and numbers:
            odd = "= 'text'" if texts <= numbers else "IN ('integer', 'real')"
            expected = f"a number, as {numbers} other rows hold" if texts <= numbers else \
                f"text, as {texts} other rows hold"
            rowid = conn.execute(f"SELECT t.rowid FROM trials t WHERE typeof(t.{_quote(name)}) "
                                 f"{odd} LIMIT 1").fetchone()[0]
            where, held = _where(conn, "trials", name, rowid)
            raise _damaged(p, f"{where} holds {held} (expected {expected})")


def _check_configs(conn: sqlite3.Connection, p: PathLike) -> None:
    """Every cell's configuration is a JSON object naming its task (SQLite's JSON functions;
    Python's reader where SQLite lacks them)."""
    try:
        _first_bad(conn, p, "cells", {}, [(
            "NOT json_valid(t.config) OR json_type(t.config) != 'object' "
            "OR json_type(t.config, '$.task') IS NOT 'text'", "config",
            "the cell's configuration as a JSON object")])
        return
    except sqlite3.OperationalError as err:
        if "no such function" not in str(err):
            raise
    for rowid, config in conn.execute("SELECT rowid, config FROM cells"):
        try:
            ok = isinstance(json.loads(config).get("task"), str)
        except (ValueError, AttributeError):
            ok = False
        if not ok:
            where, held = _where(conn, "cells", "config", rowid)
            raise _damaged(p, f"{where} holds {held} (expected the cell's configuration as a "
                           "JSON object)")


def validate(conn: sqlite3.Connection, p: PathLike) -> StoredCampaign:
    """Check every value that a command reads against the schema: its storage class, the
    JSON of the campaign definition, of its factor columns and of every cell's configuration,
    the statuses, and that every trial belongs to a stored cell.

    A few scans of each table, stopped at the first damaged value (SQL ``typeof``, no value
    read into Python but the campaign row's), so that a command never computes from a value
    it would misread (a metric stored as text read as NaN, a seed as text).

    Returns
    -------
    StoredCampaign
        The campaign row.

    Raises
    ------
    ConfigError
        ``the results database is damaged: <table>.<column> of <row> holds <value>
        (expected <what>)``; or a newer schema.
    """
    tables = {r[0] for r in conn.execute("SELECT name FROM sqlite_master WHERE type='table'")}
    if "runs" not in tables:
        raise _damaged(p, "its runs table is missing")
    columns = {t: _columns(conn, t) for t in _COLUMNS if t in tables}
    if not conn.execute("SELECT COUNT(*) FROM campaign").fetchone()[0]:
        raise ConfigError(f"{p} is not a swarmcomm campaign database (empty campaign table)",
                          field="db")
    if "schema_version" in columns["campaign"]:  # a newer schema may change the rest
        version = conn.execute("SELECT schema_version FROM campaign").fetchone()[0]
        if isinstance(version, int) and version > SCHEMA_VERSION:
            raise ConfigError(f"{p} has database schema {version}; this swarmcomm reads "
                              f"schema {SCHEMA_VERSION} and earlier ones", field="db")
    kinds: dict[str, dict[str, str]] = {}
    for table, have in columns.items():
        kinds[table] = {}
        for column, kind in _COLUMNS[table].items():
            if column in have:
                kinds[table][column] = kind
            elif (table, column) not in _OPTIONAL:
                raise _damaged(p, f"the {table} table has no column {column}")
    _first_bad(conn, p, "campaign", kinds["campaign"], [
        ("t.id != 1", "id", "1"), ("t.schema_version < 1", "schema_version",
                                          f"a schema from 1 to {SCHEMA_VERSION}"),
        ("t.seed < 0", "seed", "a seed >= 0"), ("t.trials < 1", "trials", "at least 1")])
    row = conn.execute("SELECT name, seed, trials, fingerprint, definition, factor_columns, "
                       "version, started, schema_version FROM campaign").fetchone()
    definition = _json(p, "campaign.definition", row[4], "the campaign as a JSON object")
    _check_definition(p, definition)
    factors = _check_factor_columns(
        p, _json(p, "campaign.factor_columns", row[5], "a JSON list of column names"),
        columns["trials"])
    _first_bad(conn, p, "cells", kinds["cells"])
    _check_configs(conn, p)
    known = {*kinds["trials"], *factors, "cell"}
    # key, cell, task, model and status are compared with their cell's (checked) text and the
    # two statuses instead, which also refuses another storage class: one test, not two.
    compared = ("key", "cell", "task", "model", "status")
    trial_kinds = {c: k for c, k in kinds["trials"].items() if c not in compared}
    trial_kinds.update(dict.fromkeys(factors, "level"))
    trial_kinds.update((c, "number?") for c in columns["trials"] if c not in known)
    _first_bad(conn, p, "trials", trial_kinds, [
        ("c.cell IS NULL", "cell", "the key of a cell in the cells table"),
        ("t.key IS NOT t.cell || '/' || t.replicate", "key", "its cell's key, /, its replicate"),
        ("t.task IS NOT c.task", "task", "its cell's task"),
        ("t.model IS NOT c.model", "model", "its cell's model"),
        ("t.replicate < 0", "replicate", "a replicate >= 0"),
        (f"t.replicate >= {int(row[2])}", "replicate",
         f"a replicate below the campaign's {int(row[2])} trials per cell"),
        ("t.seed < 0", "seed", "a seed >= 0"),
        ("t.status IS NOT 'done' AND t.status IS NOT 'failed'", "status",
         "'done' or 'failed'")],
        join="LEFT JOIN cells c ON c.cell = t.cell",
        texts=["error", *factors])  # the others equal the checked text of their cell
    _check_levels(conn, p, factors)
    _first_bad(conn, p, "runs", kinds["runs"])
    if "series" in kinds:
        _first_bad(conn, p, "series", kinds["series"])
    renamed = _renamed(p, row[8], columns["trials"], factors)
    if _old_naming(row[8]):
        definition = _renamed_primaries(definition)
    return StoredCampaign(row[0], row[1], row[2], row[3], definition, factors, row[6], row[7],
                          row[8], renamed)


def _renamed(p: PathLike, version: int, columns: list[str], factors: list[str]) -> dict[str, str]:
    """The metric columns of the trials table named otherwise than today, each -> the name it
    is read as (:data:`RENAMED_METRICS`), in the order PR_ever, PR of each prefix."""
    if not _old_naming(version):
        return {}
    fixed = {*HEAD_COLUMNS, *TRIAL_COLUMNS, *factors, "cell"}
    metrics = [c for c in columns if c not in fixed]
    order = list(RENAMED_METRICS)
    found = sorted((c for c in metrics if _today(c) is not None),
                   key=lambda c: (c.rpartition(".")[0], order.index(c.rpartition(".")[2])))
    out = {c: str(_today(c)) for c in found}
    for old, new in out.items():
        if new in metrics and new not in out:  # the two names would be one column
            raise ConfigError(f"{p} (schema {version}) has a column {new} beside {old}, which "
                              f"a database of schema {version} names what is now {new}: it "
                              "cannot be read unambiguously", field="db")
    return out


def _renamed_primaries(definition: dict[str, Any]) -> dict[str, Any]:
    """The stored definition with each chosen primary metric under today's name."""
    tasks = definition.get("tasks", {})
    new = {}
    for task, entry in tasks.items():
        primary = (entry or {}).get("primary")
        today = _today(primary) if primary is not None else None
        new[task] = dict(entry, primary=today) if today is not None else entry
    return dict(definition, tasks=new) if new != tasks else definition


def read_campaign(db_path: PathLike) -> StoredCampaign:
    """The campaign stored in a results database.

    Raises
    ------
    ConfigError
        A missing file or a database that is not a campaign's.
    """
    with _reading(db_path) as (_, stored):
        return stored


def _as_numeric(series: pd.Series) -> pd.Series:
    """Numbers as numbers (None -> NaN, or <NA> in an integer column); a column holding text
    stays as it is."""
    import pandas as pd

    values = series.dropna()
    if len(values) and values.map(lambda v: isinstance(v, int) and not isinstance(v, bool)).all():
        # Integer factors stay integers where another task lacks them (pandas' nullable Int64).
        return pd.to_numeric(series, errors="coerce").astype("Int64")
    if values.map(lambda v: isinstance(v, int | float) and not isinstance(v, bool)).all():
        return pd.to_numeric(series, errors="coerce")
    return series


def load_results(db_path: PathLike) -> pd.DataFrame:
    """One row per stored trial of a campaign database, in plan order.

    Parameters
    ----------
    db_path : str or os.PathLike
        The campaign's SQLite results database.

    Returns
    -------
    pandas.DataFrame
        Columns ``key, task, model, n_top`` (NaN unless topological), every factor under its
        configuration name (relative factors also as ``NAME_ratio``; NaN where a task lacks
        it), ``replicate, seed, status, wall_time, error``, then every metric under its
        name of today (a database of schema 1's ``PR_ever`` and ``PR`` as ``PR`` and
        ``PR_end``, :attr:`StoredCampaign.renamed`; NaN where a task does not record it, and
        for failed trials).

    Raises
    ------
    ConfigError
        A missing file or a database that is not a campaign's.
    """
    import pandas as pd

    with _reading(db_path) as (conn, stored):
        frame = pd.read_sql_query(
            "SELECT t.* FROM trials t JOIN cells c ON t.cell = c.cell "
            "ORDER BY c.idx, t.replicate", conn)
    frame = frame.rename(columns=stored.renamed)  # a database of schema 1: today's names
    known = set(HEAD_COLUMNS) | set(TRIAL_COLUMNS) | set(stored.factor_columns) | {"cell"}
    spec = _metric_names()
    metrics = [m for m in spec if m in frame.columns]
    metrics += sorted(c for c in frame.columns if c not in known and c not in spec)
    columns = [*HEAD_COLUMNS, *stored.factor_columns, *TRIAL_COLUMNS, *metrics]
    frame = frame[columns]
    for col in ["n_top", "wall_time", *metrics]:
        frame[col] = pd.to_numeric(frame[col], errors="coerce").astype(float)
    for col in stored.factor_columns:
        frame[col] = _as_numeric(frame[col])
    frame["seed"] = frame["seed"].astype("int64")
    frame["replicate"] = frame["replicate"].astype("int64")
    return frame


def campaign_status(db_path: PathLike) -> pd.DataFrame:
    """Trials planned, done, failed and remaining per task.

    Returns
    -------
    pandas.DataFrame
        Index: task (plan order); columns ``cells, trials, done, failed, remaining``
        (remaining counts failed trials, which a resume retries).
    """
    import pandas as pd

    with _reading(db_path) as (conn, stored):
        cells = conn.execute("SELECT task, COUNT(*), MIN(idx) FROM cells GROUP BY task "
                             "ORDER BY MIN(idx)").fetchall()
        counts = conn.execute("SELECT task, status, COUNT(*) FROM trials WHERE replicate < ? "
                              "GROUP BY task, status", (stored.trials,)).fetchall()
    by = {(t, s): n for t, s, n in counts}
    rows = []
    for task, n_cells, _ in cells:
        planned = n_cells * stored.trials
        done, failed = by.get((task, "done"), 0), by.get((task, "failed"), 0)
        rows.append({"task": task, "cells": n_cells, "trials": planned, "done": done,
                     "failed": failed, "remaining": planned - done})
    return pd.DataFrame(rows, columns=["task", "cells", "trials", "done", "failed",
                                       "remaining"]).set_index("task")


def cell_configs(db_path: PathLike) -> dict[str, str]:
    """Each cell's full configuration as stored (JSON of every parameter by its flat name),
    by cell key (a trial key less its ``/replicate``)."""
    with _reading(db_path) as (conn, _):
        return dict(conn.execute("SELECT cell, config FROM cells"))


def run_history(db_path: PathLike) -> pd.DataFrame:
    """One row per driver run: ``id, started, finished, version, code, backend, workers, done,
    failed, interrupted`` (``code``: the fingerprint of the code that computed the results;
    empty for runs recorded before it was)."""
    import pandas as pd

    with _reading(db_path) as (conn, _):
        columns = {r[1] for r in conn.execute("PRAGMA table_info(runs)")}
        code = "code" if "code" in columns else "'' AS code"
        return pd.read_sql_query(f"SELECT id, started, finished, version, {code}, backend, "
                                 "workers, done, failed, interrupted FROM runs ORDER BY id", conn)


def failed_trials(db_path: PathLike) -> list[tuple[str, str]]:
    """``(key, error)`` of every failed trial, in plan order."""
    with _reading(db_path) as (conn, _):
        return conn.execute("SELECT t.key, t.error FROM trials t JOIN cells c ON t.cell = c.cell"
                            " WHERE t.status = 'failed' ORDER BY c.idx, t.replicate").fetchall()


def rerun(db_path: PathLike, key: str) -> TrialResult:
    """Re-run one stored trial alone, from its cell's configuration and its seed.

    Used by ``swarmcomm simulate --from-db DB --key KEY``; the metrics equal the stored ones.

    Parameters
    ----------
    db_path : str or os.PathLike
        The campaign's results database.
    key : str
        The trial key (``swarmcomm export`` lists them).

    Returns
    -------
    swarmcomm.simulate.TrialResult

    Raises
    ------
    ConfigError
        A missing or non-campaign database, or a key that is not in it.
    """
    from swarmcomm.campaign.design import config_from_json, trial_seed
    from swarmcomm.simulate import simulate_batch

    cell, _, rep = key.rpartition("/")
    with _reading(db_path) as (conn, stored):
        row = conn.execute("SELECT config FROM cells WHERE cell = ?", (cell,)).fetchone()
        if row is None or not rep.isdigit() or int(rep) >= stored.trials:
            raise ConfigError(_unknown_key(conn, key, db_path), field="key")
        seeded = conn.execute("SELECT seed FROM trials WHERE key = ?", (key,)).fetchone()
    seed = int(seeded[0]) if seeded is not None else trial_seed(stored.seed, key)
    return simulate_batch(config_from_json(row[0]), [seed])[0]


def _unknown_key(conn: sqlite3.Connection, key: str, db_path: PathLike) -> str:
    import difflib

    cells = [r[0] for r in conn.execute("SELECT cell FROM cells")]
    close = difflib.get_close_matches(key.rsplit("/", 1)[0], cells, n=1, cutoff=0.6)
    hint = f"; did you mean '{close[0]}/0'?" if close else ""
    return f"no trial with key '{key}' in {db_path}{hint}"


# ----------------------------------------------------------------------------- writing
def _definition_difference(conn: sqlite3.Connection, campaign: Campaign) -> str:
    """The first difference between the stored cells and the campaign's (for the message)."""
    from swarmcomm.campaign.design import cell_config_json, config_from_json

    stored = dict(conn.execute("SELECT cell, config FROM cells"))
    mine = {c.key: cell_config_json(c.config) for c in campaign.cells}
    for key, text in mine.items():
        if key not in stored:
            return f"cell '{key}' is not in the database"
        if stored[key] != text:
            old, new = json.loads(stored[key]), json.loads(text)
            try:  # read by this version: a field added since is not the difference
                old = json.loads(cell_config_json(config_from_json(stored[key])))
            except ConfigError:
                pass
            name = next((k for k in new if old.get(k) != new.get(k)), None)
            if name is None:
                continue
            return (f"cell '{key}' has {name}={old.get(name)!r} there and "
                    f"{name}={new.get(name)!r} here")
    extra = next(iter(set(stored) - set(mine)), None)
    if extra is not None:
        return f"the database has cell '{extra}', which this campaign lacks"
    return "the campaign seed differs"


def _same_cells(conn: sqlite3.Connection, campaign: Campaign) -> bool:
    """Whether the stored cells, read by this version, are the campaign's cells.

    A cell's stored configuration lists the fields of the version that wrote it; a field added
    since takes its default when the configuration is read back (as :func:`rerun` does), so a
    database of an earlier version still holds the same campaign when every rebuilt cell equals
    this one's.
    """
    from swarmcomm.campaign.design import cell_config_json, config_from_json

    stored = dict(conn.execute("SELECT cell, config FROM cells"))
    mine = {c.key: cell_config_json(c.config) for c in campaign.cells}
    if set(stored) != set(mine):
        return False
    for key, text in mine.items():
        if stored[key] == text:
            continue
        try:
            if cell_config_json(config_from_json(stored[key])) != text:
                return False
        except ConfigError:  # a field this version no longer has, or a value it refuses
            return False
    return True


def check_same_campaign(db_path: PathLike, campaign: Campaign) -> StoredCampaign | None:
    """Check, read-only, that a database is empty or holds this campaign.

    Returns
    -------
    StoredCampaign or None
        The stored campaign, or None when the file does not exist or has no tables.

    Raises
    ------
    ConfigError
        The file is not a campaign database, is damaged, holds a different campaign, or has
        another name whose write-ahead log may hold results (:func:`check_links`).
    """
    p = Path(db_path)
    if not p.exists():
        return None
    if not p.is_file():
        raise ConfigError(f"{p} is not a file", field="db")
    check_links(p, writing=True)
    try:
        with contextlib.closing(_connect_readonly(p)) as c:
            empty = c.execute("SELECT COUNT(*) FROM sqlite_master").fetchone()[0] == 0
    except sqlite3.DatabaseError as err:
        raise ConfigError(f"{p} is not a swarmcomm campaign database ({err})", field="db") from None
    if empty:
        return None
    with _reading(p) as (conn, stored):
        if stored.fingerprint != campaign.fingerprint or stored.seed != campaign.seed:
            if stored.seed == campaign.seed and _same_cells(conn, campaign):
                return stored  # stored by an earlier version: fields added since at defaults
            why = _definition_difference(conn, campaign)
            raise ConfigError(
                f"{p} holds a different campaign ('{stored.name}', seed {stored.seed}): {why}; "
                "resume it with the same campaign file, or choose another --db", field="db")
    return stored


def check_series_folder(path: Path, stored: StoredCampaign | None) -> None:
    """Refuse to start a database beside the series folder of an earlier one of that name
    (its parts would be read as this campaign's)."""
    if stored is None and parts(side_folder(path)):
        raise ConfigError(f"{side_folder(path)} holds the series of an earlier database of "
                          f"that name: remove it (or choose another --db) to start "
                          f"{path.name} afresh", field="db")


class ResultStore:
    """The driver's connection to a results database (create, resume, write batches).

    Parameters
    ----------
    path : str or os.PathLike
        The database file (created when missing).
    campaign : Campaign
        The campaign; an existing database must hold the same one
        (:func:`check_same_campaign`), and its replicate count is raised to the campaign's.
        A database of schema 1 is resumed under its own names: a trial's ``PR`` goes to its
        ``PR_ever`` column and ``PR_end`` to its ``PR`` (:data:`RENAMED_METRICS`), which
        every reader renames back.
    """

    def __init__(self, path: PathLike, campaign: Campaign):
        from swarmcomm import __version__

        self.path = Path(path)
        self.campaign = campaign
        stored = check_same_campaign(self.path, campaign)
        if self.path.exists() and not (os.access(self.path, os.W_OK)
                                       and os.access(self.path.parent, os.W_OK)):
            raise ConfigError(f"{self.path} is read-only (or its folder is): a campaign run "
                              "writes to it; status, export and analyze can read it", field="db")
        check_series_folder(self.path, stored)
        self.resumed_from = stored.version if stored is not None else None
        #: Whether the database names metrics as schema 1 did (its columns are written so).
        self.old_naming = stored is not None and _old_naming(stored.schema_version)
        self.conn = sqlite3.connect(self.path, timeout=60, isolation_level=None)
        self.conn.execute("PRAGMA journal_mode=WAL")
        self.conn.execute("PRAGMA synchronous=NORMAL")
        self.version = __version__
        if stored is not None:  # what a killed run left in the series folder, before writing
            try:
                prune_parts(side_folder(self.path), self.finished_keys())
            except BaseException:
                self.conn.close()
                raise
        if stored is None:
            self._create()
        elif campaign.trials > stored.trials:  # more replicates: the campaign is extended
            definition = dict(stored.definition, trials=campaign.trials)
            with self.transaction():
                self.conn.execute("UPDATE campaign SET trials = ?, definition = ? WHERE id = 1",
                                  (campaign.trials, json.dumps(definition)))
        self._columns = {r[1] for r in self.conn.execute("PRAGMA table_info(trials)")}
        self._cells = {c.key: c for c in campaign.cells}

    @contextlib.contextmanager
    def transaction(self) -> Iterator[sqlite3.Connection]:
        """One atomic write: ``BEGIN IMMEDIATE`` ... ``COMMIT`` (rolled back on error)."""
        self.conn.execute("BEGIN IMMEDIATE")
        try:
            yield self.conn
        except BaseException:
            self.conn.execute("ROLLBACK")
            raise
        self.conn.execute("COMMIT")

    def _create(self) -> None:
        from swarmcomm.campaign.design import cell_config_json

        c = self.campaign
        factors = c.factor_columns
        _check_column_names([*factors, *_metric_names()])
        factor_sql = "".join(f", {_quote(f)}" for f in factors)
        metric_sql = "".join(f", {_quote(m)} REAL" for m in _metric_names())
        with self.transaction() as conn:
            conn.execute(
                "CREATE TABLE campaign (id INTEGER PRIMARY KEY CHECK (id = 1), "
                "schema_version INTEGER NOT NULL, name TEXT NOT NULL, seed INTEGER NOT NULL, "
                "trials INTEGER NOT NULL, fingerprint TEXT NOT NULL, definition TEXT NOT NULL, "
                "factor_columns TEXT NOT NULL, version TEXT NOT NULL, started TEXT NOT NULL)")
            conn.execute("CREATE TABLE cells (cell TEXT PRIMARY KEY, idx INTEGER NOT NULL, "
                         "task TEXT NOT NULL, model TEXT NOT NULL, config TEXT NOT NULL)")
            conn.execute(
                "CREATE TABLE trials (key TEXT PRIMARY KEY, cell TEXT NOT NULL REFERENCES "
                f"cells(cell), task TEXT NOT NULL, model TEXT NOT NULL, n_top INTEGER{factor_sql}, "
                "replicate INTEGER NOT NULL, seed INTEGER NOT NULL, status TEXT NOT NULL CHECK "
                f"(status IN ('done', 'failed')), wall_time REAL, error TEXT{metric_sql})")
            conn.execute("CREATE INDEX trials_task_status ON trials(task, status)")
            conn.execute("CREATE TABLE runs (id INTEGER PRIMARY KEY, started TEXT NOT NULL, "
                         "finished TEXT, version TEXT NOT NULL, backend TEXT NOT NULL, "
                         "workers INTEGER, done INTEGER NOT NULL DEFAULT 0, "
                         "failed INTEGER NOT NULL DEFAULT 0, interrupted INTEGER, code TEXT)")
            conn.execute("INSERT INTO campaign VALUES (1, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                         (SCHEMA_VERSION, c.name, c.seed, c.trials, c.fingerprint,
                          json.dumps(c.definition()), json.dumps(factors), self.version, _now()))
            conn.executemany("INSERT INTO cells VALUES (?, ?, ?, ?, ?)",
                             [(cell.key, cell.index, cell.task, cell.model,
                               cell_config_json(cell.config)) for cell in c.cells])

    # --------------------------------------------------------------- queries
    def finished_keys(self) -> set[str]:
        """Keys of the trials stored as done (failed ones are run again)."""
        return {r[0] for r in self.conn.execute("SELECT key FROM trials WHERE status = 'done'")}

    def start_run(self, backend: str, workers: int | None, code: str) -> int:
        """Record the start of a driver run and the fingerprint of the code that computes its
        results (:func:`swarmcomm.provenance.code_fingerprint`); returns its id."""
        with self.transaction() as conn:
            if "code" not in {r[1] for r in conn.execute("PRAGMA table_info(runs)")}:
                conn.execute("ALTER TABLE runs ADD COLUMN code TEXT")  # a database from 0.1
            cur = conn.execute("INSERT INTO runs (started, version, backend, workers, code) "
                               "VALUES (?, ?, ?, ?, ?)",
                               (_now(), self.version, backend, workers, code))
        return int(cur.lastrowid)

    def finish_run(self, run_id: int, done: int, failed: int, interrupted: bool) -> None:
        """Record the end of a driver run."""
        with self.transaction() as conn:
            conn.execute("UPDATE runs SET finished = ?, done = ?, failed = ?, interrupted = ? "
                         "WHERE id = ?", (_now(), done, failed, int(interrupted), run_id))

    # --------------------------------------------------------------- writing
    def write(self, trials: Sequence[Trial], outcomes: Sequence[TrialOutcome]) -> None:
        """Store the outcomes of a batch in one transaction (replacing failed rows)."""
        by_key = {t.key: t for t in trials}
        series = [(o.key, name, values) for o in outcomes if o.series
                  for name, values in o.series.items()]
        if series:  # written whole before the rows: a committed trial always has its series
            write_part(side_folder(self.path), series)
        new = sorted({self._column(m) for o in outcomes for m in o.metrics} - self._columns)
        _check_column_names(new, taken=self._columns)
        with self.transaction() as conn:
            for name in new:
                conn.execute(f"ALTER TABLE trials ADD COLUMN {_quote(name)} REAL")
            self._columns.update(new)
            for outcome in outcomes:
                row = self._row(by_key[outcome.key], outcome)
                cols = ", ".join(_quote(k) for k in row)
                marks = ", ".join("?" * len(row))
                conn.execute(f"INSERT OR REPLACE INTO trials ({cols}) VALUES ({marks})",
                             list(row.values()))

    def _row(self, trial: Trial, outcome: TrialOutcome) -> dict[str, Any]:
        cell: Cell = trial.cell
        row: dict[str, Any] = {"key": trial.key, "cell": cell.key, "task": cell.task,
                               "model": cell.model}
        row.update(cell.columns)
        row.update(replicate=trial.replicate, seed=trial.seed, status=outcome.status,
                   wall_time=outcome.wall_time, error=outcome.error)
        for name, value in outcome.metrics.items():
            row[self._column(name)] = None if math.isnan(value) else float(value)
        return row

    def _column(self, metric: str) -> str:
        """The column of a metric in this database (its own name but under schema 1's naming)."""
        return _stored_as(metric) if self.old_naming else metric

    def checkpoint(self) -> None:
        """Copy every committed transaction from the write-ahead log into the database file
        and empty the log (``wal_checkpoint(TRUNCATE)``), waiting for readers of older
        snapshots up to the busy timeout: the file alone then holds every result, even while
        a reader keeps the log open, so a copy or another name of the file is whole."""
        with contextlib.suppress(sqlite3.OperationalError):  # busy: close() tries again
            self.conn.execute("PRAGMA wal_checkpoint(TRUNCATE)").fetchall()

    def close(self) -> None:
        """Close the connection (SQLite checkpoints the log and removes it when this is the
        last connection; :meth:`checkpoint` first, where readers may still hold it)."""
        self.conn.close()


def _check_column_names(names: Sequence[str], taken: set[str] | None = None) -> None:
    """Column names are case-insensitive in SQLite: refuse two that differ only by case."""
    seen = {n.lower(): n for n in (taken or set())}
    reserved = {c.lower() for c in (*HEAD_COLUMNS, *TRIAL_COLUMNS, "cell")}
    for name in names:
        low = name.lower()
        if low in reserved and (taken is None or name not in taken):
            raise ConfigError(f"result column '{name}' clashes with a reserved column",
                              field=name)
        if low in seen and seen[low] != name:
            raise ConfigError(f"result columns '{seen[low]}' and '{name}' differ only by case "
                              "(SQLite column names are case-insensitive)", field=name)
        seen[low] = name
