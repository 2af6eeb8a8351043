"""Multi-agent reinforcement-learning environments of every task and model (docs/model.md section 11).

- :class:`SwarmParallelEnv`: one trial as a PettingZoo ``ParallelEnv``, one agent per member;
- :class:`SwarmEnv`: one trial as a Gymnasium ``Env`` observed and driven as a whole swarm
  (a shared policy: observation [N, D], action [N]);
- :class:`SwarmVectorEnv`: B trials as a Gymnasium vector environment, stepped together;
- :class:`~swarmcomm.env.core.SwarmCore`: the batched engine under all three (no PettingZoo
  or Gymnasium needed).

Every step is :class:`swarmcomm.stepper.Stepper`'s, the step of every simulation; the actions
(a weight on the swarming direction, or the heading change) enter through its optional
control, and a weight of 1 gives exactly the trial ``simulate`` runs with the same seed.
The environments need PettingZoo and Gymnasium (``pip install "swarmcomm[rl]"``); they are
imported on first use.

>>> from swarmcomm.env import SwarmCore, resolve_config
>>> core = SwarmCore(resolve_config("goal", "visual", {"N": 10, "steps": 5}), n_envs=2)
>>> core.reset([1, 2]).shape
(2, 10, 42)
"""

from __future__ import annotations

from typing import Any

from swarmcomm.env.core import SwarmCore, episode_seed, resolve_config
from swarmcomm.env.terms import TERMS, Terms, register_terms

__all__ = ["SwarmCore", "SwarmParallelEnv", "SwarmEnv", "SwarmVectorEnv", "episode_seed",
           "resolve_config", "Terms", "TERMS", "register_terms"]

_LAZY = {"SwarmParallelEnv": "swarmcomm.env.parallel", "SwarmEnv": "swarmcomm.env.single",
         "SwarmVectorEnv": "swarmcomm.env.vector"}


def __getattr__(name: str) -> Any:
    # PettingZoo and Gymnasium are optional (the rl extra): load them on first use.
    if name in _LAZY:
        import importlib

        try:
            module = importlib.import_module(_LAZY[name])
        except ModuleNotFoundError as err:
            if err.name not in ("pettingzoo", "gymnasium"):
                raise
            raise ImportError(f"swarmcomm.env.{name} needs PettingZoo and Gymnasium: "
                              f'pip install "swarmcomm[rl]" ({err})') from None
        return getattr(module, name)
    raise AttributeError(f"module 'swarmcomm.env' has no attribute {name!r}")
