"""B trials as one Gymnasium vector environment, stepped together (docs/model.md section 11).

Each sub-environment is a :class:`swarmcomm.env.SwarmEnv` trial (observation [N, D], action
[N], reward the agents' mean); the batch is one :class:`swarmcomm.env.core.SwarmCore`, so
every iteration of the B trials is one call of each compiled kernel. Gymnasium's conventions
hold: ``reset(seed=s)`` seeds sub-environment b with s + b (the trial ``simulate(seed=s + b)``
runs, whatever B), a list seeds each; and the autoreset mode is next-step: the step after the
one that truncates restarts the trials (each with its next episode's seed) and returns their
first observations with zero reward. Every trial has the same length, so all truncate
together, and a partial reset (``options={"reset_mask": ...}``) must name every trial.

>>> from swarmcomm.env import SwarmVectorEnv
>>> envs = SwarmVectorEnv("flock", num_envs=3, config={"N": 8, "steps": 10})
>>> obs, info = envs.reset(seed=0)
>>> obs.shape == envs.observation_space.shape
True
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, Literal

import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from swarmcomm.config import TrialConfig
from swarmcomm.env.core import Episodes, SwarmCore, resolve_config
from swarmcomm.errors import ConfigError

__all__ = ["SwarmVectorEnv"]


class SwarmVectorEnv(VectorEnv):
    """``num_envs`` trials of one configuration, each a sub-environment.

    Parameters
    ----------
    task, model, config, k, action, max_weight, frame, scale, record_metrics
        As in :class:`swarmcomm.env.SwarmParallelEnv`.
    num_envs
        B, the trials stepped together.

    The infos carry ``"rewards"`` ([B, N], each agent's) and, at the step that truncates,
    ``"metrics"`` (name -> [B], the trials' metrics), each with its ``"_"`` mask.
    """

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, task: str | None = None, *, num_envs: int = 1, model: str | None = None,
                 config: TrialConfig | Mapping[str, Any] | None = None, k: int = 7,
                 action: Literal["weight", "turn"] = "weight", max_weight: float = 2.0,
                 frame: Literal["agent", "world"] = "agent", scale: float | None = None,
                 record_metrics: bool = False) -> None:
        cfg = resolve_config(task, model, config)
        self.core = core = SwarmCore(cfg, num_envs, k=k, action=action, max_weight=max_weight,
                                     frame=frame, scale=scale, record_metrics=record_metrics)
        self.num_envs = core.n_envs
        lo, hi = core.obs_bounds()
        a_lo, a_hi = core.action_bounds()
        self.single_observation_space = spaces.Box(np.tile(lo, (core.n, 1)),
                                                   np.tile(hi, (core.n, 1)), dtype=np.float32)
        self.single_action_space = spaces.Box(a_lo, a_hi, shape=(core.n,), dtype=np.float32)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._slots = [Episodes() for _ in range(self.num_envs)]
        self._autoreset = False
        self._started = False

    def _seeds(self, seed: int | Sequence[int] | None) -> list[np.random.SeedSequence]:
        if seed is None:
            return [s.next(None) for s in self._slots]
        if isinstance(seed, int | np.integer) and not isinstance(seed, bool):
            seeds = [int(seed) + b for b in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ConfigError(f"reset needs {self.num_envs} seeds, got {len(seeds)}",
                                  field="seed")
        return [s.next(x) for s, x in zip(self._slots, seeds, strict=True)]

    def reset(self, *, seed: int | Sequence[int] | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        mask = (options or {}).get("reset_mask")
        if mask is not None and not np.all(mask):
            raise ConfigError("the trials of a batch advance in lockstep: reset_mask must "
                              "name every trial", field="reset_mask")
        if isinstance(seed, int | np.integer) and not isinstance(seed, bool):
            super().reset(seed=int(seed))
        obs = self.core.reset(self._seeds(seed))
        self._autoreset = False
        self._started = True
        return obs, {}

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                 np.ndarray, dict[str, Any]]:
        if not self._started:
            raise ConfigError("call reset before step", field="step")
        b = self.num_envs
        no = np.zeros(b, bool)
        if self._autoreset:  # next-step autoreset: the actions are ignored
            obs = self.core.reset(self._seeds(None))
            self._autoreset = False
            return obs, np.zeros(b), no.copy(), no.copy(), {}
        obs, rew, done = self.core.step(np.asarray(actions).reshape(b, -1))
        info: dict[str, Any] = {"rewards": rew, "_rewards": np.ones(b, bool)}
        if done:
            info["metrics"] = self.core.metrics()
            info["_metrics"] = np.ones(b, bool)
            self._autoreset = True
        return obs, rew.mean(axis=1), no.copy(), np.full(b, bool(done)), info
