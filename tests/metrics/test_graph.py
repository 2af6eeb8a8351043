import networkx as nx
import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from swarmcomm.metrics import clustering_coefficient, connected_components, isolated_fraction


def _nx(A):
    G = nx.DiGraph()
    G.add_nodes_from(range(A.shape[0]))
    G.add_edges_from(zip(*np.nonzero(A)))
    return G


@st.composite
def digraphs(draw):
    n = draw(st.integers(1, 30))
    p = draw(st.floats(0.0, 0.6))
    seed = draw(st.integers(0, 2**31 - 1))
    rng = np.random.default_rng(seed)
    A = rng.random((n, n)) < p
    np.fill_diagonal(A, False)
    return A


@settings(max_examples=200, deadline=None)
@given(digraphs())
def test_against_networkx(A):
    G = _nx(A)
    assert connected_components(A) == nx.number_weakly_connected_components(G)
    assert clustering_coefficient(A) == pytest.approx(nx.average_clustering(G.to_undirected()))
    assert isolated_fraction(A) == pytest.approx(np.mean([G.out_degree(i) == 0 for i in G]))
    S = sp.csr_array(A)
    assert connected_components(S) == connected_components(A)


def test_hand_built():
    tri = np.array([[0, 1, 0], [0, 0, 1], [1, 0, 0]], bool)  # directed 3-cycle
    assert connected_components(tri) == 1
    assert clustering_coefficient(tri) == pytest.approx(1.0)
    path = np.zeros((4, 4), bool)
    path[0, 1] = path[1, 2] = True
    assert connected_components(path) == 2
    assert clustering_coefficient(path) == 0.0
    assert isolated_fraction(path) == pytest.approx(0.5)
    star = np.zeros((5, 5), bool)
    star[0, 1:] = True
    star[1, 2] = True  # one triangle 0-1-2
    # node 0: deg 4, 1 link of 6 pairs; nodes 1, 2: deg 2, 1 of 1; nodes 3, 4: deg 1 -> 0
    assert clustering_coefficient(star) == pytest.approx((1 / 6 + 1 + 1) / 5)


def test_dense_graph_uses_bitsets_and_agrees():
    rng = np.random.default_rng(1)
    A = rng.random((150, 150)) < 0.8
    np.fill_diagonal(A, False)
    G = _nx(A)
    assert clustering_coefficient(A) == pytest.approx(nx.average_clustering(G.to_undirected()))


@st.composite
def csr_graphs(draw):
    """A directed CSR graph on n agents plus up to 2 non-member nodes, with self-links and
    repeated links (which both formulations must ignore)."""
    n = draw(st.integers(1, 300))
    extra = draw(st.integers(0, 2))
    density = draw(st.sampled_from([0.0, 0.01, 0.05, 0.3, 0.9]))
    rng = np.random.default_rng(draw(st.integers(0, 2**31 - 1)))
    rows = []
    for _ in range(n):
        k = rng.binomial(n + extra, density)
        rows.append(np.sort(rng.integers(0, n + extra, k)))
    indptr = np.zeros(n + 1, np.int64)
    indptr[1:] = np.cumsum([len(r) for r in rows])
    indices = np.concatenate(rows + [np.zeros(3)]).astype(np.int32)
    return n, indptr, indices


@settings(max_examples=150, deadline=None)
@given(csr_graphs())
def test_bitset_metrics_equal_the_list_path_bit_for_bit(graph):
    from swarmcomm.kernels.graph import graph_metrics_bits, graph_metrics_lists

    n, indptr, indices = graph
    fast, slow = np.zeros(4), np.zeros(4)
    graph_metrics_bits(indptr, indices, n, np.empty((n, (n + 63) // 64), np.uint64), fast)
    graph_metrics_lists(indptr, indices, n, slow)
    assert fast.tolist() == slow.tolist()  # exact, not approximate
    A = np.zeros((n, n), bool)
    for i in range(n):
        js = indices[indptr[i]:indptr[i + 1]]
        A[i, js[js < n]] = True
    np.fill_diagonal(A, False)
    assert fast[0] == nx.number_weakly_connected_components(_nx(A))
