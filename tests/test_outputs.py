"""No output ever destroys data: one test per class of issue 22, through the command line.

Each command runs in this process (``swarmcomm.cli.main``) in a fresh folder, through
:func:`tests.test_fuzz.check`: exit 0 or 2, no traceback, a refusal (2) leaves no file behind.
The rules themselves are :mod:`swarmcomm.files`.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from swarmcomm.files import _host, is_temporary, remove_stale
from tests.test_fuzz import GOLDEN, check, run

CSV = "x,y,heading\n0,0,0\n10,0,0\n0,10,1.5\n"

#: The commands that write a file, each as (argv before the path, option, suffix, input).
#: ``{db}`` and ``{csv}`` are the inputs of the folder.
WRITERS = {
    "export": (["export", "{db}", "--format", "csv", "--out"], "out", ".csv"),
    "network": (["network", "{csv}", "--out"], "out", ".csv"),
    "render": (["simulate", "--steps", "3", "--N", "8", "--render"], "render", ".png"),
    "save": (["simulate", "--steps", "3", "--N", "8", "--save"], "save", ".parquet"),
    "figure": (["figure", "models", "--N", "8", "--models", "metric", "--dpi", "30", "--out"],
               "out", ".png"),
    "view": (["view", "--N", "8", "--steps", "3", "--out"], "out", ".html"),
}
#: The commands that write a folder.
FOLDERS = {
    "analyze": ["analyze", "{db}", "--metrics", "PF", "--dpi", "40", "--out"],
    "reproduce": ["reproduce", "--no-progress", "--out"],
}


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.fixture
def folder(tmp_path) -> Path:
    """A folder with a results database (and its series folder) and a CSV of tracks."""
    shutil.copy(GOLDEN, tmp_path / "X.sqlite")
    (tmp_path / "tracks.csv").write_text(CSV)
    return tmp_path


def _argv(words: list[str], folder: Path) -> list[str]:
    return [w.format(db=folder / "X.sqlite", csv=folder / "tracks.csv") for w in words]


def _refused(argv: list[str], folder: Path, *needles: str) -> str:
    code, out, err = run(argv, folder)
    assert code == 2, (argv, code, err)
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    for needle in needles:
        assert needle in err, (needle, err)
    return err


# ----------------------------------------------------------------------------- the input itself
@pytest.mark.parametrize("name", ["X.sqlite", "X.sqlite-wal", "X.sqlite-shm", "X.sqlite.lock",
                                  "hard.sqlite", "link.sqlite", "X.sqlite.series/part.csv"])
def test_export_never_writes_over_its_database_or_its_companions(folder, name):
    db = folder / "X.sqlite"
    os.link(db, folder / "hard.sqlite")
    (folder / "link.sqlite").symlink_to(db)
    (folder / "X.sqlite-wal").write_bytes(b"")
    (folder / "X.sqlite-shm").write_bytes(b"")
    (folder / "X.sqlite.lock").write_bytes(b"")
    (folder / "X.sqlite.series").mkdir()
    before = _digest(db)
    _refused(["export", str(db), "--format", "csv", "--out", str(folder / name)], folder,
             f"--out {folder / name}")
    assert _digest(db) == before
    assert (folder / "link.sqlite").is_symlink()


def test_no_command_writes_over_the_file_it_reads(folder):
    csv, db = folder / "tracks.csv", folder / "X.sqlite"
    _refused(["network", str(csv), "--out", str(csv)], folder, "the input this command reads")
    assert csv.read_text() == CSV
    _refused(["figure", "series", str(db), "--out", str(db)], folder, "SQLite database")
    _refused(["analyze", str(db), "--out", str(db)], folder, "not a folder")
    _refused(["analyze", str(db), "--out", str(folder / "X.sqlite.series")], folder,
             "series folder")
    # any database at all, not only the input
    other = folder / "other.sqlite"
    shutil.copy(GOLDEN, other)
    _refused(["export", str(db), "--format", "csv", "--out", str(other)], folder, "SQLite")
    _refused(["simulate", "--steps", "2", "--N", "5", "--save", str(other)], folder)
    assert _digest(other) == _digest(GOLDEN)


# ----------------------------------------------------------------------------- links and devices
@pytest.mark.parametrize("kind", list(WRITERS))
def test_a_symlink_is_written_through_and_stays_a_link(folder, kind):
    words, option, suffix = WRITERS[kind]
    target = folder / f"target{suffix}"
    link = folder / f"link{suffix}"
    link.symlink_to(target.name)  # dangling until written
    assert check(_argv(words, folder) + [str(link)], folder) == 0
    assert link.is_symlink() and os.readlink(link) == target.name
    assert target.is_file() and target.stat().st_size > 0
    assert not [p for p in folder.iterdir() if is_temporary(p.name)]


@pytest.mark.parametrize("kind", list(WRITERS))
def test_a_device_a_fifo_or_a_link_to_one_is_never_replaced(folder, kind):
    words, option, suffix = WRITERS[kind]
    fifo = folder / f"fifo{suffix}"
    os.mkfifo(fifo)
    to_null = folder / f"null{suffix}"
    to_null.symlink_to("/dev/null")
    for path in (fifo, to_null):
        _refused(_argv(words, folder) + [str(path)], folder, f"--{option} {path}",
                 "replaces only regular files")
    _refused(_argv(words, folder) + ["/dev/null"], folder)  # (or for its lack of a suffix)
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)
    assert to_null.is_symlink() and stat.S_ISCHR(os.stat("/dev/null").st_mode)


def test_a_character_device_made_here_is_refused(folder):
    node = folder / "dev.csv"
    try:
        os.mknod(node, 0o600 | stat.S_IFCHR, os.makedev(1, 3))  # /dev/null's numbers
    except (PermissionError, OSError) as err:
        pytest.skip(f"cannot make a device node here: {err}")
    _refused(["export", str(folder / "X.sqlite"), "--out", str(node)], folder,
             "a character device")
    assert stat.S_ISCHR(os.lstat(node).st_mode)


# ----------------------------------------------------------------------------- paths
@pytest.mark.parametrize("kind", list(WRITERS) + list(FOLDERS) + ["db"])
def test_an_empty_path_is_refused(folder, kind):
    if kind == "db":
        argv = ["campaign", "run", "quick", "--db", ""]
        option = "db"
    elif kind in FOLDERS:
        argv, option = _argv(FOLDERS[kind], folder) + [""], "out"
    else:
        words, option, _ = WRITERS[kind]
        argv = _argv(words, folder) + [""]
    _refused(argv, folder, f"--{option} is empty")


@pytest.mark.parametrize("kind", list(WRITERS) + list(FOLDERS))
def test_a_missing_folder_is_refused_and_named_never_created(folder, kind):
    if kind in FOLDERS:
        argv, option, path = _argv(FOLDERS[kind], folder), "out", folder / "no" / "rep"
    else:
        words, option, suffix = WRITERS[kind]
        argv, path = _argv(words, folder), folder / "no" / f"x{suffix}"
    _refused(argv + [str(path)], folder, f"the folder {folder / 'no'} does not exist")
    assert not (folder / "no").exists()


@pytest.mark.parametrize("kind", list(WRITERS) + list(FOLDERS))
@pytest.mark.parametrize("where", ["proc", "sys", "file-as-folder"])
def test_an_unwritable_target_is_one_line(folder, kind, where):
    (folder / "existing.txt").write_text("x")
    base = {"proc": Path("/proc"), "sys": Path("/sys"),
            "file-as-folder": folder / "existing.txt"}[where]
    if kind in FOLDERS:
        argv, option, path = _argv(FOLDERS[kind], folder), "out", base / "rep"
    else:
        words, option, suffix = WRITERS[kind]
        argv, path = _argv(words, folder), base / f"x{suffix}"
    err = _refused(argv + [str(path)], folder, f"--{option} {path}")
    if where == "file-as-folder":
        assert "is a file, not a folder" in err
    assert (folder / "existing.txt").read_text() == "x"


@pytest.mark.skipif(hasattr(os, "geteuid") and os.geteuid() == 0,
                    reason="root writes into a read-only folder")
def test_a_read_only_folder_is_one_line(folder):
    ro = folder / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        _refused(["export", str(folder / "X.sqlite"), "--out", str(ro / "x.csv")], folder,
                 "not writable")
    finally:
        ro.chmod(0o700)


# ----------------------------------------------------------------------------- stale temporaries
def _dead_pid() -> int:
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def test_the_next_write_removes_the_temporaries_a_killed_write_left(folder):
    dead, host = _dead_pid(), _host()
    stale = folder / f".out.csv.tmp-{host}-{dead}-abc.part.csv"
    stale.write_text("half an export")
    other_output = folder / f".other.csv.tmp-{host}-{dead}-abc.part.csv"
    other_output.write_text("someone else's")
    live = folder / f".out.csv.tmp-{host}-{os.getppid()}-abc.part.csv"  # a live process
    live.write_text("still being written")
    foreign = folder / f".out.csv.tmp-00000000-{dead}-abc.part.csv"  # made on another host
    foreign.write_text("another machine's")
    assert check(["export", str(folder / "X.sqlite"), "--out", str(folder / "out.csv")],
                 folder) == 0
    assert not stale.exists()
    assert other_output.exists() and live.exists() and foreign.exists()


def test_the_next_report_removes_the_staging_folders_a_killed_report_left(folder):
    dead, host = _dead_pid(), _host()
    rep = folder / "rep"
    rep.mkdir()
    stale = rep / f".staged-{host}-{dead}-xyz"
    (stale / "figures").mkdir(parents=True)
    swapped = rep / f".figures.old-{host}-{dead}"
    swapped.mkdir()
    assert check(_argv(FOLDERS["analyze"], folder) + [str(rep)], folder) == 0
    assert not stale.exists() and not swapped.exists()
    assert (rep / "report.md").is_file()
    assert not [p for p in rep.iterdir() if is_temporary(p.name)]


def test_remove_stale_touches_only_temporaries(tmp_path):
    dead = _dead_pid()
    keep = [tmp_path / "report.md", tmp_path / ".hidden", tmp_path / f".x.tmp-zz-{dead}"]
    for p in keep:
        p.write_text("mine")
    gone = tmp_path / f".x.tmp-{_host()}-{dead}-q.part"
    gone.write_text("stale")
    assert remove_stale(tmp_path) == [gone]
    assert all(p.exists() for p in keep)


@pytest.mark.parametrize("path", ["/dev/stdout", "/dev/fd/1", "/proc/self/fd/1", "link"])
def test_a_link_to_a_stream_never_replaces_the_file_behind_it(folder, path):
    """``/dev/stdout`` of a command whose output goes to a file resolves to that file: written
    through, the atomic rename would replace it (and everything printed before)."""
    log = folder / "log.txt"
    (folder / "link").symlink_to("/dev/stdout")
    target = str(folder / "link") if path == "link" else path
    with open(log, "w") as out:
        out.write("printed before\n")
        out.flush()
        r = subprocess.run([sys.executable, "-m", "swarmcomm", "export", str(folder / "X.sqlite"),
                            "--format", "csv", "--out", target], stdout=out,
                           stderr=subprocess.PIPE, text=True, timeout=120)
    assert r.returncode == 2 and "a process's open file" in r.stderr, r.stderr
    assert log.read_text() == "printed before\n"
    assert (folder / "link").is_symlink()


def test_the_file_that_is_the_command_s_own_output_is_refused(folder):
    log = folder / "out.csv"
    with open(log, "w") as out:
        r = subprocess.run([sys.executable, "-m", "swarmcomm", "export", str(folder / "X.sqlite"),
                            "--out", str(log)], stdout=out, stderr=subprocess.PIPE, text=True,
                           timeout=120)
    assert r.returncode == 2 and "this command's standard output" in r.stderr, r.stderr
