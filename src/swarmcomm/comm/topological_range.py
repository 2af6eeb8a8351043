"""Range-limited topological model: N_i is the n_top nearest other nodes within d_top.

A band-limited radio (docs/model.md section 3.6): an agent attends to its n_top nearest
neighbours, but only among those its radio reaches. The n_top nearest at any distance
(the topological kernel) keep exactly the in-range ones: an in-range node is nearer than any
node out of range, so the in-range members of the n_top nearest are the n_top nearest in range.
"""

from swarmcomm.comm.base import CommModel, CommParams, Graph, Scene, register
from swarmcomm.comm.topological import fill_topological
from swarmcomm.kernels.select import keep_within


def top_range(params: CommParams) -> float:
    """The model's range, px: ``d_top``, or ``d_met`` when it is None."""
    return params.d_met if params.d_top is None else params.d_top


@register
class TopologicalRange(CommModel):
    name = "topological_range"
    params = ("n_top", "d_top")

    def compute(self, scene: Scene, params: CommParams, graph: Graph) -> None:
        fill_topological(scene, params.n_top, graph)
        keep_within(graph.indptr, graph.indices, graph.nnz, scene.pos, float(top_range(params)))
