"""D, the dispersion of the swarm: the percent increase of the mean pairwise agent distance
from the first to the last iteration (docs/model.md section 6; the study's dispersion task
measures it, and it is recorded for every task).

A metric plugin like any other (:class:`~swarmcomm.metrics.base.TrialMetric`): it keeps the
mean distance of the initial state and compares the final one with it.
"""

from __future__ import annotations

import numpy as np

from swarmcomm.kernels.distance import condensed_distances
from swarmcomm.metrics.base import TrialMetric, register_metric

__all__ = ["Dispersion", "mean_pairwise_distance"]


def mean_pairwise_distance(pos: np.ndarray) -> np.ndarray:
    """Mean distance over the pairs of agents of each trial.

    Parameters
    ----------
    pos : ndarray, shape (B, N, 2)
        Positions, px.

    Returns
    -------
    ndarray, shape (B,)
        px; 0 for a trial with fewer than two agents.
    """
    n_b, n = pos.shape[:2]
    if n < 2:
        return np.zeros(n_b)
    d = np.empty(n * (n - 1) // 2)
    out = np.empty(n_b)
    for b in range(n_b):
        condensed_distances(np.ascontiguousarray(pos[b], np.float64), d)
        out[b] = d.mean()  # numpy's pairwise summation, as over scipy's pdist
    return out


@register_metric
class Dispersion(TrialMetric):
    """D (%): 100 (d_last - d_first) / d_first, 0 when d_first is 0."""

    name = "D"
    definition = "percent increase of the mean pairwise agent distance, first to last iteration"
    unit = "%"
    higher_is_better = True
    title = "dispersion increase"

    def start(self, cfg, pos, head):
        return mean_pairwise_distance(pos)

    def finish(self, state, pos, head):
        d_first, d_last = state, mean_pairwise_distance(pos)
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(d_first > 0, 100.0 * (d_last - d_first) / d_first, 0.0)
