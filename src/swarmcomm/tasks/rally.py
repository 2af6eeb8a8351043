"""Rally (docs/model.md section 5.3): a fraction p_i of the agents knows the rally point and pulls toward it.

The informed agents never pass the information on. Agents start in g separate groups.
"""

import math
from dataclasses import dataclass

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from swarmcomm.config import TrialConfig
from swarmcomm.errors import ConfigError
from swarmcomm.glyphs import RALLY
from swarmcomm.metrics.task import (
    DINF,
    PR,
    PR_END,
    nan_mean,
    percent_ever,
    percent_reached,
    within,
)
from swarmcomm.tasks.base import (
    Task,
    TaskState,
    check_disks_fit,
    inform_fraction,
    random_headings,
    register,
    start_swarm,
)
from swarmcomm.tasks.goal import Informed, InformedState, area_glyphs
from swarmcomm.world import far_point, place_disks


class RallyParams(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    p_i: float = Field(0.16, gt=0, le=1, description="fraction of informed agents (docs/model.md section 7: "
                       "middle of {8, 16, 24} %)")
    g: int = Field(1, ge=1, le=100_000, description="number of start groups, at most N and as many as fit the arena (docs/model.md section 7: {1, 2, 4})")
    omega: float = Field(0.5, ge=0, le=1e6, description="weight of the pull toward the rally point")
    reach_radius: float = Field(50.0, gt=0, le=1e6, description="PR and PR_end count agents this "
                                "close to the rally point, px (docs/model.md section 5.3)")
    rally_distance: float = Field(0.35, gt=0, le=1.0, description="minimum distance of the rally "
                                  "point from the groups' centre, fraction of the shorter side")


@dataclass(kw_only=True)
class RallyState(InformedState):
    """point [B, 2] px, the rally point, and the reach radius; omega, the informed agents'
    pull; ever [B, N], agents that were ever within reach."""

    point: np.ndarray
    radius: float
    omega: float
    ever: np.ndarray


@register
class Rally(Task):
    name = "rally"
    Params = RallyParams
    default_steps = 750
    order = 3
    metrics = (PR, PR_END, DINF)
    primary = "PR"
    description = "rally at a point known to a few"
    sheet_steps = 300

    def check(self, cfg: TrialConfig) -> None:
        p, a, n = cfg.params, cfg.arena, cfg.swarm.N
        if p.g > n:  # a start group holds at least one agent
            raise ConfigError(f"g={p.g} start groups need at least as many agents (N={n})",
                              field="g")
        # The largest group's disk (init), kept r_a from the others and wall_margin from the
        # walls (place_disks): exclusion disks of rmax + r_a / 2 around centres that lie in
        # the arena less rmax + wall_margin on every side.
        spacing = cfg.start_radius / math.sqrt(n / math.pi)
        rmax = max(spacing * math.sqrt(-(-n // p.g) / math.pi), 2 * cfg.swarm.body_radius)
        grow = rmax + cfg.zones.r_a / 2
        lo = rmax + cfg.wall_margin
        check_disks_fit(p.g, grow, a.width - 2 * lo + 2 * grow, a.height - 2 * lo + 2 * grow,
                        f"g={p.g} start groups of radius {rmax:.4g} px, r_a={cfg.zones.r_a:g} "
                        "px apart", "g")
        if not 2 * p.reach_radius < min(a.width, a.height):  # the rally point's margin
            raise ConfigError(f"reach_radius={p.reach_radius:g} px must be below half the "
                              f"arena's shorter side ({min(a.width, a.height) / 2:g} px)",
                              field="reach_radius")

    def init(self, cfg: TrialConfig, gens: list[np.random.Generator]) -> TaskState:
        p, a, n = cfg.params, cfg.arena, cfg.swarm.N
        sizes = np.full(p.g, n // p.g)
        sizes[: n % p.g] += 1
        spacing = cfg.start_radius / math.sqrt(n / math.pi)
        radii = [max(spacing * math.sqrt(max(k, 1) / math.pi), 2 * cfg.swarm.body_radius)
                 for k in sizes]
        rmax = max(radii)
        pos, head, rally, informed = [], [], [], []
        for gen in gens:
            centres = place_disks(gen, p.g, rmax, a.width, a.height, np.zeros((0, 3)),
                                  gap=cfg.zones.r_a, wall_gap=cfg.wall_margin,
                                  what="start groups")
            parts = [start_swarm(cfg, gen, (c[0], c[1]), np.zeros((0, 3)), n=int(k), radius=r)
                     for c, k, r in zip(centres, sizes, radii)]
            mid = centres[:, :2].mean(axis=0)
            rally.append(far_point(gen, a.width, a.height, (mid[0], mid[1]),
                                   p.rally_distance * min(a.width, a.height), p.reach_radius))
            pos.append(np.vstack(parts))
            head.append(random_headings(gen, n))
            informed.append(inform_fraction(gen, n, p.p_i))
        return RallyState(pos=np.stack(pos), head=np.stack(head),
                          obstacles=np.zeros((len(gens), 0, 3)), point=np.array(rally, float),
                          radius=p.reach_radius, omega=p.omega,
                          ever=np.zeros((len(gens), n), bool),
                          **Informed.fields(np.stack(informed)))

    def observe(self, ts, t, pos, head, graph):
        # No hop: rally information stays with its holders.
        Informed.observe(ts, t, pos, graph, ts.point, hop=False)

    def force(self, ts, pos, head, graph):
        return Informed.force(ts, pos, ts.point)

    def finish(self, ts, pos, head):
        return {"PR": percent_ever(ts.ever | within(pos, ts.point, ts.radius)),
                "PR_end": percent_reached(pos, ts.point, ts.radius),
                "DINF": nan_mean(ts.dinf_sum, ts.dinf_n)}

    def glyphs(self, snap, config):
        return area_glyphs(snap, RALLY, "o", "rally area")

    def status(self, snap, frame):
        return f"informed {int(np.sum(snap['informed']))}/{len(frame.pos)}"

    def snapshot(self, ts, b):
        return {"goal": ts.point[b].copy(), "goal_radius": ts.radius,
                "informed": ts.informed[b].copy()}
