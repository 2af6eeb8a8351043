"""The study's open readings as configuration options (docs/model.md sections 4.1, 5.2 and 8),
each against a hand computation on a scene of three or four agents.

- ``zone_sums``: ``unit`` weights each zone's sum as a unit vector, ``plain`` the sums
  themselves, s_i = unit(w_r F_r + w_o F_o + w_a F_a);
- ``steered_by``: ``zones`` lets only the members of N_i within r_a steer, ``links`` every
  member (those at d >= r_o attract whatever their distance);
- goal's ``spread``: ``pull`` (i learns from N_i) or ``push`` (an informed j informs N_j);
- ``omega``: the informed agents' pull has weight omega.

The scenes are noise-free, far from walls and with a turn limit of pi, so an agent's new
heading is its desired direction itself (docs/model.md section 4.4).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from swarmcomm.comm.base import Graph
from swarmcomm.configure import make_config
from swarmcomm.errors import ConfigError
from swarmcomm.kernels.dynamics import (
    LINKS,
    PLAIN,
    UNIT,
    ZONES,
    advance_batch,
    heading_vectors,
    motion_of,
)
from swarmcomm.kernels.rng import trial_generator
from swarmcomm.simulate import seed_sequence
from swarmcomm.tasks import get_task
from tests.reference.dynamics_ref import step_ref
from tests.reference.tasks_ref import reference

#: r_r = 10, r_o = 20, r_a = 40 px (the defaults), no noise, any turn allowed.
ZONES_ = dict(r_r=10.0, r_o=20.0, r_a=40.0, noise_sigma=0.0, max_turn=math.pi)


def step(pos, head, nbrs, **options):
    """One compiled iteration of a flock trial's motion update with these options ->
    (new headings [N] rad, new unit headings [N, 2]), and the same from the Python reference,
    which must agree bit for bit."""
    cfg = make_config("flock", N=len(pos), **ZONES_, **options)
    mp = motion_of(cfg)
    pos = np.asarray(pos, np.float64)
    head = np.asarray(head, np.float64)
    n = len(pos)
    hvec = np.empty((1, n, 2))
    heading_vectors(head[None], hvec)
    indptr = np.zeros((1, n + 1), np.int64)
    indptr[0, 1:] = np.cumsum([len(r) for r in nbrs])
    indices = np.array([[j for r in nbrs for j in r] + [0]], np.int32)
    out = (np.empty((1, n, 2)), np.empty((1, n)), np.empty((1, n, 2)))
    advance_batch((pos[None], head[None], hvec), (indptr, indices), np.zeros((1, n, 2)),
                  np.zeros((1, 0, 3)), np.array([7], np.uint64), 0, mp, out)
    z, s, a = cfg.zones, cfg.swarm, cfg.arena
    want = step_ref(pos.tolist(), head.tolist(), hvec[0].tolist(), nbrs, [[0.0, 0.0]] * n, [],
                    np.uint64(7), 0, width=a.width, height=a.height, body_r=s.body_radius,
                    speed=s.speed, noise_sigma=s.noise_sigma, max_turn=s.max_turn,
                    margin=cfg.wall_margin, w_obstacle=a.w_obstacle, r_r=z.r_r, r_o=z.r_o,
                    r_a=z.r_a, w_r=z.w_r, w_o=z.w_o, w_a=z.w_a,
                    priority=z.swarming == "priority", plain=z.zone_sums == "plain",
                    links=z.steered_by == "links")
    for got, ref in zip(out, want, strict=True):
        ref = np.asarray(ref, np.float64).reshape(got[0].shape)
        assert (got[0].view(np.uint64) == ref.view(np.uint64)).all()
    return out[1][0], out[2][0]


def direction(x, y):
    n = math.hypot(x, y)
    return np.array([x / n, y / n])


# ----------------------------------------------------------------------------- zone_sums
#: Agent 0 at (500, 500) heading +y; agent 1 at distance 5 along +x (repulsion zone: F_r =
#: -(1, 0)); agents 2 and 3 at distances 30 and 35 along +y (attraction zone: F_a = (0, 2)).
#: One neighbour repels, two attract: the zone counts differ.
UNEQUAL = [[500.0, 500.0], [505.0, 500.0], [500.0, 530.0], [500.0, 535.0]]
UP = [math.pi / 2, 0.0, 0.0, 0.0]
ROW = [[1, 2, 3], [], [], []]


def test_plain_sums_differ_from_unit_sums_where_the_zone_counts_differ():
    # unit: s = unit(w_r unit(-1, 0) + w_a unit(0, 2)) = unit(-1, 1), at 3 pi / 4.
    head, hv = step(UNEQUAL, UP, ROW)
    np.testing.assert_allclose(hv[0], direction(-1.0, 1.0), rtol=0, atol=1e-12)
    assert head[0] == pytest.approx(3 * math.pi / 4, abs=1e-12)
    # plain: s = unit(w_r (-1, 0) + w_a (0, 2)) = unit(-1, 2): the two attracting neighbours
    # count twice.
    head, hv = step(UNEQUAL, UP, ROW, zone_sums="plain")
    np.testing.assert_allclose(hv[0], direction(-1.0, 2.0), rtol=0, atol=1e-12)
    assert head[0] == pytest.approx(math.atan2(2.0, -1.0), abs=1e-12)
    # Weights scale the plain sums: w_a = 0.25 gives unit(-1, 0.5).
    head, hv = step(UNEQUAL, UP, ROW, zone_sums="plain", w_a=0.25)
    np.testing.assert_allclose(hv[0], direction(-1.0, 0.5), rtol=0, atol=1e-12)


def test_plain_and_unit_sums_agree_with_one_neighbour_per_zone():
    # Agent 1 repels (d = 5 along +x), agent 2 orients (d = 15 along -x, heading -y), agent 3
    # attracts (d = 30 along +y): every zone's sum is a unit vector already, so both readings
    # give unit((-1, 0) + (0, -1) + (0, 1)) = (-1, 0).
    pos = [[500.0, 500.0], [505.0, 500.0], [485.0, 500.0], [500.0, 530.0]]
    heads = [math.pi / 2, 0.0, -math.pi / 2, 0.0]
    for sums in ("unit", "plain"):
        _, hv = step(pos, heads, ROW, zone_sums=sums)
        np.testing.assert_allclose(hv[0], [-1.0, 0.0], rtol=0, atol=1e-12)


def test_plain_sums_under_the_priority_form():
    # A neighbour in the repulsion zone: repulsion alone, unit(F_r) = (-1, 0), in both readings.
    for sums in ("unit", "plain"):
        _, hv = step(UNEQUAL, UP, ROW, swarming="priority", zone_sums=sums)
        np.testing.assert_allclose(hv[0], [-1.0, 0.0], rtol=0, atol=1e-12)
    # None in it (agent 1 left out of N_0): unit(w_o F_o + w_a F_a) = unit(0, 2) = +y, the
    # heading kept, whichever reading.
    for sums in ("unit", "plain"):
        head, _ = step(UNEQUAL, UP, [[2, 3], [], [], []], swarming="priority", zone_sums=sums)
        assert head[0] == pytest.approx(math.pi / 2, abs=1e-12)


def test_cancelled_plain_sums_keep_the_heading():
    # Two repelling neighbours exactly left and right: F_r is a rounding residue (about 1e-16),
    # shorter than 1e-12, so s_i is the heading (docs/model.md section 4.1), in both readings.
    x = 229.90767085034398
    pos = [[x, 500.0], [x + 6.733863721520805, 500.0], [x - 6.368445074564249, 500.0]]
    heads = [-0.9054914467778272, 0.3, 2.0]
    for sums in ("unit", "plain"):
        head, _ = step(pos, heads, [[1, 2], [], []], zone_sums=sums)
        assert head[0] == heads[0]


# ----------------------------------------------------------------------------- steered_by
def test_a_far_member_of_n_i_attracts_only_under_steered_by_links():
    # Agent 0 at (500, 500) heading +x; agent 1, a member of N_0, 100 px away along +y
    # (beyond r_a = 40): under zones it does nothing (s_0 = h_0, heading 0 kept); under links
    # it attracts, s_0 = unit(0, 1), a turn to pi / 2.
    pos = [[500.0, 500.0], [500.0, 600.0]]
    heads = [0.0, 0.0]
    head, _ = step(pos, heads, [[1], []])
    assert head[0] == 0.0
    head, hv = step(pos, heads, [[1], []], steered_by="links")
    np.testing.assert_allclose(hv[0], [0.0, 1.0], rtol=0, atol=1e-12)
    assert head[0] == pytest.approx(math.pi / 2, abs=1e-12)
    # Not a member of N_0 (no link): nothing, under links too.
    head, _ = step(pos, heads, [[], []], steered_by="links")
    assert head[0] == 0.0


def test_steered_by_links_keeps_the_inner_zones_and_combines_with_plain_sums():
    # Agent 1 orients (d = 15 along -x, heading -y); agents 2 and 3 are members far away
    # along +y (d = 100 and 300). zones: only F_o = (0, -1) -> s = -y. links: F_a = (0, 2),
    # s = unit(unit(0, -1) + unit(0, 2)) = 0: the heading +x is kept. links + plain: s =
    # unit((0, -1) + (0, 2)) = +y.
    pos = [[500.0, 500.0], [485.0, 500.0], [500.0, 600.0], [500.0, 800.0]]
    heads = [0.0, -math.pi / 2, 0.0, 0.0]
    _, hv = step(pos, heads, ROW)
    np.testing.assert_allclose(hv[0], [0.0, -1.0], rtol=0, atol=1e-12)
    head, _ = step(pos, heads, ROW, steered_by="links")
    assert head[0] == 0.0
    _, hv = step(pos, heads, ROW, steered_by="links", zone_sums="plain")
    np.testing.assert_allclose(hv[0], [0.0, 1.0], rtol=0, atol=1e-12)


def test_the_motion_record_carries_the_readings():
    mp = motion_of(make_config("flock"))[0]
    assert (mp["sums"], mp["steer"]) == (UNIT, ZONES)  # the defaults: today's rule
    mp = motion_of(make_config("flock", zone_sums="plain", steered_by="links"))[0]
    assert (mp["sums"], mp["steer"]) == (PLAIN, LINKS)


# ----------------------------------------------------------------------------- spread
#: The directed chain 0 -> 1 -> 2 -> 3 (A -> B: B in N_A): N_0 = {1}, N_1 = {2}, N_2 = {3}.
CHAIN = [[1], [2], [3], []]


def chain_graph() -> Graph:
    g = Graph(1, 4, 4, cap=16)
    g.indptr[0] = [0, 1, 2, 3, 3]
    g.indices[0, :3] = [1, 2, 3]
    g.nnz[0] = 3
    return g


def goal_state(spread: str, informed: list[bool], **factors):
    cfg = make_config("goal", N=4, N_o=0, spread=spread, **factors)
    task = get_task("goal")
    ts = task.init(cfg, [trial_generator(seed_sequence(1))])
    ts.informed[:] = np.array(informed)[None]
    # Every agent far from the goal: only the hop informs.
    pos = ts.goal[:, None, :] + np.array([[300.0 + 10 * i, 0.0] for i in range(4)])[None]
    return task, ts, pos


@pytest.mark.parametrize("which", ["compiled", "reference"])
@pytest.mark.parametrize(("spread", "start", "hops"), [
    # pull: i learns from N_i. From agent 3, the end the links point to, information runs
    # against the links, 3 -> 2 -> 1 -> 0, one hop per iteration ...
    ("pull", 3, [[2, 3], [1, 2, 3], [0, 1, 2, 3]]),
    # ... and from agent 0 it goes nowhere: no agent has 0 in its N_i.
    ("pull", 0, [[0], [0], [0]]),
    # push: an informed j informs N_j. From agent 0 it runs along the links, 0 -> 1 -> 2 -> 3
    ("push", 0, [[0, 1], [0, 1, 2], [0, 1, 2, 3]]),
    # ... and from agent 3 (N_3 empty) nowhere.
    ("push", 3, [[3], [3], [3]]),
])
def test_push_and_pull_spread_in_opposite_directions_on_a_directed_chain(which, spread, start,
                                                                        hops):
    task, ts, pos = goal_state(spread, [i == start for i in range(4)])
    if which == "reference":
        task = reference(task)
    graph = chain_graph()
    head = np.zeros((1, 4))
    for t, want in enumerate(hops):
        task.observe(ts, t, pos, head, graph)
        assert np.flatnonzero(ts.informed[0]).tolist() == want, (spread, start, t)


@pytest.mark.parametrize(("spread", "start", "hops"), [
    # The chain reversed, 3 -> 2 -> 1 -> 0 (N_1 = {0}, N_2 = {1}, N_3 = {2}): the hop reads
    # the state before it, so the agents' order does not let information run ahead.
    ("pull", 0, [[0, 1], [0, 1, 2], [0, 1, 2, 3]]),
    ("push", 3, [[2, 3], [1, 2, 3], [0, 1, 2, 3]]),
])
def test_one_hop_per_iteration_whatever_the_agents_order(spread, start, hops):
    task, ts, pos = goal_state(spread, [i == start for i in range(4)])
    graph = Graph(1, 4, 4, cap=16)
    graph.indptr[0] = [0, 0, 1, 2, 3]
    graph.indices[0, :3] = [0, 1, 2]
    graph.nnz[0] = 3
    for t, want in enumerate(hops):
        task.observe(ts, t, pos, np.zeros((1, 4)), graph)
        assert np.flatnonzero(ts.informed[0]).tolist() == want, (spread, start, t)


# ----------------------------------------------------------------------------- omega
@pytest.mark.parametrize("task_name", ["goal", "rally", "follow"])
def test_omega_scales_the_informed_agents_pull(task_name):
    # Agent 0, informed (follow: the leader in N_0), 50 px from the point at offset (30, 40):
    # its force is omega unit(30, 40) = omega (0.6, 0.8); agent 1, uninformed, feels none.
    forces = {}
    for omega in (0.25, 1.0):
        extra = {"N_o": 0} if task_name == "goal" else {}
        cfg = make_config(task_name, N=3, omega=omega, **extra)
        task = get_task(task_name)
        ts = task.init(cfg, [trial_generator(seed_sequence(2))])
        if task_name == "follow":
            point = ts.leader[:, 0, :]
            ts.sees[:] = [[True, False, False]]
        else:
            point = ts.goal if task_name == "goal" else ts.point
            ts.informed[:] = [[True, False, False]]
        pos = np.repeat(point[:, None, :], 3, axis=1) - np.array([[30.0, 40.0]])
        forces[omega] = np.array(task.force(ts, pos, np.zeros((1, 3)), None))
    np.testing.assert_allclose(forces[0.25][0, 0], [0.15, 0.2], rtol=0, atol=1e-12)
    np.testing.assert_allclose(forces[1.0][0, 0], [0.6, 0.8], rtol=0, atol=1e-12)
    for f in forces.values():
        assert (f[0, 1:] == 0.0).all()


# ----------------------------------------------------------------------------- validation
@pytest.mark.parametrize(("task", "name", "value"), [
    ("flock", "zone_sums", "sum"), ("flock", "steered_by", "all"), ("goal", "spread", "both"),
    ("flock", "zone_sums", 1), ("goal", "spread", None),
])
def test_bad_values_name_the_field(task, name, value):
    with pytest.raises(ConfigError) as err:
        make_config(task, **{name: value})
    assert err.value.field == name
    assert name in str(err.value)


def test_spread_is_a_parameter_of_goal_only():
    with pytest.raises(ConfigError) as err:
        make_config("rally", spread="push")
    assert err.value.field == "spread"
    # In a combination, goal's component takes it.
    cfg = make_config("goal+avoid", N=20, spread="push")
    ts = get_task("goal+avoid").init(cfg, [trial_generator(seed_sequence(1))])
    assert ts.parts[0].spread == "push"


def test_defaults_are_todays_rule():
    cfg = make_config("goal")
    assert (cfg.zones.zone_sums, cfg.zones.steered_by, cfg.params.spread) == (
        "unit", "zones", "pull")
    flat = cfg.flat()
    assert (flat["zone_sums"], flat["steered_by"], flat["spread"]) == ("unit", "zones", "pull")
