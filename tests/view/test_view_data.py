"""The viewer's data layer: recorded frames, each model's links, occluded lines of sight."""

from __future__ import annotations

import base64
import math

import numpy as np
import pytest

import swarmcomm
from swarmcomm.configure import make_config
from swarmcomm.errors import ConfigError
from swarmcomm.simulate import simulate
from swarmcomm.view.data import links_json, thin, trial_json
from swarmcomm.view.links import frame_links, link_pairs, occluded_lines, visual_row
from swarmcomm.view.params import MAX_N, run_request
from swarmcomm.view.record import choose_stride, record_trial
from tests.reference.brute import in_range_in_view_ref, segment_blocked_ref, visual_ref

DTYPES = {"f32": "<f4", "u8": "<u1", "u16": "<u2", "u32": "<u4"}


def unpack(p: dict) -> np.ndarray:
    a = np.frombuffer(base64.b64decode(p["b64"]), DTYPES[p["dtype"]])
    return a.reshape(p["shape"])


@pytest.fixture(scope="module")
def targets():
    """A targets trial with obstacles (occluders), every iteration recorded."""
    cfg = make_config("targets", model="visual", N=40, N_o=3, steps=30)
    return record_trial(cfg, 2, stride=1)


def test_recording_is_the_simulated_trial(targets):
    r = simulate("targets", model="visual", seed=2, N=40, N_o=3, steps=30)
    assert targets.n_frames == 31 and list(targets.t) == list(range(31))
    np.testing.assert_array_equal(targets.nodes[-1, :40], r.pos)
    np.testing.assert_array_equal(targets.nodes_head[-1, :40], r.head)
    assert targets.metrics == pytest.approx(r.metrics, nan_ok=True)
    j = trial_json(targets, run="7")
    assert j["run"] == "7" and j["N"] == 40 and j["frames"] == 31
    np.testing.assert_array_equal(unpack(j["nodes"]), targets.nodes.astype(np.float32))
    np.testing.assert_array_equal(unpack(j["head"]), targets.nodes_head[:, :40].astype(np.float32))
    assert len(j["obstacles"]) == 3 and j["palette"][0] == swarmcomm.glyphs.AGENT
    labels = [e["label"] for e in j["legend"]]
    assert "obstacle" in labels and any("target" in x for x in labels)
    assert len(j["shape_of"]) == 31 and max(j["shape_of"]) < len(j["shapes"])


def _directed(deg: np.ndarray, idx: np.ndarray) -> set[tuple[int, int, int]]:
    f, n = deg.shape
    rows = np.repeat(np.tile(np.arange(n), f), deg.reshape(-1))
    frame = np.repeat(np.arange(f), deg.sum(axis=1))
    return set(zip(frame.tolist(), rows.tolist(), np.asarray(idx).tolist()))


@pytest.mark.parametrize("model", ["visual", "metric", "topological", "delaunay",
                                   "visual_topological"])
def test_model_links_equal_neighbor_graph(targets, model):
    rec, cfg = targets, targets.cfg
    for k in (0, 17, 30):
        deg, idx = frame_links(rec, model, k, k + 1)
        A = swarmcomm.neighbor_graph(
            model, rec.nodes[k], rec.nodes_head[k], obstacles=rec.occ[k],
            body_radius=cfg.swarm.body_radius, d_met=cfg.d_met, n_top=cfg.comm.n_top,
            d_vis=cfg.d_vis, phi=cfg.comm.phi).tocoo()
        want = {(0, int(i), int(j)) for i, j in zip(A.row, A.col)}
        assert _directed(deg, idx) == want and want
    # several frames in one batch: the same as one by one; and as pairs with directions
    deg, idx = frame_links(rec, model, 10, 20)
    one = set()
    for k in range(10, 20):
        d1, i1 = frame_links(rec, model, k, k + 1)
        one |= {(k - 10, i, j) for _, i, j in _directed(d1, i1)}
    assert _directed(deg, idx) == one
    j = links_json(rec, model, 10, 20)
    count, a, b, way = (unpack(j[x]) for x in ("count", "a", "b", "way"))
    frame = np.repeat(np.arange(10), count)
    back = {(int(f), int(x), int(y)) for f, x, y, w in zip(frame, a, b, way) if w & 1} | \
           {(int(f), int(y), int(x)) for f, x, y, w in zip(frame, a, b, way) if w & 2}
    assert back == one and (a < b).all()


def test_unknown_model_is_refused(targets):
    with pytest.raises(ConfigError, match="unknown communication model"):
        frame_links(targets, "nope", 0, 1)


def test_link_pairs_round_trip():
    rng = np.random.default_rng(5)
    n, m, f = 30, 32, 4  # two bodies (nodes 30, 31) that have no rows
    deg = rng.integers(0, 6, (f, n))
    idx = np.concatenate([rng.choice(np.delete(np.arange(m), i), d, replace=False)
                          for row in deg for i, d in enumerate(row)])
    count, a, b, way = link_pairs(deg, idx, m)
    assert count.sum() == len(a) and (a < b).all() and set(way.tolist()) <= {1, 2, 3}
    frame = np.repeat(np.arange(f), count)
    assert len({(int(x), int(y), int(z)) for x, y, z in zip(frame, a, b)}) == len(a)
    back = {(int(x), int(y), int(z)) for x, y, z, w in zip(frame, a, b, way) if w & 1} | \
           {(int(x), int(z), int(y)) for x, y, z, w in zip(frame, a, b, way) if w & 2}
    assert back == _directed(deg, idx)


@pytest.mark.parametrize("d_vis,phi", [(math.inf, 2 * math.pi / 3), (60.0, 1.2),
                                       (80.0, math.pi)])
def test_occluded_lines_are_the_visual_rule(d_vis, phi):
    rng = np.random.default_rng(11)
    pos = rng.uniform(0, 150, (45, 2))
    head = rng.uniform(-math.pi, math.pi, 45)
    obstacles = np.array([[75.0, 75.0, 12.0], [30.0, 120.0, 8.0]])
    seen = visual_ref(pos, head, obstacles, body_radius=3.0, d_vis=d_vis, phi=phi)
    cand = in_range_in_view_ref(pos, head, d_vis=d_vis, phi=phi)
    hidden_any = 0
    for i in range(45):
        occ = occluded_lines(pos, head, obstacles, i, body_radius=3.0, d_vis=d_vis, phi=phi)
        want = np.flatnonzero(cand[i] & ~seen[i])
        np.testing.assert_array_equal(occ, want)
        np.testing.assert_array_equal(
            visual_row(pos, head, obstacles, i, body_radius=3.0, d_vis=d_vis, phi=phi),
            np.flatnonzero(seen[i]))
        disks = [(p, 3.0, k) for k, p in enumerate(pos)] + [(o[:2], o[2], -1) for o in obstacles]
        for j in occ:  # a body or an obstacle blocks each occluded line of sight
            assert any(k not in (i, j) and segment_blocked_ref(pos[i], pos[j], c, r)
                       for c, r, k in disks)
        hidden_any += len(occ)
    assert hidden_any > 0


def test_thinning_keeps_the_last_frame(targets, monkeypatch):
    th = thin(targets, 4)
    assert list(th.t) == [0, 4, 8, 12, 16, 20, 24, 28, 30] and th.stride == 4
    np.testing.assert_array_equal(th.nodes[-1], targets.nodes[-1])
    assert len(th.indices) == th.n_frames == len(th.status)
    import swarmcomm.view.data as data

    monkeypatch.setattr(data, "LINK_BUDGET", 100)
    j = trial_json(targets, links=True)
    assert j["frames"] < targets.n_frames and j["t"][-1] == 30
    assert list(j["links"]) == ["visual"] and j["links"]["visual"]["stop"] == j["frames"]


def test_stride_bounds_the_recording():
    assert choose_stride(1000, 100) == 1
    assert choose_stride(1000, 1000, budget=400_000) == 3
    assert choose_stride(10, 5000) == 1


def test_run_parameters_are_validated():
    req = run_request({"N": "50", "model": "visual", "seed": "4"}, base={"steps": 20})
    assert req.cfg.swarm.N == 50 and req.cfg.comm.model == "visual" and req.seed == 4
    assert req.cfg.steps == 20
    # a default task factor does not follow the page to another task
    req = run_request({"task": "flock"}, base={"task": "targets", "N_o": 3})
    assert req.cfg.task == "flock"
    cases = [({"N": "abc"}, "N"), ({"N": True}, "N"), ({"N": [3]}, "N"), ({"N": 0}, "N"),
             ({"N": MAX_N + 1}, "N"), ({"phi": 4.0}, "phi"), ({"r_r": -1}, "r_r"),
             ({"model": "nope"}, "model"), ({"task": "nope"}, "task"), ({"task": 3}, "task"),
             ({"bogus": 1}, "bogus"), ({"seed": -1}, "seed"), ({"seed": 1.5}, "seed"),
             ({"stride": 0}, "stride"), ({"n_top": "x"}, "n_top")]
    for params, field in cases:
        with pytest.raises(ConfigError) as err:
            run_request(params)
        assert err.value.field == field, (params, err.value)
        assert field in str(err.value) or field in ("model", "task")
