"""From flat parameter names to a validated :class:`~swarmcomm.config.TrialConfig`.

The configuration models (:mod:`swarmcomm.config`) know nothing of tasks and models; this
module, above the registries, resolves the task (its factors and trial length; a combination
``goal+avoid`` too, docs/model.md section 5.8) and checks the communication model's name.
"""

from __future__ import annotations

from typing import Any

from pydantic import ValidationError

from swarmcomm.comm.base import get_model
from swarmcomm.comm.hybrid import check_components
from swarmcomm.config import SECTIONS, TrialConfig, section_of
from swarmcomm.errors import ConfigError
from swarmcomm.tasks.base import get_task
from swarmcomm.tasks.composite import Composite

__all__ = ["make_config", "flat_fields", "factor_hint"]


def flat_fields(task: str | None = None) -> dict[str, Any]:
    """Flat name -> pydantic FieldInfo of every settable parameter (for the CLI and campaigns):
    every section's, and the task's factors when ``task`` is given."""
    fields: dict[str, Any] = {}
    for model in SECTIONS.values():
        fields.update(model.model_fields)
    if task is not None:
        fields.update(get_task(task).Params.model_fields)
    return fields


def factor_hint(task: str, name: str) -> str:
    """Why ``name`` is not a factor of ``task`` when a combination explains it (a name that
    several components share, a prefix that is not needed), else ""."""
    spec = get_task(task)
    return spec.Params.hint(name) if isinstance(spec, Composite) else ""


def _describe(err: ValidationError) -> tuple[str | None, str]:
    first = err.errors()[0]
    loc = [str(p) for p in first.get("loc", ()) if not str(p).isdigit()]
    name = loc[-1] if loc else None
    msg = first.get("msg", str(err)).removeprefix("Value error, ")
    if name and name not in SECTIONS and name != "params":
        return name, f"invalid value for '{name}': {msg} (got {first.get('input')!r})"
    return None, msg


def make_config(task: str = "flock", base: TrialConfig | None = None,
                **overrides: Any) -> TrialConfig:
    """Build a validated :class:`TrialConfig` from flat parameter names.

    Parameters
    ----------
    task
        Registered task name (``swarmcomm.tasks.names()``), or a combination of them
        (``goal+avoid``, docs/model.md section 5.8).
    base
        Configuration of the same task to start from; defaults everywhere when None.
    **overrides
        Flat parameter names (``N=200, r_r=20, model="visual", N_o=6``), validated: an unknown
        name or a bad value raises :class:`ConfigError` naming it.
    """
    spec = get_task(task)  # raises ConfigError for an unknown task
    if base is not None and base.task != task:
        raise ConfigError(f"the base configuration is for task '{base.task}', not '{task}'",
                          field="task")
    where = section_of()
    sections: dict[str, dict[str, Any]] = {
        s: (getattr(base, s).model_dump() if base is not None else {}) for s in SECTIONS}
    params: dict[str, Any] = base.params.model_dump() if base is not None else {}
    for name, value in overrides.items():
        if name in where:
            sections[where[name]][name] = value
        elif name in spec.Params.model_fields:
            params[name] = value
        else:
            known = sorted(set(where) | set(spec.Params.model_fields))
            raise ConfigError(f"unknown parameter '{name}' for task '{task}'"
                              f"{factor_hint(task, name)} (known: {', '.join(known)})",
                              field=name)
    try:
        built = {s: SECTIONS[s](**v) for s, v in sections.items()}
        p = spec.Params(**params)
        cfg = TrialConfig(task=task, params=p, **built)
    except ValidationError as err:
        field, msg = _describe(err)
        raise ConfigError(msg, field=field) from None
    get_model(cfg.comm.model)  # raises ConfigError for an unknown model
    check_components(cfg.comm)  # the hybrid's hybrid_a and hybrid_b name models too
    cfg._default_steps = spec.default_steps
    # What the task builds must fit (targets in the arena, start groups ...): refused here,
    # before a trial allocates; a combination checks each component's configuration.
    spec.check(cfg)
    return cfg
