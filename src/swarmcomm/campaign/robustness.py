"""The robustness study: a design run once under the defaults and once under each reading.

The study leaves some of its model open to reading (docs/model.md section 8): how the zonal
rule's sums enter the swarming direction, its form, who steers an agent, how information
spreads in goal, rigid bodies, the informed agents' weight. Each *reading* is a set of
configuration overrides (flat names, as in a campaign file); ``default`` is the empty set,
today's behaviour. :class:`RobustnessCampaign` crosses a base design (the ``paper`` preset that
``swarmcomm reproduce`` runs, by default) with the readings, changed one at a time, as one
more factor named ``reading``; its trials go into one ordinary campaign database
(:mod:`swarmcomm.campaign.store`), run and resumed by :func:`swarmcomm.campaign.runner.run_campaign`
on any backend (``swarmcomm robustness``, :func:`swarmcomm.cli_robustness.run_robustness`, runs
it and writes the report).

Applicability
    A reading applies to a task when every option it sets is a configuration field of that
    task (:func:`swarmcomm.configure.flat_fields`): ``spread`` is a goal parameter, ``omega`` one
    of goal, rally and follow, the others are common. A reading is not run for a task it does
    not apply to.

Keys and seeds
    A trial's key is its base key with the reading after ``@`` in the cell part,
    ``goal/metric/N=50,N_o=3,...@reading=spread=push/0``; its seed is that of the base key
    (:func:`swarmcomm.campaign.identity.seed_key`). So the readings are paired: every reading of
    a cell and replicate runs with the same seed, the seed of that trial under ``default``
    (and of the same trial in the base design's own database: ``default`` reruns it exactly).

Examples
--------
>>> from swarmcomm.campaign.robustness import robustness_campaign
>>> study = robustness_campaign(readings=["swarming=priority"], tasks=["goal", "avoid"])
>>> study.counts()["goal"]
(864, 864)
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from functools import cached_property
from pathlib import Path
from typing import Any

from swarmcomm.campaign.design import Campaign, load_campaign
from swarmcomm.campaign.identity import PAIRED_SEPARATOR, Cell, Scalar, TaskDesign, format_level
from swarmcomm.config import ConfigError

__all__ = ["READING", "DEFAULT", "READINGS", "RobustnessCampaign", "parse_value",
           "parse_reading", "parse_readings", "robustness_campaign"]

#: The factor's name: the column of the results table and the key's paired part.
READING = "reading"
#: The level of today's behaviour (no override).
DEFAULT = "default"

#: The study's open readings (docs/model.md section 8), by their agreed names: each one the
#: configuration overrides (flat names) that make it; ``default`` overrides nothing.
READINGS: dict[str, dict[str, Scalar]] = {
    DEFAULT: {},
    "zone_sums=plain": {"zone_sums": "plain"},
    "swarming=priority": {"swarming": "priority"},
    "steered_by=links": {"steered_by": "links"},
    "spread=push": {"spread": "push"},
    "rigid_bodies=false": {"rigid_bodies": False},
    "omega=0.25": {"omega": 0.25},
    "omega=1": {"omega": 1.0},
}


# ----------------------------------------------------------------------------- readings
def parse_value(text: str, where: str) -> Scalar:
    """A value as a campaign file writes it (YAML: ``false``, ``0.25``, ``plain``); ``where``
    names it in the message of a :class:`ConfigError`."""
    import yaml

    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError:
        value = None
    if isinstance(value, bool | int | float | str) and text.strip():
        return value
    raise ConfigError(f"{where}: {text!r} is not a single value", field=READING)


def parse_reading(name: str) -> dict[str, Scalar]:
    """The overrides of a reading named ``option=value`` (several joined by ``+``).

    Parameters
    ----------
    name : str
        A name of :data:`READINGS`, or ``option=value[+option=value...]`` with flat
        configuration names and values written as in a campaign file.

    Returns
    -------
    dict of str to scalar
        Option -> value (empty for ``default``).

    Raises
    ------
    ConfigError
        A malformed name, or one holding ``/``, ``@`` or ``,`` (they delimit trial keys).
    """
    if not isinstance(name, str) or not name.strip():
        raise ConfigError(f"a reading is named option=value, got {name!r}", field=READING)
    name = name.strip()
    if name in READINGS:
        return dict(READINGS[name])
    if any(c in name for c in ("/", PAIRED_SEPARATOR, ",")) or any(c.isspace() for c in name):
        raise ConfigError(f"reading {name!r}: a name holds no '/', '@', ',' or space",
                          field=READING)
    out: dict[str, Scalar] = {}
    for part in name.split("+"):
        option, eq, value = part.partition("=")
        if not eq or not option.isidentifier() or not value:
            raise ConfigError(f"reading {name!r}: expected option=value (e.g. zone_sums=plain; "
                              f"known readings: {', '.join(READINGS)})", field=READING)
        if option in out:
            raise ConfigError(f"reading {name!r} sets {option} twice", field=READING)
        out[option] = parse_value(value, f"reading {name!r}")
    return out


def parse_readings(readings: Sequence[str] | Mapping[str, Mapping[str, Scalar]] | None
                   ) -> dict[str, dict[str, Scalar]]:
    """The readings of a study, ``default`` first (always included).

    Parameters
    ----------
    readings : sequence of str, mapping, or None
        Reading names (:func:`parse_reading`), or name -> overrides; None: every reading of
        :data:`READINGS`.

    Returns
    -------
    dict of str to dict
        Name -> overrides, ``default`` first, in the order given.

    Raises
    ------
    ConfigError
        A malformed or repeated reading, an override of ``default``, two readings with the
        same overrides, or an option that no task has.
    """
    from swarmcomm.configure import flat_fields
    from swarmcomm.tasks.base import TASKS

    if readings is None:
        readings = list(READINGS)
    if isinstance(readings, str):
        readings = [r for r in readings.split(",") if r.strip()]
    if isinstance(readings, Mapping):
        given = {str(k): dict(v) for k, v in readings.items()}
        for k in given:
            if k != DEFAULT:
                parse_reading(k)  # the name's form (it becomes part of the trial keys)
    else:
        given = {}
        for name in readings:
            key = str(name).strip()
            if key in given:
                raise ConfigError(f"reading {key!r} is named twice", field=READING)
            given[key] = parse_reading(key)
    if given.get(DEFAULT, {}):
        raise ConfigError("the reading 'default' overrides nothing", field=READING)
    out = {DEFAULT: {}} | {k: v for k, v in given.items() if k != DEFAULT}
    seen: dict[tuple, str] = {}
    known = set().union(*(flat_fields(t) for t in TASKS.names()))
    for name, overrides in out.items():
        for option in overrides:
            if option not in known:
                raise ConfigError(f"reading {name!r}: no task has an option {option!r}",
                                  field=READING)
        same = tuple(sorted((k, format_level(v)) for k, v in overrides.items()))
        if same in seen:
            raise ConfigError(f"readings {seen[same]!r} and {name!r} are the same overrides",
                              field=READING)
        seen[same] = name
    return out


# ----------------------------------------------------------------------------- the design
class RobustnessCampaign(Campaign):
    """A base campaign crossed with readings: one more factor, ``reading``, with paired seeds.

    Parameters
    ----------
    base : Campaign
        The design run under every reading (its tasks, models, factors, replicates, seed).
    readings : mapping of str to mapping
        Reading name -> configuration overrides (:func:`parse_readings`; ``default`` first).
    validate : bool
        Build and check every cell now (see :class:`~swarmcomm.campaign.design.Campaign`).

    Notes
    -----
    The cells are, per task, the base cells under each applicable reading (``default`` first);
    a cell under ``default`` has the base cell's configuration. Keys and seeds: see the module
    docstring.
    """

    def __init__(self, base: Campaign, readings: Mapping[str, Mapping[str, Scalar]],
                 validate: bool = True) -> None:
        from swarmcomm.configure import flat_fields

        self.base = base
        self.readings = {str(k): dict(v) for k, v in readings.items()}
        if next(iter(self.readings), None) != DEFAULT or self.readings[DEFAULT]:
            raise ConfigError("a robustness study's first reading is 'default', with no "
                              "override", field=READING)
        #: Task -> the readings run for it (those whose options are all its fields).
        self.applicable: dict[str, list[str]] = {}
        for design in base.tasks:
            fields = flat_fields(design.task)
            self.applicable[design.task] = [name for name, ov in self.readings.items()
                                            if all(o in fields for o in ov)]
        for design in base.tasks:
            set_here = {n for n, _ in design.fixed} | {f.name for f in design.factors} \
                | {n for m in base.models for n, _ in m.params}
            for name in self.applicable[design.task]:
                clash = sorted(set_here & set(self.readings[name]))
                if clash:
                    raise ConfigError(f"reading {name!r} sets {', '.join(clash)}, which the "
                                      f"design of task {design.task} sets or sweeps itself",
                                      field=READING)
        super().__init__(f"{base.name}-robustness", base.seed, base.trials, base.tasks,
                         base.models, base.batch_size,
                         f"{base.name} under the readings {', '.join(self.readings)} "
                         "(docs/model.md section 8)", base.source, validate=validate,
                         plugins=base.plugins, series=base.series, primary=base.primary)

    @cached_property
    def cells(self) -> tuple[Cell, ...]:
        """Every cell: per task, each applicable reading's copy of the base cells."""
        from swarmcomm.configure import make_config

        base_cells = self.base.cells
        cells: list[Cell] = []
        for design in self.tasks:
            own = [c for c in base_cells if c.task == design.task]
            for name in self.applicable[design.task]:
                overrides = self.readings[name]
                for c in own:
                    key = f"{c.key}{PAIRED_SEPARATOR}{READING}={name}"
                    try:
                        cfg = (c.config if not overrides else
                               make_config(design.task, base=c.config, **overrides))
                    except ConfigError as err:
                        raise ConfigError(f"reading {name!r}: cell {c.key}: {err}",
                                          field=err.field) from None
                    cells.append(Cell(len(cells), key, c.task, c.model,
                                      {**c.columns, READING: name}, cfg))
        return tuple(cells)

    def counts(self) -> dict[str, tuple[int, int]]:
        """Cells and trials per task: the base design's times the task's readings."""
        out: dict[str, tuple[int, int]] = {}
        for d in self.tasks:
            n_cells = d.n_combinations * len(self.models) * len(self.applicable[d.task])
            out[d.task] = (n_cells, n_cells * self.trials)
        return out

    @property
    def factor_columns(self) -> list[str]:
        """The base design's result columns and ``reading``."""
        return [*self.base.factor_columns, READING]

    def definition(self) -> dict[str, Any]:
        """The base design's definition, with the readings and the tasks each applies to."""
        return {**self.base.definition(), "name": self.name, "description": self.description,
                "trials": self.trials, "readings": {k: dict(v) for k, v in self.readings.items()},
                "reading_tasks": {t: list(r) for t, r in self.applicable.items()}}

    def with_trials(self, trials: int | None) -> RobustnessCampaign:
        """The same study with another number of replicates (None: unchanged)."""
        if trials is None or trials == self.trials:
            return self
        return RobustnessCampaign(self.base.with_trials(trials), self.readings)


def _restrict(base: Campaign, tasks: Sequence[str] | None,
              fix: Mapping[str, Scalar] | None) -> Campaign:
    """The base design with only ``tasks`` (in its order) and ``fix`` set in every task (a
    factor of that name is dropped: it takes the one value)."""
    if not tasks and not fix:
        return base
    designs: Sequence[TaskDesign] = base.tasks
    if tasks:
        names = [t.strip() for t in tasks if t.strip()]
        unknown = [t for t in names if t not in {d.task for d in designs}]
        if unknown or not names:
            raise ConfigError(f"--tasks: {', '.join(unknown) or 'none'} not in the design "
                              f"(its tasks: {', '.join(d.task for d in designs)})", field="tasks")
        designs = [d for d in designs if d.task in names]
    if fix:
        designs = [TaskDesign(d.task, tuple((k, v) for k, v in d.fixed if k not in fix)
                              + tuple(fix.items()),
                              tuple(f for f in d.factors if f.name not in fix))
                   for d in designs]
    return Campaign(base.name, base.seed, base.trials, designs, base.models, base.batch_size,
                    base.description, base.source, plugins=base.plugins, series=base.series,
                    primary={t: m for t, m in base.primary.items()
                             if t in {d.task for d in designs}})


def robustness_campaign(design: str | Path = "paper", *, trials: int | None = None,
                        readings: Sequence[str] | Mapping[str, Mapping[str, Scalar]] | None
                        = None, tasks: Sequence[str] | None = None,
                        fix: Mapping[str, Scalar] | None = None) -> RobustnessCampaign:
    """The robustness study of a design.

    Parameters
    ----------
    design : str or Path
        The base design: a preset (``paper``, what ``swarmcomm reproduce`` runs) or a campaign
        file.
    trials : int, optional
        Replicates per cell (default: the design's; ``swarmcomm robustness`` passes 1).
    readings : sequence of str or mapping, optional
        The readings (:func:`parse_readings`; default: every reading of :data:`READINGS`).
    tasks : sequence of str, optional
        Only these tasks of the design.
    fix : mapping of str to scalar, optional
        Configuration fields set to one value in every task (a factor of that name is
        dropped): a smaller study, ``{"N": 50}``.

    Returns
    -------
    RobustnessCampaign

    Raises
    ------
    ConfigError
        An unknown design, task, option or value, a malformed reading.
    """
    chosen = parse_readings(readings)
    base = _restrict(load_campaign(design, trials=trials), tasks, dict(fix or {}))
    return RobustnessCampaign(base, chosen)
