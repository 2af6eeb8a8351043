"""Configuration models: every parameter, its unit, its default and the source of that default.

Every numeric default of the system lives here (task factors live beside their task, in the
task's ``Params`` model). All models are frozen and reject unknown keys. Parameters are
addressed by a *flat* name (``N``, ``r_r``, ``n_top``, ``N_o`` ...), the same in Python, on the
command line (``--r-r``) and in campaign files; :func:`swarmcomm.configure.make_config`
builds a validated :class:`TrialConfig` from such flat overrides (it needs the task registry,
which sits above this module).
"""

from __future__ import annotations

import math
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, PrivateAttr, model_validator

from swarmcomm.errors import ConfigError

__all__ = [
    "ArenaConfig",
    "SwarmConfig",
    "ZoneConfig",
    "CommConfig",
    "RunConfig",
    "TrialConfig",
    "ConfigError",
    "SECTIONS",
    "section_of",
]


#: Largest packing fraction of the bodies in the arena minus obstacles (docs/model.md section 2).
MAX_PACKING = 0.5


#: Largest magnitude of any task parameter (a length in px, a count, a weight): far beyond any
#: arena, small enough that squared distances stay finite.
MAX_MAGNITUDE = 1e9


class _Frozen(BaseModel):
    # inf and NaN are refused in every float field: no physical quantity is infinite here.
    model_config = ConfigDict(extra="forbid", frozen=True, validate_default=True,
                              allow_inf_nan=False)


class ArenaConfig(_Frozen):
    """The rectangular arena (origin at a corner, walls on all four sides)."""

    width: float = Field(1000.0, gt=0, le=1e6, description="arena width, px (docs/model.md section 1: 1000 x 1000 px)")
    height: float = Field(1000.0, gt=0, le=1e6, description="arena height, px (docs/model.md section 1)")
    obstacle_radius: float = Field(30.0, gt=0, le=1e6, description="radius of circular obstacles, px (docs/model.md section 1)")
    wall_margin: float | None = Field(
        None, gt=0, le=1e6, description="distance from a wall or obstacle surface at which the environment "
        "force acts, px; None means r_r (docs/model.md section 4.3)")
    w_obstacle: float = Field(1.0, ge=0, le=1e6, description="weight of the push away from an obstacle "
                              "centre, in units of the swarming force (docs/model.md section 4.3: simple on purpose)")


class SwarmConfig(_Frozen):
    """The agents: size, speed and heading noise."""

    N: int = Field(100, ge=1, le=100_000, description="number of agents (docs/model.md section 7: middle level of {50, 100, 200})")
    body_radius: float = Field(3.0, gt=0, le=1e6, description="agent body radius, px (docs/model.md section 2)")
    speed: float = Field(2.0, gt=0, le=1e6, description="constant speed, px per iteration (docs/model.md section 2)")
    noise_sigma: float = Field(0.05, ge=0, le=1e3, description="SD of the Gaussian angular noise, rad (docs/model.md section 4.4)")
    max_turn: float = Field(0.15, gt=0, le=math.pi, description="maximum turn per iteration, rad (docs/model.md section 4.4)")
    rigid_bodies: bool = Field(True, description="bodies are rigid: after every move, "
                               "overlapping bodies are separated (docs/model.md section 2); "
                               "false lets agents pass through each other")
    contact_sweeps: int = Field(500, ge=1, le=100_000, description="cap on the contact sweeps per "
                                "iteration; the deepest overlap left is the metric OVL, px")
    start_spacing: float | None = Field(
        None, gt=0, le=1e6, description="start disk area per agent is start_spacing**2, px; None means r_r, "
        "so a new swarm starts inside its members' attraction zones")


class ZoneConfig(_Frozen):
    """Repulsion-orientation-attraction zones and their weights (docs/model.md section 4.1)."""

    r_r: float = Field(10.0, gt=0, le=1e6, description="repulsion radius, px (docs/model.md section 7: level of {10, 20})")
    r_o: float = Field(20.0, gt=0, le=1e6, description="orientation radius, px (docs/model.md section 7: 2.0 x r_r)")
    r_a: float = Field(40.0, gt=0, le=1e6, description="attraction radius, px (docs/model.md section 7: 2.0 x r_o)")
    w_r: float = Field(1.0, ge=0, le=1e6, description="repulsion weight (docs/model.md section 4.1: 1)")
    w_o: float = Field(1.0, ge=0, le=1e6, description="orientation weight (docs/model.md section 4.1: 1)")
    w_a: float = Field(1.0, ge=0, le=1e6, description="attraction weight (docs/model.md section 4.1: 1)")
    swarming: Literal["additive", "priority"] = Field(
        "additive", description="additive form of the study, or Couzin-2002 priority form "
        "(repulsion alone when any neighbour is in the repulsion zone)")
    zone_sums: Literal["unit", "plain"] = Field(
        "unit", description="how the zones' sums enter the swarming direction: 'unit' turns "
        "each zone's sum into a unit vector before weighting, s_i = unit(w_r unit(F_r) + "
        "w_o unit(F_o) + w_a unit(F_a)); 'plain' weights the sums themselves, s_i = unit(w_r "
        "F_r + w_o F_o + w_a F_a), as the study's equation writes F_r + F_o + F_a "
        "(docs/model.md sections 4.1 and 8)")
    steered_by: Literal["zones", "links"] = Field(
        "zones", description="which members of N_i steer agent i: 'zones', those within r_a "
        "(a member beyond r_a is perceived but does not steer); 'links', every member, those "
        "at d >= r_o in the attraction zone whatever their distance (docs/model.md sections "
        "4.1 and 8)")


class CommConfig(_Frozen):
    """The communication model and its parameters (docs/model.md section 3)."""

    model: str = Field("metric", description="communication model name (see swarmcomm.comm.names())")
    d_met: float | None = Field(None, gt=0, le=1e9, description="metric range, px; None means r_a (docs/model.md section 3.1)")
    n_top: int = Field(7, ge=1, le=100_000, description="topological neighbour count (docs/model.md section 3.2: reported at 7)")
    d_vis: float | None = Field(None, gt=0, le=1e9, description="visual range, px; None means half the "
                                "arena diagonal (docs/model.md section 3.3)")
    phi: float = Field(2 * math.pi / 3, ge=0, le=math.pi, description="half-angle of the field of "
                       "view, rad: j is seen when the angle between h_i and p_j - p_i is at most "
                       "phi (docs/model.md section 3.3: 2 pi / 3)")
    p_drop: float = Field(0.0, ge=0, le=1, description="probability that a link is dropped, "
                          "independently per link and iteration (docs/model.md section 3.5: 0)")
    d_top: float | None = Field(None, gt=0, le=1e9, description="range of the topological_range "
                                "model, px: the n_top nearest within it; None means d_met, the "
                                "same radio (docs/model.md section 3.6)")
    hybrid_a: str = Field("metric", description="model of the hybrid's first group of agents, a "
                          "registered model other than hybrid (docs/model.md section 3.8)")
    hybrid_b: str = Field("topological", description="model of the hybrid's second group of "
                          "agents, a registered model other than hybrid (docs/model.md "
                          "section 3.8)")
    hybrid_frac: float = Field(0.5, ge=0, le=1, description="fraction of agents in the hybrid's "
                               "second group, spread evenly over the agent indices "
                               "(docs/model.md section 3.8: 0.5, our choice)")
    d_prr: float | None = Field(None, gt=0, le=1e9, description="distance at which half the links "
                                "succeed under the logistic radio model, px; None means no "
                                "distance-dependent loss (docs/model.md section 3.9)")
    w_prr: float = Field(0.1, gt=0, le=1e3, description="width of the radio's transitional "
                         "region, a fraction of d_prr: success falls from 73% to 27% between "
                         "(1 - w_prr) d_prr and (1 + w_prr) d_prr (docs/model.md section 3.9: "
                         "0.1, our choice)")


class RunConfig(_Frozen):
    """Trial length and recording."""

    steps: int | None = Field(None, ge=1, le=10_000_000, description="iterations; None means the task's default "
                              "(the study's trial length)")
    metric_stride: int = Field(1, ge=1, le=10_000_000, description="graph metrics every this many iterations "
                               "(docs/model.md section 6: default 1)")


SECTIONS: dict[str, type[_Frozen]] = {
    "arena": ArenaConfig,
    "swarm": SwarmConfig,
    "zones": ZoneConfig,
    "comm": CommConfig,
    "run": RunConfig,
}


def _section_of() -> dict[str, str]:
    index: dict[str, str] = {}
    for section, model in SECTIONS.items():
        for name in model.model_fields:
            assert name not in index, f"duplicate flat name {name}"
            index[name] = section
    return index


_SECTION_OF = _section_of()


def section_of() -> dict[str, str]:
    """Flat name -> the section (arena, swarm, zones, comm, run) that holds it."""
    return dict(_SECTION_OF)


class TrialConfig(_Frozen):
    """The full, validated configuration of one trial (without its seed).

    ``params`` is the task's own ``Params`` model (see :mod:`swarmcomm.tasks`).
    """

    model_config = ConfigDict(extra="forbid", frozen=True, arbitrary_types_allowed=True,
                              allow_inf_nan=False)

    task: str = "flock"
    arena: ArenaConfig = ArenaConfig()
    swarm: SwarmConfig = SwarmConfig()
    zones: ZoneConfig = ZoneConfig()
    comm: CommConfig = CommConfig()
    run: RunConfig = RunConfig()
    params: BaseModel
    # The task's trial length, set by make_config (the task registry lives above this module).
    _default_steps: int | None = PrivateAttr(None)

    @model_validator(mode="after")
    def _check(self) -> TrialConfig:
        z, s, a = self.zones, self.swarm, self.arena
        for name, value in self.params.model_dump().items():
            # A task's own parameters obey the same rule as ours, whoever wrote the task.
            if isinstance(value, float) and not math.isfinite(value):
                raise ValueError(f"{name} must be a finite number, got {value}")
            if isinstance(value, int | float) and not isinstance(value, bool) \
                    and abs(value) > MAX_MAGNITUDE:
                raise ValueError(f"{name} must be at most {MAX_MAGNITUDE:g} in size, got {value}")
        n_obs = getattr(self.params, "N_o", 0)
        if not z.r_r < z.r_o:
            raise ValueError(f"r_o must be greater than r_r (r_r={z.r_r}, r_o={z.r_o})")
        if not z.r_o < z.r_a:
            raise ValueError(f"r_a must be greater than r_o (r_o={z.r_o}, r_a={z.r_a})")
        if not s.body_radius < z.r_r / 2:
            raise ValueError(f"body_radius must be below r_r / 2 (body_radius={s.body_radius}, "
                             f"r_r={z.r_r})")
        radius = self.start_radius
        if 2 * radius > min(a.width, a.height):
            raise ValueError(f"N={s.N} agents do not fit in the arena: the start disk needs a "
                             f"diameter of {2 * radius:.0f} px")
        if n_obs:
            # Random sequential placement jams near 50 % coverage; keep well below it.
            covered = n_obs * math.pi * (a.obstacle_radius + 2 * s.body_radius) ** 2
            if covered > 0.3 * a.width * a.height:
                raise ValueError(f"N_o={n_obs} obstacles of radius {a.obstacle_radius} cannot fit: "
                                 "they would cover more than 30% of the arena")
        free = a.width * a.height - n_obs * math.pi * a.obstacle_radius ** 2
        packing = s.N * math.pi * s.body_radius ** 2 / free
        if packing > MAX_PACKING:
            raise ValueError(f"N={s.N} bodies of radius {s.body_radius} px cannot fit: they would "
                             f"cover {100 * packing:.0f}% of the free arena (at most "
                             f"{100 * MAX_PACKING:.0f}%)")
        return self

    # Derived values (one place for every "None means ..." rule).
    @property
    def steps(self) -> int:
        if self.run.steps is not None:
            return self.run.steps
        if self._default_steps is None:
            raise ConfigError("the trial length is unknown: build the configuration with "
                              "swarmcomm.configure.make_config", field="steps")
        return self._default_steps

    @property
    def d_met(self) -> float:
        return self.comm.d_met if self.comm.d_met is not None else self.zones.r_a

    @property
    def d_vis(self) -> float:
        return self.comm.d_vis if self.comm.d_vis is not None else 0.5 * math.hypot(
            self.arena.width, self.arena.height)

    @property
    def wall_margin(self) -> float:
        return self.arena.wall_margin if self.arena.wall_margin is not None else self.zones.r_r

    @property
    def start_radius(self) -> float:
        spacing = self.swarm.start_spacing if self.swarm.start_spacing is not None else self.zones.r_r
        return max(spacing * math.sqrt(self.swarm.N / math.pi), 2 * self.swarm.body_radius)

    def flat(self) -> dict[str, Any]:
        """Every parameter under its flat name (sections, then the task's factors)."""
        out: dict[str, Any] = {"task": self.task}
        for section in SECTIONS:
            out.update(getattr(self, section).model_dump())
        out.update(self.params.model_dump())
        return out
