"""The fast metric and topological kernels and the bitset graph metrics, row for row.

The oracle tests (tests/comm/test_models.py, tests/metrics/test_graph.py) compare neighbour
*sets* and metric values; the rule sums a row's links in the row's order, so this file checks
the order too, against plain references written from its definition:

- metric (docs/model.md section 3.1): row i lists the nodes within d_met in the cell order of
  ``_grid`` (cells of side >= d_met row by row, then node index within a cell);
- topological (section 3.2): row i lists the n_top nearest by (squared distance, index);
- truncation: with a buffer too small, the kernel returns the full count and writes its
  prefix (the grow-and-retry protocol of ``Graph.fill``);
- graph metrics: the bitset path equals the list path bit for bit on dense graphs and on
  graphs of more than 256 agents (more than 4 words a row), and the batch driver uses it.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from swarmcomm.kernels.graph import graph_metrics_batch, graph_metrics_bits, graph_metrics_lists
from swarmcomm.kernels.neighbors import _grid, metric_trial, topological_trial

_ROOT = str(Path(__file__).resolve().parents[2])
if _ROOT not in sys.path:  # make ``tests.reference`` importable without a conftest
    sys.path.insert(0, _ROOT)

from tests.comm.test_models import SETTINGS, swarms  # noqa: E402


def _d2(pos: np.ndarray, i: int, j: int) -> float:
    """The models' squared distance from node i to node j (docs/model.md section 3.1)."""
    dx = float(pos[j, 0]) - float(pos[i, 0])
    dy = float(pos[j, 1]) - float(pos[i, 1])
    return dx * dx + dy * dy


def metric_rows_ref(pos: np.ndarray, n_src: int, d_met: float) -> list[list[int]]:
    """Rows of the metric graph in the kernel's order, by brute force and a sort."""
    n = pos.shape[0]
    cell = _grid(pos, n, min(d_met, 1e300))[5]
    r2 = d_met * d_met
    rows = []
    for i in range(n_src):
        near = [j for j in range(n) if j != i and _d2(pos, i, j) <= r2]
        rows.append(sorted(near, key=lambda j: (cell[j], j)))
    return rows


def topological_rows_ref(pos: np.ndarray, n_src: int, k: int) -> list[list[int]]:
    """The k nearest other nodes of each agent, nearest first, ties by index."""
    n = pos.shape[0]
    rows = []
    for i in range(n_src):
        keyed = sorted((_d2(pos, i, j), j) for j in range(n) if j != i)
        rows.append([j for _, j in keyed[:max(min(k, n - 1), 0)]])
    return rows


def _rows(indptr: np.ndarray, indices: np.ndarray) -> list[list[int]]:
    return [indices[indptr[i]:indptr[i + 1]].tolist() for i in range(indptr.shape[0] - 1)]


def _run(kernel, pos, n_src, param, cap):
    indptr = np.zeros(n_src + 1, np.int64)
    indices = np.full(max(cap, 1), -7, np.int32)
    nnz = kernel(pos, n_src, pos.shape[0], param, indptr, indices)
    return nnz, indptr, indices


@settings(max_examples=150, **SETTINGS)
@given(swarms(max_n=80), st.sampled_from([0.0, 3.0, 10.0, 40.0, 150.0, 1e300, math.inf]),
       st.integers(0, 2))
def test_metric_rows_in_cell_order(pos, d_met, extra):
    """Every row, in order; the last ``extra`` nodes are non-member bodies (no row)."""
    n_src = max(pos.shape[0] - extra, 1)
    want = metric_rows_ref(pos, n_src, d_met)
    nnz, indptr, indices = _run(metric_trial, pos, n_src, d_met, 8 * pos.shape[0] ** 2)
    assert nnz == sum(map(len, want))
    assert _rows(indptr, indices) == want


@settings(max_examples=150, **SETTINGS)
@given(swarms(max_n=80), st.integers(0, 9), st.integers(0, 2))
def test_topological_rows_nearest_first(pos, n_top, extra):
    n_src = max(pos.shape[0] - extra, 1)
    want = topological_rows_ref(pos, n_src, n_top)
    nnz, indptr, indices = _run(topological_trial, pos, n_src, n_top, 8 * pos.shape[0] ** 2)
    assert nnz == sum(map(len, want))
    assert _rows(indptr, indices) == want


@settings(max_examples=60, **SETTINGS)
@given(swarms(min_n=2, max_n=60), st.sampled_from([10.0, 40.0, 1e300]), st.data())
def test_metric_truncated_buffer(pos, d_met, data):
    """A short buffer: the full count, and the prefix of the full graph's links."""
    n = pos.shape[0]
    full, fptr, fidx = _run(metric_trial, pos, n, d_met, n * n)
    cap = data.draw(st.integers(1, max(full, 1)))
    nnz, _, indices = _run(metric_trial, pos, n, d_met, cap)
    assert nnz == full
    m = min(cap, full)
    assert indices[:m].tolist() == fidx[:m].tolist()


def _dense_cluster(n: int, seed: int, spread: float) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.normal(0.0, spread, (n, 2))


@settings(max_examples=25, deadline=None)
@given(st.integers(2, 700), st.integers(0, 2**31 - 1), st.sampled_from([5.0, 20.0, 60.0]),
       st.sampled_from([0.0, 0.3]))
def test_bitset_metrics_of_swarm_graphs(n, seed, spread, p_drop):
    """Metric graphs of dense clusters (the transposing build), with links dropped (not
    symmetric), up to 11 words a row: the bitset path equals the list path bit for bit."""
    pos = _dense_cluster(n, seed, spread)
    nnz, indptr, indices = _run(metric_trial, pos, n, 40.0, n * n)
    if p_drop:
        keep = np.random.default_rng(seed + 1).random(nnz) >= p_drop
        rows = [indices[indptr[i]:indptr[i + 1]][keep[indptr[i]:indptr[i + 1]]]
                for i in range(n)]
        indptr = np.zeros(n + 1, np.int64)
        indptr[1:] = np.cumsum([len(r) for r in rows])
        indices = np.concatenate(rows + [np.zeros(1, np.int32)]).astype(np.int32)
    fast, slow = np.zeros(4), np.zeros(4)
    graph_metrics_bits(indptr, indices, n, np.empty((n, (n + 63) // 64), np.uint64), fast)
    graph_metrics_lists(indptr, indices, n, slow)
    assert fast.tolist() == slow.tolist()
    batch = np.zeros((1, 4))
    graph_metrics_batch(indptr[None], indices[None], n, batch)
    assert batch[0].tolist() == slow.tolist()


@settings(max_examples=150, **SETTINGS)
@given(swarms(min_n=2, max_n=80), st.integers(1, 9), st.integers(0, 2),
       st.sampled_from([0.0, 0.5, 2.0, 30.0, 500.0]), st.integers(0, 2**31 - 1),
       st.sampled_from(["last", "stale", "garbage", "none"]))
def test_topological_hint_never_changes_rows(pos, n_top, extra, move, seed, kind):
    """Rows from a hint (last iteration's rows, rows of another state, invalid entries, none)
    are the reference's, and the hint becomes this call's rows."""
    from swarmcomm.kernels.neighbors import topological_trial_hinted

    n = pos.shape[0]
    n_src = max(n - extra, 1)
    k = min(n_top, n - 1)
    rng = np.random.default_rng(seed)
    hint = np.full((n_src, k), -1, np.int32)
    if kind != "none":
        before = pos if kind == "last" else rng.uniform(-100, 100, pos.shape)
        _, ip, ix = _run(topological_trial, before, n_src, n_top, n * n)
        hint[:] = ix[:ip[-1]].reshape(n_src, k)
    if kind == "garbage":
        bad = rng.random(hint.shape) < 0.2
        hint[bad] = rng.integers(-3, n + 3, int(bad.sum()))
        hint[0, :] = 0  # repeated entries (and node 0 itself in row 0)
    moved = pos + rng.normal(0.0, move, pos.shape) if move else pos
    want = topological_rows_ref(moved, n_src, n_top)
    indptr = np.zeros(n_src + 1, np.int64)
    indices = np.zeros(8 * n * n, np.int32)
    nnz = topological_trial_hinted(moved, n_src, n, n_top, hint, indptr, indices)
    assert nnz == sum(map(len, want))
    assert _rows(indptr, indices) == want
    assert hint.tolist() == [r[:k] for r in want]


@settings(max_examples=40, **SETTINGS)
@given(swarms(min_n=2, max_n=60), st.sampled_from([1, 3, 7, 70]), st.integers(0, 2**31 - 1))
def test_topological_models_over_iterations(pos, n_top, seed):
    """The models keep their hint in the graph from one call to the next (n_top > 64: none);
    every call's rows are the reference's, whatever moved in between."""
    from swarmcomm.comm.base import CommParams, Graph, Scene, get_model

    n = pos.shape[0]
    rng = np.random.default_rng(seed)
    for name in ("topological", "topological_range"):
        graph = Graph(1, n, n)
        params = CommParams(d_met=40.0, n_top=n_top, d_vis=math.inf, phi=2.0,
                            body_radius=3.0, d_top=None)
        p = pos.copy()
        for _ in range(4):
            scene = Scene(pos=p[None], head=np.zeros((1, n)), n_agents=n,
                          occ=np.zeros((1, 0, 3)))
            get_model(name).compute(scene, params, graph)
            got = _rows(graph.indptr[0], graph.indices[0])
            want = topological_rows_ref(p, n, n_top)
            if name == "topological_range":
                want = [[j for j in r if _d2(p, i, j) <= 40.0 * 40.0]
                        for i, r in enumerate(want)]
            assert got == want
            p = p + rng.normal(0.0, rng.choice([0.5, 5.0, 100.0]), p.shape)


@settings(max_examples=4, deadline=None)
@given(st.integers(1025, 1400), st.integers(0, 2**31 - 1), st.sampled_from([8.0, 200.0]))
def test_bitset_metrics_of_large_swarms(n, seed, spread):
    """Beyond 1024 agents the bitset path counts in breadth-first names: still the list
    path's values bit for bit (several clusters, and one packed one)."""
    rng = np.random.default_rng(seed)
    centres = rng.uniform(0.0, 20.0 * spread, (4, 2))
    pos = centres[rng.integers(0, 4, n)] + rng.normal(0.0, spread, (n, 2))
    nnz, indptr, indices = _run(metric_trial, pos, n, 40.0, n * n)
    fast, slow = np.zeros(4), np.zeros(4)
    graph_metrics_bits(indptr, indices, n, np.empty((n, (n + 63) // 64), np.uint64), fast)
    graph_metrics_lists(indptr, indices, n, slow)
    assert fast.tolist() == slow.tolist()
