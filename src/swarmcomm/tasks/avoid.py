"""Avoid adversaries (docs/model.md section 5.5): one or more predators attack the swarm.

The swarm starts as one aligned group. ``n_pred`` predators (default 1, the study's case)
move at ``predator_speed`` times the agent speed under a ``strategy``:

- ``line`` (default, the study's design): a predefined straight path through the swarm's
  starting centre; several predators run abreast on parallel lanes spanning the start disk;
- ``pursue``: each steers, with a turn limit, toward the nearest agent not yet captured (or
  the swarm's centroid, ``pursue_target``);
- ``encircle``: from evenly spaced bearings around the swarm's centroid, each closes on it
  along its own bearing;
- ``relay``: one predator at a time attacks (pursues) for ``relay_period`` iterations, in
  turn, while the others hold on a ring around the centroid.

Agents within r_a of a predator are pushed straight away with weight ``push`` (one push per
predator). A predator is a rigid, agent-sized body that blocks lines of sight; it is not
perceived as a neighbour (an occluder, not a node of the graph). An agent in contact with a
predator for ``capture_k`` consecutive iterations is captured: it is marked, keeps moving and
communicating, and is no longer a pursuit target. The strategies live in
:mod:`swarmcomm.tasks.predators`.
"""

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from swarmcomm.config import TrialConfig
from swarmcomm.glyphs import PREDATOR, Disk, Marker, Ring, Tint
from swarmcomm.kernels.task_avoid import (
    LINE,
    STRATEGIES,
    Arena,
    Contacts,
    Hunt,
    avoid_aim,
    avoid_observe,
    predator_disks,
    push_away,
    steer_apart,
)
from swarmcomm.metrics.base import Metric
from swarmcomm.tasks import predators as pr
from swarmcomm.tasks.base import Task, TaskState, register, start_swarm

#: Gap between bodies still counted as touching, as a fraction of the body radius.
TOUCH = 0.05
#: Most sweeps of the predators' own separation per iteration (a handful suffice).
PRED_SWEEPS = 50


class AvoidParams(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    predator_speed: float = Field(1.5, gt=0, le=1e6, description="predator speed / agent speed (docs/model.md section 5.5)")
    push: float = Field(2.0, ge=0, le=1e6, description="weight of the push away from each predator "
                        "within r_a (docs/model.md section 5.5: 2)")
    predator_start: float = Field(150.0, gt=0, le=1e6, description="initial distance of the predators "
                                  "beyond the start disk's edge, px (docs/model.md section 5.5)")
    n_pred: int = Field(1, ge=1, le=32, description="number of predators (docs/model.md "
                        "section 5.5: 1, the study's case)")
    strategy: Literal["line", "pursue", "encircle", "relay"] = Field(
        "line", description="how the predators move: line (a predefined straight path, the "
        "study's), pursue, encircle or relay (docs/model.md section 5.5: line)")
    pursue_target: Literal["nearest", "centroid"] = Field(
        "nearest", description="what a pursuing (pursue, relay) predator steers toward: the "
        "nearest agent not yet captured, or the centroid of those agents (docs/model.md "
        "section 5.5: nearest)")
    turn_rate: float = Field(0.1, gt=0, le=math.pi, description="a steering predator's "
                             "largest turn per iteration, rad (docs/model.md section 5.5: 0.1, "
                             "below the agents' max_turn)")
    relay_period: int = Field(50, ge=1, le=10_000_000, description="iterations each relay "
                              "predator attacks before the next takes over (docs/model.md "
                              "section 5.5: 50)")
    standoff: float | None = Field(None, gt=0, le=1e6, description="distance from the swarm's centroid "
                                   "at which waiting relay predators hold, px; None means the "
                                   "start distance, start radius + predator_start "
                                   "(docs/model.md section 5.5)")
    capture_k: int = Field(5, ge=1, le=10_000_000, description="consecutive iterations of "
                           "contact with a predator that capture an agent (docs/model.md "
                           "section 5.5: 5)")


@dataclass(kw_only=True)
class AvoidState(TaskState):
    """The predators of a batch of avoid trials and their bookkeeping.

    pred [B, P, 2] px; vel [B, P, 2] px per iteration (line); phead [B, P] rad (steering
    headings); bearing [B, P, 2] unit vectors (each predator's approach or station bearing);
    aim [B, P, 2] px (where each steers next); attacking [B, P] bool; near [B, P, N] (agent
    within r_a of the predator now); caught [B, N] (touched a predator at least once); hold
    [B, N] int (consecutive iterations in contact); captured [B, N]; t_cap [B] int (iteration
    of the first capture, -1 before); lcc_sum, lcc_n [B] (the largest-component fraction summed
    over, and the number of, iterations with a predator in the arena); disks [B, P, 3] and
    force_out [B, N, 2]: the buffers ``occluders`` and ``force`` write to (allocated by their
    first call).
    """

    pred: np.ndarray
    vel: np.ndarray
    phead: np.ndarray
    bearing: np.ndarray
    aim: np.ndarray
    attacking: np.ndarray
    strategy: str
    target: str
    speed: float
    turn: float
    period: int
    standoff: float
    capture_k: int
    steps: int
    push: float
    r_a: float
    body: float
    caught: np.ndarray
    near: np.ndarray
    hold: np.ndarray
    captured: np.ndarray
    t_cap: np.ndarray
    lcc_sum: np.ndarray
    lcc_n: np.ndarray
    lcc_now: np.ndarray
    width: float
    height: float
    disks: np.ndarray | None = field(default=None, repr=False, compare=False)
    force_out: np.ndarray | None = field(default=None, repr=False, compare=False)


def _buffer(buf: np.ndarray | None, shape: tuple[int, ...]) -> np.ndarray:
    """``buf`` if it is a writable C-contiguous float64 array of ``shape``, else a new one."""
    if buf is None or buf.shape != shape or buf.dtype != np.float64 or \
            not buf.flags.c_contiguous or not buf.flags.writeable:
        return np.empty(shape)
    return buf


@register
class Avoid(Task):
    name = "avoid"
    Params = AvoidParams
    default_steps = 200
    order = 5
    metrics = (
        Metric("CAUGHT", "percent of agents that ever touched a predator's body "
               "(contact, within 5% of the body radius)", "%", False, title="agents caught"),
        Metric("CAPTURED", "percent of agents captured: in contact with a predator's body for "
               "capture_k consecutive iterations", "%", False, title="agents captured"),
        Metric("TCAP", "iteration of the first capture (the trial length if none)",
               "iterations", True, title="time to first capture", censored=True),
        Metric("LCC", "fraction of agents in the largest connected component of the "
               "communication graph (direction ignored), averaged over the iterations with a "
               "predator in the arena", "fraction", True, title="largest component under attack"),
    )
    primary = "D"
    description = "avoid predators attacking the swarm"

    def init(self, cfg: TrialConfig, gens: list[np.random.Generator]) -> TaskState:
        p, a, s = cfg.params, cfg.arena, cfg.swarm
        n_p, r0 = p.n_pred, cfg.start_radius + p.predator_start
        c = np.array([a.width / 2, a.height / 2])
        pos, head, pred, vel, theta = [], [], [], [], []
        for g in gens:
            ang = g.uniform(-math.pi, math.pi)
            u = np.array([math.cos(ang), math.sin(ang)])
            pos.append(start_swarm(cfg, g, (c[0], c[1]), np.zeros((0, 3))))
            head.append(np.full(s.N, ang))  # aligned, facing the (first) predator
            pred.append(c + u * r0)
            vel.append(-u * p.predator_speed * s.speed)
            theta.append(ang)
        b = len(gens)
        pos_a = np.stack(pos)
        pred_a, vel_a = np.array(pred)[:, None, :], np.array(vel)[:, None, :]
        ang_b = pr.bearings(np.array(theta), n_p)  # [B, P]
        bearing = np.stack([np.cos(ang_b), np.sin(ang_b)], axis=-1)
        if p.strategy == "line":
            if n_p > 1:  # abreast, on parallel lanes across the start disk
                off = pr.line_offsets(n_p, cfg.start_radius, s.body_radius)
                perp = np.stack([-bearing[:, 0, 1], bearing[:, 0, 0]], axis=-1)  # [B, 2]
                pred_a = pred_a + off[None, :, None] * perp[:, None, :]
                vel_a = np.repeat(vel_a, n_p, axis=1)
        else:  # evenly spaced bearings around the swarm's actual centroid, facing it
            pred_a = pr.ring_aims(pos_a.mean(axis=1), bearing, r0)
            pr.keep_apart(pred_a, a.width, a.height, s.body_radius, PRED_SWEEPS)
            vel_a = np.zeros_like(pred_a)
        to_c = pos_a.mean(axis=1)[:, None, :] - pred_a
        phead = np.arctan2(to_c[..., 1], to_c[..., 0])
        attacking = (pr.relay_attackers(0, p.relay_period, b, n_p) if p.strategy == "relay"
                     else np.ones((b, n_p), bool))
        return AvoidState(
            pos=pos_a, head=np.stack(head), obstacles=np.zeros((b, 0, 3)),
            pred=np.ascontiguousarray(pred_a), vel=vel_a, phead=phead, bearing=bearing,
            aim=pred_a.copy(), attacking=attacking, strategy=p.strategy,
            target=p.pursue_target, speed=p.predator_speed * s.speed, turn=p.turn_rate,
            period=p.relay_period, standoff=r0 if p.standoff is None else p.standoff,
            capture_k=p.capture_k, steps=cfg.steps, push=p.push, r_a=cfg.zones.r_a,
            body=s.body_radius, caught=np.zeros((b, s.N), bool),
            near=np.zeros((b, n_p, s.N), bool), hold=np.zeros((b, s.N), np.int64),
            captured=np.zeros((b, s.N), bool), t_cap=np.full(b, -1, np.int64),
            lcc_sum=np.zeros(b), lcc_n=np.zeros(b), lcc_now=np.zeros(b),
            width=a.width, height=a.height)

    def _inside(self, ts) -> np.ndarray:
        """[B, P] bool: predators whose body still overlaps the arena."""
        x, y = ts.pred[..., 0], ts.pred[..., 1]
        return (x >= -ts.body) & (x <= ts.width + ts.body) & (y >= -ts.body) & (
            y <= ts.height + ts.body)

    def occluders(self, ts):
        # Each predator's disk; radius 0 once it has left (compiled: predator_disks).
        ts.disks = disk = _buffer(ts.disks, ts.pred.shape[:2] + (3,))
        predator_disks(ts.pred, float(ts.body), float(ts.width), float(ts.height), disk)
        return disk

    def observe(self, ts, t, pos, head, graph):
        # One compiled call (swarmcomm.kernels.task_avoid.avoid_observe): touching (bodies in
        # contact, up to the contact resolution's slack: rigid bodies keep the centres at
        # least 2 body radii apart), reach, capture, the largest component while a predator
        # is present; then a steering strategy's aim (avoid_aim, :meth:`_hunt`).
        pos = np.ascontiguousarray(pos, np.float64)
        arena = self._arena(ts)
        avoid_observe(graph.indptr, graph.indices, pos, t, arena,
                      Contacts(ts.caught, ts.near, ts.hold, ts.captured, ts.t_cap, ts.lcc_sum,
                               ts.lcc_n, ts.lcc_now))
        strategy = STRATEGIES[ts.strategy]
        if strategy != LINE:
            if not (ts.aim.flags.writeable and ts.aim.flags.c_contiguous
                    and ts.aim.shape == ts.pred.shape):
                ts.aim = np.empty_like(ts.pred)  # the kernel writes every aim point
            avoid_aim(pos, t, arena, ts.captured, self._hunt(ts, strategy))

    @staticmethod
    def _arena(ts) -> Arena:
        return Arena(ts.pred, float(ts.body), float(ts.width), float(ts.height),
                     (2 + TOUCH) * ts.body, float(ts.r_a), int(ts.capture_k))

    @staticmethod
    def _hunt(ts, strategy: int) -> Hunt:
        """The strategy's aim (docs/model.md section 5.5): encircle closes one step on the
        free agents' centroid along each predator's bearing, down to the ring where the
        predators keep PAIR_GAP body radii apart; pursue chases the nearest free agent (or
        the centroid); relay's attacker of iteration t, predator (t // period) mod P, chases
        while the others hold on the standoff ring."""
        n_p = ts.pred.shape[1]
        rho_min = 0.0 if n_p == 1 else pr.PAIR_GAP * ts.body / (2 * math.sin(math.pi / n_p))
        return Hunt(strategy, ts.target != "centroid", ts.bearing, ts.aim, ts.attacking,
                    float(ts.speed), float(rho_min), int(ts.period), float(ts.standoff))

    def force(self, ts, pos, head, graph):
        # One push per predator within r_a, summed (compiled: push_away).
        pos = np.ascontiguousarray(pos, np.float64)
        ts.force_out = f = _buffer(ts.force_out, pos.shape)
        push_away(pos, ts.pred, float(ts.push), ts.near, f)
        return f

    def move(self, ts, t):
        if ts.strategy == "line":
            np.add(ts.pred, ts.vel, out=ts.pred)
            return
        steer_apart(ts.pred, ts.phead, ts.aim, float(ts.speed), float(ts.turn),
                    float(ts.width), float(ts.height), float(ts.body), PRED_SWEEPS)

    def finish(self, ts, pos, head):
        lcc = np.divide(ts.lcc_sum, ts.lcc_n, out=np.full(len(ts.lcc_n), np.nan),
                        where=ts.lcc_n > 0)
        return {"CAUGHT": 100.0 * ts.caught.mean(axis=1),
                "CAPTURED": 100.0 * ts.captured.mean(axis=1),
                "TCAP": np.where(ts.t_cap >= 0, ts.t_cap, ts.steps).astype(float),
                "LCC": lcc}

    def snapshot(self, ts, b):
        return {"predator": ts.pred[b].copy(), "body": ts.body,
                "present": self._inside(ts)[b].copy(), "attacking": ts.attacking[b].copy(),
                "captured": ts.captured[b].copy()}

    def glyphs(self, snap, config):
        p = np.asarray(snap["predator"], float).reshape(-1, 2)
        present = np.broadcast_to(np.asarray(snap.get("present", True), bool), len(p))
        attacking = np.broadcast_to(np.asarray(snap.get("attacking", True), bool), len(p))
        body = float(snap["body"])
        out = []
        captured = np.asarray(snap.get("captured", ()), bool)
        if captured.any():
            out.append(Tint(captured, PREDATOR, label="captured agent"))
        hunt, wait = p[present & attacking], p[present & ~attacking]
        if len(hunt):
            out += [Ring(hunt, config.zones.r_a, PREDATOR, lw=0.9, dashed=True, alpha=0.7, z=3,
                         label="predator's reach (r_a)"),
                    Disk(hunt, body, PREDATOR, edge="black", z=6, min_size=1.5, in_view=True,
                         label="predator"),
                    Marker(hunt, "x", "white", size=5, edge="white", edge_width=1.5, z=6.1,
                           label="predator")]
        if len(wait):  # relay predators waiting their turn: hollow
            out += [Ring(wait, config.zones.r_a, PREDATOR, lw=0.9, dashed=True, alpha=0.7,
                         z=3, label="predator's reach (r_a)"),
                    Disk(wait, body, "white", edge=PREDATOR, lw=1.2, z=6, min_size=1.5,
                         in_view=True, label="waiting predator (relay)")]
        return out

    def status(self, snap, frame):
        captured = np.asarray(snap.get("captured", ()), bool)
        return f"captured {int(captured.sum())}/{len(frame.pos)}" if captured.any() else ""

    sheet_steps = 200

    def sheet_at(self, config, steps):
        """Just after the predator meets the swarm (both head for each other)."""
        p = config.params
        closing = (p.predator_speed + 1.0) * config.swarm.speed
        return min(int(math.ceil((config.start_radius + p.predator_start) / closing)) + 10,
                   steps)
