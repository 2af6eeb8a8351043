"""Search for a goal (docs/model.md section 5.2): information spreads one hop per iteration along links.

An agent that enters the goal area becomes informed; an agent becomes informed when any agent
it perceives is informed (``spread: push``: when an informed agent perceives it). Informed
agents are attracted to the goal with weight omega.
"""

from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from swarmcomm.config import TrialConfig
from swarmcomm.errors import ConfigError
from swarmcomm.glyphs import GOAL, INFORMED, Disk, Marker, Ring, Tint
from swarmcomm.kernels.task_informed import InformedArrays, informed_observe
from swarmcomm.metrics.base import Metric
from swarmcomm.metrics.task import (
    DINF,
    PR,
    PR_END,
    direct_influence,
    latency,
    nan_mean,
    percent_ever,
    percent_reached,
    within,
)
from swarmcomm.tasks.base import (
    Task,
    TaskState,
    obstacles_for,
    pull,
    random_headings,
    register,
    stack,
    start_swarm,
)
from swarmcomm.world import far_point


class GoalParams(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    N_o: int = Field(6, ge=0, le=10_000, description="number of obstacles, as many as cover at most 30% of the arena (docs/model.md section 7: middle of {3, 6, 9})")
    omega: float = Field(0.5, ge=0, le=1e6, description="weight of the pull toward the goal (docs/model.md section 5.2)")
    goal_radius: float = Field(50.0, gt=0, le=1e6, description="radius of the goal area, px (docs/model.md section 5.2)")
    goal_distance: float = Field(0.5, gt=0, le=1.0, description="minimum start-goal distance as "
                                 "a fraction of the arena's shorter side ('far from the start')")
    spread: Literal["pull", "push"] = Field(
        "pull", description="how information spreads, one hop per iteration: 'pull', agent i "
        "learns from the informed agents in N_i; 'push', an informed agent j informs the "
        "agents in N_j (along reversed links) (docs/model.md sections 5.2 and 8)")


@dataclass(kw_only=True)
class InformedState(TaskState):
    """Bookkeeping of informed agents, shared by goal and rally.

    informed [B, N]; dinf_sum, dinf_n, dinf_now [B]: DINF accumulated, the iterations that
    counted, this iteration's value; first, everyone [B] int: the iteration of the first
    informed agent and of everyone informed (-1 until then). force_out [B, N, 2]: the buffer
    the task force is written to (allocated by the first ``force``).
    """

    informed: np.ndarray
    dinf_sum: np.ndarray
    dinf_n: np.ndarray
    dinf_now: np.ndarray
    first: np.ndarray
    everyone: np.ndarray
    force_out: np.ndarray | None = field(default=None, repr=False, compare=False)


def area_glyphs(snap: dict, colour: str, marker: str, label: str) -> list:
    """A point's area (goal, rally point) as a tinted disk with its outline and a marker, one
    legend entry ``label``, and the informed agents tinted."""
    g = np.asarray(snap["goal"], float).reshape(1, 2)
    r = float(snap["goal_radius"])
    return [Disk(g, r, colour, alpha=0.25, lw=0, z=1, in_view=True, label=label),
            Ring(g, r, colour, lw=1.5, z=1.1, label=label),
            Marker(g, marker, colour, size=10, z=1.2, label=label),
            Tint(np.asarray(snap["informed"], bool), INFORMED, label="informed agent")]


class Informed:
    """Shared bookkeeping of informed agents: DINF, first and all-informed iterations."""

    @staticmethod
    def fields(informed: np.ndarray) -> dict[str, np.ndarray]:
        """The :class:`InformedState` fields for an initial mask ``informed`` [B, N]."""
        b = informed.shape[0]
        return dict(informed=informed, dinf_sum=np.zeros(b), dinf_n=np.zeros(b),
                    dinf_now=np.zeros(b), first=np.full(b, -1), everyone=np.full(b, -1))

    @staticmethod
    def observe(ts: InformedState, t: int, pos: np.ndarray, graph, point: np.ndarray,
                hop: bool, push: bool = False) -> None:
        """The events of iteration t in one compiled call
        (:func:`swarmcomm.kernels.task_informed.informed_observe`): with ``hop`` (goal), one
        hop of information along links (i from the informed in N_i; with ``push``, from an
        informed j that has i in N_j) and the agents inside the area informed; then ``ever``
        for the agents within ``ts.radius`` of ``point`` [B, 2], and :meth:`record`'s
        bookkeeping."""
        informed_observe(graph.indptr, graph.indices, np.ascontiguousarray(pos, np.float64),
                         point, float(ts.radius), hop, push, t,
                         InformedArrays(ts.informed, ts.ever, ts.dinf_now, ts.dinf_sum,
                                        ts.dinf_n, ts.first, ts.everyone))

    @staticmethod
    def force(ts: InformedState, pos: np.ndarray, point: np.ndarray) -> np.ndarray:
        """The informed agents' pull of weight ``ts.omega`` toward ``point`` [B, 2], written
        to ``ts.force_out``."""
        ts.force_out = pull(pos, point, ts.omega, ts.informed, out=ts.force_out)
        return ts.force_out

    @staticmethod
    def record(ts: InformedState, t: int, graph) -> None:
        """DINF of iteration t and the first / all-informed iterations (numpy; the built-in
        tasks do this inside :meth:`observe`)."""
        inf = ts.informed
        direct_influence(graph.indptr, graph.indices, inf, inf.shape[1], ts.dinf_now)
        ok = ~np.isnan(ts.dinf_now)
        ts.dinf_sum[ok] += ts.dinf_now[ok]
        ts.dinf_n[ok] += 1
        anyone = inf.any(axis=1)
        ts.first[(ts.first < 0) & anyone] = t
        ts.everyone[(ts.everyone < 0) & inf.all(axis=1)] = t


@dataclass(kw_only=True)
class GoalState(InformedState):
    """goal [B, 2] px and its radius; omega, the informed agents' pull; ever [B, N], agents
    that were ever in the goal area; spread, how information hops ("pull" or "push")."""

    goal: np.ndarray
    radius: float
    omega: float
    steps: int
    ever: np.ndarray
    spread: str = "pull"


@register
class Goal(Task):
    name = "goal"
    Params = GoalParams
    default_steps = 1000
    order = 2
    metrics = (PR, PR_END,
               Metric("L", "iterations from the first informed agent to all informed (trial "
                      "length if never)", "iterations", False,
                      title="time to inform all", censored=True),
               DINF, Metric("INFORMED", "percent of agents informed at the end", "%", True,
                                  title="agents informed"))
    primary = "PR"
    description = "search for a goal; information spreads along links"
    sheet_steps = 300

    def check(self, cfg: TrialConfig) -> None:
        # The start disk's centre is drawn at least `edge` from every wall (init).
        a = cfg.arena
        edge = cfg.start_radius + cfg.wall_margin + cfg.swarm.body_radius
        if 2 * edge > min(a.width, a.height):
            raise ConfigError(f"the start disk (radius {cfg.start_radius:.4g} px) kept "
                              f"wall_margin={cfg.wall_margin:g} px from the walls does not fit "
                              f"in the arena ({a.width:g} x {a.height:g} px)",
                              field="wall_margin")

    def init(self, cfg: TrialConfig, gens: list[np.random.Generator]) -> TaskState:
        p, a = cfg.params, cfg.arena
        r0 = cfg.start_radius
        edge = r0 + cfg.wall_margin + cfg.swarm.body_radius
        obstacles, goals, pos, head = [], [], [], []
        for g in gens:
            c = (g.uniform(edge, a.width - edge), g.uniform(edge, a.height - edge))
            goal = far_point(g, a.width, a.height, c, p.goal_distance * min(a.width, a.height),
                             margin=min(p.goal_radius, 0.25 * min(a.width, a.height)))
            keep = np.array([[c[0], c[1], r0], [goal[0], goal[1], p.goal_radius]])
            obs = obstacles_for(cfg, g, p.N_o, keep)
            obstacles.append(obs)
            goals.append(goal)
            pos.append(start_swarm(cfg, g, c, obs))
            head.append(random_headings(g, cfg.swarm.N))
        heads = np.stack(head)
        return GoalState(pos=np.stack(pos), head=heads, obstacles=stack(obstacles, 3),
                         goal=np.array(goals, float), radius=p.goal_radius, omega=p.omega,
                         steps=cfg.steps, ever=np.zeros(heads.shape, bool), spread=p.spread,
                         **Informed.fields(np.zeros(heads.shape, bool)))

    def observe(self, ts, t, pos, head, graph):
        Informed.observe(ts, t, pos, graph, ts.goal, hop=True, push=ts.spread == "push")

    def force(self, ts, pos, head, graph):
        return Informed.force(ts, pos, ts.goal)

    def finish(self, ts, pos, head):
        return {
            "PR": percent_ever(ts.ever | within(pos, ts.goal, ts.radius)),
            "PR_end": percent_reached(pos, ts.goal, ts.radius),
            "L": latency(ts.first, ts.everyone, ts.steps),
            "DINF": nan_mean(ts.dinf_sum, ts.dinf_n),
            "INFORMED": 100.0 * ts.informed.mean(axis=1),
        }

    def snapshot(self, ts, b):
        return {"goal": ts.goal[b].copy(), "goal_radius": ts.radius,
                "informed": ts.informed[b].copy()}

    def glyphs(self, snap, config):
        return area_glyphs(snap, GOAL, "*", "goal area")

    def status(self, snap, frame):
        return f"informed {int(np.sum(snap['informed']))}/{len(frame.pos)}"

