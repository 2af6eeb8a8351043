"""Each task's part of an agent's observation and its reward (docs/model.md section 11).

A task's :class:`Terms` say what an agent observes of the task (the goal's direction if it is
informed, the leader if it has it in N_i, each predator within r_a) and what it is rewarded
for. Every reward is a per-agent array [B, N] whose mean over the agents, summed over an
episode, equals the task's metric (docs/model.md section 6) less its value at t = 0: the
reward is the per-iteration increment of the metric the study records. Built-in tasks have
theirs here; a combination (docs/model.md section 5.8) concatenates its components'
observations and sums their rewards with the components' weights; a task without terms (a
plugin that registered none with :func:`register_terms`) has no task observation and a zero
reward.

Terms are called once per iteration after the task's events (``Task.observe``) of iteration
t + 1, and with ``final=True`` at the last state of an episode (t = steps), where the
simulation records no events: each reward there follows what the metric counts at the end.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from swarmcomm.comm.base import Graph
from swarmcomm.config import TrialConfig
from swarmcomm.env.observe import to_frame
from swarmcomm.metrics.dispersion import mean_pairwise_distance
from swarmcomm.metrics.task import discover, within
from swarmcomm.tasks.base import TaskState, get_task
from swarmcomm.tasks.composite import Composite

__all__ = ["Terms", "TERMS", "register_terms", "make_terms"]


def _unit(v: np.ndarray) -> np.ndarray:
    """Unit vectors of v [..., 2] (zero where v is zero)."""
    norm = np.hypot(v[..., 0], v[..., 1])[..., None]
    return np.divide(v, norm, out=np.zeros_like(v), where=norm > 0)


class Terms:
    """A task's observation and reward for a batch (default: nothing observed, no reward).

    Attributes
    ----------
    names : tuple of str
        The task's observation values, in order (``dim`` of them).
    metric : str
        The metric the reward accumulates (docs/model.md section 6).
    """

    names: tuple[str, ...] = ()
    metric: str = ""

    def __init__(self, cfg: TrialConfig, scale: float) -> None:
        self.cfg = cfg
        self.n = cfg.swarm.N
        self.inv_scale = 1.0 / scale
        a = cfg.arena
        self.reach = float(np.hypot(a.width, a.height)) / scale  # longest offset, in scales

    @property
    def dim(self) -> int:
        return len(self.names)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """The lowest and highest value of each observation value, [dim] each."""
        return -np.ones(self.dim), np.ones(self.dim)

    def reset(self, ts: TaskState, pos: np.ndarray, head: np.ndarray, graph: Graph) -> None:
        """Remember what the rewards are increments of, at t = 0."""

    def features(self, ts: TaskState, pos: np.ndarray, head: np.ndarray, graph: Graph,
                 ego: bool) -> np.ndarray:
        """The task's observation of every agent, [B, N, dim]."""
        return np.zeros(pos.shape[:2] + (self.dim,))

    def reward(self, ts: TaskState, pos: np.ndarray, head: np.ndarray, graph: Graph,
               final: bool) -> np.ndarray:
        """Each agent's reward for the iteration that led to the current state, [B, N]."""
        return np.zeros(pos.shape[:2])


#: Task name -> its Terms class.
TERMS: dict[str, type[Terms]] = {}


def register_terms(task: str) -> Callable[[type[Terms]], type[Terms]]:
    """Class decorator: the observation and reward of ``task`` (a plugin's, or a built-in's
    replaced)."""
    def add(cls: type[Terms]) -> type[Terms]:
        TERMS[task] = cls
        return cls

    return add


@register_terms("flock")
class FlockTerms(Terms):
    """Reward: the polarisation POL(t + 1) / steps, for every agent: the return is the mean
    POL of iterations 1 .. steps (POL, docs/model.md section 6, averages 0 .. steps - 1)."""

    metric = "POL"

    def reward(self, ts, pos, head, graph, final):
        pol = np.hypot(np.cos(head).mean(axis=1), np.sin(head).mean(axis=1))
        return np.repeat((pol / self.cfg.steps)[:, None], pos.shape[1], axis=1)


@register_terms("targets")
class TargetsTerms(Terms):
    """Reward: 100 x (targets discovered in the iteration) / N_t, for every agent: the
    return is PF less the targets found at t = 0. No task observation (the study's agents
    explore by swarming alone)."""

    metric = "PF"

    def reset(self, ts, pos, head, graph):
        self.count = ts.found.sum(axis=1)

    def reward(self, ts, pos, head, graph, final):
        found = ts.found
        if final:  # the metric discovers once more at the end
            found = found.copy()
            discover(pos, ts.targets, found, ts.radius)
        count = found.sum(axis=1)
        r = 100.0 * (count - self.count) / max(found.shape[1], 1)
        self.count = count
        return np.repeat(r[:, None], pos.shape[1], axis=1)


class _PointTerms(Terms):
    """A point known to the informed agents (goal, rally). Observation: informed (0 / 1) and
    the unit direction to the point when informed (zero otherwise). Reward: 100 x (in_i(t+1)
    - in_i(t)), in_i whether agent i is within the reach radius: the return's mean over
    agents is PR_end less PR_end at t = 0 (the end-state count, a potential of the state; PR,
    every agent that reached the area, depends on the whole trial: docs/model.md section
    11.4)."""

    names = ("informed", "point_x", "point_y")
    metric = "PR_end"

    def _point(self, ts) -> np.ndarray:
        raise NotImplementedError

    def bounds(self):
        return np.array([0.0, -1.0, -1.0]), np.ones(3)

    def reset(self, ts, pos, head, graph):
        self.inside = within(pos, self._point(ts), ts.radius)

    def features(self, ts, pos, head, graph, ego):
        inf = ts.informed
        u = _unit(self._point(ts)[:, None, :] - pos) * inf[..., None]
        return np.concatenate([inf[..., None].astype(float), to_frame(u, head, ego)], axis=2)

    def reward(self, ts, pos, head, graph, final):
        inside = within(pos, self._point(ts), ts.radius)
        r = 100.0 * (inside.astype(float) - self.inside)
        self.inside = inside
        return r


@register_terms("goal")
class GoalTerms(_PointTerms):
    __doc__ = _PointTerms.__doc__

    def _point(self, ts):
        return ts.goal


@register_terms("rally")
class RallyTerms(_PointTerms):
    __doc__ = _PointTerms.__doc__

    def _point(self, ts):
        return ts.point


@register_terms("disperse")
class DisperseTerms(Terms):
    """Observation: the unit direction of the radial push (away from the centre). Reward:
    100 (d(t+1) - d(t)) / d(0), d the mean pairwise distance, for every agent: the return is
    D exactly."""

    names = ("push_x", "push_y")
    metric = "D"

    def reset(self, ts, pos, head, graph):
        self.d0 = mean_pairwise_distance(pos)
        self.d = self.d0

    def features(self, ts, pos, head, graph, ego):
        return to_frame(_unit(pos - ts.centre[:, None, :]), head, ego)

    def reward(self, ts, pos, head, graph, final):
        d = mean_pairwise_distance(pos)
        with np.errstate(divide="ignore", invalid="ignore"):
            r = np.where(self.d0 > 0, 100.0 * (d - self.d) / self.d0, 0.0)
        self.d = d
        return np.repeat(r[:, None], pos.shape[1], axis=1)


@register_terms("avoid")
class AvoidTerms(Terms):
    """Observation, per predator: within r_a of the agent (0 / 1, the predator's reach,
    docs/model.md section 5.5) and, when it is, its offset over the length scale. Reward:
    -100 when the agent first touches a predator (CAUGHT's event): the return's mean over
    agents is -(CAUGHT less CAUGHT at t = 0)."""

    metric = "CAUGHT"

    def __init__(self, cfg, scale):
        super().__init__(cfg, scale)
        self.n_pred = cfg.params.n_pred
        self.names = tuple(f"pred{k}_{v}" for k in range(self.n_pred)
                           for v in ("near", "x", "y"))
        self.r_a = cfg.zones.r_a

    def bounds(self):
        hi = np.tile([1.0, self.r_a * self.inv_scale, self.r_a * self.inv_scale], self.n_pred)
        lo = np.tile([0.0, -self.r_a * self.inv_scale, -self.r_a * self.inv_scale], self.n_pred)
        return lo, hi

    def reset(self, ts, pos, head, graph):
        self.caught = ts.caught.copy()

    def features(self, ts, pos, head, graph, ego):
        x, y = ts.pred[..., 0], ts.pred[..., 1]  # [B, P]
        inside = ((x >= -ts.body) & (x <= ts.width + ts.body) & (y >= -ts.body)
                  & (y <= ts.height + ts.body))
        off = ts.pred[:, None, :, :] - pos[:, :, None, :]  # [B, N, P, 2]
        near = (np.hypot(off[..., 0], off[..., 1]) < self.r_a) & inside[:, None, :]
        off = off * (near[..., None] * self.inv_scale)
        if ego:
            c, s = np.cos(head)[..., None], np.sin(head)[..., None]
            off = np.stack([off[..., 0] * c + off[..., 1] * s,
                            off[..., 1] * c - off[..., 0] * s], axis=-1)
        out = np.concatenate([near[..., None].astype(float), off], axis=3)
        return out.reshape(pos.shape[0], pos.shape[1], 3 * self.n_pred)

    def reward(self, ts, pos, head, graph, final):
        new = ts.caught & ~self.caught
        self.caught = ts.caught.copy()
        return -100.0 * new


@register_terms("follow")
class FollowTerms(Terms):
    """Observation: the leader in N_i (0 / 1) and, when it is, its offset over the length
    scale and the cos and sin of its heading relative to the agent's. Reward: 1 for each
    iteration t + 1 < steps with the leader in N_i: the return's mean over agents is ASTK
    less iteration 0's count."""

    names = ("leader", "leader_x", "leader_y", "leader_cos", "leader_sin")
    metric = "ASTK"

    def bounds(self):
        r = self.reach
        return np.array([0.0, -r, -r, -1.0, -1.0]), np.array([1.0, r, r, 1.0, 1.0])

    def features(self, ts, pos, head, graph, ego):
        sees = ts.sees[..., None]
        off = to_frame((ts.leader - pos) * self.inv_scale, head, ego) * sees
        dh = ts.lhead - head
        return np.concatenate([sees.astype(float), off, np.cos(dh)[..., None] * sees,
                               np.sin(dh)[..., None] * sees], axis=2)

    def reward(self, ts, pos, head, graph, final):
        if final:  # ASTK counts iterations 0 .. steps - 1
            return np.zeros(pos.shape[:2])
        return ts.sees.astype(float)


class CompositeTerms(Terms):
    """A combination's terms: its components' observations, concatenated in the listed order,
    and the sum of their rewards, each times the component's weight (docs/model.md section
    5.8)."""

    def __init__(self, cfg: TrialConfig, scale: float) -> None:
        super().__init__(cfg, scale)
        task = get_task(cfg.task)
        assert isinstance(task, Composite)
        self.parts = [TERMS.get(c, Terms)(sub, scale)
                      for c, sub in zip(task.components, task.configs(cfg), strict=True)]
        self.components = task.components
        self.weights = [cfg.params.weight(c) for c in task.components]
        self.names = tuple(f"{c}.{v}" for c, p in zip(self.components, self.parts, strict=True)
                           for v in p.names)
        self.metric = ", ".join(f"{c}.{p.metric}" for c, p in
                                zip(self.components, self.parts, strict=True) if p.metric)

    def bounds(self):
        lo, hi = zip(*(p.bounds() for p in self.parts), strict=True)
        return np.concatenate(lo), np.concatenate(hi)

    def _views(self, ts, graph):
        return [graph if v is None else v for v in ts.views]

    def reset(self, ts, pos, head, graph):
        for p, part, g in zip(self.parts, ts.parts, self._views(ts, graph), strict=True):
            p.reset(part, pos, head, g)

    def features(self, ts, pos, head, graph, ego):
        return np.concatenate(
            [np.zeros(pos.shape[:2] + (0,))]
            + [p.features(part, pos, head, g, ego)
               for p, part, g in zip(self.parts, ts.parts, self._views(ts, graph), strict=True)],
            axis=2)

    def reward(self, ts, pos, head, graph, final):
        total = np.zeros(pos.shape[:2])
        for p, part, g, w in zip(self.parts, ts.parts, self._views(ts, graph), self.weights,
                                 strict=True):
            total += w * p.reward(part, pos, head, g, final)
        return total


def make_terms(cfg: TrialConfig, scale: float) -> Terms:
    """The terms of a configuration's task (a combination's from its components')."""
    if isinstance(get_task(cfg.task), Composite):
        return CompositeTerms(cfg, scale)
    return TERMS.get(cfg.task, Terms)(cfg, scale)
