"""Metrics: graph metrics of neighbour graphs, task metrics and metric plugins
(:class:`TrialMetric`, registered with :func:`register_metric`; docs/model.md section 6).

Graph functions take an adjacency (boolean array or scipy sparse, ``A[i, j]`` = j in N_i).
"""

from swarmcomm.metrics.base import COMMON, METRICS, Metric, TrialMetric, register_metric
from swarmcomm.metrics.graph import clustering_coefficient, connected_components, isolated_fraction

__all__ = ["connected_components", "clustering_coefficient", "isolated_fraction", "Metric",
           "COMMON", "METRICS", "TrialMetric", "register_metric"]
