"""Plugins in campaigns: --plugin, a campaign file's plugins, and the check of the workers.

The plugin module lies in the folder the command runs in, so every command that imports it
names that folder with ``--plugin-path .`` (plugins are never imported from the current folder
otherwise: tests/test_plugin_safety.py)."""

import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from tests.test_registry import PLUGIN

CAMPAIGN = """\
name: plug
seed: 1
trials: 2
{plugins}tasks:
  drift:
    fixed: {{N: 16, steps: 15}}
models: [nearest1, metric]
"""


def swarmcomm(args, path: Path) -> subprocess.CompletedProcess:
    code = "import sys; from swarmcomm.cli import main; sys.exit(main(sys.argv[1:]))"
    return subprocess.run([sys.executable, "-c", code, *args], cwd=path,
                          env={"PYTHONPATH": str(path), "PATH": "/usr/bin:/bin"},
                          capture_output=True, text=True, timeout=600)


@pytest.fixture
def plugin_dir(tmp_path):
    (tmp_path / "myplugin.py").write_text(PLUGIN)
    (tmp_path / "c.yaml").write_text(CAMPAIGN.format(plugins=""))
    (tmp_path / "with_plugins.yaml").write_text(CAMPAIGN.format(plugins="plugins: [myplugin]\n"))
    return tmp_path


@pytest.mark.slow
def test_plugin_on_the_command_line_reaches_two_workers(plugin_dir):
    out = swarmcomm(["campaign", "run", "c.yaml", "--db", "c.sqlite", "--workers", "2",
                     "--plugin", "myplugin", "--plugin-path", ".", "--no-progress"], plugin_dir)
    assert out.returncode == 0, out.stderr
    assert "4 trials done, 0 failed" in out.stdout
    out = swarmcomm(["simulate", "drift", "--model", "nearest1", "--plugin", "myplugin",
                     "--plugin-path", ".", "--N", "10", "--steps", "5", "--json"], plugin_dir)
    assert out.returncode == 0, out.stderr


@pytest.mark.slow
def test_campaign_file_names_its_plugins(plugin_dir):
    out = swarmcomm(["campaign", "run", "with_plugins.yaml", "--db", "p.sqlite", "--workers",
                     "2", "--plugin-path", ".", "--no-progress"], plugin_dir)
    assert out.returncode == 0, out.stderr
    assert "4 trials done, 0 failed" in out.stdout


def test_unknown_model_is_refused_before_anything_is_written(plugin_dir):
    out = swarmcomm(["campaign", "run", "c.yaml", "--db", "c.sqlite", "--no-progress"],
                    plugin_dir)
    assert out.returncode == 2
    assert "unknown task 'drift'" in out.stderr or "unknown communication model" in out.stderr
    assert not list(plugin_dir.glob("c.sqlite*"))


@pytest.mark.slow
def test_a_model_only_the_driver_knows_is_refused(plugin_dir):
    # As in a notebook: the plugin's classes exist in the driver's __main__ only.
    code = textwrap.dedent(f'''
        exec(compile({PLUGIN!r}, "<notebook cell>", "exec"))
        from swarmcomm.campaign.design import load_campaign
        from swarmcomm.campaign.runner import run_campaign
        from swarmcomm.config import ConfigError
        campaign = load_campaign("c.yaml")
        try:
            run_campaign(campaign, "nb.sqlite", workers=2)
        except ConfigError as err:
            print("refused:", err)
        import os
        print("written:", [f for f in os.listdir(".") if f.startswith("nb.sqlite")])
        report = run_campaign(campaign, "inline.sqlite", workers=0)
        print("inline:", report.done, report.failed)
    ''')
    out = subprocess.run([sys.executable, "-c", code], cwd=plugin_dir, capture_output=True,
                         text=True, timeout=600, env={"PATH": "/usr/bin:/bin"})
    assert out.returncode == 0, out.stderr
    assert "refused: local worker 1 does not know communication model 'nearest1'" in out.stdout
    assert "--workers 0" in out.stdout
    assert "written: []" in out.stdout
    assert "inline: 4 0" in out.stdout
