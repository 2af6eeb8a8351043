"""Avoid an adversary (docs/model.md section 5.5): a predator crosses the swarm on a straight path.

The swarm starts as one aligned group facing the predator, which moves through the swarm's
starting centroid at ``predator_speed`` times the agent speed. Agents within r_a of it are
pushed straight away with weight ``push``. Its body blocks visual lines of sight; it is not
perceived as a neighbour (it is an occluder, not a node of the graph).
"""

import math
from dataclasses import dataclass

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from swarmcomm.config import TrialConfig
from swarmcomm.glyphs import PREDATOR, Disk, Marker, Ring
from swarmcomm.metrics.base import Metric
from swarmcomm.tasks.base import Task, TaskState, pull, register, start_swarm

#: Gap between bodies still counted as touching, as a fraction of the body radius.
TOUCH = 0.05


class AvoidParams(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    predator_speed: float = Field(1.5, gt=0, description="predator speed / agent speed (docs/model.md section 5.5)")
    push: float = Field(2.0, ge=0, description="weight of the push away from the predator "
                        "(docs/model.md section 5.5: 2)")
    predator_start: float = Field(150.0, gt=0, description="initial distance of the predator "
                                  "ahead of the start disk's edge, px")


@dataclass(kw_only=True)
class AvoidState(TaskState):
    """The predator of a batch of avoid trials: pred [B, 2] px, vel [B, 2] px per iteration;
    caught [B, N] (touched it at least once), near [B, N] (within r_a now)."""

    pred: np.ndarray
    vel: np.ndarray
    push: float
    r_a: float
    body: float
    caught: np.ndarray
    near: np.ndarray
    width: float
    height: float


@register
class Avoid(Task):
    name = "avoid"
    Params = AvoidParams
    default_steps = 200
    order = 5
    metrics = (Metric("CAUGHT", "percent of agents that ever touched the predator's body "
                      "(contact, within 5% of the body radius)", "%", False,
                      title="agents caught"),)
    primary = "D"
    description = "avoid a predator crossing the swarm"

    def init(self, cfg: TrialConfig, gens: list[np.random.Generator]) -> TaskState:
        p, a, s = cfg.params, cfg.arena, cfg.swarm
        c = np.array([a.width / 2, a.height / 2])
        pos, head, pred, vel = [], [], [], []
        for g in gens:
            ang = g.uniform(-math.pi, math.pi)
            u = np.array([math.cos(ang), math.sin(ang)])
            pos.append(start_swarm(cfg, g, (c[0], c[1]), np.zeros((0, 3))))
            head.append(np.full(s.N, ang))  # aligned, facing the predator
            pred.append(c + u * (cfg.start_radius + p.predator_start))
            vel.append(-u * p.predator_speed * s.speed)
        b = len(gens)
        return AvoidState(pos=np.stack(pos), head=np.stack(head), obstacles=np.zeros((b, 0, 3)),
                          pred=np.array(pred), vel=np.array(vel), push=p.push, r_a=cfg.zones.r_a,
                          body=s.body_radius, caught=np.zeros((b, s.N), bool),
                          near=np.zeros((b, s.N), bool), width=a.width, height=a.height)

    def _inside(self, ts) -> np.ndarray:
        x, y = ts.pred[:, 0], ts.pred[:, 1]
        return (x >= -ts.body) & (x <= ts.width + ts.body) & (y >= -ts.body) & (
            y <= ts.height + ts.body)

    def occluders(self, ts):
        disk = np.zeros((len(ts.pred), 1, 3))
        disk[:, 0, :2] = ts.pred
        disk[:, 0, 2] = np.where(self._inside(ts), ts.body, 0.0)  # gone once it has left
        return disk

    def observe(self, ts, t, pos, head, graph):
        d = np.hypot(pos[..., 0] - ts.pred[:, None, 0], pos[..., 1] - ts.pred[:, None, 1])
        # Touching: bodies in contact, up to the contact resolution's slack (rigid bodies keep
        # the centres at least 2 body radii apart).
        ts.caught |= (d < (2 + TOUCH) * ts.body) & self._inside(ts)[:, None]
        ts.near = (d < ts.r_a) & self._inside(ts)[:, None]

    def force(self, ts, pos, head, graph):
        return pull(pos, ts.pred, ts.push, ts.near, away=True)

    def move(self, ts, t):
        ts.pred = ts.pred + ts.vel

    def finish(self, ts, pos, head):
        return {"CAUGHT": 100.0 * ts.caught.mean(axis=1)}

    def snapshot(self, ts, b):
        inside = bool(self._inside(ts)[b])
        return {"predator": ts.pred[b].copy(), "body": ts.body, "present": inside}

    def glyphs(self, snap, config):
        if not snap.get("present", True):
            return []  # it has left the arena
        p = np.asarray(snap["predator"], float).reshape(1, 2)
        return [Ring(p, config.zones.r_a, PREDATOR, lw=0.9, dashed=True, alpha=0.7, z=3,
                     label="predator's reach (r_a)"),
                Disk(p, float(snap["body"]), PREDATOR, edge="black", z=6, min_size=1.5,
                     in_view=True, label="predator"),
                Marker(p, "x", "white", size=5, edge="white", edge_width=1.5, z=6.1,
                       label="predator")]

    sheet_steps = 200

    def sheet_at(self, config, steps):
        """Just after the predator meets the swarm (both head for each other)."""
        p = config.params
        closing = (p.predator_speed + 1.0) * config.swarm.speed
        return min(int(math.ceil((config.start_radius + p.predator_start) / closing)) + 10,
                   steps)
