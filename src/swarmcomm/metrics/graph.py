"""Graph metrics on one adjacency matrix (the same compiled kernels the step loop uses)."""

from __future__ import annotations

import numpy as np

from swarmcomm.kernels.graph import clustering as _clustering
from swarmcomm.kernels.graph import undirected, weak_components

__all__ = ["connected_components", "clustering_coefficient", "isolated_fraction", "to_csr"]


def to_csr(A) -> tuple[np.ndarray, np.ndarray, int]:
    """(indptr, indices, n) of a square adjacency given as a dense array or scipy sparse."""
    import scipy.sparse as sp  # only for these helpers, not for every simulation

    m = sp.csr_array(A)
    if m.shape[0] != m.shape[1]:
        raise ValueError(f"adjacency must be square, got shape {m.shape}")
    m.eliminate_zeros()
    m.sort_indices()
    return m.indptr.astype(np.int64), m.indices.astype(np.int64), m.shape[0]


def connected_components(A) -> int:
    """Number of weakly connected components (link direction ignored).

    Parameters
    ----------
    A : array_like or sparse [N, N]
        ``A[i, j]`` true iff j is in N_i.
    """
    indptr, indices, n = to_csr(A)
    return int(weak_components(indptr, indices, n))


def clustering_coefficient(A) -> float:
    """Mean local clustering coefficient of the undirected graph; nodes of degree < 2 count 0."""
    indptr, indices, n = to_csr(A)
    uptr, uidx = undirected(indptr, indices, n)
    return float(_clustering(uptr, uidx, n))


def isolated_fraction(A) -> float:
    """Fraction of agents whose N_i is empty (rows with no link)."""
    indptr, _, n = to_csr(A)
    if n == 0:
        return 0.0
    return float(np.mean(np.diff(indptr) == 0))
