"""A metric written in one file: recorded by every trial of its tasks, stored by a campaign on
two workers, analysed in the report, with no other file touched; and refused when the workers
do not know it."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import numpy as np
import pandas as pd
import pytest

from swarmcomm.metrics.base import METRICS, TrialMetric, metric_plugins, register_metric
from swarmcomm.tasks.base import metric_catalog

PEAK = textwrap.dedent('''
    """A metric plugin: the largest mean out-degree over the iterations."""
    import numpy as np

    from swarmcomm.metrics import TrialMetric, register_metric


    @register_metric
    class PeakDegree(TrialMetric):
        name = "PEAKDEG"
        definition = "largest mean out-degree |N_i| over the iterations"
        unit = "links"
        higher_is_better = True
        title = "peak mean degree"
        tasks = ("disperse",)

        def start(self, cfg, pos, head):
            return np.zeros(pos.shape[0])

        def observe(self, state, t, pos, head, graph):
            links = graph.indptr[:, graph.n_agents] - graph.indptr[:, 0]
            np.maximum(state, links / graph.n_agents, out=state)

        def finish(self, state, pos, head):
            return state
''')

CAMPAIGN = """\
name: peak
seed: 3
trials: 2
tasks:
  disperse:
    fixed: {N: 14, steps: 25}
    factors: {N_o: [3]}
  avoid:
    fixed: {N: 14, steps: 25}
models: [metric, topological]
"""


def _run(args, path, code=None):
    code = code or "import sys; from swarmcomm.cli import main; sys.exit(main(sys.argv[1:]))"
    return subprocess.run([sys.executable, "-c", code, *args], cwd=path,
                          env={"PYTHONPATH": str(path), "PATH": "/usr/bin:/bin"},
                          capture_output=True, text=True, timeout=600)


def test_observe_hook_sees_every_iteration_and_only_its_tasks():
    import swarmcomm

    @register_metric
    class Count(TrialMetric):
        name = "COUNT-test"
        definition = "iterations observed"
        tasks = ("flock",)

        def start(self, cfg, pos, head):
            return np.zeros(pos.shape[0])

        def observe(self, state, t, pos, head, graph):
            state += 1

        def finish(self, state, pos, head):
            return state

    try:
        assert "COUNT-test" in metric_catalog() and METRICS.get("COUNT-test").observes()
        assert [m.name for m in metric_plugins("flock")] == ["COUNT-test", "D"]
        r = swarmcomm.simulate("flock", model="metric", N=8, steps=17, seed=2)
        assert r.metrics["COUNT-test"] == 17.0
        assert "COUNT-test" not in swarmcomm.simulate("goal", N=8, steps=5).metrics
    finally:
        METRICS.remove("COUNT-test")
    assert "COUNT-test" not in metric_catalog()


@pytest.mark.slow
def test_a_metric_in_one_file_is_recorded_stored_and_analysed(tmp_path):
    (tmp_path / "peakplugin.py").write_text(PEAK)
    (tmp_path / "c.yaml").write_text(CAMPAIGN)
    out = _run(["campaign", "run", "c.yaml", "--db", "c.sqlite", "--workers", "2",
                "--plugin", "peakplugin", "--plugin-path", ".", "--no-progress"], tmp_path)
    assert out.returncode == 0, out.stderr
    assert "8 trials done, 0 failed" in out.stdout
    out = _run(["export", "c.sqlite", "--out", "c.csv", "--plugin", "peakplugin",
                "--plugin-path", "."], tmp_path)
    assert out.returncode == 0, out.stderr
    frame = pd.read_csv(tmp_path / "c.csv")
    disperse = frame[frame["task"] == "disperse"]
    assert disperse["PEAKDEG"].notna().all() and (disperse["PEAKDEG"] > 0).all()
    assert frame.loc[frame["task"] == "avoid", "PEAKDEG"].isna().all()  # not its task
    # the peak is at least the mean over the iterations
    assert (disperse["PEAKDEG"] >= disperse["DEG"] - 1e-12).all()
    out = _run(["analyze", "c.sqlite", "--out", "rep", "--plugin", "peakplugin",
                "--plugin-path", "."], tmp_path)
    assert out.returncode == 0, out.stderr
    md = (tmp_path / "rep" / "report.md").read_text()
    assert "### disperse: PEAKDEG" in md and "| PEAKDEG | largest mean out-degree" in md
    assert (tmp_path / "rep" / "figures" / "disperse__PEAKDEG__all.png").is_file()


@pytest.mark.slow
def test_a_metric_only_the_driver_knows_is_refused(tmp_path):
    (tmp_path / "c.yaml").write_text(CAMPAIGN)
    code = textwrap.dedent(f'''
        exec(compile({PEAK!r}, "<notebook cell>", "exec"))
        import os
        from swarmcomm.campaign.design import load_campaign
        from swarmcomm.campaign.runner import run_campaign
        from swarmcomm.config import ConfigError
        try:
            run_campaign(load_campaign("c.yaml"), "nb.sqlite", workers=2)
        except ConfigError as err:
            print("refused:", err)
        print("written:", [f for f in os.listdir(".") if f.startswith("nb.sqlite")])
    ''')
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True,
                         text=True, timeout=600, env={"PATH": "/usr/bin:/bin"})
    assert out.returncode == 0, out.stderr
    assert "refused: local worker 1 does not know metric 'PEAKDEG'" in out.stdout
    assert "written: []" in out.stdout
