"""Follow (docs/model.md section 5.6): a leader wanders the arena; agents that perceive it are attracted to it.

The leader has an agent-sized body and the agents' speed, wanders smoothly at random (its
heading changes by a Gaussian step each iteration) and reflects at the walls. It is a node of
the communication graph (agents can have it in N_i; it perceives nothing), it blocks visual
lines of sight, and it is not a swarm member (no swarming force, not counted in NCC, SCC, I).
"""

import math
from dataclasses import dataclass, field

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from swarmcomm.config import TrialConfig
from swarmcomm.glyphs import LEADER, Marker
from swarmcomm.kernels.task_follow import Leader, Stickiness, follow_move, follow_observe
from swarmcomm.metrics.base import Metric
from swarmcomm.tasks.base import Task, TaskState, pull, random_headings, register, start_swarm
from swarmcomm.world import place_disks


class FollowParams(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    omega: float = Field(0.5, ge=0, le=1e6, description="weight of the pull toward the leader")
    wander_sigma: float = Field(0.1, ge=0, le=1e3, description="SD of the leader's heading change per "
                                "iteration, rad (smooth random wander)")
    leader_speed: float = Field(1.0, gt=0, le=1e6, description="leader speed / agent speed (docs/model.md section 5.6: "
                                "the same speed)")


@dataclass(kw_only=True)
class FollowState(TaskState):
    """The leader and the stickiness bookkeeping of a batch of follow trials.

    leader [B, 1, 2] px and lhead [B, 1] rad: the leader (a graph node); noise [B, steps] rad:
    its heading steps; sees [B, N] (leader in N_i now), reached [B, N] (a path to it now),
    ever [B, N] (a path at least once), astk [B, N], sstk [B]: counts of iterations;
    force_out [B, N, 2]: the buffer the task force is written to (allocated by the first
    ``force``).
    """

    leader: np.ndarray
    lhead: np.ndarray
    noise: np.ndarray
    speed: float
    omega: float
    width: float
    height: float
    body: float
    sees: np.ndarray
    reached: np.ndarray
    ever: np.ndarray
    astk: np.ndarray
    sstk: np.ndarray
    force_out: np.ndarray | None = field(default=None, repr=False, compare=False)


@register
class Follow(Task):
    name = "follow"
    Params = FollowParams
    default_steps = 2000
    order = 6
    metrics = (
        Metric("ASTK", "iterations with the leader in N_i, averaged over agents", "iterations",
               True, title="time tracking the leader"),
        Metric("SSTK", "iterations in which at least one agent has the leader in N_i",
               "iterations", True, title="time the leader is tracked"),
        Metric("INF", "fraction of agents that at least once had a directed path of links to "
               "the leader", "fraction", True, title="agents ever reaching the leader"),
    )
    primary = "SSTK"
    description = "follow a wandering leader"
    body_name = "leader"

    def init(self, cfg: TrialConfig, gens: list[np.random.Generator]) -> TaskState:
        p, a, s = cfg.params, cfg.arena, cfg.swarm
        c = (a.width / 2, a.height / 2)
        steps = cfg.steps
        pos, head, leader, lhead, noise = [], [], [], [], []
        for g in gens:
            agents = start_swarm(cfg, g, c, np.zeros((0, 3)))
            pos.append(agents)
            head.append(random_headings(g, s.N))
            # Uniform over the free arena (clear of every agent's body), not beside the swarm.
            keep = np.column_stack([agents, np.full(s.N, s.body_radius)])
            leader.append(place_disks(g, 1, s.body_radius, a.width, a.height, keep, gap=0.0,
                                      wall_gap=0.0, what="leader")[0, :2])
            lhead.append(g.uniform(-math.pi, math.pi))
            noise.append(g.standard_normal(steps))
        b = len(gens)
        return FollowState(
            pos=np.stack(pos), head=np.stack(head), obstacles=np.zeros((b, 0, 3)),
            leader=np.array(leader, float)[:, None, :], lhead=np.array(lhead, float)[:, None],
            noise=np.stack(noise) * p.wander_sigma, speed=p.leader_speed * s.speed,
            omega=p.omega, width=a.width, height=a.height, body=s.body_radius,
            sees=np.zeros((b, s.N), bool), reached=np.zeros((b, s.N), bool),
            ever=np.zeros((b, s.N), bool), astk=np.zeros((b, s.N)), sstk=np.zeros(b))

    def bodies(self, ts):
        return ts.leader, ts.lhead

    def observe(self, ts, t, pos, head, graph):
        follow_observe(graph.indptr, graph.indices, pos.shape[1],
                       Stickiness(ts.sees, ts.reached, ts.ever, ts.astk, ts.sstk))

    def force(self, ts, pos, head, graph):
        ts.force_out = pull(pos, ts.leader[:, 0, :], ts.omega, ts.sees, out=ts.force_out)
        return ts.force_out

    def move(self, ts, t):
        # Heading step, a step of the leader's speed, reflection at the walls (compiled:
        # swarmcomm.kernels.task_follow.follow_move).
        follow_move(t, Leader(ts.leader, ts.lhead, ts.noise, float(ts.speed), float(ts.width),
                              float(ts.height), float(ts.body)))

    def finish(self, ts, pos, head):
        return {"ASTK": ts.astk.mean(axis=1), "SSTK": ts.sstk.copy(),
                "INF": ts.ever.mean(axis=1)}

    def glyphs(self, snap, config):
        ld = np.asarray(snap["leader"], float).reshape(1, 2)
        return [Marker(ld, "*", LEADER, size=16, edge="black", edge_width=0.8, z=6,
                       in_view=True, label="leader")]

    def status(self, snap, frame):
        n = len(frame.pos)
        edges = np.asarray(frame.edges, np.int64).reshape(-1, 2)
        return f"see leader {len(np.unique(edges[edges[:, 1] >= n, 0]))}/{n}"

    sheet_steps = 300

    def snapshot(self, ts, b):
        return {"leader": ts.leader[b, 0].copy(), "body": ts.body,
                "sees": ts.sees[b].copy()}
