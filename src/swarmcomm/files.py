"""Atomic outputs: a file or folder appears whole under its name, or not at all.

Every command writes through :func:`atomic_file` or :func:`staged_folder`: the content goes to a
hidden temporary name in the same directory and is renamed into place (``os.replace``, atomic on
one filesystem) only once complete. A command killed at any moment leaves the previous output,
or none, never a plausible fragment; an overwrite keeps the old file until the new one is whole.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

from swarmcomm.errors import ConfigError

__all__ = ["atomic_file", "staged_folder", "check_output_path"]


def _umask() -> int:
    mask = os.umask(0)  # reading the umask means setting it: set it straight back
    os.umask(mask)
    return mask


def check_output_path(path: str | os.PathLike, field: str = "out") -> Path:
    """``path`` as a file to write: its directory must exist and it must not be a directory."""
    out = Path(path)
    if out.is_dir():
        raise ConfigError(f"--{field} names a directory, not a file: {out}", field=field)
    if not out.parent.is_dir():
        raise ConfigError(f"directory of --{field} does not exist: {out.parent}", field=field)
    return out


@contextlib.contextmanager
def atomic_file(path: str | os.PathLike, field: str = "out") -> Iterator[Path]:
    """Yield a temporary path (same directory and suffix) to write; rename it onto ``path``
    when the block ends without an exception, delete it otherwise.

    The suffix is kept so that writers that choose the format by extension (matplotlib,
    imageio, pandas) write the right one.
    """
    out = check_output_path(path, field)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{out.name}.", suffix=f".part{out.suffix}",
                                    dir=out.parent)
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        yield tmp
        # mkstemp makes the file private (0600); give it the mode any new file would get.
        with contextlib.suppress(OSError):
            os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, out)
    finally:
        tmp.unlink(missing_ok=True)


@contextlib.contextmanager
def staged_folder(path: str | os.PathLike, last: tuple[str, ...] = (),
                  field: str = "out") -> Iterator[Path]:
    """Yield a hidden temporary folder inside ``path`` to fill; when the block ends without an
    exception, move each of its entries into ``path`` (replacing the entry of that name whole),
    the names in ``last`` at the very end; delete it otherwise.

    The ``last`` entries of ``path`` (a report's ``report.md``) are deleted before anything is
    moved, so an interrupted swap leaves no ``report.md`` beside a mixture of old and new files:
    the folder holds the old output, or visibly none. Other files of ``path`` (a results
    database beside the report) are left alone.
    """
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--{field} names a file, not a folder: {out}", field=field)
    out.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=".staged.", dir=out))
    try:
        yield tmp
        for name in last:
            target = out / name
            if target.is_dir() and not target.is_symlink():
                shutil.rmtree(target)
            else:
                target.unlink(missing_ok=True)
        entries = sorted(tmp.iterdir(), key=lambda e: (e.name in last, last.index(e.name)
                                                        if e.name in last else 0, e.name))
        for entry in entries:
            target = out / entry.name
            old = None
            if target.exists() or target.is_symlink():
                old = out / f".{entry.name}.old"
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
