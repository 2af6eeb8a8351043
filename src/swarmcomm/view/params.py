"""The parameters of a viewer run: validated like every configuration, and the page's sliders.

A request names the task, the model, the seed and any configuration field by its flat name
(``N``, ``r_r``, ``n_top``, ``d_vis``, ``phi`` ...; docs/model.md), as the command line and
campaign files do. :func:`run_request` checks them with :func:`swarmcomm.configure.make_config`
(a bad value raises :class:`~swarmcomm.errors.ConfigError` naming the field, which the server
answers with 400) and refuses, beside, what a JSON body can get wrong that a command line
cannot (a boolean or a list for a number) and runs too large to stay interactive: every request
is bounded in the work and memory it may ask for (:data:`MAX_N` agents, :data:`MAX_STEPS`
iterations, :data:`MAX_AGENT_STEPS` agent-iterations, :data:`MAX_AGENT_FRAMES` recorded
agent-frames, :data:`MAX_ENTITIES` obstacles or targets), so that no page, slider or script
can start a run of hours or of gigabytes. `swarmcomm simulate` runs larger trials.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from swarmcomm.config import TrialConfig
from swarmcomm.configure import flat_fields, make_config
from swarmcomm.errors import ConfigError

__all__ = ["RunRequest", "run_request", "sliders", "SLIDERS", "MAX_N", "MAX_STEPS",
           "MAX_AGENT_STEPS", "MAX_AGENT_FRAMES", "MAX_ENTITIES"]

#: Largest swarm and trial the viewer runs (`swarmcomm simulate` runs larger ones).
MAX_N = 5000
MAX_STEPS = 20_000
#: Largest N * steps of one run: the N slider's top (2000) over the longest default trial
#: (follow, 2000 iterations), about a minute for the visual model on one core.
MAX_AGENT_STEPS = 4_000_000
#: Largest N * shown frames of one run (an explicit stride; the automatic one keeps 400,000):
#: positions, headings and links of every frame stay in memory.
MAX_AGENT_FRAMES = 2_000_000
#: Largest number of obstacles (N_o) or targets (N_t): each is a body every agent tests.
MAX_ENTITIES = 1000

#: The page's sliders: flat name -> (low, high, step); N, the zone radii, the models'
#: parameters (px, px, rad, count).
SLIDERS: dict[str, tuple[float, float, float]] = {
    "N": (1, 2000, 1),
    "r_r": (1, 100, 0.5),
    "r_o": (2, 200, 0.5),
    "r_a": (3, 400, 0.5),
    "n_top": (1, 30, 1),
    "d_vis": (5, 1500, 5),
    "phi": (0, round(math.pi, 4), 0.01),
}

_NOT_CONFIG = ("task", "seed", "stride")


@dataclass(frozen=True)
class RunRequest:
    """A validated run: its configuration, seed and frame stride (None: automatic)."""

    cfg: TrialConfig
    seed: int
    stride: int | None


def _integer(name: str, value: Any, low: int, high: int) -> int:
    """An integer option (seed, stride) from a JSON value or a query string."""
    wrong = isinstance(value, bool | list | dict) or (isinstance(value, float)
                                                     and not value.is_integer())
    try:
        out = None if wrong else int(value.strip() if isinstance(value, str) else value)
    except (TypeError, ValueError):
        out = None
    if out is None:
        raise ConfigError(f"invalid value for '{name}': an integer is required (got {value!r})",
                          field=name)
    if not low <= out <= high:
        raise ConfigError(f"invalid value for '{name}': it must lie in [{low}, {high}] (got "
                          f"{out})", field=name)
    return out


def run_request(params: Mapping[str, Any], *, base: Mapping[str, Any] | None = None) -> RunRequest:
    """Validate a run's parameters.

    Parameters
    ----------
    params
        Flat names to values: ``task``, ``seed``, ``stride`` and any configuration field
        (``model``, ``N``, ``steps``, ``r_r`` ...); strings are parsed as on the command line.
    base
        Defaults that ``params`` override (the command line's options).

    Returns
    -------
    RunRequest

    Raises
    ------
    ConfigError
        An unknown name, a value of the wrong type or out of range (the message names the
        field), a swarm or trial too large for the viewer.
    """
    base = dict(base or {})
    task = params.get("task", base.get("task", "flock"))
    if not isinstance(task, str):
        raise ConfigError(f"invalid value for 'task': a name is required (got {task!r})",
                          field="task")
    fields = flat_fields(task)  # raises ConfigError for an unknown task
    # the defaults' task factors apply to their own task only
    merged = {k: v for k, v in base.items() if k in fields or k in _NOT_CONFIG}
    merged.update(params)
    merged.pop("task", None)
    seed = _integer("seed", merged.pop("seed", 0), 0, 2**63 - 1)
    stride = merged.pop("stride", None)
    stride = None if stride in (None, "", "auto") else _integer("stride", stride, 1, MAX_STEPS)
    for name, value in merged.items():
        info = fields.get(name)
        if info is not None and "bool" not in str(info.annotation) and (
                isinstance(value, bool) or isinstance(value, list | dict)):
            raise ConfigError(f"invalid value for '{name}': a "
                              f"{'number' if 'str' not in str(info.annotation) else 'name'} "
                              f"is required (got {value!r})", field=name)
    cfg = make_config(task, **merged)
    if cfg.swarm.N > MAX_N:
        raise ConfigError(f"invalid value for 'N': the viewer runs at most {MAX_N} agents (got "
                          f"{cfg.swarm.N}; `swarmcomm simulate` runs more)", field="N")
    if cfg.steps > MAX_STEPS:
        raise ConfigError(f"invalid value for 'steps': the viewer runs at most {MAX_STEPS} "
                          f"iterations (got {cfg.steps})", field="steps")
    _check_work(cfg, stride)
    return RunRequest(cfg=cfg, seed=seed, stride=stride)


def _check_work(cfg: TrialConfig, stride: int | None) -> None:
    """Refuse a run whose work or recording is too large (the message names a field)."""
    n, steps = cfg.swarm.N, cfg.steps
    if n * steps > MAX_AGENT_STEPS:
        raise ConfigError(f"invalid value for 'steps': the viewer runs at most "
                          f"{MAX_AGENT_STEPS:,} agent-iterations (N * steps; got {n} * {steps} "
                          f"= {n * steps:,}): lower N or steps", field="steps")
    if stride is not None:
        frames = len(range(0, steps + 1, stride)) + (steps % stride != 0)
        if n * frames > MAX_AGENT_FRAMES:
            least = math.ceil((steps + 1) / max(1, MAX_AGENT_FRAMES // n - 1))
            raise ConfigError(f"invalid value for 'stride': the viewer keeps at most "
                              f"{MAX_AGENT_FRAMES:,} agent-frames (N * frames; got {n} * "
                              f"{frames} = {n * frames:,}): a stride of at least {least} "
                              "(or automatic)", field="stride")
    for name in ("N_o", "N_t"):
        value = getattr(cfg.params, name, None)
        if value is not None and value > MAX_ENTITIES:
            raise ConfigError(f"invalid value for '{name}': the viewer runs at most "
                              f"{MAX_ENTITIES} (got {value})", field=name)


def sliders(cfg: TrialConfig) -> list[dict[str, Any]]:
    """The page's sliders at a configuration's values: name, range, step, value, and the
    field's description (unit and source) as their tooltip."""
    fields = flat_fields(cfg.task)
    resolved = {"d_vis": cfg.d_vis, "d_met": cfg.d_met}
    flat = cfg.flat()
    out = []
    for name, (low, high, step) in SLIDERS.items():
        value = resolved.get(name, flat[name])
        out.append({"name": name, "min": low, "max": max(high, value), "step": step,
                    "value": value, "help": fields[name].description or ""})
    return out
