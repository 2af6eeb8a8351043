"""Topological model: N_i is the n_top nearest other nodes at any distance; ties by index."""

from swarmcomm.comm.base import CommModel, CommParams, Graph, Scene, register
from swarmcomm.kernels.neighbors import topological_batch


@register
class Topological(CommModel):
    name = "topological"
    params = ("n_top",)

    def compute(self, scene: Scene, params: CommParams, graph: Graph) -> None:
        graph.fill(topological_batch, scene.pos, scene.n_agents, params.n_top)
