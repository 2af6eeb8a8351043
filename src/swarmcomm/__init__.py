"""swarmcomm: how the communication model changes what an artificial swarm achieves."""

__version__ = "0.1.0"

from swarmcomm.comm import neighbor_graph  # noqa: E402

__all__ = ["__version__", "neighbor_graph"]
