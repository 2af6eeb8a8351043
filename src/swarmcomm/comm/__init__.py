"""Communication models: one file per model, one registry (:func:`get_model`, :func:`names`)."""

from swarmcomm.comm.base import (
    CommModel,
    CommParams,
    Graph,
    Scene,
    get_model,
    names,
    register,
)
from swarmcomm.comm.graph import neighbor_graph

__all__ = ["CommModel", "CommParams", "Graph", "Scene", "get_model", "names", "register",
           "neighbor_graph"]
