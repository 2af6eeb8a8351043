"""``neighbor_graph``: one communication model applied to one set of positions and headings."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from swarmcomm.comm.base import CommParams, Graph, Scene, get_model
from swarmcomm.config import ConfigError

if TYPE_CHECKING:
    import scipy.sparse as sp

#: Largest coordinate or radius accepted, px: far beyond any arena or tracking frame, and small
#: enough that squared distances stay finite in the kernels.
MAX_COORDINATE = 1e9
#: Largest heading magnitude, rad: far beyond any unwrapped track, while a float64 there still
#: resolves 1e-10 rad (at 1e308 rad the spacing is 1e292: no direction is left).
MAX_HEADING = 1e6


def check_params(body_radius: float, d_met: float, n_top: int, d_vis: float, phi: float,
                 strict: bool = False) -> None:
    """Refuse NaN and out-of-range model parameters with a :class:`ConfigError`.

    The library accepts the degenerate values its kernels define (points of radius 0, a range
    of 0, n_top 0, phi beyond pi: full view); ``strict`` applies a configuration's ranges
    (docs/model.md section 3), as the ``network`` command does.
    """
    lo = 0.0
    checks = [
        ("body_radius", body_radius, (body_radius > lo if strict else body_radius >= lo)
         and body_radius <= MAX_COORDINATE, "a length in px, > 0" if strict else ">= 0"),
        ("d_met", d_met, d_met > lo if strict else d_met >= lo,
         "a range in px, > 0 (inf: unbounded)" if strict else ">= 0"),
        ("d_vis", d_vis, d_vis > lo if strict else d_vis >= lo,
         "a range in px, > 0 (inf: unbounded)" if strict else ">= 0"),
        ("phi", phi, (0 <= phi <= math.pi) if strict else phi >= 0,
         "a half-angle in [0, pi] rad" if strict else ">= 0"),
    ]
    for name, value, ok, what in checks:
        if not ok:  # NaN fails every comparison
            raise ConfigError(f"{name} must be {what}, got {value}", field=name)
    least = 1 if strict else 0
    # int64 at most: the kernels' type (beyond it numba cannot even compile the call).
    if isinstance(n_top, bool) or int(n_top) != n_top or not least <= n_top < 2**63:
        raise ConfigError(f"n_top must be an integer from {least} to 2**63 - 1, got {n_top}",
                          field="n_top")


def neighbor_graph(
    model: str,
    positions: np.ndarray,
    headings: np.ndarray,
    *,
    obstacles: np.ndarray | None = None,
    body_radius: float = 3.0,
    d_met: float = 40.0,
    n_top: int = 7,
    d_vis: float = math.inf,
    phi: float = 2 * math.pi / 3,
    d_top: float | None = None,
    hybrid_a: str = CommParams.hybrid_a,
    hybrid_b: str = CommParams.hybrid_b,
    hybrid_frac: float = CommParams.hybrid_frac,
) -> sp.csr_array:
    """Neighbour sets of one configuration under a communication model.

    Parameters
    ----------
    model
        Registered model name (``swarmcomm.comm.names()``).
    positions : array_like [N, 2], px
    headings : array_like [N], rad
    obstacles : array_like [M, 3], optional
        Rows of (x, y, radius) in px; they occlude the visual model.
    body_radius
        Agent body radius, px (occluder size for the visual model).
    d_met, n_top, d_vis, phi
        Model parameters as in docs/model.md section 3 (metric range px, neighbour count, visual range
        px, half-angle of the field of view rad).
    d_top, hybrid_a, hybrid_b, hybrid_frac
        The parameters of topological_range (range px, None: d_met) and of the hybrid (its two
        models and the fraction of agents in the second group), docs/model.md sections 3.6
        and 3.8.

    Returns
    -------
    scipy.sparse.csr_array [N, N] of bool
        ``A[i, j]`` is True iff j is in N_i (i perceives j).

    Examples
    --------
    >>> import numpy as np, swarmcomm
    >>> p = np.array([[0.0, 0.0], [10.0, 0.0], [100.0, 0.0]])
    >>> swarmcomm.neighbor_graph("metric", p, np.zeros(3), d_met=20.0).toarray().astype(int)
    array([[0, 1, 0],
           [1, 0, 0],
           [0, 0, 0]])
    """
    pos = np.ascontiguousarray(positions, dtype=np.float64)
    head = np.ascontiguousarray(headings, dtype=np.float64)
    if pos.ndim != 2 or pos.shape[1] != 2:
        raise ConfigError(f"positions must have shape (N, 2), got {pos.shape}", field="positions")
    if head.shape != (pos.shape[0],):
        raise ConfigError(f"headings must have shape ({pos.shape[0]},), got {head.shape}",
                          field="headings")
    if not (np.isfinite(pos).all() and np.isfinite(head).all()):
        raise ConfigError("positions and headings must be finite", field="positions")
    if np.abs(pos).max(initial=0.0) > MAX_COORDINATE:
        raise ConfigError(f"positions must lie within +-{MAX_COORDINATE:g} px", field="positions")
    if np.abs(head).max(initial=0.0) > MAX_HEADING:
        raise ConfigError(f"headings must lie within +-{MAX_HEADING:g} rad", field="headings")
    occ = np.zeros((0, 3)) if obstacles is None else np.asarray(obstacles, np.float64).reshape(-1, 3)
    if not np.isfinite(occ).all() or np.abs(occ).max(initial=0.0) > MAX_COORDINATE \
            or (occ[:, 2] < 0).any():
        raise ConfigError(f"obstacles must be finite rows (x, y, radius >= 0) within "
                          f"+-{MAX_COORDINATE:g} px", field="obstacles")
    check_params(body_radius, d_met, n_top, d_vis, phi)
    if d_top is not None and not 0.0 <= d_top <= MAX_COORDINATE:
        raise ConfigError(f"d_top must be a range in [0, {MAX_COORDINATE:g}] px or None, got "
                          f"{d_top!r}", field="d_top")
    if not 0.0 <= hybrid_frac <= 1.0:
        raise ConfigError(f"hybrid_frac must lie in [0, 1], got {hybrid_frac!r}",
                          field="hybrid_frac")
    n = pos.shape[0]
    if n == 0:
        import scipy.sparse

        return scipy.sparse.csr_array((0, 0), dtype=bool)
    params = CommParams(d_met=float(d_met), n_top=int(n_top), d_vis=float(d_vis), phi=float(phi),
                        body_radius=float(body_radius),
                        d_top=None if d_top is None else float(d_top), hybrid_a=hybrid_a,
                        hybrid_b=hybrid_b, hybrid_frac=float(hybrid_frac))
    graph = Graph(1, n, n)
    scene = Scene(pos=pos[None], head=head[None], n_agents=n, occ=np.ascontiguousarray(occ[None]))
    get_model(model).compute(scene, params, graph)
    return graph.to_sparse(0)
