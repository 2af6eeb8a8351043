"""Visual model: range d_vis, blind spot beyond half-angle phi, exact line-of-sight occlusion.

Every other node's body disk, every obstacle and every bodied task entity (predator, leader)
occludes; see :func:`swarmcomm.kernels.visual.visual_trial` for the exact rule.
"""

from swarmcomm.comm.base import CommModel, CommParams, Graph, Scene, register
from swarmcomm.kernels.visual import visual_batch


@register
class Visual(CommModel):
    name = "visual"
    params = ("d_vis", "phi")

    def compute(self, scene: Scene, params: CommParams, graph: Graph) -> None:
        graph.fill(visual_batch, scene.pos, scene.head, scene.n_agents, scene.occ,
                   params.body_radius, params.d_vis, params.phi)
