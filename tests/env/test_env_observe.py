"""An agent's observation lists exactly N_i (the K nearest when |N_i| > K, nearest first,
ties by index), with offsets and headings as the state gives them, whatever the model."""

import math

import numpy as np
import pytest

import swarmcomm
from swarmcomm.env.core import SwarmCore, resolve_config
from swarmcomm.env.observe import OWN, SLOT


def expected_members(adj_row: np.ndarray, pos: np.ndarray, i: int, n: int, k: int) -> list[int]:
    """The K nearest agents of N_i by (distance^2, index), computed plainly."""
    js = [j for j in np.flatnonzero(adj_row) if j < n]
    d2 = {j: (pos[j, 0] - pos[i, 0]) ** 2 + (pos[j, 1] - pos[i, 1]) ** 2 for j in js}
    return sorted(js, key=lambda j: (d2[j], j))[:k]


@pytest.mark.parametrize("model,k,frame", [
    ("metric", 4, "agent"), ("topological", 7, "world"), ("visual", 3, "agent"),
    ("delaunay", 5, "agent"), ("visual_topological", 2, "world")])
def test_observation_is_the_neighbour_graph(model, k, frame):
    cfg = resolve_config("goal", model, {"N": 30, "steps": 50, "N_o": 3, "d_met": 60.0,
                                        "n_top": 4})
    core = SwarmCore(cfg, 2, k=k, frame=frame, action="turn")
    obs = core.reset([7, 8])
    rng = np.random.default_rng(1)
    for _ in range(int(rng.integers(3, 9))):
        obs, _, _ = core.step(rng.uniform(-1, 1, (2, 30)))
    run = core.stepper
    c = cfg.comm
    listed_total = 0
    for b in range(2):
        pos, head = run.pos[b], run.head[b]
        adj = swarmcomm.neighbor_graph(
            model, pos, head, obstacles=np.asarray(run.ts.obstacles[b]),
            body_radius=cfg.swarm.body_radius, d_met=cfg.d_met, n_top=c.n_top,
            d_vis=cfg.d_vis, phi=c.phi).toarray()
        for i in range(30):
            want = expected_members(adj[i], pos, i, 30, k)
            got = core.members[b, i]
            assert list(got[got >= 0]) == want and (got[len(want):] == -1).all()
            o = obs[b, i]
            np.testing.assert_allclose(o[:OWN], [pos[i, 0] / cfg.arena.width,
                                                 pos[i, 1] / cfg.arena.height,
                                                 math.cos(head[i]), math.sin(head[i])],
                                       rtol=1e-6, atol=1e-6)
            for r in range(k):
                slot = o[OWN + SLOT * r: OWN + SLOT * (r + 1)]
                if r >= len(want):
                    assert not slot.any()
                    continue
                j = want[r]
                off = (pos[j] - pos[i]) / cfg.zones.r_a
                if frame == "agent":  # rotate by -h_i: x along the agent's heading
                    ch, sh = math.cos(head[i]), math.sin(head[i])
                    off = np.array([off[0] * ch + off[1] * sh, off[1] * ch - off[0] * sh])
                dh = head[j] - head[i]
                np.testing.assert_allclose(slot, [off[0], off[1], math.cos(dh), math.sin(dh),
                                                  1.0], rtol=1e-5, atol=1e-5)
            listed_total += len(want)
    assert listed_total > 0


def test_task_observation_goal_direction_when_informed():
    cfg = resolve_config("goal", "metric", {"N": 20, "steps": 30})
    core = SwarmCore(cfg, 1, k=2, frame="world")
    obs = core.reset([2])
    run = core.stepper
    run.ts.informed[0, :5] = True  # as if told
    obs = core._observe()
    task = obs[0, :, OWN + SLOT * 2:]
    goal = run.ts.goal[0]
    u = goal - run.pos[0, :5]
    u /= np.hypot(u[:, 0], u[:, 1])[:, None]
    np.testing.assert_allclose(task[:5], np.column_stack([np.ones(5), u]), atol=1e-6)
    assert not task[5:].any()  # the uninformed know nothing of the goal


def test_task_observation_leader_when_in_view():
    cfg = resolve_config("follow", "visual", {"N": 40, "steps": 30})
    core = SwarmCore(cfg, 1, k=1, frame="world")
    obs = core.reset([4])
    run = core.stepper
    sees = run.ts.sees[0]
    assert sees.any() and not sees.all()  # some see it, some do not (field of view, occlusion)
    task = obs[0, :, OWN + SLOT:]
    np.testing.assert_array_equal(task[:, 0], sees)
    off = (run.ts.leader[0, 0] - run.pos[0]) / cfg.zones.r_a
    np.testing.assert_allclose(task[sees, 1:3], off[sees], rtol=1e-5)
    assert not task[~sees].any()


def test_no_slots():
    cfg = resolve_config("rally", "metric", {"N": 12, "steps": 3})
    core = SwarmCore(cfg, 2, k=0)
    obs = core.reset([1, 2])
    assert obs.shape == (2, 12, OWN + 3) and core.members.shape == (2, 12, 0)
    obs, _, _ = core.step(core.rule_action())
    np.testing.assert_array_equal(obs[..., OWN], core.stepper.ts.informed)
