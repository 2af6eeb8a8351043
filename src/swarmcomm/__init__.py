"""swarmcomm: how the communication model changes what an artificial swarm achieves.

>>> import swarmcomm
>>> r = swarmcomm.simulate("rally", model="visual", seed=1, N=30, steps=50)
>>> 0.0 <= r.metrics["PR"] <= 100.0
True
"""

from __future__ import annotations

from typing import Any

__version__ = "0.1.0"

from swarmcomm.comm import neighbor_graph  # noqa: E402
from swarmcomm.simulate import simulate, simulate_batch  # noqa: E402

__all__ = ["__version__", "neighbor_graph", "simulate", "simulate_batch", "Campaign",
           "load_campaign", "analyze", "reproduce"]


def __getattr__(name: str) -> Any:
    # Campaign and analysis pull in pandas, dask and matplotlib: load them on first use.
    if name in ("Campaign", "load_campaign"):
        from swarmcomm.campaign import design

        return getattr(design, name)
    if name == "analyze":
        from swarmcomm.analysis.report import analyze

        return analyze
    if name == "reproduce":
        from swarmcomm.reproduce import reproduce

        return reproduce
    raise AttributeError(f"module 'swarmcomm' has no attribute {name!r}")
