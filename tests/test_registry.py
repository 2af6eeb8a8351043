"""The plugin registries: built-ins always load, whatever registers first; entry points."""

import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from swarmcomm.comm import names as model_names
from swarmcomm.config import ConfigError
from swarmcomm.registry import Registry, load_plugins
from swarmcomm.tasks import names as task_names

PLUGIN = textwrap.dedent('''
    """A plugin module: one communication model and one task."""
    import numpy as np

    from swarmcomm.comm.base import CommModel, register
    from swarmcomm.tasks.base import register as register_task
    from swarmcomm.tasks.flock import Flock


    @register
    class Nearest1(CommModel):
        name = "nearest1"

        def compute(self, scene, params, graph):
            for b in range(scene.pos.shape[0]):
                p = scene.pos[b, : scene.n_agents]
                d = np.hypot(*(p[:, None] - p[None]).transpose(2, 0, 1))
                np.fill_diagonal(d, np.inf)
                rows = [np.argsort(d[i], kind="stable")[:1] for i in range(len(p))]
                graph.set_rows(b, rows)


    @register_task
    class Drift(Flock):
        name = "drift"
''')


def run_python(code: str, path: Path, cwd: Path | None = None) -> subprocess.CompletedProcess:
    env = {"PYTHONPATH": str(path), "PATH": "/usr/bin:/bin"}
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], cwd=cwd or path,
                          env=env, capture_output=True, text=True, timeout=300)


def installed(tmp_path: Path) -> tuple[Path, Path]:
    """(a site folder on PYTHONPATH, a separate working folder): entry points are read from
    installed distributions only, never from the current folder."""
    (tmp_path / "site").mkdir()
    (tmp_path / "work").mkdir()
    return tmp_path / "site", tmp_path / "work"


def test_registering_first_keeps_every_builtin(tmp_path):
    (tmp_path / "myplugin.py").write_text(PLUGIN)
    out = run_python('''
        import myplugin  # registers before swarmcomm has loaded any built-in
        import swarmcomm
        from swarmcomm.comm import names
        from swarmcomm.tasks import names as tasks
        assert {"metric", "topological", "visual", "nearest1"} <= set(names()), names()
        assert {"goal", "follow", "drift"} <= set(tasks()), tasks()
        r = swarmcomm.simulate("flock", model="metric", N=10, steps=5)
        r = swarmcomm.simulate("drift", model="nearest1", N=10, steps=5)
        print("ok", r.metrics["DEG"])
    ''', tmp_path)
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith("ok 1.0")


def test_entry_points_load_installed_plugins(tmp_path):
    site, work = installed(tmp_path)
    (site / "myplugin.py").write_text(PLUGIN)
    dist = site / "myplugin-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: myplugin\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text(
        "[swarmcomm.models]\nnearest1 = myplugin\n\n[swarmcomm.tasks]\ndrift = myplugin:Drift\n")
    out = run_python('''
        from swarmcomm.comm import names
        from swarmcomm.tasks import names as tasks
        print(sorted(set(names()) & {"nearest1", "metric"}), "drift" in tasks())
    ''', site, work)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "['metric', 'nearest1'] True"


def test_builtins_after_user_registration_in_process():
    assert {"metric", "topological", "visual", "delaunay"} <= set(model_names())
    assert {"targets", "goal", "rally", "disperse", "avoid", "follow", "flock"} <= set(
        task_names())


def test_duplicate_names_are_refused():
    reg: Registry = Registry("widget", "swarmcomm.comm", "swarmcomm.no-such-group", "model")

    class A:
        name = "a"

    class B:
        name = "a"

    reg.register(A)
    reg.register(A)  # the same class again (a module imported twice) is fine
    with pytest.raises(ValueError, match="already registered"):
        reg.register(B)


def test_unknown_plugin_module_is_a_config_error():
    with pytest.raises(ConfigError, match="no_such_plugin_module"):
        load_plugins(["no_such_plugin_module"])


def test_metric_plugins_by_entry_point_and_registered_first(tmp_path):
    from tests.metrics.test_metric_plugins import PEAK

    (tmp_path / "peakplugin.py").write_text(PEAK)
    out = run_python('''
        import peakplugin  # registers before swarmcomm has loaded the built-in metrics
        from swarmcomm.metrics.base import METRICS
        print(METRICS.names())
    ''', tmp_path)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "['D', 'PEAKDEG']"
    site, work = installed(tmp_path)
    (tmp_path / "peakplugin.py").rename(site / "peakdist.py")
    dist = site / "peakdist-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: peakdist\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text("[swarmcomm.metrics]\nPEAKDEG = peakdist:PeakDegree\n")
    out = run_python('''
        from swarmcomm.tasks.base import metric_catalog
        print("PEAKDEG" in metric_catalog(), metric_catalog()["PEAKDEG"].unit)
    ''', site, work)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "True links"
