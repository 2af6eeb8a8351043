"""Topological model: N_i is the n_top nearest other nodes at any distance; ties by index."""

import numpy as np

from swarmcomm.comm.base import CommModel, CommParams, Graph, Scene, register
from swarmcomm.kernels.neighbors import topological_batch_hinted

#: Largest n_top for which the model keeps last iteration's rows as a hint.
HINT_MAX_K = 64


def fill_topological(scene: Scene, n_top: int, graph: Graph) -> None:
    """The n_top nearest other nodes of every agent into ``graph`` (docs/model.md section
    3.2), started from the rows of the graph's last call (kept in ``graph.memory``: a hint
    that changes the cost, never the result)."""
    k = max(min(int(n_top), scene.pos.shape[1] - 1), 0)
    if k > HINT_MAX_K:  # a hint as large as the graph itself: the ring search alone
        k = 0
    hint = graph.kept("topological.hint", (graph.batch, scene.n_agents, k), np.int32, -1)
    graph.fill(topological_batch_hinted, scene.pos, scene.n_agents, n_top, hint)


@register
class Topological(CommModel):
    name = "topological"
    params = ("n_top",)

    def compute(self, scene: Scene, params: CommParams, graph: Graph) -> None:
        fill_topological(scene, params.n_top, graph)
