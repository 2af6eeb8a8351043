"""Contact resolution (rigid bodies) against the plain-Python reference, and its edge cases."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from swarmcomm.config import ConfigError
from swarmcomm.kernels.contact import contact_params, resolve_batch, resolve_trial
from swarmcomm.world import place_disks
from tests.reference.contact_ref import deepest_overlap, resolve_ref

R = 3.0
TOL = 1e-6


@st.composite
def packings(draw):
    """Random, often dense, overlapping placements in a square arena with a few solid disks."""
    n = draw(st.integers(0, 90))
    fraction = draw(st.sampled_from([0.05, 0.2, 0.35, 0.45]))
    side = max(math.sqrt(max(n, 1) * math.pi * R * R / fraction), 8 * R)
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    pos = rng.uniform(0, side, (n, 2))  # some start outside the walls' reach
    if n > 3 and draw(st.booleans()):
        pos[1] = pos[0]  # a coincident pair
    # Solids as in a trial: clear of each other and of the walls by more than a body.
    k = draw(st.integers(0, 3))
    radius = draw(st.sampled_from([0.0, R, 2.5 * R]))
    try:
        solids = place_disks(rng, k, radius, side, side, np.zeros((0, 3)), gap=2.5 * R,
                             wall_gap=2.5 * R)
    except ConfigError:
        solids = np.zeros((0, 3))
    return pos, solids, side


@settings(max_examples=120, deadline=None)
@given(packings())
def test_resolution_matches_reference(case):
    pos, solids, side = case
    got = pos.copy()
    left = resolve_trial(got, solids, side, side, R, 400, TOL)
    want = pos.tolist()
    left_ref = resolve_ref(want, solids.tolist(), side, side, R, 400, TOL)
    np.testing.assert_allclose(got, np.array(want).reshape(-1, 2), rtol=0, atol=1e-9)
    assert left == pytest.approx(left_ref, abs=1e-12)
    assert np.isfinite(got).all()
    # Converged: no overlap anywhere, measured by brute force on the kernel's own output.
    assert left <= TOL
    assert deepest_overlap(got.tolist(), solids.tolist(), side, side, R) <= TOL


def test_nothing_touches_nothing_moves():
    pos = np.array([[10.0, 10.0], [16.5, 10.0], [50.0, 50.0]])
    got = pos.copy()
    assert resolve_trial(got, np.zeros((0, 3)), 100.0, 100.0, R, 10, TOL) == 0.0
    assert (got == pos).all()


def test_head_on_pair_separates_along_its_line():
    pos = np.array([[50.0, 50.0], [53.0, 50.0]])  # overlap 3 px, on the x axis
    resolve_trial(pos, np.zeros((0, 3)), 100.0, 100.0, R, 50, TOL)
    assert pos[1, 0] - pos[0, 0] >= 2 * R - TOL
    assert pos[0, 1] == pos[1, 1] == 50.0
    assert pos.mean(axis=0) == pytest.approx([51.5, 50.0])  # each moved half the overlap


def test_coincident_pair():
    pos = np.array([[40.0, 40.0], [40.0, 40.0], [40.0, 40.0]])
    left = resolve_trial(pos, np.zeros((0, 3)), 100.0, 100.0, R, 100, TOL)
    assert np.isfinite(pos).all() and left <= TOL
    assert deepest_overlap(pos.tolist(), [], 100.0, 100.0, R) <= TOL


def test_squeezed_between_wall_and_obstacle():
    # An obstacle 4 px from the left wall leaves no room for a 6 px body in the gap: the agent
    # must slide out along the gap, not through the obstacle or the wall.
    obstacle = np.array([[34.0, 50.0, 30.0]])
    pos = np.array([[2.0, 50.2], [2.5, 49.0]])
    left = resolve_trial(pos, obstacle, 100.0, 100.0, R, 500, TOL)
    assert np.isfinite(pos).all() and left <= TOL
    assert (pos >= R - TOL).all() and (pos <= 100.0 - R + TOL).all()
    assert (np.hypot(*(pos - obstacle[0, :2]).T) >= 30.0 + R - TOL).all()


def test_solids_do_not_yield_and_walls_hold():
    leader = np.array([[20.0, 20.0, R]])
    pos = np.array([[21.0, 20.0], [-5.0, 120.0]])
    resolve_trial(pos, leader, 100.0, 100.0, R, 50, TOL)
    assert leader[0].tolist() == [20.0, 20.0, R]
    assert math.hypot(*(pos[0] - leader[0, :2])) >= 2 * R - TOL
    assert pos[1].tolist() == [R, 100.0 - R]


def test_absent_solid_is_ignored():
    gone = np.array([[20.0, 20.0, 0.0]])  # the predator after it has left
    pos = np.array([[20.0, 20.0]])
    resolve_trial(pos, gone, 100.0, 100.0, R, 5, TOL)
    assert pos.tolist() == [[20.0, 20.0]]


def test_batch_records_running_maximum_and_cap():
    rng = np.random.default_rng(0)
    pos = rng.uniform(0, 40, (2, 60, 2))  # far too dense for one sweep
    deepest = np.array([0.0, 7.0])
    resolve_batch(pos, np.zeros((2, 0, 3)), 40.0, 40.0, 2.0, 1, TOL, deepest)
    assert deepest[0] > TOL  # the cap of one sweep leaves overlaps, and OVL shows them
    assert deepest[1] == 7.0


def test_params_bundle_fixes_types_and_batch_equals_trials():
    """The typed bundle takes ints or floats alike (one compiled kernel), and a batch resolves
    each trial as resolve_trial does."""
    prm = contact_params(100, 100, 3, 40.0, 0)
    assert [type(v) for v in prm] == [float, float, float, int, float]
    assert prm._fields == ("width", "height", "body_r", "max_sweeps", "tol")
    rng = np.random.default_rng(7)
    pos = rng.uniform(20, 60, (3, 50, 2))
    solids = np.zeros((3, 1, 3))
    solids[:, 0] = [40.0, 40.0, 6.0]
    solids[2, 0, 2] = 0.0  # absent in the last trial
    want = pos.copy()
    lefts = [resolve_trial(want[b], solids[b], 100.0, 100.0, R, 400, TOL) for b in range(3)]
    got = pos.copy()
    deepest = np.zeros(3)
    resolve_batch(got, solids, 100, 100, 3, 400, TOL, deepest)  # ints where floats belong
    assert np.array_equal(got, want)
    assert deepest.tolist() == lefts


@st.composite
def trial_states(draw):
    """States like a trial's: dense clusters and spread swarms, solids, walls, coincidences."""
    pos, solids, side = draw(packings())
    if len(pos) > 4 and draw(st.booleans()):
        rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
        centre = rng.uniform(0.3 * side, 0.7 * side, 2)
        pos = centre + rng.normal(0, draw(st.sampled_from([2 * R, 5 * R])), pos.shape)
    return pos, solids, side


@settings(max_examples=200, deadline=None)
@given(trial_states(), st.sampled_from([1, 3, 40, 400]))
def test_fast_path_equals_the_plain_kernel_bit_for_bit(case, cap):
    from tests.reference.contact_plain import resolve_trial_plain

    pos, solids, side = case
    fast, plain = pos.copy(), pos.copy()
    left = resolve_trial(fast, solids, side, side, R, cap, TOL)
    left_plain = resolve_trial_plain(plain, solids, side, side, R, cap, TOL)
    assert np.array_equal(fast, plain)
    assert left == left_plain


def test_fast_path_equals_plain_over_a_whole_trial():
    """Many iterations of real trials, swarms packing against obstacles and walls."""
    import sys

    from swarmcomm.configure import make_config
    from swarmcomm.simulate import simulate_batch
    from tests.reference.contact_plain import resolve_trial_plain

    sim = sys.modules["swarmcomm.stepper"]  # the module whose step calls the kernel
    calls = []

    def both(pos, solids, width, height, body_r, sweeps, tol, deepest, cache):
        plain = pos.copy()
        for b in range(len(pos)):
            left = resolve_trial_plain(plain[b], solids[b], width, height, body_r, sweeps, tol)
            calls.append(left)
        resolve_batch(pos, solids, width, height, body_r, sweeps, tol, deepest, cache)
        assert np.array_equal(pos, plain)

    sim.resolve_batch = both
    try:
        for task in ("targets", "avoid", "follow"):
            simulate_batch(make_config(task, model="metric", N=120, steps=150, r_r=10.0),
                           [1, 2])
    finally:
        sim.resolve_batch = resolve_batch
    assert len(calls) > 900


@settings(max_examples=60, deadline=None)
@given(trial_states(), st.lists(st.sampled_from([0.0, 0.3, 1.0, 2.0, 6.0, 40.0]), min_size=2,
                                max_size=8), st.integers(0, 2**32 - 1))
def test_kept_superset_equals_the_plain_kernel_over_many_steps(case, moves, seed):
    """The superset kept between calls (ContactCache) gives the plain kernel's positions at
    every step while the agents drift, jump (a rebuild) and pack against solids and walls."""
    from swarmcomm.kernels.contact import ContactCache
    from tests.reference.contact_plain import resolve_trial_plain

    pos, solids, side = case
    rng = np.random.default_rng(seed)
    kept = pos[None].copy()
    cache = ContactCache(1, len(pos))
    deepest = np.zeros(1)
    for step in moves:
        kept[0] += rng.normal(0.0, step + 1e-12, kept[0].shape)  # the next iteration's moves
        kept[0] = np.clip(kept[0], 0.0, side)
        plain = kept[0].copy()
        left = resolve_trial_plain(plain, solids, side, side, R, 400, TOL)
        resolve_batch(kept, solids[None], side, side, R, 400, TOL, deepest, cache)
        assert np.array_equal(kept[0], plain)
        assert deepest[0] >= left
