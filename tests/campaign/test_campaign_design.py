"""Design: full-factorial expansion, the paper preset, keys, seeds and strict validation."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from swarmcomm.campaign.design import (
    PAPER,
    Campaign,
    format_level,
    load_campaign,
    trial_seed,
)
from swarmcomm.cli import main
from swarmcomm.config import ConfigError

from .conftest import TINY, write_campaign

EXAMPLES = Path(__file__).resolve().parents[2] / "examples" / "campaigns"
PAPER_COUNTS = {"targets": 32_400, "goal": 10_800, "rally": 32_400, "disperse": 32_400,
                "avoid": 3_600, "follow": 3_600}


def test_paper_counts_structure():
    campaign = Campaign.from_dict(PAPER, validate=False)  # structure only
    assert {t: n for t, (_, n) in campaign.counts().items()} == PAPER_COUNTS
    assert campaign.total_trials == 115_200
    assert [m.label for m in campaign.models] == [
        "metric", "visual", "topological,n_top=5", "topological,n_top=6",
        "topological,n_top=7", "topological,n_top=8"]


def test_paper_plan_cli(capsys):
    assert main(["campaign", "plan", "paper"]) == 0
    out = capsys.readouterr().out
    assert "115,200" in out
    for task, n in PAPER_COUNTS.items():
        assert task in out and f"{n:,}" in out
    assert main(["campaign", "plan", "paper", "--json"]) == 0
    plan = json.loads(capsys.readouterr().out)
    assert plan["total_trials"] == 115_200 and plan["total_cells"] == 4_608
    assert {t: v["trials"] for t, v in plan["tasks"].items()} == PAPER_COUNTS
    one = Campaign.from_dict(PAPER, validate=False).with_trials(1)
    assert one.total_trials == 4_608 and one.counts()["avoid"] == (144, 144)


def test_paper_cells_resolve_ratios():
    paper = load_campaign("paper")
    cell = next(c for c in paper.cells if c.key == (
        "rally/topological,n_top=6/N=100,g=2,p_i=0.16,r_a_ratio=2,r_o_ratio=1.5,r_r=20"))
    cfg = cell.config
    assert (cfg.swarm.N, cfg.zones.r_r, cfg.zones.r_o, cfg.zones.r_a) == (100, 20, 30, 60)
    assert (cfg.comm.model, cfg.comm.n_top, cfg.steps) == ("topological", 6, 750)
    assert (cfg.params.p_i, cfg.params.g) == (0.16, 2)
    assert cell.columns == {"N": 100, "r_r": 20.0, "r_o": 30.0, "r_o_ratio": 1.5, "r_a": 60.0,
                            "r_a_ratio": 2.0, "p_i": 0.16, "g": 2, "n_top": 6}
    metric = next(c for c in paper.cells if c.task == "avoid" and c.model == "metric")
    assert metric.columns["n_top"] is None and metric.config.steps == 200
    assert paper.factor_columns == ["N", "r_r", "r_o", "r_o_ratio", "r_a", "r_a_ratio",
                                    "N_o", "N_t", "p_i", "g", "s"]


def test_paper_yaml_is_the_preset():
    from_file = Campaign.from_yaml(EXAMPLES / "paper.yaml")
    preset = Campaign.preset("paper")
    assert from_file.definition() == preset.definition()
    assert from_file.fingerprint == preset.fingerprint


def test_quick_yaml_covers_every_task_and_model():
    quick = load_campaign(EXAMPLES / "quick.yaml")
    tasks = {"targets", "goal", "rally", "disperse", "avoid", "follow"}
    assert {d.task for d in quick.tasks} == tasks
    for task in tasks:
        for model in ("metric", "visual", "topological"):
            cells = [c for c in quick.cells if c.task == task and c.model == model]
            assert len(cells) * quick.trials >= 3
            assert len(cells) >= 2  # varied factors
            assert all(c.config.swarm.N <= 50 for c in cells)
            if model == "topological":
                assert {c.config.comm.n_top for c in cells} == {7}


def test_keys_are_canonical(tmp_path):
    a = Campaign.from_yaml(write_campaign(tmp_path, TINY, "a.yaml"))
    # The same campaign written differently: other key order, floats for ints.
    b = Campaign.from_dict({
        "models": ["metric", {"topological": {"n_top": [3, 5]}}],
        "tasks": {"flock": {"steps": 25},
                  "disperse": {"factors": {"s": [0.5]}, "fixed": {"N_o": 1}, "steps": 20}},
        "common": {"factors": {"r_o": {"levels": [1.5, 2], "times": "r_r"},
                               "r_r": [10.0, 12.0]}, "fixed": {"N": 16}},
        "trials": 1, "seed": 11, "name": "other"})
    assert [c.key for c in a.cells] != [] and sorted(c.key for c in a.cells) == sorted(
        c.key for c in b.cells)
    assert a.fingerprint == b.fingerprint  # replicates and name are not part of it
    assert a.cells[0].key == "flock/metric/r_o_ratio=1.5,r_r=10"
    keys = [t.key for t in a.iter_trials()]
    assert len(keys) == len(set(keys)) == a.total_trials == 2 * 2 * 3 * 2 * 3


def test_trial_seed():
    key = "flock/metric/r_o_ratio=1.5,r_r=10/0"
    seed = trial_seed(11, key)
    assert seed == trial_seed(11, key) and 0 <= seed < 2**63
    assert seed != trial_seed(12, key) and seed != trial_seed(11, key[:-1] + "1")
    import hashlib

    words = tuple(int(w) for w in np.frombuffer(hashlib.sha256(key.encode()).digest(), "<u4"))
    state = np.random.SeedSequence(11, spawn_key=words).generate_state(2, np.uint32)
    assert seed == (int(state[1]) << 32 | int(state[0])) & (2**63 - 1)


def test_format_level():
    assert [format_level(v) for v in (10, 10.0, 0.08, None, True, "additive", 1e20)] == [
        "10", "10", "0.08", "none", "true", "additive", "1e+20"]


def test_task_entries_replace_common_ones(tmp_path):
    c = Campaign.from_dict({
        "common": {"fixed": {"N": 16, "steps": 10}, "factors": {"r_r": [10, 12]}},
        "tasks": {"flock": {"fixed": {"r_r": 11}, "factors": {"N": [12, 14]}},
                  "disperse": None},
        "models": ["metric"]})
    flock = [cell for cell in c.cells if cell.task == "flock"]
    assert sorted((x.config.swarm.N, x.config.zones.r_r) for x in flock) == [(12, 11), (14, 11)]
    disperse = [cell for cell in c.cells if cell.task == "disperse"]
    assert sorted(x.config.zones.r_r for x in disperse) == [10, 12]
    assert all(x.config.steps == 10 and x.config.swarm.N == 16 for x in disperse)


def test_default_steps_are_stored_explicitly():
    c = Campaign.from_dict({"tasks": ["avoid"], "models": ["visual"]})
    assert c.cells[0].config.run.steps == 200
    assert c.cells[0].key == "avoid/visual/-"


BAD = [
    ("trails: 3", "trails: unknown key"),
    ("trials: three", "trials: expected an integer"),
    ("trials: 0", "trials: must be at least 1"),
    ("seed: -1", "seed: must be at least 0"),
    ("common: {factors: {r_r: []}}", "common.factors.r_r: empty list of levels"),
    ("common: {factors: {r_r: 10}}", "common.factors.r_r: expected a list of levels"),
    ("common: {fixed: {N: [10, 20]}}", "common.fixed.N: expected a single value"),
    ("common: {fixed: {N: 10}, factors: {N: [10, 20]}}", "'N' is both fixed and a factor"),
    ("common: {factors: {r_r: [10, 10.0]}}", "duplicate level"),
    ("common: {factors: {N_x: [1, 2]}}", "unknown parameter 'N_x'"),
    ("common: {factors: {model: [metric]}}", "choose communication models under 'models'"),
    ("common: {factors: {n_top: [5, 6]}}", "sweep n_top inside its model entry"),
    ("common: {factors: {r_o: {times: r_r}}}", "a relative factor needs 'levels'"),
    ("common: {factors: {r_o: {times: r_r, levels: [2], by: 3}}}", "r_o.by: unknown key"),
    ("common: {factors: {r_o: {times: r_r, levels: [fast]}}}", "expected a number"),
    ("common: {factors: {r_o: {times: r_x, levels: [2]}}}", "unknown parameter 'r_x'"),
    ("common: {factors: {r_o: {times: r_a, levels: [0.5]}, r_a: {times: r_o, levels: [2]}}}",
     "relative factors form a cycle"),
    ("common: {factors: {r_o: {times: r_r, levels: [0.5]}}}", "r_o must be greater than r_r"),
    ("common: {factors: {N: [0, 10]}}", "invalid value for 'N'"),
    ("common: {fixed: {speed: fast}}", "invalid value for 'speed'"),
    ("common: {fixed: {N_t: 5}}", "unknown parameter 'N_t' for task 'flock'"),
    ("extra_tasks: {flok: {}}", "extra_tasks: unknown key"),
    ("models_extra: 1", "unknown key"),
]


@pytest.mark.parametrize("line,needle", BAD)
def test_invalid_campaign_files(tmp_path, capsys, line, needle):
    body = "name: bad\ntasks: {flock: {steps: 10}}\nmodels: [metric]\n" + line + "\n"
    path = write_campaign(tmp_path, body, "bad.yaml")
    db = tmp_path / "results.sqlite"
    for argv in (["campaign", "plan", str(path)],
                 ["campaign", "run", str(path), "--db", str(db), "--workers", "0"]):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert err.startswith("swarmcomm: error: bad.yaml: ") and needle in err, err
        assert len(err.strip().splitlines()) == 1
    assert not db.exists() and list(tmp_path.iterdir()) == [path]


@pytest.mark.parametrize("text,needle", [
    ("tasks: {flok: {}}\nmodels: [metric]", "tasks.flok: unknown task"),
    ("tasks: {flock: {}}\nmodels: [metrik]", "unknown communication model 'metrik'"),
    ("tasks: {flock: {}}\nmodels: []", "models: empty list of models"),
    ("tasks: {flock: {}}\nmodels: [metric, metric]", "duplicate model level 'metric'"),
    ("tasks: {flock: {}}\nmodels: [{topological: {n_top: [5, 5]}}]", "duplicate level"),
    ("tasks: {flock: {}}\nmodels: [{topological: {n_top: [0]}}]", "invalid value for 'n_top'"),
    ("tasks: {flock: {}}\nmodels: [{metric: 1, visual: 2}]", "a mapping with one model name"),
    ("tasks: {flock: {}}", "models: missing (required)"),
    ("tasks: {}\nmodels: [metric]", "tasks: no task given"),
    ("tasks: {flock: {steps: 0}}\nmodels: [metric]", "tasks.flock.steps: must be at least 1"),
    ("tasks: {flock: {stesp: 10}}\nmodels: [metric]", "tasks.flock.stesp: unknown key"),
    ("tasks: [flock, flock]\nmodels: [metric]", "duplicate task name"),
    ("tasks: {flock: {}}\nmodels: [metric]\nseed: 1\nseed: 2", "duplicate key 'seed'"),
    ("tasks: {flock: {}\nmodels: [metric]", "not valid YAML"),
    ("- a list", "expected a mapping"),
    ("", "empty campaign"),
])
def test_invalid_campaign_structure(tmp_path, capsys, text, needle):
    path = write_campaign(tmp_path, text + "\n", "bad.yaml")
    assert main(["campaign", "plan", str(path)]) == 2
    err = capsys.readouterr().err
    assert needle in err and len(err.strip().splitlines()) == 1, err


def test_invalid_campaign_raises_config_error(tmp_path):
    path = write_campaign(tmp_path, "tasks: [flock]\nmodels: [metric]\ntrials: 1.5\n")
    with pytest.raises(ConfigError, match="trials: expected an integer"):
        load_campaign(path)
    with pytest.raises(ConfigError, match="no campaign file or preset named 'papr'"):
        load_campaign("papr")
    with pytest.raises(ConfigError, match="campaign file not found"):
        load_campaign(tmp_path / "missing.yaml")
    with pytest.raises(ConfigError, match="--trials"):
        load_campaign("paper", trials=0)


def test_definition_round_trip(tiny):
    campaign = load_campaign(tiny)
    again = Campaign.from_dict(json.loads(json.dumps(campaign.definition())))
    assert again.fingerprint == campaign.fingerprint
    assert [c.key for c in again.cells] == [c.key for c in campaign.cells]
    assert (again.trials, again.batch_size, again.name) == (3, 2, "tiny")


def test_yaml_alias_bomb_is_refused_at_once(tmp_path):
    # 9 levels of 9 aliases: 387 million values once expanded, in about 300 bytes.
    lines = ['a0: &a0 ["x","x","x","x","x","x","x","x","x"]']
    for k in range(1, 9):
        lines.append(f"a{k}: &a{k} [" + ",".join([f"*a{k - 1}"] * 9) + "]")
    path = tmp_path / "bomb.yaml"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(ConfigError, match="expands to more than"):
        load_campaign(path)


def test_deep_nesting_is_refused(tmp_path):
    path = tmp_path / "deep.yaml"
    path.write_text("tasks: " + "[" * 100 + "]" * 100 + "\nmodels: [metric]\n")
    with pytest.raises(ConfigError, match="nested more than"):
        load_campaign(path)


def test_designs_beyond_the_stated_size_are_refused_before_expansion(tmp_path):
    levels = list(range(10, 20))
    path = tmp_path / "huge.yaml"
    path.write_text(yaml.safe_dump({
        "tasks": ["flock"], "models": ["metric"],
        "common": {"factors": {"N": levels, "r_r": levels, "w_r": levels, "w_o": levels,
                               "w_a": levels, "speed": levels, "noise_sigma": [0.1, 0.2, 0.3]}},
    }))
    with pytest.raises(ConfigError, match="3,000,000 cells"):
        load_campaign(path)
    with pytest.raises(ConfigError, match="1,000,000,000 trials"):
        load_campaign("paper", trials=10**9)


def test_a_trial_count_written_as_a_float_is_refused(tmp_path):
    path = tmp_path / "t.yaml"
    for text in ("1e12", "1.0e12"):  # a string and a float in YAML: neither an integer
        path.write_text(f"trials: {text}\ntasks: [flock]\nmodels: [metric]\n")
        with pytest.raises(ConfigError, match="trials: expected an integer"):
            load_campaign(path)


@pytest.mark.parametrize("key", ["seed", "trials"])
def test_integers_beyond_the_databases_range_are_refused(tmp_path, key):
    path = tmp_path / "big.yaml"
    path.write_text(f"{key}: {2**63}\ntasks: [flock]\nmodels: [metric]\n")
    with pytest.raises(ConfigError, match="below 2\\*\\*63|larger than"):
        load_campaign(path)
