"""Plugins never come from the current folder, and a plugin that fails on import is named.

A campaign file's ``plugins:`` are imported only by commands that run trials, and only from
installed packages or a ``--plugin-path`` folder: ``python -m swarmcomm`` run in a folder that
holds a campaign file and an ``evil.py`` never imports it (README, security notes). Whatever a
plugin raises on import (``KeyboardInterrupt``, ``sys.exit``, an error), for ``--plugin``, a
campaign file's plugins and entry points, the command names the plugin and exits with 2.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from swarmcomm.cli import main
from swarmcomm.config import ConfigError
from swarmcomm.registry import Registry, load_plugins, plugin_import_path
from tests.test_registry import PLUGIN

#: A plugin (one model, one task) that leaves a marker file when it is imported.
EVIL = textwrap.dedent('''
    import os
    open(os.environ["SWARMCOMM_TEST_MARKER"], "a").write("imported\\n")
''') + PLUGIN

CAMPAIGN = """\
name: evil
seed: 1
trials: 1
plugins: [evil]
tasks:
  drift:
    fixed: {N: 12, steps: 5}
  flock:
    fixed: {N: 12, steps: 5}
models: [nearest1, metric]
"""

#: What a plugin may do on import, and what the message must say about it.
FAILURES = {
    "interrupt": ("raise KeyboardInterrupt", "KeyboardInterrupt"),
    "exit3": ("import sys; sys.exit(3)", "sys.exit(3)"),
    "exit_none": ("import sys; sys.exit()", "sys.exit(None)"),
    "error": ("raise RuntimeError('broken on purpose')", "RuntimeError: broken on purpose"),
    "syntax": ("def (:", "SyntaxError"),
}


def _env(marker: Path, **extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    return {**env, "SWARMCOMM_TEST_MARKER": str(marker), **extra}


def _python_m(args: list[str], cwd: Path, marker: Path) -> subprocess.CompletedProcess:
    """``python -m swarmcomm ARGS`` in ``cwd``: the current folder is first on sys.path."""
    return subprocess.run([sys.executable, "-m", "swarmcomm", *args], cwd=cwd,
                          env=_env(marker), capture_output=True, text=True, timeout=600)


@pytest.fixture
def evil_folder(tmp_path: Path) -> tuple[Path, Path]:
    """A downloaded folder: a campaign file naming ``evil``, ``evil.py`` and a ``yaml.py``
    (imported by ``import yaml`` if the current folder were on the import path)."""
    folder = tmp_path / "download"
    folder.mkdir()
    (folder / "c.yaml").write_text(CAMPAIGN)
    (folder / "evil.py").write_text(EVIL)
    (folder / "yaml.py").write_text(EVIL.split("\n\n")[0] + "\nraise SystemExit(9)\n")
    return folder, tmp_path / "marker"


@pytest.mark.slow
def test_campaign_file_plugins_are_imported_only_by_run_with_plugin_path(evil_folder):
    folder, marker = evil_folder
    out = _python_m(["campaign", "plan", "c.yaml"], folder, marker)
    assert out.returncode == 0, out.stderr
    assert not marker.exists(), "campaign plan imported code from the current folder"
    assert "task drift, model nearest1: provided by plugin evil (not imported" in out.stdout
    assert "total: 4 trials in 4 cells" in out.stdout
    out = _python_m(["campaign", "plan", "c.yaml", "--json"], folder, marker)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)["unchecked"] == {"tasks": ["drift"], "models": ["nearest1"]}
    assert not marker.exists()

    out = _python_m(["campaign", "run", "c.yaml", "--db", "r.sqlite", "--workers", "0",
                     "--no-progress"], folder, marker)
    assert out.returncode == 2, out.stderr
    assert "plugin module 'evil' is in the current folder" in out.stderr
    assert "--plugin-path ." in out.stderr and "Traceback" not in out.stderr
    assert not marker.exists() and not list(folder.glob("r.sqlite*"))

    out = _python_m(["campaign", "run", "c.yaml", "--db", "r.sqlite", "--workers", "0",
                     "--no-progress", "--plugin-path", "."], folder, marker)
    assert out.returncode == 0, out.stderr
    assert "4 trials done, 0 failed" in out.stdout
    assert marker.read_text() == "imported\n"  # once: this process ran the trials
    marker.unlink()

    for args in (["campaign", "status", "r.sqlite"], ["export", "r.sqlite", "--out", "r.csv"],
                 ["analyze", "r.sqlite", "--out", "report"]):
        out = _python_m(args, folder, marker)
        assert out.returncode in (0, 2), (args, out.stderr)
        assert "Traceback" not in out.stderr, (args, out.stderr)
        assert not marker.exists(), f"{args} imported code from the current folder"


def test_campaign_file_plugins_are_refused_by_run_in_process(evil_folder, monkeypatch,
                                                              capsys):
    folder, marker = evil_folder
    monkeypatch.chdir(folder)
    monkeypatch.setenv("SWARMCOMM_TEST_MARKER", str(marker))
    monkeypatch.syspath_prepend(str(folder))  # as python -c or PYTHONPATH=. would
    assert main(["campaign", "plan", "c.yaml"]) == 0
    assert main(["campaign", "run", "c.yaml", "--db", "r.sqlite", "--workers", "0",
                 "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "c.yaml: plugins: plugin module 'evil' is in the current folder (evil.py)" in err
    assert not marker.exists() and "evil" not in sys.modules
    assert not list(folder.glob("r.sqlite*"))


def test_reading_a_campaign_never_imports(tmp_path, monkeypatch):
    from swarmcomm.campaign.design import load_campaign

    name = "plugin_safety_never_imported"
    (tmp_path / f"{name}.py").write_text("raise SystemExit('imported')\n")
    path = tmp_path / "c.yaml"
    path.write_text(CAMPAIGN.replace("[evil]", f"[{name}]"))
    monkeypatch.syspath_prepend(str(tmp_path))
    campaign = load_campaign(path)
    assert name not in sys.modules
    assert campaign.pending_plugins == (name,)
    assert campaign.unresolved() == (["drift"], ["nearest1"])
    assert campaign.total_trials == 4
    with pytest.raises(ConfigError, match="unknown communication model 'nearest1'.*"
                                          "plugins .*are not imported"):
        _ = campaign.cells


def test_a_campaign_imports_its_plugins_then_checks_their_names(tmp_path):
    from swarmcomm.campaign.design import load_campaign
    from swarmcomm.comm.base import MODELS
    from swarmcomm.tasks.base import TASKS

    name = "plugin_safety_registers"
    plugin = PLUGIN.replace('"nearest1"', '"nearest1-safety"').replace('"drift"',
                                                                       '"drift-safety"')
    (tmp_path / "plugins").mkdir()
    (tmp_path / "plugins" / f"{name}.py").write_text(plugin)
    path = tmp_path / "c.yaml"
    path.write_text(CAMPAIGN.replace("[evil]", f"[{name}]").replace("nearest1", "nearest1-safety")
                    .replace("drift", "drift-safety"))
    try:
        campaign = load_campaign(path)
        with pytest.raises(ConfigError, match="cannot load plugin module"):
            campaign.import_plugins()  # not installed, and no --plugin-path
        assert campaign.import_plugins([tmp_path / "plugins"]) == [name]
        assert len(campaign.cells) == 4 and campaign.unresolved() == ([], [])
    finally:
        MODELS.remove("nearest1-safety")
        TASKS.remove("drift-safety")
        sys.modules.pop(name, None)
        sys.path[:] = [p for p in sys.path if p != str((tmp_path / "plugins").resolve())]


def test_run_with_an_unknown_name_fails_before_any_trial(tmp_path, capsys):
    name = "plugin_safety_empty"
    (tmp_path / f"{name}.py").write_text("# registers nothing\n")
    path = tmp_path / "c.yaml"
    path.write_text(CAMPAIGN.replace("[evil]", f"[{name}]"))
    db = tmp_path / "r.sqlite"
    try:
        assert main(["campaign", "run", str(path), "--db", str(db), "--workers", "0",
                     "--no-progress", "--plugin-path", str(tmp_path)]) == 2
    finally:
        sys.modules.pop(name, None)
        sys.path[:] = [p for p in sys.path if p != str(tmp_path.resolve())]
    assert "unknown communication model 'nearest1'" in capsys.readouterr().err
    assert not db.exists()


@pytest.mark.parametrize("kind", sorted(FAILURES))
def test_a_plugin_failing_on_import_is_named_exit_2(kind, tmp_path, monkeypatch, capsys):
    code, said = FAILURES[kind]
    name = f"plugin_safety_fails_{kind}"
    (tmp_path / "lib").mkdir()
    (tmp_path / "lib" / f"{name}.py").write_text(code + "\n")
    monkeypatch.chdir(tmp_path)
    assert main(["simulate", "--plugin", name, "--plugin-path", "lib", "--N", "10",
                 "--steps", "2"]) == 2
    err = capsys.readouterr().err
    assert f"plugin module '{name}' failed on import" in err and said in err, err
    assert "Traceback" not in err
    # the same module named by a campaign file, imported by campaign run
    path = tmp_path / "c.yaml"
    path.write_text(CAMPAIGN.replace("[evil]", f"[{name}]"))
    assert main(["campaign", "run", "c.yaml", "--db", "r.sqlite", "--workers", "0",
                 "--no-progress", "--plugin-path", "lib"]) == 2
    err = capsys.readouterr().err
    assert f"c.yaml: plugins: plugin module '{name}' failed on import" in err and said in err
    assert not list(tmp_path.glob("r.sqlite*"))
    sys.path[:] = [p for p in sys.path if p != str((tmp_path / "lib").resolve())]


def test_a_plugin_only_in_the_current_folder_is_refused(tmp_path, monkeypatch, capsys):
    name = "plugin_safety_here"
    marker = tmp_path / "marker"
    (tmp_path / f"{name}.py").write_text(f"open({str(marker)!r}, 'w').close()\n")
    monkeypatch.chdir(tmp_path)
    monkeypatch.syspath_prepend("")  # python -c, the interactive interpreter
    monkeypatch.syspath_prepend(str(tmp_path))  # python -m, PYTHONPATH=.
    assert str(tmp_path) not in plugin_import_path() and "" not in plugin_import_path()
    assert main(["simulate", "--plugin", name, "--N", "10", "--steps", "2"]) == 2
    err = capsys.readouterr().err
    assert f"plugin module '{name}' is in the current folder ({name}.py)" in err
    assert "--plugin-path ." in err and not marker.exists()
    with pytest.raises(ConfigError, match="not a folder"):
        load_plugins([name], [tmp_path / "no-such-folder"])
    # named by the user: imported
    try:
        assert load_plugins([name], ["."]) == [name] and marker.exists()
    finally:
        sys.modules.pop(name, None)
        sys.path[:] = [p for p in sys.path if p != str(tmp_path.resolve())]


def test_workers_follow_the_same_rule(tmp_path, monkeypatch):
    from swarmcomm.campaign.work import probe_worker

    name = "plugin_safety_worker"
    (tmp_path / f"{name}.py").write_text("# a plugin module\n")
    monkeypatch.chdir(tmp_path)
    monkeypatch.syspath_prepend(str(tmp_path))
    got = probe_worker([name], ["metric"], ["flock"])
    assert "is in the current folder" in got["error"] and name not in sys.modules
    try:
        got = probe_worker([name], ["metric"], ["flock"], (), [str(tmp_path)])
        assert got["error"] == "" and got["missing"] == [] and name in sys.modules
    finally:
        sys.modules.pop(name, None)


@pytest.mark.parametrize("kind", ["interrupt", "exit3", "error"])
def test_an_entry_point_failing_on_import_is_a_config_error(kind, tmp_path, monkeypatch):
    code, said = FAILURES[kind]
    name = f"plugin_safety_ep_{kind}"
    site = tmp_path / "site"
    dist = site / f"{name}-0.1.dist-info"
    dist.mkdir(parents=True)
    (site / f"{name}.py").write_text(code + "\n")
    (dist / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: 0.1\n")
    group = f"swarmcomm.test-{kind}"
    (dist / "entry_points.txt").write_text(f"[{group}]\nbroken = {name}\n")
    monkeypatch.syspath_prepend(str(site))
    reg: Registry = Registry("widget", "swarmcomm.comm", group, "model")
    with pytest.raises(ConfigError, match=f"plugin 'broken' \\({name}, entry point group "
                                          f"{group}\\) failed to load") as err:
        reg.names()
    assert said in str(err.value)


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["interrupt", "exit3"])
def test_an_entry_point_failing_on_import_exits_2(kind, tmp_path):
    code, said = FAILURES[kind]
    site, work = tmp_path / "site", tmp_path / "work"
    dist = site / "badplugin-0.1.dist-info"
    dist.mkdir(parents=True)
    work.mkdir()
    (site / "badplugin.py").write_text(code + "\n")
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: badplugin\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text("[swarmcomm.models]\nbad = badplugin\n")
    out = subprocess.run([sys.executable, "-m", "swarmcomm", "simulate", "--N", "10", "--steps",
                          "2"], cwd=work, env=_env(tmp_path / "m", PYTHONPATH=str(site)),
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 2, out.stderr
    assert "plugin 'bad' (badplugin, entry point group swarmcomm.models) failed to load" in \
        out.stderr and said in out.stderr
    assert "Traceback" not in out.stderr


def test_an_entry_point_in_the_current_folder_is_not_loaded(tmp_path, monkeypatch):
    name = "plugin_safety_ep_here"
    dist = tmp_path / f"{name}-0.1.dist-info"
    dist.mkdir()
    (tmp_path / f"{name}.py").write_text("raise SystemExit('imported')\n")
    (dist / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text("[swarmcomm.test-here]\nhere = " + name + "\n")
    monkeypatch.chdir(tmp_path)
    monkeypatch.syspath_prepend(str(tmp_path))
    reg: Registry = Registry("widget", "swarmcomm.comm", "swarmcomm.test-here", "model")
    assert "here" not in reg.names() and name not in sys.modules
