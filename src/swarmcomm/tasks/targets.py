"""Search for multiple targets (docs/model.md section 5.1): explore by swarming alone, among obstacles.

A target is discovered, for good, once any agent comes within ``detect_radius`` of it.
"""

from dataclasses import dataclass

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from swarmcomm.config import TrialConfig
from swarmcomm.glyphs import FOUND, NOT_FOUND, Disk
from swarmcomm.metrics.base import Metric
from swarmcomm.metrics.task import discover, percent_found
from swarmcomm.tasks.base import (
    Task,
    TaskState,
    check_disks_fit,
    obstacles_for,
    random_headings,
    register,
    stack,
    start_swarm,
)
from swarmcomm.world import place_disks


class TargetsParams(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    N_o: int = Field(6, ge=0, le=10_000, description="number of obstacles, as many as cover at most 30% of the arena (docs/model.md section 7: middle of {3, 6, 9})")
    N_t: int = Field(20, ge=1, le=10_000, description="number of targets, as many as fit the arena detect_radius apart (docs/model.md section 7: middle of {10, 20, 30})")
    detect_radius: float = Field(10.0, gt=0, le=1e6, description="discovery distance, px (docs/model.md section 5.1)")


@dataclass(kw_only=True)
class TargetsState(TaskState):
    """targets [B, T, 2] px; found [B, T] (for good); radius, the discovery distance, px."""

    targets: np.ndarray
    found: np.ndarray
    radius: float


@register
class Targets(Task):
    name = "targets"
    Params = TargetsParams
    default_steps = 1000
    order = 1
    metrics = (Metric("PF", "percent of targets discovered by the end", "%", True,
                      title="targets found"),)
    primary = "PF"
    sheet_steps = 300
    description = "search for multiple targets among obstacles"

    def check(self, cfg: TrialConfig) -> None:
        # Targets are kept detect_radius apart and a body radius from the walls (init).
        p, a, br = cfg.params, cfg.arena, cfg.swarm.body_radius
        check_disks_fit(p.N_t, p.detect_radius / 2, a.width - 2 * br, a.height - 2 * br,
                        f"N_t={p.N_t} targets at least detect_radius={p.detect_radius:g} px "
                        "apart", "N_t")

    def init(self, cfg: TrialConfig, gens: list[np.random.Generator]) -> TaskState:
        p = cfg.params
        a = cfg.arena
        c = (a.width / 2, a.height / 2)
        start = np.array([[c[0], c[1], cfg.start_radius]])
        obstacles, targets, pos, head = [], [], [], []
        for g in gens:
            obs = obstacles_for(cfg, g, p.N_o, start)
            keep = np.vstack([obs, start]) if len(obs) else start
            tgt = place_disks(g, p.N_t, 0.0, a.width, a.height, keep, gap=p.detect_radius,
                              wall_gap=cfg.swarm.body_radius, what="targets")[:, :2]
            obstacles.append(obs)
            targets.append(tgt)
            pos.append(start_swarm(cfg, g, c, obs))
            head.append(random_headings(g, cfg.swarm.N))
        tg = np.ascontiguousarray(np.stack(targets))
        return TargetsState(pos=np.stack(pos), head=np.stack(head),
                            obstacles=stack(obstacles, 3), targets=tg,
                            found=np.zeros(tg.shape[:2], bool), radius=p.detect_radius)

    def observe(self, ts, t, pos, head, graph):
        discover(pos, ts.targets, ts.found, ts.radius)

    def finish(self, ts, pos, head):
        discover(pos, ts.targets, ts.found, ts.radius)
        return {"PF": percent_found(ts.found)}

    def snapshot(self, ts, b):
        return {"targets": ts.targets[b].copy(), "found": ts.found[b].copy(),
                "radius": ts.radius}

    def glyphs(self, snap, config):
        tg = np.asarray(snap["targets"], float).reshape(-1, 2)
        found = np.asarray(snap["found"], bool)
        r = float(snap.get("radius", config.params.detect_radius))
        return [Disk(tg[found], r, FOUND, edge="#1b5e20", z=3, min_size=1.2,
                     label="target found"),
                Disk(tg[~found], r, "none", edge=NOT_FOUND, lw=1.5, z=3, min_size=1.2,
                     label="target not found")]

    def status(self, snap, frame):
        return f"found {int(np.sum(snap['found']))}/{len(snap['found'])}"
