"""The dispersion metric's pairwise distances against scipy's pdist (the plain reference)."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.spatial.distance import pdist

from swarmcomm.kernels.distance import condensed_distances
from swarmcomm.metrics.dispersion import mean_pairwise_distance

coords = st.floats(-1e4, 1e4, allow_nan=False, width=64)


@settings(max_examples=60, deadline=None)
@given(arrays(np.float64, st.tuples(st.integers(2, 40), st.just(2)), elements=coords))
def test_condensed_distances_equal_pdist_bit_for_bit(p):
    out = np.empty(len(p) * (len(p) - 1) // 2)
    condensed_distances(p, out)
    np.testing.assert_array_equal(out, pdist(p))


@settings(max_examples=30, deadline=None)
@given(st.integers(1, 4), st.integers(0, 300), st.integers(0, 2**32 - 1))
def test_mean_pairwise_distance_equals_pdist_mean(n_b, n, seed):
    pos = np.random.default_rng(seed).uniform(0, 1000, (n_b, n, 2))
    want = np.array([pdist(p).mean() if n >= 2 else 0.0 for p in pos])
    np.testing.assert_array_equal(mean_pairwise_distance(pos), want)
