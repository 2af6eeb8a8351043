"""The compiled-kernel cache is per code fingerprint and CPU, private, and never stale.

numba's own check of a cached kernel is the hash of its source file; swarmcomm keeps its
kernels in a folder named by the code fingerprint and the target CPU
(:mod:`swarmcomm.kernel_cache`), so machine code compiled by other code (another checkout,
an edit of any module), for another CPU, or put in a folder others can write is never loaded.
"""

from __future__ import annotations

import json
import os
import shutil
import stat
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

import swarmcomm
from swarmcomm import kernel_cache
from swarmcomm.provenance import code_fingerprint

#: Compile (or load) one small kernel and say where it is cached and whether it was loaded.
PROBE = textwrap.dedent('''
    import json, warnings
    import numpy as np
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        import swarmcomm.kernels.distance as d
    from swarmcomm.kernel_cache import cache_dir
    from swarmcomm.provenance import code_fingerprint
    f = d.condensed_distances
    f(np.zeros((3, 2)), np.empty(3))
    print(json.dumps({"dir": cache_dir(), "path": f.stats.cache_path,
                      "hits": sum(f.stats.cache_hits.values()),
                      "misses": sum(f.stats.cache_misses.values()),
                      "code": code_fingerprint(), "warnings": [str(w.message) for w in caught]}))
''')


def test_the_kernels_are_cached_in_this_fingerprints_folder():
    import llvmlite.binding as ll
    from numba.core import config

    from swarmcomm.kernels.distance import condensed_distances

    key = kernel_cache.cache_key()
    cpu = config.CPU_NAME or ll.get_host_cpu_name()
    assert key.startswith(f"{code_fingerprint()}-{cpu}-")
    folder = Path(kernel_cache.cache_dir())
    assert folder == kernel_cache.cache_root() / key or folder.name.startswith("swarmcomm-numba-")
    assert kernel_cache.is_private(folder)
    path = Path(condensed_distances.stats.cache_path)
    assert folder in path.parents
    package = Path(swarmcomm.__file__).parent
    assert package not in path.parents  # not numba's in-tree __pycache__


def test_a_folder_others_can_write_is_not_private(tmp_path):
    folder = tmp_path / "shared"
    folder.mkdir(mode=0o700)
    assert kernel_cache.is_private(folder)
    folder.chmod(0o777)
    assert not kernel_cache.is_private(folder)
    folder.chmod(0o770)
    assert not kernel_cache.is_private(folder)
    link = tmp_path / "link"
    link.symlink_to(tmp_path / "elsewhere", target_is_directory=True)
    (tmp_path / "elsewhere").mkdir(mode=0o700)
    assert not kernel_cache.is_private(link)  # a link could be pointed anywhere later


def _probe(package_root: Path, cache: Path, **env: str) -> dict:
    base = {k: v for k, v in os.environ.items()
            if not k.startswith("NUMBA_") and k != "PYTHONPATH"}
    out = subprocess.run([sys.executable, "-c", PROBE], cwd=package_root,
                         env={**base, "PYTHONPATH": str(package_root),
                              "NUMBA_CACHE_DIR": str(cache), **env},
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.mark.slow
def test_a_stale_or_foreign_cache_is_never_loaded(tmp_path):
    # A copy of the package, with numba's in-tree cache of its kernels left out.
    root = tmp_path / "src"
    shutil.copytree(Path(swarmcomm.__file__).parent, root / "swarmcomm",
                    ignore=shutil.ignore_patterns("__pycache__"))
    cache = tmp_path / "cache"

    # numba's own rule, forced: the kernel cached beside its source, valid by numba's check.
    intree = _probe(root, cache, NUMBA_CACHE_LOCATOR_CLASSES="InTreeCacheLocator")
    assert intree["misses"] == 1 and "__pycache__" in intree["path"]
    assert _probe(root, cache, NUMBA_CACHE_LOCATOR_CLASSES="InTreeCacheLocator")["hits"] == 1

    # swarmcomm's rule: that cache is not looked at; the kernel goes to $NUMBA_CACHE_DIR's
    # per-fingerprint folder, and is loaded from there by the next process.
    first = _probe(root, cache)
    assert first["misses"] == 1 and first["hits"] == 0
    folder = Path(first["dir"])
    assert folder.parent == cache / "swarmcomm" and folder.name.startswith(first["code"])
    assert folder in Path(first["path"]).parents
    assert stat.S_IMODE(folder.stat().st_mode) == 0o700
    again = _probe(root, cache)
    assert again["hits"] == 1 and again["misses"] == 0 and again["dir"] == first["dir"]

    # Any other module edited: another fingerprint, so the kernel is compiled anew although
    # its own file (all numba checks) did not change; the old folder is kept, unused.
    cli = root / "swarmcomm" / "cli.py"
    cli.write_text(cli.read_text() + "\n# an edit elsewhere\n")
    edited = _probe(root, cache)
    assert edited["code"] != first["code"] and edited["dir"] != first["dir"]
    assert edited["misses"] == 1 and edited["hits"] == 0
    assert any(folder.rglob("*.nbi"))

    # The folder made writable by others (anyone could have put machine code in it): not
    # used; the process compiles into a private temporary folder, and says so.
    current = Path(edited["dir"])
    current.chmod(0o777)
    try:
        foreign = _probe(root, cache)
    finally:
        current.chmod(0o700)
    assert foreign["misses"] == 1 and foreign["hits"] == 0
    assert Path(foreign["dir"]).name.startswith("swarmcomm-numba-")
    assert any("not private" in w for w in foreign["warnings"])
    assert not Path(foreign["dir"]).exists()  # removed at exit


def test_old_fingerprint_folders_are_pruned(tmp_path, monkeypatch):
    root = tmp_path / "root"
    root.mkdir(mode=0o700)
    for i in range(kernel_cache.KEEP + 3):
        old = root / f"{i:016x}-generic-{i:08x}"
        old.mkdir(mode=0o700)
        os.utime(old, (1000 + i, 1000 + i))
    (root / "not-ours").mkdir()
    current = root / f"{'f' * 16}-generic-{'0' * 8}"
    current.mkdir(mode=0o700)
    kernel_cache._prune(root, current)
    left = sorted(p.name for p in root.iterdir())
    assert "not-ours" in left and current.name in left
    kept = [n for n in left if n not in ("not-ours", current.name)]
    assert len(kept) == kernel_cache.KEEP - 1
    assert kept == sorted(f"{i:016x}-generic-{i:08x}"
                          for i in range(4, kernel_cache.KEEP + 3))
