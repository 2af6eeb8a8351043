"""Code identity: a fingerprint of the code that computes results.

A version string does not identify code (every editable checkout reports the same one), so the
fingerprint hashes what decides a trial's numbers: every source file of the installed
``swarmcomm`` package, and the numba and numpy versions that compile and run it. Each process
computes it once. Campaign workers attach it to every batch they return, and the driver refuses
results computed by other code (docs/model.md, README "Running a campaign on several machines").
"""

from __future__ import annotations

import functools
import hashlib
import os
import socket
from pathlib import Path

__all__ = ["code_fingerprint", "process_label", "versions"]


@functools.lru_cache(maxsize=1)
def code_fingerprint() -> str:
    """16 hex digits of SHA-256 over the package's ``*.py`` files (sorted by path) and the
    numba and numpy versions."""
    import numba
    import numpy

    root = Path(__file__).resolve().parent
    digest = hashlib.sha256()
    digest.update(f"numba {numba.__version__}; numpy {numpy.__version__}\n".encode())
    for path in sorted(root.rglob("*.py")):
        digest.update(path.relative_to(root).as_posix().encode() + b"\0")
        digest.update(path.read_bytes() + b"\0")
    return digest.hexdigest()[:16]


def process_label() -> str:
    """Where this process runs, for messages: the Dask worker's address, else host:pid."""
    try:
        from distributed import get_worker

        return str(get_worker().address)
    except (ImportError, ValueError):  # not inside a Dask worker
        return f"{socket.gethostname()}:{os.getpid()}"


def versions() -> dict[str, str]:
    """The versions that produced an output: swarmcomm (and its code fingerprint), numpy,
    numba, scipy, pandas, statsmodels and Python."""
    import platform
    from importlib import metadata

    from swarmcomm import __version__

    out = {"swarmcomm": __version__, "code": code_fingerprint(), "python": platform.python_version()}
    for name in ("numpy", "numba", "scipy", "pandas", "statsmodels"):
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:  # pragma: no cover - every one is a dependency
            out[name] = "absent"
    return out
