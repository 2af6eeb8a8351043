"""The compiled task force and reach test against their numpy forms, bit for bit."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from swarmcomm.metrics.task import within
from swarmcomm.tasks.base import pull


def pull_numpy(pos, point, weight, mask=None, away=False):
    """The plain form: numpy's hypot, the division where the norm is positive, the weight,
    then the mask."""
    target = point[:, None, :] if point.ndim == 2 else point
    v = (pos - target) if away else (target - pos)
    norm = np.hypot(v[..., 0], v[..., 1])[..., None]
    f = np.divide(v, norm, out=np.zeros_like(v), where=norm > 0) * weight
    if mask is not None:
        f *= mask[..., None]
    return f


def within_numpy(pos, point, radius):
    return np.hypot(pos[..., 0] - point[:, None, 0], pos[..., 1] - point[:, None, 1]) <= radius


@st.composite
def scenes(draw):
    seed = draw(st.integers(0, 2**32 - 1))
    n_b, n = draw(st.integers(1, 4)), draw(st.integers(0, 60))
    rng = np.random.default_rng(seed)
    scale = draw(st.sampled_from([1e-6, 1.0, 1e3, 1e6]))
    pos = rng.normal(0, scale, (n_b, n, 2))
    per_agent = draw(st.booleans())
    point = rng.normal(0, scale, (n_b, n, 2) if per_agent else (n_b, 2))
    if n and draw(st.booleans()):  # agents exactly at their target feel nothing
        k = rng.integers(n)
        if per_agent:
            point[:, k] = pos[:, k]
        else:
            pos[:, k] = point
    return pos, point, rng


@settings(max_examples=80, deadline=None)
@given(scenes(), st.sampled_from([0.0, 0.5, 1.7]), st.booleans(), st.booleans())
def test_pull_equals_numpy_bit_for_bit(scene, weight, masked, away):
    pos, point, rng = scene
    mask = rng.random(pos.shape[:2]) < 0.5 if masked else None
    got = pull(pos, point, weight, mask, away=away)
    want = pull_numpy(pos, point, weight, mask, away=away)
    assert got.shape == want.shape
    np.testing.assert_array_equal(got, want)
    assert np.array_equal(np.signbit(got), np.signbit(want))  # zeros keep their sign


@settings(max_examples=60, deadline=None)
@given(scenes(), st.floats(0, 1e6))
def test_within_equals_numpy(scene, radius):
    pos, point, _ = scene
    if point.ndim == 3:
        point = point[:, 0] if point.shape[1] else np.zeros((len(pos), 2))
    np.testing.assert_array_equal(within(pos, point, radius), within_numpy(pos, point, radius))


def test_pull_broadcasts_and_takes_weights_as_numpy_does():
    rng = np.random.default_rng(5)
    pos = rng.uniform(0, 100, (3, 7, 2))
    point = rng.uniform(0, 100, (1, 2))  # one point for every trial
    weights = rng.uniform(0, 2, (3, 7))  # a float mask: a weight per agent
    for mask in (None, weights, rng.random((3, 7)) < 0.5, rng.random((1, 7)) < 0.5):
        np.testing.assert_array_equal(pull(pos, point, 0.8, mask),
                                      pull_numpy(pos, np.broadcast_to(point, (3, 2)), 0.8, mask))
    np.testing.assert_array_equal(within(pos, point, 40.0),
                                  within_numpy(pos, np.broadcast_to(point, (3, 2)), 40.0))
