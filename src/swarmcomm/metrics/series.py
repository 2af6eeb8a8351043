"""The per-iteration series of a batch (docs/model.md section 6), recorded in one compiled call.

:data:`swarmcomm.stepper.SERIES` names the rows: NCC, SCC, I, DEG (graph metrics of N_i(t),
:func:`swarmcomm.kernels.graph.graph_metrics_batch`; I in percent), POL and MIL (order
parameters, :func:`swarmcomm.metrics.order.order_parameters_vec`). One call per recorded
iteration instead of six numpy assignments: the same arithmetic, so the same bits.
"""

from __future__ import annotations

from numba import njit

from swarmcomm.kernels.graph import graph_metrics_batch
from swarmcomm.metrics.order import order_parameters_vec

__all__ = ["record_series"]


@njit(cache=True)
def record_series(indptr, indices, n, pos, hvec, gm, series, r):
    """Column ``r`` of every series of a batch at one iteration.

    Parameters
    ----------
    indptr : [B, n + 1]; indices : [B, cap]
        The neighbour graphs N_i(t) (CSR, rows are the n agents).
    pos : [B, n, 2] px; hvec : [B, n, 2]
        Positions and unit heading vectors at t.
    gm : [B, 4] float64
        Scratch for the graph metrics.
    series : [6, B, R] float64
        Receives column ``r`` of NCC, SCC, I (percent), DEG, POL, MIL.
    """
    graph_metrics_batch(indptr, indices, n, gm)
    for b in range(gm.shape[0]):
        series[0, b, r] = gm[b, 0]
        series[1, b, r] = gm[b, 1]
        series[2, b, r] = gm[b, 2] * 100.0
        series[3, b, r] = gm[b, 3]
    order_parameters_vec(pos, hvec, series[4], series[5], r)
