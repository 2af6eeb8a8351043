"""Visual model: range d_vis, blind spot beyond half-angle phi, exact line-of-sight occlusion.

Every other node's body disk, every obstacle and every bodied task entity (predator, leader)
occludes; docs/model.md section 3.3 gives the exact rule (the kernel:
:func:`swarmcomm.kernels.visual.visual_trial`).
"""

import numpy as np

from swarmcomm.comm.base import CommModel, CommParams, Graph, Scene, register
from swarmcomm.kernels.visual import visual_batch, witness_shape


@register
class Visual(CommModel):
    name = "visual"
    params = ("d_vis", "phi")

    def compute(self, scene: Scene, params: CommParams, graph: Graph) -> None:
        wit = graph.kept("visual.witness", witness_shape(
            graph.batch, scene.n_agents, scene.pos.shape[1] + scene.occ.shape[1]), np.int32, -1)
        graph.fill(visual_batch, scene.pos, scene.head, scene.n_agents, scene.occ,
                   params.body_radius, params.d_vis, params.phi, wit)
