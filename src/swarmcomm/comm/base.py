"""The communication-model contract, the neighbour graph and the one registry of models.

A communication model maps a :class:`Scene` (the nodes' positions and headings, the agents
among them, the occluding disks) to the neighbour sets N_i of every agent, written into a
:class:`Graph` (a batch of CSR adjacency rows). Built-in models run compiled kernels over the
whole batch; a user model may be plain numpy, as long as it fills the graph (see
``docs`` in the README, "Adding a communication model").
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from swarmcomm.config import CommConfig
from swarmcomm.registry import Registry

if TYPE_CHECKING:
    import scipy.sparse

__all__ = ["Scene", "CommParams", "Graph", "CommModel", "MODELS", "register", "get_model",
           "names"]


@dataclass(frozen=True)
class CommParams:
    """Resolved model parameters (px and rad), see :class:`swarmcomm.config.CommConfig`.

    The fields after ``body_radius`` have defaults, so that a hand-built ``CommParams`` of the
    five base fields stays valid; ``d_top`` None means ``d_met``.
    """

    d_met: float
    n_top: int
    d_vis: float
    phi: float
    body_radius: float
    d_top: float | None = None
    hybrid_a: str = CommConfig.model_fields["hybrid_a"].default
    hybrid_b: str = CommConfig.model_fields["hybrid_b"].default
    hybrid_frac: float = CommConfig.model_fields["hybrid_frac"].default


@dataclass
class Scene:
    """What a communication model sees, for a batch of B trials.

    Attributes
    ----------
    pos : ndarray [B, M, 2] float64, px
        Node positions: the ``n_agents`` agents first, then perceivable non-member bodies.
    head : ndarray [B, M] float64, rad
        Node headings (the agents' are read).
    n_agents : int
        Number of agents (rows of the graph).
    occ : ndarray [B, K, 3] float64
        Extra occluding disks (x, y, radius, px): obstacles and bodies that block sight but
        cannot be perceived (the predator).
    """

    pos: np.ndarray
    head: np.ndarray
    n_agents: int
    occ: np.ndarray


class Graph:
    """A batch of directed neighbour graphs in CSR form, reused from one iteration to the next.

    ``indptr[b, i] : indptr[b, i + 1]`` slices ``indices[b]`` to give N_i of agent i in trial b
    (node indices; values >= ``n_agents`` are non-member bodies such as the leader).
    """

    def __init__(self, batch: int, n_agents: int, n_nodes: int, cap: int | None = None):
        self.n_agents = n_agents
        self.n_nodes = n_nodes
        self.indptr = np.zeros((batch, n_agents + 1), np.int64)
        self.indices = np.zeros((batch, cap or max(16, 8 * n_agents)), np.int32)
        self.nnz = np.zeros(batch, np.int64)
        #: Arrays a model keeps from one iteration to the next (hints that make the next call
        #: cheaper, never part of its result), by name.
        self.memory: dict[str, np.ndarray] = {}

    @property
    def batch(self) -> int:
        return self.indptr.shape[0]

    def fill(self, kernel: Callable[..., None], *args) -> None:
        """Run ``kernel(*args, indptr, indices, nnz)``, growing the index buffer until it fits."""
        while True:
            kernel(*args, self.indptr, self.indices, self.nnz)
            need = int(self.nnz.max()) if self.nnz.size else 0
            if need <= self.indices.shape[1]:
                return
            # Links grow with the model's range (all-to-all at most): refuse rather than
            # let the buffer exhaust the machine's memory.
            from swarmcomm.bounds import check_memory

            check_memory(self.batch * 2 * need * 4, f"the neighbour graph ({need:,} links "
                         f"in a trial of {self.n_agents:,} agents)", "N",
                         "lower N or the model's range (d_met, d_vis, d_top)")
            self.indices = np.zeros((self.batch, 2 * need), np.int32)

    def kept(self, name: str, shape: tuple[int, ...], dtype: type, fill: float) -> np.ndarray:
        """An array the graph keeps for a model from one iteration to the next (``memory``):
        the one of this name, or a new one filled with ``fill`` when none has this shape."""
        arr = self.memory.get(name)
        if arr is None or arr.shape != shape or arr.dtype != dtype:
            arr = self.memory[name] = np.full(shape, fill, dtype)
        return arr

    def set_rows(self, b: int, rows: list[np.ndarray]) -> None:
        """Set trial b's rows from a list of index arrays (for models written in numpy)."""
        counts = np.fromiter((len(r) for r in rows), np.int64, len(rows))
        total = int(counts.sum())
        if total > self.indices.shape[1]:
            grown = np.zeros((self.batch, 2 * total), np.int32)
            grown[:, : self.indices.shape[1]] = self.indices
            self.indices = grown
        self.indptr[b, 0] = 0
        np.cumsum(counts, out=self.indptr[b, 1:])
        if total:
            self.indices[b, :total] = np.concatenate(rows)
        self.nnz[b] = total

    def to_sparse(self, b: int = 0) -> scipy.sparse.csr_array:
        """Trial b's adjacency as a boolean ``csr_array`` of shape (n_agents, n_nodes)."""
        nnz = int(self.indptr[b, -1])
        data = np.ones(nnz, bool)
        import scipy.sparse as sp  # imported on use: it costs a third of a second

        return sp.csr_array((data, self.indices[b, :nnz].astype(np.int64), self.indptr[b].copy()),
                            shape=(self.n_agents, self.n_nodes))

    def to_dense(self, b: int = 0) -> np.ndarray:
        return self.to_sparse(b).toarray()


class CommModel:
    """Base class of communication models.

    Required
    --------
    name : str
        Registry name (``--model NAME``).
    params : tuple of str
        The configuration fields the model reads (documentation and CLI help).
    compute(scene, params, graph)
        Fill ``graph`` with N_i for every agent of every trial of ``scene``.
    """

    name: ClassVar[str] = ""
    params: ClassVar[tuple[str, ...]] = ()

    def compute(self, scene: Scene, params: CommParams, graph: Graph) -> None:
        raise NotImplementedError


#: The one registry of communication models (built-ins, entry points ``swarmcomm.models``,
#: and any model registered by hand).
MODELS: Registry[CommModel] = Registry("communication model", "swarmcomm.comm",
                                       "swarmcomm.models", field="model")


def register(cls: type[CommModel]) -> type[CommModel]:
    """Class decorator: add a model to the registry under ``cls.name``."""
    return MODELS.register(cls)


def get_model(name: str) -> CommModel:
    """The registered model called ``name``; :class:`ConfigError` if there is none."""
    return MODELS.get(name)


def names() -> list[str]:
    """Names of every registered communication model."""
    return MODELS.names()
