"""Metric model: N_i is every other node within distance d_met of agent i (symmetric)."""

from swarmcomm.comm.base import CommModel, CommParams, Graph, Scene, register
from swarmcomm.kernels.neighbors import metric_batch


@register
class Metric(CommModel):
    name = "metric"
    params = ("d_met",)

    def compute(self, scene: Scene, params: CommParams, graph: Graph) -> None:
        graph.fill(metric_batch, scene.pos, scene.n_agents, params.d_met)
