"""The batched engine behind every learning environment (docs/model.md section 11).

:class:`SwarmCore` runs B trials of one configuration with :class:`swarmcomm.stepper.Stepper`,
the step of every simulation, and adds what a learner needs: observations [B, N, D], the
control of each agent's step, rewards [B, N] and episodes that restart from seeds. The
PettingZoo (:mod:`swarmcomm.env.parallel`), Gymnasium (:mod:`swarmcomm.env.single`) and
vector (:mod:`swarmcomm.env.vector`) environments are thin views of it; this module needs
neither library.

One episode is one trial: ``reset`` runs iteration 0's communication and events, each
``step`` advances under the agents' controls and runs the next iteration's communication and
events, so that the controls that reproduce the rule (a weight of 1) give exactly the trial
that ``simulate`` runs with the same seed (section 4.5's order). The episode is truncated
after ``steps`` iterations; no task ends a trial early, so it is never terminated.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, Literal

import numpy as np

from swarmcomm.config import TrialConfig
from swarmcomm.configure import make_config
from swarmcomm.env.observe import OWN, SLOT, observe_agents
from swarmcomm.env.terms import Terms, make_terms
from swarmcomm.errors import ConfigError
from swarmcomm.stepper import SERIES, Stepper, seed_sequence

__all__ = ["SwarmCore", "episode_seed", "resolve_config", "ACTIONS", "FRAMES", "EPISODES",
           "Episodes"]

#: The two ways an agent acts: a weight on its swarming direction, or its heading change.
ACTIONS = ("weight", "turn")
#: The frames of the offsets an agent observes: its own (x along its heading), or the world's.
FRAMES = ("agent", "world")
#: The spawn-key branch of a seed's later episodes (0 and 1 are the trial's kernel key and
#: generator, :mod:`swarmcomm.kernels.rng`).
EPISODES = 2


def episode_seed(root: int | np.random.SeedSequence, episode: int) -> np.random.SeedSequence:
    """The SeedSequence of episode ``episode`` of a seed: episode 0 is the seed itself (the
    trial ``simulate(seed=root)`` runs); episode k > 0 is the child (2, k) of its spawn key, a
    branch no trial draws from."""
    seq = seed_sequence(root)
    if episode == 0:
        return seq
    return np.random.SeedSequence(seq.entropy, spawn_key=tuple(seq.spawn_key) + (EPISODES,
                                                                               episode))


class Episodes:
    """The seeds of successive episodes of one slot: a seeded reset starts again at episode 0
    of that seed; an unseeded one takes the next episode (episode 0 of fresh OS entropy if no
    seed was ever given), so a run of resets after a seeded one is reproducible."""

    def __init__(self) -> None:
        self.root: np.random.SeedSequence | None = None
        self.episode = 0

    def next(self, seed: int | np.random.SeedSequence | None) -> np.random.SeedSequence:
        if seed is not None:
            self.root, self.episode = seed_sequence(seed), 0
        elif self.root is None:
            self.root = np.random.SeedSequence()
        out = episode_seed(self.root, self.episode)
        self.episode += 1
        return out


def resolve_config(task: str | None, model: str | None,
                   config: TrialConfig | Mapping[str, Any] | None) -> TrialConfig:
    """A validated configuration from a task (None: the configuration's, else flock), an
    optional model and either a configuration or flat parameter names (``{"N": 30,
    "steps": 200}``)."""
    if task is None:
        task = config.task if isinstance(config, TrialConfig) else "flock"
    if isinstance(config, TrialConfig):
        over = {} if model is None else {"model": model}
        return make_config(task, base=config, **over)
    flat = dict(config or {})
    if model is not None:
        flat["model"] = model
    return make_config(task, **flat)


class SwarmCore:
    """B trials of one configuration as a learning environment.

    Parameters
    ----------
    cfg
        The validated configuration (:func:`resolve_config`).
    n_envs
        B, the trials stepped together.
    k
        Neighbour slots per agent (default 7, the topological model's n_top: docs/model.md
        section 3.2).
    action
        ``"weight"``: an action a in [0, 1] weights the swarming direction by
        ``max_weight`` x a (a = 1 / ``max_weight`` is the rule); ``"turn"``: an action a in
        [-1, 1] is the heading change ``max_turn`` x a, rad. Both ranges are normalised, as
        Gymnasium's checker recommends.
    max_weight
        The largest weight of the ``weight`` action (default 2: a = 0.5 is the rule, exactly;
        a power of two keeps 1 / ``max_weight`` exact).
    frame
        ``"agent"`` (offsets in the agent's frame, x along its heading) or ``"world"``.
    scale
        Length scale of observed offsets, px; default the attraction radius r_a.
    record_metrics
        Also record the graph series each iteration (as ``simulate`` does), so that the
        metrics at an episode's end are every metric of the trial; otherwise they are the
        task's and the metric plugins' (D) only.

    Attributes
    ----------
    obs_dim : int
        D = 4 + 5 k + the task's values (:attr:`obs_names`).
    stepper : Stepper
        The running trials (positions, headings, graph, task state).
    members : ndarray [B, N, k] int64
        The agents listed in each agent's observation, nearest first (-1: empty slot).
    """

    def __init__(self, cfg: TrialConfig, n_envs: int = 1, *, k: int = 7,
                 action: Literal["weight", "turn"] = "weight", max_weight: float = 2.0,
                 frame: Literal["agent", "world"] = "agent", scale: float | None = None,
                 record_metrics: bool = False) -> None:
        if isinstance(n_envs, bool) or not isinstance(n_envs, int | np.integer) or n_envs < 1:
            raise ConfigError(f"n_envs must be a positive integer, got {n_envs!r}",
                              field="n_envs")
        if isinstance(k, bool) or not isinstance(k, int | np.integer) or not 0 <= k <= 1024:
            raise ConfigError(f"k must be an integer in 0 .. 1024, got {k!r}", field="k")
        if action not in ACTIONS:
            raise ConfigError(f"action must be one of {', '.join(ACTIONS)}, got {action!r}",
                              field="action")
        if frame not in FRAMES:
            raise ConfigError(f"frame must be one of {', '.join(FRAMES)}, got {frame!r}",
                              field="frame")
        if not (np.isfinite(max_weight) and max_weight > 0):
            raise ConfigError(f"max_weight must be positive, got {max_weight!r}",
                              field="max_weight")
        scale = cfg.zones.r_a if scale is None else float(scale)
        if not (np.isfinite(scale) and scale > 0):
            raise ConfigError(f"scale must be a positive length, px, got {scale!r}",
                              field="scale")
        self.cfg, self.n_envs, self.k, self.action = cfg, int(n_envs), int(k), action
        self.max_weight, self.ego, self.scale = float(max_weight), frame == "agent", scale
        self.record_metrics = record_metrics
        self.n = cfg.swarm.N
        self.steps = cfg.steps
        self.terms: Terms = make_terms(cfg, scale)
        self.obs_dim = OWN + SLOT * self.k + self.terms.dim
        self.members = np.full((self.n_envs, self.n, self.k), -1, np.int64)
        self._obs = np.zeros((self.n_envs, self.n, self.obs_dim), np.float32)
        self.stepper: Stepper | None = None
        self.seeds: list[np.random.SeedSequence] = []

    # ------------------------------------------------------------------ spaces
    @property
    def obs_names(self) -> list[str]:
        """The name of each of the D values of an agent's observation."""
        slot = ("x", "y", "cos", "sin", "mask")
        return (["self_x", "self_y", "self_cos", "self_sin"]
                + [f"n{r}_{v}" for r in range(self.k) for v in slot] + list(self.terms.names))

    def obs_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Lowest and highest value of each observation value, [D] float32 each."""
        a = self.cfg.arena
        reach = float(np.hypot(a.width, a.height)) / self.scale
        slot_lo, slot_hi = [-reach, -reach, -1.0, -1.0, 0.0], [reach, reach, 1.0, 1.0, 1.0]
        t_lo, t_hi = self.terms.bounds()
        lo = np.concatenate([[0.0, 0.0, -1.0, -1.0], np.tile(slot_lo, self.k), t_lo])
        hi = np.concatenate([[1.0, 1.0, 1.0, 1.0], np.tile(slot_hi, self.k), t_hi])
        return lo.astype(np.float32), hi.astype(np.float32)

    def action_bounds(self) -> tuple[float, float]:
        """The range of one agent's action: [0, 1] (weight) or [-1, 1] (turn)."""
        return (0.0, 1.0) if self.action == "weight" else (-1.0, 1.0)

    def rule_action(self) -> np.ndarray:
        """The actions [B, N] float32 that reproduce the rule-based swarm: 1 / ``max_weight``
        (a weight of 1 on the swarming direction)."""
        if self.action != "weight":
            raise ConfigError("only the weight action has a rule-following value",
                              field="action")
        return np.full((self.n_envs, self.n), 1.0 / self.max_weight, np.float32)

    def control(self, actions: np.ndarray) -> np.ndarray:
        """The weights or heading changes (rad) of actions [B, N], clipped to their range."""
        a = np.asarray(actions, np.float64).reshape(self.n_envs, self.n)
        if not np.isfinite(a).all():
            raise ConfigError("actions must be finite", field="action")
        lo, hi = self.action_bounds()
        scale = self.max_weight if self.action == "weight" else self.cfg.swarm.max_turn
        return np.clip(a, lo, hi) * scale

    # ------------------------------------------------------------------ episodes
    def reset(self, seeds: Sequence[int | np.random.SeedSequence]) -> np.ndarray:
        """Start one trial per seed; -> the observations of iteration 0, [B, N, D] float32."""
        if len(seeds) != self.n_envs:
            raise ConfigError(f"reset needs {self.n_envs} seeds, got {len(seeds)}",
                              field="seed")
        self.seeds = [seed_sequence(s) for s in seeds]
        self.stepper = run = Stepper(self.cfg, self.seeds)
        run.sense(measure=self.record_metrics)  # iteration 0, as in simulate
        self.terms.reset(run.ts, run.pos, run.head, run.graph)
        return self._observe()

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool]:
        """Advance every trial one iteration under the agents' actions.

        Parameters
        ----------
        actions : array_like [B, N]
            One action per agent, clipped to :meth:`action_bounds` (see :meth:`control`).

        Returns
        -------
        obs : ndarray [B, N, D] float32
        rewards : ndarray [B, N] float64
        truncated : bool
            The episode has reached ``steps`` iterations (every trial at once).
        """
        run = self.stepper
        if run is None:
            raise ConfigError("call reset before step", field="step")
        if run.t >= self.steps:
            raise ConfigError("the episode is over: call reset", field="step")
        a = self.control(actions)
        if self.action == "weight":
            run.step(weight=a, measure=self.record_metrics)
        else:
            run.step(turn=a, measure=self.record_metrics)
        final = run.t >= self.steps
        rewards = self.terms.reward(run.ts, run.pos, run.head, run.graph, final)
        return self._observe(), rewards, final

    def _observe(self) -> np.ndarray:
        run = self.stepper
        obs = self._obs
        observe_agents(run.pos, run.head, run.graph.indptr, run.graph.indices, self.n, self.k,
                       self.ego, 1.0 / self.scale, self.cfg.arena.width, self.cfg.arena.height,
                       obs, self.members)
        if self.terms.dim:
            obs[..., OWN + SLOT * self.k:] = self.terms.features(
                run.ts, run.pos, run.head, run.graph, self.ego)
        return obs.copy()

    def metrics(self) -> dict[str, np.ndarray]:
        """The trials' metrics at the end of an episode, each [B] (the graph series only with
        ``record_metrics``)."""
        out = self.stepper.finish()
        if not self.record_metrics:
            out = {k: v for k, v in out.items() if k not in SERIES}
        return out
