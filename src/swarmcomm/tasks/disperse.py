"""Disperse (docs/model.md section 5.4): agents start packed around the arena centre and feel a radial push.

The push has constant strength s (a fraction of the unit swarming force) away from the centre.
"""

from dataclasses import dataclass, field

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from swarmcomm.config import MAX_PACKING, TrialConfig
from swarmcomm.errors import ConfigError
from swarmcomm.glyphs import Marker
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


class DisperseParams(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    N_o: int = Field(6, ge=0, le=10_000, description="number of obstacles, as many as cover at most 30% of the arena (docs/model.md section 7: middle of {3, 6, 9})")
    s: float = Field(0.9, ge=0, le=1e6, description="radial push as a fraction of the swarming force "
                     "(docs/model.md section 7: middle of {45, 90, 135} %)")
    pack_spacing: float = Field(8.0, gt=0, le=1e6, description="start disk area per agent is "
                                "pack_spacing**2, px: packed, below every r_r level")


@dataclass(kw_only=True)
class DisperseState(TaskState):
    """centre [B, 2] px, the point the push is away from; s, its strength; force_out
    [B, N, 2], the buffer the push is written to (allocated by the first ``force``)."""

    centre: np.ndarray
    s: float
    force_out: np.ndarray | None = field(default=None, repr=False, compare=False)


@register
class Disperse(Task):
    name = "disperse"
    Params = DisperseParams
    default_steps = 200
    order = 4
    primary = "D"
    description = "disperse from a packed start under a radial push"
    sheet_steps = 200

    @staticmethod
    def _radius(cfg: TrialConfig) -> float:
        """The packed start disk's radius, px."""
        return max(cfg.params.pack_spacing * np.sqrt(cfg.swarm.N / np.pi),
                   2 * cfg.swarm.body_radius)

    def check(self, cfg: TrialConfig) -> None:
        p, a, s = cfg.params, cfg.arena, cfg.swarm
        radius = self._radius(cfg)
        if 2 * radius > min(a.width, a.height):
            raise ConfigError(f"pack_spacing={p.pack_spacing:g} px: the packed start disk of "
                              f"N={s.N} agents needs a diameter of {2 * radius:.4g} px, more "
                              "than the arena's shorter side", field="pack_spacing")
        packing = s.N * s.body_radius ** 2 / radius ** 2  # bodies' share of the disk
        if packing > MAX_PACKING:
            raise ConfigError(f"pack_spacing={p.pack_spacing:g} px: N={s.N} bodies of radius "
                              f"{s.body_radius:g} px would cover {packing:.0%} of the packed "
                              f"start disk (at most {MAX_PACKING:.0%})", field="pack_spacing")

    def init(self, cfg: TrialConfig, gens: list[np.random.Generator]) -> TaskState:
        p, a = cfg.params, cfg.arena
        c = (a.width / 2, a.height / 2)
        radius = self._radius(cfg)
        start = np.array([[c[0], c[1], radius]])
        obstacles, pos, head = [], [], []
        for g in gens:
            obs = obstacles_for(cfg, g, p.N_o, start)
            obstacles.append(obs)
            pos.append(start_swarm(cfg, g, c, obs, radius=radius))
            head.append(random_headings(g, cfg.swarm.N))
        return DisperseState(pos=np.stack(pos), head=np.stack(head),
                             obstacles=stack(obstacles, 3),
                             centre=np.tile(np.array(c, float), (len(gens), 1)), s=p.s)

    def force(self, ts, pos, head, graph):
        ts.force_out = pull(pos, ts.centre, ts.s, away=True, out=ts.force_out)
        return ts.force_out

    def snapshot(self, ts, b):
        return {"centre": ts.centre[b].copy()}

    def glyphs(self, snap, config):
        c = np.asarray(snap["centre"], float).reshape(1, 2)
        return [Marker(c, "+", "black", size=10, edge="black", edge_width=1.2, z=3,
                       in_view=True, label="dispersion centre")]
