"""The swarm as a PettingZoo ``ParallelEnv``: every agent acts at once (docs/model.md section 11).

>>> from swarmcomm.env import SwarmParallelEnv
>>> env = SwarmParallelEnv("goal", model="visual", config={"N": 10, "steps": 20})
>>> obs, infos = env.reset(seed=1)
>>> obs["agent_0"].shape == env.observation_space("agent_0").shape
True
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Literal

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from swarmcomm.config import TrialConfig
from swarmcomm.env.core import Episodes, SwarmCore, resolve_config
from swarmcomm.errors import ConfigError

__all__ = ["SwarmParallelEnv"]


class SwarmParallelEnv(ParallelEnv):
    """One trial of a task under a communication model, each agent a PettingZoo agent.

    Parameters
    ----------
    task
        A registered task or a combination (``goal+avoid``); default the configuration's,
        else flock.
    model
        A registered communication model (default: the configuration's, else metric).
    config
        A :class:`~swarmcomm.config.TrialConfig` of ``task``, or flat parameter names
        (``{"N": 30, "steps": 300, "N_o": 3}``), as ``simulate`` takes them.
    k, action, max_weight, frame, scale, record_metrics
        As in :class:`swarmcomm.env.core.SwarmCore`.

    Agents are ``agent_0`` .. ``agent_{N-1}``. Each observes a Box of D float32 values
    (:attr:`obs_names`) and acts with a Box of one value (normalised: [0, 1] weight, [-1, 1]
    turn). An episode is one trial of ``steps`` iterations, then every agent is truncated;
    the infos of that last step carry the trial's metrics (``"metrics"``). ``reset(seed=s)``
    starts the trial that ``simulate(seed=s)`` runs; later unseeded resets continue with
    episodes derived from s (:func:`swarmcomm.env.core.episode_seed`).
    """

    metadata = {"name": "swarmcomm_v0", "render_modes": [], "is_parallelizable": True}

    def __init__(self, task: str | None = None, *, model: str | None = None,
                 config: TrialConfig | Mapping[str, Any] | None = None, k: int = 7,
                 action: Literal["weight", "turn"] = "weight", max_weight: float = 2.0,
                 frame: Literal["agent", "world"] = "agent", scale: float | None = None,
                 record_metrics: bool = False) -> None:
        cfg = resolve_config(task, model, config)
        self.core = core = SwarmCore(cfg, 1, k=k, action=action, max_weight=max_weight,
                                     frame=frame, scale=scale, record_metrics=record_metrics)
        self.possible_agents = [f"agent_{i}" for i in range(core.n)]
        self.agents: list[str] = []
        self._index = {a: i for i, a in enumerate(self.possible_agents)}
        lo, hi = core.obs_bounds()
        a_lo, a_hi = core.action_bounds()
        self._obs_spaces = {a: spaces.Box(lo, hi, dtype=np.float32)
                            for a in self.possible_agents}
        self._act_spaces = {a: spaces.Box(a_lo, a_hi, shape=(1,), dtype=np.float32)
                            for a in self.possible_agents}
        s_lo, s_hi = np.tile(lo[:4], core.n), np.tile(hi[:4], core.n)
        self.state_space = spaces.Box(s_lo, s_hi, dtype=np.float32)
        self._episodes = Episodes()
        self._obs: np.ndarray | None = None

    @property
    def obs_names(self) -> list[str]:
        """The name of each value of an agent's observation."""
        return self.core.obs_names

    def observation_space(self, agent: str) -> spaces.Box:
        return self._obs_spaces[agent]

    def action_space(self, agent: str) -> spaces.Box:
        return self._act_spaces[agent]

    def reset(self, seed: int | None = None,
              options: dict | None = None) -> tuple[dict[str, np.ndarray], dict[str, dict]]:
        obs = self.core.reset([self._episodes.next(seed)])
        self._obs = obs
        self.agents = list(self.possible_agents)
        return ({a: obs[0, i] for i, a in enumerate(self.agents)},
                {a: {} for a in self.agents})

    def step(self, actions: Mapping[str, Any]) -> tuple[dict, dict, dict, dict, dict]:
        if not self.agents:
            raise ConfigError("the episode is over: call reset", field="step")
        missing = [a for a in self.agents if a not in actions]
        if missing:
            raise ConfigError(f"no action for {missing[0]} (every live agent acts)",
                              field="action")
        act = np.empty((1, self.core.n), np.float64)
        for a, v in actions.items():
            if a not in self._index:
                raise ConfigError(f"unknown agent {a!r}", field="action")
            act[0, self._index[a]] = np.asarray(v, np.float64).reshape(-1)[0]
        obs, rew, done = self.core.step(act)
        self._obs = obs
        agents = self.agents
        infos: dict[str, dict] = {a: {} for a in agents}
        if done:
            metrics = {k: float(v[0]) for k, v in self.core.metrics().items()}
            for a in agents:
                infos[a]["metrics"] = dict(metrics)
            self.agents = []
        return ({a: obs[0, self._index[a]] for a in agents},
                {a: float(rew[0, self._index[a]]) for a in agents},
                dict.fromkeys(agents, False), dict.fromkeys(agents, bool(done)), infos)

    def state(self) -> np.ndarray:
        """The global state: every agent's own values (x / width, y / height, cos h, sin h)."""
        if self._obs is None:
            raise ConfigError("call reset before state", field="state")
        return self._obs[0, :, :4].reshape(-1).copy()

    def close(self) -> None:
        return None
