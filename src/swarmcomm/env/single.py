"""The swarm as one Gymnasium ``Env``: a shared policy drives every agent (docs/model.md section 11).

The observation is the whole swarm's, [N, D] float32 (row i is agent i's own view), the action
one value per agent, [N], and the reward the mean of the agents' rewards, so that the return
of an episode is the task's metric (:mod:`swarmcomm.env.terms`). The per-agent rewards are in
``info["rewards"]``.

>>> from swarmcomm.env import SwarmEnv
>>> env = SwarmEnv("flock", config={"N": 8, "steps": 10})
>>> obs, info = env.reset(seed=0)
>>> obs.shape == env.observation_space.shape
True
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Literal

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from swarmcomm.config import TrialConfig
from swarmcomm.env.core import Episodes, SwarmCore, resolve_config

__all__ = ["SwarmEnv"]


class SwarmEnv(gym.Env):
    """One trial at a time, observed and driven as a whole swarm.

    Parameters are those of :class:`swarmcomm.env.SwarmParallelEnv`. ``reset(seed=s)`` starts
    the trial ``simulate(seed=s)`` runs; unseeded resets continue with the episodes of s.
    """

    metadata = {"render_modes": []}

    def __init__(self, task: str | None = None, *, model: str | None = None,
                 config: TrialConfig | Mapping[str, Any] | None = None, k: int = 7,
                 action: Literal["weight", "turn"] = "weight", max_weight: float = 2.0,
                 frame: Literal["agent", "world"] = "agent", scale: float | None = None,
                 record_metrics: bool = False) -> None:
        cfg = resolve_config(task, model, config)
        self.core = core = SwarmCore(cfg, 1, k=k, action=action, max_weight=max_weight,
                                     frame=frame, scale=scale, record_metrics=record_metrics)
        lo, hi = core.obs_bounds()
        a_lo, a_hi = core.action_bounds()
        self.observation_space = spaces.Box(np.tile(lo, (core.n, 1)), np.tile(hi, (core.n, 1)),
                                            dtype=np.float32)
        self.action_space = spaces.Box(a_lo, a_hi, shape=(core.n,), dtype=np.float32)
        self._episodes = Episodes()

    def reset(self, *, seed: int | None = None,
              options: dict | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        obs = self.core.reset([self._episodes.next(seed)])
        return obs[0], {}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        obs, rew, done = self.core.step(np.asarray(action).reshape(1, -1))
        info: dict[str, Any] = {"rewards": rew[0].copy()}
        if done:
            info["metrics"] = {k: float(v[0]) for k, v in self.core.metrics().items()}
        return obs[0], float(rew[0].mean()), False, bool(done), info
