"""swarmcomm: how the communication model changes what an artificial swarm achieves.

>>> import swarmcomm
>>> r = swarmcomm.simulate("rally", model="visual", seed=1, N=30, steps=50)
>>> 0.0 <= r.metrics["PR"] <= 100.0
True
"""

from __future__ import annotations

import os as _os
import sys as _sys
from typing import Any

__version__ = "0.1.0"


def _leave_current_folder() -> None:
    # ``python -m swarmcomm`` puts the current folder first on the import path, so a
    # ``yaml.py`` beside a campaign file would be imported by a later ``import yaml``; the
    # command never imports from there (README, security notes; ``python -P`` does the same).
    if not _sys.argv or _sys.argv[0] != "-m":  # only while runpy imports the package
        return
    args = iter(getattr(_sys, "orig_argv", ())[1:])
    run = ""
    for arg in args:
        if arg in ("-W", "-X"):  # options with a separate value
            next(args, None)
        elif arg == "-m" or arg.startswith("-m"):
            run = arg[2:] or next(args, "")
            break
        elif arg in ("-c", "-") or not arg.startswith("-"):
            return
    if (run == "swarmcomm" or run.startswith("swarmcomm.")) and _sys.path and (
            _sys.path[0] in ("", ".")
            or _os.path.realpath(_sys.path[0]) == _os.path.realpath(_os.getcwd())):
        del _sys.path[0]


_leave_current_folder()

from swarmcomm import kernel_cache as _kernel_cache  # noqa: E402

_kernel_cache.install()  # before any kernel is defined: their cache is per fingerprint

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
