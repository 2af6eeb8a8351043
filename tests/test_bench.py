"""The benchmark's sampling, projection and targets (its timings are never asserted)."""

import math
from collections import Counter

import pytest

from swarmcomm import bench
from swarmcomm.bench import project_from_rates, sample_cells
from swarmcomm.campaign.design import load_campaign


def test_campaign_sample_covers_every_task_and_model_level_in_proportion():
    cells = load_campaign("paper").cells
    sample = sample_cells(cells, every=24)
    levels = Counter((c.task, c.key.split("/")[1]) for c in sample)
    full = Counter((c.task, c.key.split("/")[1]) for c in cells)
    assert set(levels) == set(full)  # every (task, model level), not one model by stride
    for group, count in full.items():
        assert levels[group] == -(-count // 24)
    assert sample_cells(cells, every=24) == sample  # seeded


def test_projection_from_rates_adds_each_cells_agent_steps():
    rates = {(m, n): 1e6 for m in ("metric", "topological", "visual") for n in (50, 200)}
    campaign = load_campaign("paper")
    steps = sum(c.config.swarm.N * c.config.steps for c in campaign.cells) * campaign.trials
    assert project_from_rates(rates) == pytest.approx(steps / 1e6 / 3600)
    assert project_from_rates({("metric", 200): 1e6}) is None


# --------------------------------------------------------------------------- the targets
RATES = {("metric", 200): 0.5e6, ("metric", 1000): 0.4e6, ("metric", 5000): 0.2e6,
         ("topological", 200): 3.3e6, ("topological", 5000): 2.5e6,
         ("visual", 200): 0.5e6, ("visual", 5000): 30e3}


def _by_name(targets):
    return {t.name: t for t in targets}


def test_rate_targets_are_issue_23s_beside_the_measured_rates():
    assert bench.TARGETS == {"metric": 1e6, "topological": 3e6, "visual": 0.5e6}
    assert bench.LARGE_TARGETS == {("visual", 5000): 60e3}
    got = _by_name(bench.rate_targets(RATES))
    assert got["metric @ N=200"].ratio == pytest.approx(0.5)
    assert got["metric @ N=200"].met is False
    assert got["topological @ N=200"].ratio == pytest.approx(1.1)
    assert got["topological @ N=200"].met is True
    assert got["visual @ N=200"].met is True  # exactly on the target counts as met
    assert got["visual @ N=5000"].target == 60e3
    assert got["visual @ N=5000"].ratio == pytest.approx(0.5)
    # Within log N of the N = 200 rate: at N, at least rate(200) x log 200 / log N.
    bound = 0.5e6 * math.log(200) / math.log(5000)
    check = got["metric @ N=5000, within log N of N=200"]
    assert check.target == pytest.approx(bound) and check.measured == 0.2e6
    assert check.met is False  # 0.2 M < 0.311 M
    check = got["metric @ N=1000, within log N of N=200"]
    assert check.target == pytest.approx(0.5e6 * math.log(200) / math.log(1000))
    assert check.met is True  # 0.4 M > 0.383 M
    check = got["topological @ N=5000, within log N of N=200"]
    assert check.met is True and check.ratio == pytest.approx(2.5e6 / (3.3e6 * math.log(200)
                                                                        / math.log(5000)))
    assert not any("visual @ N=5000, within" in name for name in got)  # visual: no log N rule


def test_a_target_at_a_size_not_measured_is_said_so():
    got = _by_name(bench.rate_targets({("visual", 200): 0.6e6, ("metric", 50): 1e6}))
    assert got["visual @ N=5000"].measured is None and got["visual @ N=5000"].met is None
    assert got["metric @ N=200"].met is None
    assert got["metric @ N=5000, within log N of N=200"].met is None  # no N = 200 rate
    lines = bench.format_targets(list(got.values()))
    assert any("visual @ N=5000" in line and line.endswith("not measured") for line in lines)
    assert any("visual @ N=200" in line and line.endswith("met") for line in lines)


def test_campaign_targets_are_ceilings():
    hours, memory = bench.campaign_targets(1.5, 1.0e9)
    assert hours.target == 1.0 and hours.ratio == pytest.approx(1.5) and hours.met is False
    assert memory.target == 2e9 and memory.ratio == pytest.approx(0.5) and memory.met is True
    assert bench.campaign_targets(1.0, None)[0].met is True
    assert bench.campaign_targets(1.0, None)[1].met is None


def test_format_targets_prints_figure_target_ratio_and_verdict():
    lines = bench.format_targets(bench.rate_targets(RATES)
                                 + bench.campaign_targets(2.7, 1.2e9))
    text = "\n".join(lines)
    row = next(line for line in lines if "metric @ N=200" in line)
    assert "500 k/s" in row and ">= 1 M/s" in row and "0.50" in row and row.endswith("missed")
    row = next(line for line in lines if "visual @ N=5000" in line)
    assert "30 k/s" in row and ">= 60 k/s" in row and row.endswith("missed")
    row = next(line for line in lines if "campaign on 2 cores" in line)
    assert "2.7 h" in row and "<= 1 h" in row and "2.70" in row and row.endswith("missed")
    row = next(line for line in lines if "peak memory" in line)
    assert "1.2 GB" in row and "<= 2 GB" in row and "0.60" in row and row.endswith("met")
    assert "within log N" in text


def test_peak_memory_adds_each_workers_largest_peak_and_the_drivers():
    reports = [(11, 100), (12, 300), (11, 250), (12, 200)]
    assert bench.peak_memory(reports) == 550
    assert bench.peak_memory(reports, driver=50) == 600
    assert bench.peak_memory([]) == 0
    assert bench._peak_rss() > 0  # this process's own, bytes


def test_run_bench_prints_the_targets_beside_the_rates(monkeypatch):
    monkeypatch.setattr(bench, "measure", lambda model, n, seconds=1.0: RATES[(model, n)])
    lines = []
    got = bench.run_bench(["metric", "topological", "visual"], [200, 5000], 0.1,
                          out=lines.append)
    assert got == {k: v for k, v in RATES.items() if k[1] in (200, 5000)}
    text = "\n".join(lines)
    assert "targets (issue 23)" in text
    for name in ("metric @ N=200", "topological @ N=200", "visual @ N=200",
                 "visual @ N=5000", "metric @ N=5000, within log N of N=200",
                 "topological @ N=5000, within log N of N=200",
                 "full paper campaign on 2 cores (from the rates)"):
        row = next(line for line in lines if name in line)
        assert row.endswith(("met", "missed"))


def test_campaign_throughput_prints_the_hour_and_the_memory_targets(monkeypatch):
    import concurrent.futures

    class InlinePool:  # the pool's bookkeeping without processes or timings
        def __init__(self, workers):
            pass

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            return False

        map = staticmethod(map)

    def fake_cell(args):
        cfg, seeds = args
        return (cfg.task, cfg.comm.model), 0.01 * len(seeds), len(seeds), 7, 300_000_000

    monkeypatch.setattr(concurrent.futures, "ProcessPoolExecutor", InlinePool)
    monkeypatch.setattr(bench, "_run_cell", fake_cell)
    lines = []
    got = bench.campaign_throughput(every=1000, workers=2, trials=1, out=lines.append)
    # 0.01 s per trial: 115,200 trials = 1152 core-seconds, on 2 cores 0.16 h.
    assert got["hours_on_target_cores"] == pytest.approx(115_200 * 0.01 / 2 / 3600)
    assert got["peak_bytes"] >= 300_000_000  # the one worker's peak and the driver's
    text = "\n".join(lines)
    assert "a real campaign's hold 25 (--trials 25 measures those)" in text
    row = next(line for line in lines if "full paper campaign on 2 cores" in line)
    assert "<= 1 h" in row and row.endswith("met")
    row = next(line for line in lines if "peak memory of the campaign's processes" in line)
    assert "<= 2 GB" in row and row.endswith(("met", "missed"))
