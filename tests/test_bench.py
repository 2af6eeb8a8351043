"""The benchmark's sampling and projection (its timings are never asserted)."""

from collections import Counter

import pytest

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
