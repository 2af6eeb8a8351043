"""Visual topological model: N_i is the n_top nearest of the nodes agent i can see.

Vision plus limited attention (docs/model.md section 3.7): the visual model's N_i (range
d_vis, blind spot beyond phi, exact occlusion), of which i attends to the n_top nearest, ties
by the lower index as in the topological model. It is a subset of the visual N_i of the same
scene, of size min(n_top, |visual N_i|).
"""

import numpy as np

from swarmcomm.comm.base import CommModel, CommParams, Graph, Scene, register
from swarmcomm.kernels.select import keep_nearest
from swarmcomm.kernels.visual import visual_batch, witness_shape


@register
class VisualTopological(CommModel):
    name = "visual_topological"
    params = ("n_top", "d_vis", "phi")

    def compute(self, scene: Scene, params: CommParams, graph: Graph) -> None:
        wit = graph.kept("visual.witness", witness_shape(
            graph.batch, scene.n_agents, scene.pos.shape[1] + scene.occ.shape[1]), np.int32, -1)
        graph.fill(visual_batch, scene.pos, scene.head, scene.n_agents, scene.occ,
                   params.body_radius, params.d_vis, params.phi, wit)
        keep_nearest(graph.indptr, graph.indices, graph.nnz, scene.pos, int(params.n_top))
