"""Where the compiled kernels are cached: a private folder per code fingerprint and CPU.

numba's ``cache=True`` stores each kernel's machine code (``*.nbi`` index, ``*.nbc`` data)
and loads it in later processes without compiling. Its own check is the hash of the kernel's
source file: a kernel that inlines a function of another module (``kernels/rng.py``) or reads
a constant from one would load stale machine code after only that module changed, and a
cache folder that others can write would have its files loaded as machine code into every
swarmcomm process.

So every swarmcomm kernel is cached in a folder of its own:
``<root>/<fingerprint>-<target>``, where ``fingerprint`` is
:func:`swarmcomm.provenance.code_fingerprint` (every ``.py`` file of the package, the numba and
numpy versions) and ``target`` hashes what else the machine code depends on (llvmlite and
Python versions, the target CPU's name and features, as numba compiles for them:
``NUMBA_CPU_NAME``, ``NUMBA_CPU_FEATURES``). ``root`` is ``$NUMBA_CACHE_DIR/swarmcomm`` when
that is set, else the user's cache folder (``~/.cache/swarmcomm/numba`` on Linux). A cache
written by other code, for another CPU, or left by an older checkout is therefore never
looked at. The folders are created private (mode 0700) and used only while owned by this
user and not writable by group or others; otherwise the process compiles into a fresh private
temporary folder, removed at exit. The :data:`KEEP` most recently used fingerprint folders are
kept, older ones removed when a new one is made.

Only the package's own kernels are affected (a plugin's ``cache=True`` kernels follow numba's
rules), and ``NUMBA_CACHE_LOCATOR_CLASSES``, when set, overrides all of this as it does for
numba.
"""

from __future__ import annotations

import atexit
import functools
import hashlib
import os
import platform
import re
import shutil
import stat
import sys
import tempfile
import warnings
from pathlib import Path

__all__ = ["cache_dir", "cache_key", "cache_root", "install", "is_private", "KEEP"]

#: Fingerprint folders kept under the root (one per checkout state that ran recently).
KEEP = 8

_PACKAGE = os.path.realpath(os.path.dirname(os.path.abspath(__file__)))

#: The names :func:`cache_key` makes (only those are ever pruned).
_KEY = re.compile(r"^[0-9a-f]{16}-[A-Za-z0-9_.-]+-[0-9a-f]{8}$")


def cache_root() -> Path:
    """The folder holding one cache folder per fingerprint.

    Returns
    -------
    Path
        ``$NUMBA_CACHE_DIR/swarmcomm`` if ``NUMBA_CACHE_DIR`` is set, else ``swarmcomm/numba``
        in the user's cache folder (numba's ``appdirs``: ``$XDG_CACHE_HOME`` or ``~/.cache``
        on Linux).
    """
    from numba.core import config

    if config.CACHE_DIR:
        return Path(os.path.abspath(os.path.expanduser(config.CACHE_DIR))) / "swarmcomm"
    from numba.misc.appdirs import AppDirs

    return Path(AppDirs(appname="swarmcomm", appauthor=False).user_cache_dir) / "numba"


def cache_key() -> str:
    """The name of this code's cache folder: ``<code fingerprint>-<cpu>-<8 hex digits>``.

    The hex digits hash the llvmlite and Python versions and the CPU name and features numba
    compiles for (its ``magic_tuple``), so the folder changes whenever the machine code would.
    """
    import llvmlite
    import llvmlite.binding as ll
    from numba.core import codegen, config

    from swarmcomm.provenance import code_fingerprint

    cpu = config.CPU_NAME or ll.get_host_cpu_name()
    features = config.CPU_FEATURES if config.CPU_FEATURES is not None \
        else codegen.get_host_cpu_features()
    target = (f"llvmlite {llvmlite.__version__}; {platform.python_implementation()} "
              f"{sys.version_info[0]}.{sys.version_info[1]}; {platform.machine()}; "
              f"cpu {cpu}; features {features}")
    digest = hashlib.sha256(target.encode()).hexdigest()[:8]
    return f"{code_fingerprint()}-{re.sub(r'[^A-Za-z0-9_.-]', '_', cpu)}-{digest}"


def is_private(path: Path) -> bool:
    """Whether ``path`` is a real folder (no symbolic link) owned by this user and not
    writable by group or others: nobody else can put machine code in it. Always true where
    there are no POSIX owners and modes (Windows: access lists are not checked)."""
    try:
        st = os.lstat(path)
    except OSError:
        return False
    if not stat.S_ISDIR(st.st_mode):
        return False
    if os.name != "posix":  # pragma: no cover - POSIX only in the tests
        return True
    return st.st_uid == os.getuid() and not st.st_mode & (stat.S_IWGRP | stat.S_IWOTH)


def _private_folder(path: Path) -> bool:
    """Create ``path`` (mode 0700) if missing; whether it is private."""
    try:
        path.mkdir(mode=0o700, exist_ok=True)
    except OSError:
        return False
    return is_private(path)


@functools.lru_cache(maxsize=1)
def _temporary() -> str:
    folder = tempfile.mkdtemp(prefix="swarmcomm-numba-")  # 0700, new: nothing foreign in it
    atexit.register(shutil.rmtree, folder, ignore_errors=True)
    return folder


def _prune(root: Path, current: Path) -> None:
    """Remove the fingerprint folders beyond the :data:`KEEP` most recently used."""
    try:
        folders = [p for p in root.iterdir()
                   if p != current and _KEY.match(p.name) and is_private(p)]
        folders.sort(key=lambda p: p.stat().st_mtime, reverse=True)
    except OSError:
        return
    for old in folders[KEEP - 1:]:
        shutil.rmtree(old, ignore_errors=True)  # a process still using it just recompiles


@functools.lru_cache(maxsize=1)
def cache_dir() -> str:
    """This process's kernel cache folder, checked private (see the module docstring).

    Returns
    -------
    str
        ``cache_root() / cache_key()``, or a private temporary folder when that cannot be made
        or is not private (with a warning).
    """
    root = cache_root()
    folder = root / cache_key()
    try:
        root.parent.mkdir(parents=True, exist_ok=True)
    except OSError:
        pass
    new = not folder.exists()
    if _private_folder(root) and _private_folder(folder):
        if new:
            _prune(root, folder)
        try:
            os.utime(folder)  # most recently used: what pruning keeps
        except OSError:
            pass
        return str(folder)
    warnings.warn(f"swarmcomm: the kernel cache folder {folder} cannot be made or is not "
                  "private (owned by another user, or writable by others): compiling into a "
                  "temporary folder for this process instead", RuntimeWarning, stacklevel=2)
    return _temporary()


def _in_package(py_file: str) -> bool:
    try:
        return os.path.commonpath([os.path.realpath(py_file), _PACKAGE]) == _PACKAGE
    except ValueError:  # another drive
        return False


def install() -> None:
    """Put swarmcomm's kernels in :func:`cache_dir`: numba asks this locator first.

    Called once by ``swarmcomm/__init__.py``, before any kernel is defined (numba picks a
    kernel's cache folder when the ``@njit(cache=True)`` decorator runs).
    """
    from numba.core import caching

    class SwarmcommCacheLocator(caching._SourceFileBackedLocatorMixin, caching._CacheLocator):
        """numba cache locator of swarmcomm's kernels: the per-fingerprint folder."""

        def __init__(self, py_func, py_file: str) -> None:
            self._py_file = py_file
            self._lineno = py_func.__code__.co_firstlineno
            self._cache_path = os.path.join(cache_dir(), self.get_suitable_cache_subpath(py_file))

        def get_cache_path(self) -> str:
            return self._cache_path

        @classmethod
        def from_function(cls, py_func, py_file: str):
            if not _in_package(py_file) or not os.path.exists(py_file):
                return None  # not ours: numba's own locators
            self = cls(py_func, py_file)
            try:
                self.ensure_cache_path()
            except OSError:
                # Never numba's next locator (the in-tree __pycache__, a stale cache): a
                # private folder of this process instead.
                self._cache_path = os.path.join(_temporary(),
                                                self.get_suitable_cache_subpath(py_file))
                self.ensure_cache_path()
            return self

    classes = caching.CacheImpl._locator_classes
    if not any(c.__name__ == SwarmcommCacheLocator.__name__ for c in classes):
        classes.insert(0, SwarmcommCacheLocator)
