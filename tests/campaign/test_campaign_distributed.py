"""Dask: the same campaign on a real local cluster gives the same database."""

from __future__ import annotations

import os
import signal
import threading
import time

import pytest

from swarmcomm.campaign.design import load_campaign
from swarmcomm.campaign.runner import run_campaign
from swarmcomm.cli import main

from .conftest import assert_same_db, count_rows

distributed = pytest.importorskip("distributed")

pytestmark = pytest.mark.distributed


@pytest.fixture(scope="module")
def cluster():
    """A LocalCluster of two single-threaded worker processes (with nannies)."""
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None, silence_logs=40) as c:
        yield c


def test_local_cluster_gives_the_same_database(cluster, tiny, tmp_path):
    reference = tmp_path / "reference.sqlite"
    run_campaign(load_campaign(tiny), reference, workers=1)
    db = tmp_path / "dask.sqlite"
    assert main(["campaign", "run", str(tiny), "--db", str(db), "--no-progress",
                 "--scheduler", cluster.scheduler_address]) == 0
    assert_same_db(db, reference)

    def kernel_loads() -> int:
        # Loads from numba's on-disk cache plus compilations of the dynamics kernel in this
        # worker process, over every batch it ran.
        from swarmcomm.kernels.dynamics import advance_batch

        stats = advance_batch.stats
        return sum(stats.cache_hits.values()) + sum(stats.cache_misses.values())

    with distributed.Client(cluster.scheduler_address, set_as_default=False) as client:
        loads = client.run(kernel_loads)
    assert list(loads.values()) == [1, 1]  # 36 batches, the kernel compiled once per worker


def test_unreachable_scheduler(tiny, tmp_path, capsys, monkeypatch):
    import swarmcomm.campaign.backends as backends

    monkeypatch.setattr(backends, "DASK_CONNECT_TIMEOUT", "1s")
    db = tmp_path / "results.sqlite"
    assert main(["campaign", "run", str(tiny), "--db", str(db),
                 "--scheduler", "tcp://127.0.0.1:9"]) == 2
    assert "cannot reach the Dask scheduler at tcp://127.0.0.1:9" in capsys.readouterr().err
    assert not db.exists()


@pytest.mark.slow
def test_killed_worker_has_its_batch_rerun(cluster, slow, slow_reference, tmp_path):
    reference = slow_reference
    db = tmp_path / "dask.sqlite"
    result = {}

    def drive():
        result["report"] = run_campaign(load_campaign(slow), db,
                                        scheduler=cluster.scheduler_address)

    thread = threading.Thread(target=drive)
    thread.start()
    deadline = time.monotonic() + 120
    while count_rows(db) < 2 and time.monotonic() < deadline:
        time.sleep(0.02)
    with distributed.Client(cluster.scheduler_address, set_as_default=False) as client:
        pid = next(iter(client.run(os.getpid).values()))
        os.kill(pid, signal.SIGKILL)  # mid-batch; the nanny starts a new worker
        assert count_rows(db) < load_campaign(slow).total_trials
        thread.join(300)
        assert pid not in client.run(os.getpid).values()
    report = result["report"]
    assert (report.failed, report.remaining) == (0, 0)
    assert_same_db(db, reference)


def test_workers_that_lack_a_model_are_refused(cluster, tmp_path):
    import numpy as np

    from swarmcomm.campaign.design import Campaign
    from swarmcomm.comm.base import MODELS, CommModel, register
    from swarmcomm.config import ConfigError

    @register
    class DriverOnly(CommModel):
        """Known in this process only, as a model defined in a notebook cell."""

        name = "driver-only-test"

        def compute(self, scene, params, graph):
            for b in range(scene.pos.shape[0]):
                graph.set_rows(b, [np.zeros(0, int)] * scene.n_agents)

    try:
        campaign = Campaign.from_dict({"name": "d", "trials": 1, "models": [DriverOnly.name],
                                       "tasks": {"flock": {"fixed": {"N": 5, "steps": 3}}}})
        db = tmp_path / "d.sqlite"
        with pytest.raises(ConfigError, match="does not know communication model "
                                              "'driver-only-test'"):
            run_campaign(campaign, db, scheduler=cluster.scheduler_address)
        assert not list(tmp_path.glob("d.sqlite*"))
    finally:
        MODELS.remove(DriverOnly.name)


@pytest.fixture(scope="module")
def altered(tmp_path_factory):
    """A copy of the package with one metric changed (D, the dispersion, scaled by 1.01): what
    an out-of-date checkout on a worker would compute. Its numba caches are copied with it."""
    import shutil
    from pathlib import Path

    import swarmcomm

    root = tmp_path_factory.mktemp("altered")
    shutil.copytree(Path(swarmcomm.__file__).parent, root / "swarmcomm")
    plugin = root / "swarmcomm" / "metrics" / "dispersion.py"
    text = plugin.read_text()
    assert "100.0 * (d_last - d_first)" in text
    plugin.write_text(text.replace("100.0 * (d_last - d_first)", "101.0 * (d_last - d_first)"))
    return root


def _worker(address: str, path, name: str):
    import subprocess
    import sys

    env = {**os.environ, "PYTHONPATH": str(path)}
    return subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", address,
                             "--nthreads", "1", "--no-nanny", "--no-dashboard", "--name", name],
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def _wait_workers(address: str, n: int) -> None:
    with distributed.Client(address, set_as_default=False) as client:
        client.wait_for_workers(n, timeout=120)


@pytest.mark.slow
def test_a_worker_with_other_code_is_refused_at_connect(altered, tiny, tmp_path, capsys):
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                                  dashboard_address=":0", worker_dashboard_address=None,
                                  silence_logs=40) as c:
        bad = _worker(c.scheduler_address, altered, "altered")
        try:
            _wait_workers(c.scheduler_address, 2)
            db = tmp_path / "r.sqlite"
            assert main(["campaign", "run", str(tiny), "--db", str(db), "--no-progress",
                         "--scheduler", c.scheduler_address]) == 2
            err = capsys.readouterr().err
            assert "runs other code than this driver" in err and "code fingerprint" in err
            assert not db.exists()
        finally:
            bad.kill()
            bad.wait()


@pytest.mark.slow
def test_a_late_joiner_with_other_code_is_refused_and_its_batches_rerun(altered, slow,
                                                                       slow_reference,
                                                                       tmp_path):
    reference = slow_reference
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                                  dashboard_address=":0", worker_dashboard_address=None,
                                  silence_logs=40) as c:
        db = tmp_path / "dask.sqlite"
        result = {}

        def drive():
            result["report"] = run_campaign(load_campaign(slow), db, batch_size=1,
                                            scheduler=c.scheduler_address)

        thread = threading.Thread(target=drive)
        thread.start()
        deadline = time.monotonic() + 120
        while count_rows(db) < 1 and time.monotonic() < deadline:
            time.sleep(0.02)
        bad = _worker(c.scheduler_address, altered, "late-altered")
        try:
            thread.join(300)
        finally:
            bad.kill()
            bad.wait()
        assert not thread.is_alive()
    report = result["report"]
    assert report.refused, "the altered worker was never given a batch"
    assert report.done == count_rows(reference)
    assert_same_db(db, reference)  # not one row of the altered worker's making
