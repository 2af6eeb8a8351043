"""Outputs that can never destroy data: checked before the work, written whole, or not at all.

Every command writes through :func:`atomic_file` (a file) or :func:`staged_folder` (a report
folder), and checks its outputs first with :func:`check_output_path` or
:func:`check_output_folder`, before any trial runs or any large database is read. The rules,
one for every command:

- **Never over an input.** An output may not be any file the command reads (compared by real
  path and by inode, so a symlink or a hard link to it is the same file), nor that file's
  SQLite companions (``-wal``, ``-shm``, ``-journal``), its driver lock (``.lock``) or its
  series folder (``.series/``), nor any SQLite database at all.
- **Only regular files are replaced.** A symlink is written through, to its target (the link
  stays a link); a device, a FIFO, a socket or a folder is refused, never renamed over.
- **Folders are not invented.** The folder an output goes into must exist (a report folder
  itself is created, its parent must exist); an empty path is refused.
- **Unwritable targets are found first.** A probe file is made and removed in the output's
  folder, so a read-only folder, a path under ``/proc`` or ``/sys`` or a file used as a folder
  gets one message naming the path and the reason.
- **Atomic.** The content goes to a hidden temporary name in the same folder and is renamed
  into place (``os.replace``, atomic on one filesystem) only once complete: a command killed at
  any moment leaves the previous output, or none, never a fragment.
- **Nothing stale.** A temporary name carries the host and process that made it
  (``.NAME.tmp-HOST-PID-RANDOM.part.EXT``, ``.staged-HOST-PID-RANDOM``); the next write of the
  same output removes those whose process is gone (killed with ``kill -9``).

Every refusal is a :class:`~swarmcomm.errors.ConfigError` naming the option and the path.
"""

from __future__ import annotations

import contextlib
import errno
import os
import re
import shutil
import socket
import stat
import tempfile
import zlib
from collections.abc import Iterable, Iterator
from pathlib import Path

from swarmcomm.errors import ConfigError

__all__ = ["atomic_file", "staged_folder", "check_output_path", "check_output_folder",
           "check_database_path", "is_temporary", "remove_stale", "SQLITE_COMPANIONS"]

PathLike = str | os.PathLike

#: What SQLite and the campaign driver keep beside a database ``DB``: ``DB-wal`` ...
SQLITE_COMPANIONS = ("-wal", "-shm", "-journal", ".lock")
#: The campaign's Parquet side table: the folder ``DB.series``.
SERIES_SUFFIX = ".series"
_SQLITE_MAGIC = b"SQLite format 3\x00"

#: Every temporary name holds ``.tmp-HOST-PID-`` (files) or starts ``.staged-HOST-PID-``
#: (report folders) or ends ``.old-HOST-PID`` (an entry being swapped).
_TEMP = re.compile(r"^\.(?P<name>.+?)\.(?:tmp|old)-(?P<host>[0-9a-f]{8})-(?P<pid>\d+)"
                   r"(?:-.*)?$|^\.staged-(?P<shost>[0-9a-f]{8})-(?P<spid>\d+)-.*$", re.DOTALL)


def _host() -> str:
    """This machine, as 8 hex digits (a temporary made on another host is never touched)."""
    return f"{zlib.crc32(socket.gethostname().encode()):08x}"


def _tag() -> str:
    return f"{_host()}-{os.getpid()}"


def _umask() -> int:
    mask = os.umask(0)  # reading the umask means setting it: set it straight back
    os.umask(mask)
    return mask


def is_temporary(name: str) -> bool:
    """Whether ``name`` (a file or folder name) is one of swarmcomm's temporary names."""
    return _TEMP.match(name) is not None


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError):
        return True  # another user's process, or a pid we cannot ask about: keep its files
    return True


def remove_stale(folder: PathLike, name: str | None = None) -> list[Path]:
    """Remove the temporaries in ``folder`` that a killed process left (made on this host, by
    a process that is gone); only those of the output ``name`` when given.

    Returns
    -------
    list of Path
        What was removed.
    """
    removed: list[Path] = []
    host = _host()
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return removed
    for entry in entries:
        m = _TEMP.match(entry.name)
        if m is None:
            continue
        staged = m.group("shost") is not None
        if name is not None and (staged or m.group("name") != name):
            continue
        pid = int(m.group("spid") if staged else m.group("pid"))
        if (m.group("shost") if staged else m.group("host")) != host or pid == os.getpid() \
                or _alive(pid):
            continue
        path = Path(entry.path)
        with contextlib.suppress(OSError):
            if entry.is_dir(follow_symlinks=False):
                shutil.rmtree(path)
            else:
                path.unlink()
            removed.append(path)
    return removed


def _refuse(field: str, path: PathLike, why: str) -> ConfigError:
    return ConfigError(f"cannot write --{field} {os.fspath(path)}: {why}", field=field)


def _kind(mode: int) -> str:
    for test, what in ((stat.S_ISDIR, "a folder"), (stat.S_ISCHR, "a character device"),
                       (stat.S_ISBLK, "a block device"), (stat.S_ISFIFO, "a FIFO (named pipe)"),
                       (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return what
    return "not a regular file"


def _is_sqlite(path: Path) -> bool:
    try:
        if not stat.S_ISREG(os.stat(path).st_mode):
            return False  # never open a FIFO or a device to read it: that may block
        with open(path, "rb") as fh:
            return fh.read(len(_SQLITE_MAGIC)) == _SQLITE_MAGIC
    except OSError:
        return False


def _same(a: Path, b: Path) -> bool:
    if os.path.realpath(a) == os.path.realpath(b):
        return True
    try:
        return os.path.samefile(a, b)
    except OSError:
        return False


def _beside_a_database(real: Path, own: PathLike | None = None) -> str | None:
    """What ``real`` is when it belongs to an SQLite database it is not: a companion file
    (``DB-wal`` ...) or anything inside a series folder (``DB.series/...``) of a database other
    than ``own`` (the campaign's own series parts)."""
    for suffix in SQLITE_COMPANIONS:
        if real.name.endswith(suffix) and _is_sqlite(real.with_name(real.name[:-len(suffix)])):
            return f"the {suffix.lstrip('-.')} file of the database " \
                   f"{real.with_name(real.name[:-len(suffix)])}"
    for parent in real.parents:
        if parent.name.endswith(SERIES_SUFFIX) and \
                _is_sqlite(parent.with_name(parent.name[:-len(SERIES_SUFFIX)])):
            db = parent.with_name(parent.name[:-len(SERIES_SUFFIX)])
            if own is not None and _same(db, Path(own)):
                continue
            return f"inside the series folder of the database {db}"
    return None


def _check_target(real: Path, shown: PathLike, field: str, inputs: Iterable[PathLike],
                  own: PathLike | None = None) -> None:
    """Refuse ``real`` when it is one of ``inputs`` or their companions, or belongs to any
    SQLite database."""
    for inp in inputs:
        p = Path(os.path.realpath(inp))
        guarded = [(p, "the input this command reads")]
        guarded += [(p.with_name(p.name + s), f"the {s.lstrip('-.')} file of the input")
                    for s in SQLITE_COMPANIONS]
        for g, what in guarded:
            if _same(real, g):
                raise _refuse(field, shown, f"it is {what} ({g})")
        series = p.with_name(p.name + SERIES_SUFFIX)
        if real == series or real.is_relative_to(series):
            raise _refuse(field, shown, f"it is the series folder of the input {p}, or inside it")
    beside = _beside_a_database(real, own)
    if beside is not None:
        raise _refuse(field, shown, f"it is {beside}")


def _probe(folder: Path, field: str, shown: PathLike) -> None:
    """Make and remove a file in ``folder``: the one sure test that an output can go there."""
    try:
        fd, name = tempfile.mkstemp(prefix=f".probe.tmp-{_tag()}-", dir=folder)
    except OSError as err:
        raise _refuse(field, shown, f"its folder {folder} is not writable "
                      f"({err.strerror or err})") from None
    os.close(fd)
    with contextlib.suppress(OSError):
        os.unlink(name)


def _folder_of(real: Path, path: PathLike, field: str) -> None:
    """Refuse unless ``real``'s parent is an existing folder."""
    parent = real.parent
    try:
        st = os.stat(parent)
    except FileNotFoundError:
        raise _refuse(field, path, f"the folder {Path(path).parent} does not exist "
                      "(create it first)") from None
    except NotADirectoryError:
        raise _refuse(field, path, f"{_first_file(parent)} is a file, not a "
                      "folder") from None
    except OSError as err:
        raise _refuse(field, path, err.strerror or str(err)) from None
    if not stat.S_ISDIR(st.st_mode):
        raise _refuse(field, path, f"{parent} is a file, not a folder")


def _first_file(path: Path) -> Path:
    """The first ancestor of ``path`` that exists and is not a folder (a file used as one)."""
    for p in [*reversed(path.parents), path]:
        if p.exists() and not p.is_dir():
            return p
    return path


#: Where a link leads to a process's open files (``/dev/stdout`` -> ``/proc/self/fd/1``), not
#: to a place a file is kept: renaming onto what they resolve to would replace whatever file
#: the descriptor happens to be (a shell's redirection target, a log).
_STREAM_LINKS = ("/proc/", "/dev/fd/", "/dev/stdin", "/dev/stdout", "/dev/stderr")


def _link_chain(text: str) -> list[str]:
    """The targets of the links ``text`` goes through, last component first to last."""
    chain, p = [], text
    for _ in range(40):  # the kernel's own bound on a chain of links
        try:
            target = os.readlink(p)
        except OSError:
            break
        p = os.path.join(os.path.dirname(p), target)
        chain.append(os.path.normpath(p))
    return chain


def _not_a_stream(text: str, real: Path, st: os.stat_result | None, field: str) -> None:
    """Refuse a path that is, or leads through a link to, a process's standard stream or file
    descriptor: written through, it would replace the file that stream writes to."""
    paths = [os.path.normpath(os.path.abspath(text)), *_link_chain(text), str(real)]
    if any(p.startswith(_STREAM_LINKS) or p in _STREAM_LINKS for p in paths):
        raise _refuse(field, text, "it leads to a process's open file (/proc, /dev/fd or "
                      "/dev/stdout), not to a file of its own")
    if st is None:
        return
    for fd, name in ((0, "standard input"), (1, "standard output"), (2, "standard error")):
        try:
            other = os.fstat(fd)
        except OSError:
            continue
        if (other.st_dev, other.st_ino) == (st.st_dev, st.st_ino):
            raise _refuse(field, text, f"it is this command's {name}")


def _stat(text: str, real: Path) -> os.stat_result:
    try:
        return os.stat(text)
    except FileNotFoundError:
        return os.stat(real)


def _text(path: PathLike, field: str) -> str:
    text = os.fspath(path)
    if not text.strip():
        raise ConfigError(f"--{field} is empty: give a path", field=field)
    if "\x00" in text:
        raise ConfigError(f"--{field} holds a NUL character: {text!r}", field=field)
    if text == "-":  # the commands that can write to standard output take "-" before this
        raise ConfigError(f"--{field} -: this output cannot go to standard output; give a "
                          "file name", field=field)
    return text


def _resolve(path: PathLike, field: str) -> tuple[str, Path, os.stat_result | None]:
    """``path`` as given (checked by :func:`_text`), its real path (where a rename would go)
    and what it names, followed through its links (``/dev/stdout`` is a pipe or a terminal,
    whatever its link's text says); None when nothing is there."""
    text = _text(path, field)
    real = Path(os.path.realpath(text))
    try:
        return text, real, _stat(text, real)
    except FileNotFoundError:
        return text, real, None
    except NotADirectoryError:
        raise _refuse(field, text, f"{_first_file(real.parent)} is a file, not a folder") \
            from None
    except OSError as err:
        raise _refuse(field, text, err.strerror or str(err)) from None


def check_output_path(path: PathLike, field: str = "out", inputs: Iterable[PathLike] = (),
                      *, database: PathLike | None = None) -> Path:
    """Check that ``path`` may be written as a file, before any work; the real path to write.

    Parameters
    ----------
    path
        The output file as the user gave it (a symlink is followed to its target).
    field
        The option, for messages (``out`` -> ``--out``).
    inputs
        Files the command reads (a database, a CSV): the output may be none of them, nor their
        companions (module docstring).
    database
        The results database whose series folder the output belongs to (the campaign's own
        Parquet parts), the one database an output may be written beside.

    Returns
    -------
    Path
        The absolute real path the output will be renamed onto.

    Raises
    ------
    ConfigError
        One message naming the path and the reason; nothing is written.
    """
    text, real, st = _resolve(path, field)
    if st is not None and not stat.S_ISREG(st.st_mode):
        what = _kind(st.st_mode)
        hint = ": name a file inside it" if stat.S_ISDIR(st.st_mode) else \
            ": swarmcomm replaces only regular files"
        raise _refuse(field, text, f"it is {what}{hint}")
    _not_a_stream(text, real, st, field)
    if st is not None and _is_sqlite(real):
        raise _refuse(field, text, "it is an SQLite database (swarmcomm never writes over a "
                      "database)")
    _folder_of(real, text, field)
    _check_target(real, text, field, inputs, database)
    _probe(real.parent, field, text)
    return real


def check_output_folder(path: PathLike, field: str = "out",
                        inputs: Iterable[PathLike] = ()) -> Path:
    """Check that ``path`` may be written as a report folder (it exists as a folder, or its
    parent does), before any work; its absolute real path.

    Raises
    ------
    ConfigError
        As :func:`check_output_path`.
    """
    text, real, st = _resolve(path, field)
    if st is not None and not stat.S_ISDIR(st.st_mode):
        what = "a file" if stat.S_ISREG(st.st_mode) else _kind(st.st_mode)
        raise _refuse(field, text, f"it is {what}, not a folder")
    if st is None:
        _folder_of(real, text, field)
    _check_target(real, text, field, inputs)
    _probe(real if st is not None else real.parent, field, text)
    return real


def check_database_path(path: PathLike, field: str = "db") -> Path:
    """Check that ``path`` may hold a results database that a run creates or resumes: a
    regular file or nothing, in an existing folder where SQLite can make its ``-wal``; the
    absolute path (a symlink is kept: SQLite writes through it).

    Raises
    ------
    ConfigError
        As :func:`check_output_path`.
    """
    text, real, st = _resolve(path, field)
    if st is not None and not stat.S_ISREG(st.st_mode):
        raise _refuse(field, text, f"it is {_kind(st.st_mode)}, not a database file")
    _folder_of(real, text, field)
    beside = _beside_a_database(real)
    if beside is not None:
        raise _refuse(field, text, f"it is {beside}")
    _probe(real.parent, field, text)
    return Path(os.path.abspath(text))


@contextlib.contextmanager
def atomic_file(path: PathLike, field: str = "out", inputs: Iterable[PathLike] = (), *,
                database: PathLike | None = None) -> Iterator[Path]:
    """Yield a temporary path (same folder and suffix) to write; rename it onto ``path`` (its
    real target) when the block ends without an exception, delete it otherwise.

    ``path`` is checked first (:func:`check_output_path`, with ``inputs`` and ``database``),
    and the stale
    temporaries of the same output are removed. The suffix is kept so that writers that choose
    the format by extension (matplotlib, imageio, pandas) write the right one.
    """
    inputs = tuple(inputs)
    out = check_output_path(path, field, inputs, database=database)
    remove_stale(out.parent, out.name)
    try:
        fd, tmp_name = tempfile.mkstemp(prefix=f".{out.name}.tmp-{_tag()}-",
                                        suffix=f".part{out.suffix}", dir=out.parent)
    except OSError as err:
        raise _refuse(field, path, err.strerror or str(err)) from None
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        yield tmp
        # mkstemp makes the file private (0600); give it the mode any new file would get.
        with contextlib.suppress(OSError):
            os.chmod(tmp, 0o666 & ~_umask())
        # Checked again just before the rename: the target may have changed while we wrote.
        check_output_path(out, field, inputs, database=database)
        os.replace(tmp, out)
    except OSError as err:
        if err.errno in (errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EACCES, errno.EPERM,
                         errno.EIO):
            raise _refuse(field, path, err.strerror or str(err)) from None
        raise
    finally:
        tmp.unlink(missing_ok=True)


@contextlib.contextmanager
def staged_folder(path: PathLike, last: tuple[str, ...] = (), field: str = "out",
                  inputs: Iterable[PathLike] = ()) -> Iterator[Path]:
    """Yield a hidden temporary folder inside ``path`` to fill; when the block ends without an
    exception, move each of its entries into ``path`` (replacing the entry of that name whole),
    the names in ``last`` at the very end; delete it otherwise.

    ``path`` is checked first (:func:`check_output_folder`) and created if missing (its parent
    must exist); the stale temporaries that killed runs left in it are removed. No entry may
    replace one of ``inputs``, an SQLite database or anything that is not a regular file or a
    folder: that is refused before anything is moved.

    The ``last`` entries of ``path`` (a report's ``report.md``) are deleted before anything is
    moved, so an interrupted swap leaves no ``report.md`` beside a mixture of old and new files:
    the folder holds the old output, or visibly none. Other files of ``path`` (a results
    database beside the report) are left alone.
    """
    inputs = tuple(inputs)
    out = check_output_folder(path, field, inputs)
    try:
        out.mkdir(exist_ok=True)
    except OSError as err:
        raise _refuse(field, path, err.strerror or str(err)) from None
    remove_stale(out)
    tmp = Path(tempfile.mkdtemp(prefix=f".staged-{_tag()}-", dir=out))
    try:
        yield tmp
        entries = sorted(tmp.iterdir(), key=lambda e: (e.name in last, last.index(e.name)
                                                        if e.name in last else 0, e.name))
        for entry in entries:  # every target checked before the first one is touched
            _check_entry(out / entry.name, field, inputs)
        for name in last:
            target = out / name
            if target.is_dir() and not target.is_symlink():
                shutil.rmtree(target)
            else:
                target.unlink(missing_ok=True)
        for entry in entries:
            target = out / entry.name
            old = None
            if target.exists() or target.is_symlink():
                old = out / f".{entry.name}.old-{_tag()}"
                if old.is_dir():
                    shutil.rmtree(old)
                os.replace(target, old)
            os.replace(entry, target)
            if old is not None:
                if old.is_dir() and not old.is_symlink():
                    shutil.rmtree(old, ignore_errors=True)
                else:
                    old.unlink(missing_ok=True)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _check_entry(target: Path, field: str, inputs: tuple[PathLike, ...]) -> None:
    """An entry of a staged folder may replace a regular file or a folder of the report's own,
    nothing else."""
    try:
        st = os.lstat(target)
    except FileNotFoundError:
        return
    if stat.S_ISLNK(st.st_mode):
        raise _refuse(field, target, "it is a symlink (a report entry replaces only its own "
                      "files and folders)")
    if not (stat.S_ISREG(st.st_mode) or stat.S_ISDIR(st.st_mode)):
        raise _refuse(field, target, f"it is {_kind(st.st_mode)}")
    if stat.S_ISREG(st.st_mode) and _is_sqlite(target):
        raise _refuse(field, target, "it is an SQLite database (swarmcomm never writes over "
                      "a database)")
    _check_target(target, target, field, inputs)
