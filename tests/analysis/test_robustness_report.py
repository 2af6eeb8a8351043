"""The report's section "Robustness of the recommendations" on a synthetic robustness study."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from swarmcomm.analysis import analyze_frame
from swarmcomm.analysis.robustness import compute_robustness, plot_robustness

PRIMARY = ["PR", "D"]  # goal's and avoid's primary metrics: the figures stay few


def _study(campaign_factory) -> pd.DataFrame:
    """goal and avoid under three readings: ``zone_sums=plain`` plants another best model for
    goal; ``spread=push`` (goal only) has the default's model means with a spread so wide
    that the best does not differ significantly from the runner-up."""
    parts = []
    for i, (reading, effects, tasks) in enumerate([
            ("default", {"goal": {"metric": 3.0}, "avoid": {"visual": 3.0}}, ["goal", "avoid"]),
            ("zone_sums=plain", {"goal": {"visual": 6.0}, "avoid": {"visual": 3.0}},
             ["goal", "avoid"])]):
        frame = campaign_factory(replicates=2, effects=effects, fail_rate=0.0, seed=i,
                                 tasks=tasks)
        frame["reading"] = reading
        parts.append(frame)
    push = parts[0][parts[0]["task"] == "goal"].copy()
    noise = pd.Series(np.random.default_rng(7).normal(0.0, 40.0, len(push)), index=push.index)
    push["PR"] += noise - noise.groupby(push["model"]).transform("mean")  # the same means
    push["reading"] = "spread=push"
    parts.append(push)
    out = pd.concat(parts, ignore_index=True)
    out["key"] = out["key"] + "@reading=" + out["reading"]
    return out


@pytest.fixture(scope="module")
def report(campaign_factory, tmp_path_factory):
    frame = _study(campaign_factory)
    out = tmp_path_factory.mktemp("robustness") / "rep"
    return frame, out, analyze_frame(frame, out, metrics=PRIMARY)


def test_comparisons_use_the_default_reading(report):
    frame, out, tables = report
    rec = tables["recommendation"].set_index("task")
    default = frame[frame["reading"] == "default"]
    assert rec.loc["goal", "best"] == "metric" and rec.loc["avoid", "best"] == "visual"
    n = tables["descriptive"].groupby("task")["n"].sum()
    compared = default[(default["model"] != "topological") | (default["n_top"] == 7)]
    assert n["goal"] == (compared["task"] == "goal").sum()
    text = (out / "report.md").read_text()
    assert ("The comparisons use the default reading; the other readings appear in section "
            "Robustness of the recommendations.") in text


def test_planted_reading_is_reported_as_a_change(report):
    _, out, tables = report
    verdict = tables["robustness_verdict"].set_index("task")
    assert verdict.loc["goal", "verdict"] == "changes under: zone_sums=plain"
    assert verdict.loc["avoid", "verdict"] == "holds under every reading"
    assert verdict.loc["avoid", "not_applicable"] == "spread=push"
    rows = tables["robustness"].set_index(["task", "reading"])
    assert rows.loc[("goal", "zone_sums=plain"), "best"] == "visual"
    assert bool(rows.loc[("goal", "zone_sums=plain"), "changes"])
    assert bool(rows.loc[("goal", "zone_sums=plain"), "significant"])
    assert rows.loc[("goal", "default"), "best"] == "metric"
    assert not bool(rows.loc[("goal", "spread=push"), "significant"])  # no planted effect
    assert ("avoid", "spread=push") not in rows.index
    # The default reading's row is the Recommendation section's.
    rec = tables["recommendation"].set_index("task")
    assert rows.loc[("goal", "default"), "p"] == rec.loc["goal", "p"]
    text = (out / "report.md").read_text()
    section = text.split("## Robustness of the recommendations", 1)[1].split("\n## ", 1)[0]
    assert "changes under: zone_sums=plain" in section and "holds under every reading" in section
    assert "figures/robustness.png" in section
    assert (out / "tables" / "robustness.csv").is_file()


def test_the_figure_is_drawn(report, tmp_path):
    from PIL import Image

    _, out, tables = report
    png = out / "figures" / "robustness.png"
    assert png.is_file() and png.stat().st_size > 10_000
    with Image.open(png) as im:
        width, height = im.size
        colours = len(np.unique(np.asarray(im.convert("RGB")).reshape(-1, 3), axis=0))
    assert width > height > 200 and colours > 50  # cells, hatching, text: not blank
    assert "robustness" in set(tables["figures"]["kind"])


def test_compute_without_the_report(campaign_factory, tmp_path):
    """The section from the computation alone, each reading through the report's choice."""
    from swarmcomm.analysis.context import Context
    from swarmcomm.analysis.inputs import prepare
    from swarmcomm.analysis.plots import model_colors
    from swarmcomm.analysis.stats import ordered_models

    full = prepare(_study(campaign_factory), PRIMARY, reading=None)
    models = ordered_models(full["model"].unique().tolist())
    ctx = Context(out_dir=tmp_path, n_top=7, alpha=0.05, metrics=PRIMARY, excluded=PRIMARY,
                  reference=None, models=models, colors=model_colors(models), figures=False)
    rob = compute_robustness(full, ctx)
    assert rob.readings == ["default", "zone_sums=plain", "spread=push"]
    assert list(rob.verdicts["verdict"]) == ["changes under: zone_sums=plain",
                                             "holds under every reading"]
    assert plot_robustness(rob, ctx.colors, tmp_path / "r.png") > 0
    assert (tmp_path / "r.png").stat().st_size > 10_000
