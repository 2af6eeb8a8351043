"""Campaign design: full-factorial expansion of a campaign file or preset into trials.

One concern in about 600 lines: from a validated structure to the campaign's cells.

A campaign is a set of tasks, each run at every combination of its factor levels, with every
communication model level, ``trials`` times. It is written in YAML (read with
``yaml.safe_load``) or given as the same structure in Python (:data:`PRESETS`). Every key is
checked: an unknown key, a wrong type, an empty level list, an unknown task, model or
parameter, or a value the configuration rejects raises :class:`swarmcomm.config.ConfigError`
with one message naming the place (``tasks.targets.factors.N_o: ...``).

The structures and the trials' keys and seeds are in :mod:`swarmcomm.campaign.identity`, the
validation of a file's structure in :mod:`swarmcomm.campaign.schema`; this module builds the
campaign: presets, expansion into cells, the check against the registries, loading.

Schema
------
::

    name: quick                 # str; default: the file's stem
    description: ...            # str, optional
    seed: 7                     # int >= 0, the campaign seed (default 0)
    trials: 3                   # int >= 1, replicates per cell (default 1; --trials overrides)
    batch_size: 32              # int >= 1, most trials per simulate_batch call (default 32)
    plugins: [mypkg.models]     # modules that register the models and tasks named below,
                                #   imported only by commands that run trials, here and on
                                #   every worker; reading or planning never imports them
                                #   (default none)
    series: false               # also store every trial's per-iteration series (NCC, SCC,
                                #   I, DEG, POL, MIL) in the database (default false)
    common:                     # applies to every task (optional)
      fixed:                    #   parameter: one value
        width: ...              #   any configuration field by its flat name (N, r_r, phi ...)
      factors:                  #   parameter: levels
        N: [50, 100, 200]       #   a list of values, or
        r_o: {times: r_r, levels: [1.5, 2.0]}   # levels relative to another parameter
    tasks:                      # task name: its settings (or null); or a list of task names
      targets:                  #   (a combination is named goal+avoid, or [goal, avoid] in
                                #   the list; docs/model.md section 5.8)
        steps: 1000             #   trial length (default: the task's own)
        primary: PF             #   the metric the analysis ranks models on (default: the
                                #   task's declared one; a combination's goal.PR, D ...)
        fixed: {...}            #   as in common; a task entry replaces a common one
        factors: {N_o: [3, 6, 9], N_t: [10, 20, 30]}
      avoid:                    #   null: common settings only
    models:                     # communication model levels (required, non-empty)
      - metric                  #   a model with its configured parameters, or
      - topological: {n_top: [5, 6, 7, 8]}    # a model with its own levels (or single values)

Factors and cells
    A task's factors are the common factors followed by its own (a task factor or fixed value
    with the name of a common one replaces it). A *cell* is one combination of factor levels
    and one model level; the task's trials are ``cells x trials``. A relative factor
    ``r_o: {times: r_r, levels: [1.5, 2.0]}`` sets ``r_o = level * r_r`` in each cell, where
    ``r_r`` may be a factor (absolute or relative itself), a fixed value or a default; its
    results carry both ``r_o`` (the absolute value) and ``r_o_ratio`` (the level).
    ``model`` and ``task`` are chosen by ``models`` and ``tasks``, never as parameters, and
    ``n_top`` is swept inside a model entry (``{topological: {n_top: [...]}}``).

Plugins
    Reading a campaign never imports code. Its ``plugins`` are recorded; names that no
    registry knows yet (a plugin's models and tasks) are checked when :meth:`Campaign.import_plugins`
    has imported them, which ``campaign run`` does before any trial (from installed packages or
    ``--plugin-path`` folders, never the current folder: :func:`swarmcomm.registry.load_plugins`).
    Until then the rest of the campaign is validated and :meth:`Campaign.unresolved` lists the
    names left to check.

Trial keys and seeds
    A trial's key is ``task/model[,param=value...]/factor=level,.../replicate`` with factors
    sorted by name (relative factors under their ``_ratio`` name, levels of equal value written
    alike: ``10`` and ``10.0`` are ``10``), or ``-`` for a cell without factors, e.g.
    ``targets/topological,n_top=5/N=50,N_o=3,N_t=10,r_a_ratio=1.5,r_o_ratio=1.5,r_r=10/0``.
    Its seed is :func:`trial_seed` of the campaign seed and the key, so any trial can be re-run
    alone (``simulate(..., seed=seed)`` with the cell's configuration) and never depends on
    batch, worker, order or backend. A robustness study's keys add the reading after ``@``
    (``goal/metric/N_o=3@reading=spread=push/0``), which the seed leaves out: every reading of
    a cell and replicate runs with one seed (:mod:`swarmcomm.campaign.robustness`).

Examples
--------
>>> from swarmcomm.campaign.design import load_campaign
>>> paper = load_campaign("paper")
>>> paper.total_trials
115200
>>> paper.with_trials(1).counts()["avoid"]
(144, 144)
"""

from __future__ import annotations

import hashlib
import itertools
import json
import sys
from collections.abc import Collection, Iterator, Sequence
from functools import cached_property
from pathlib import Path
from typing import Any

from swarmcomm.campaign.identity import (
    Cell,
    Factor,
    ModelLevel,
    Scalar,
    TaskDesign,
    Trial,
    format_level,
    trial_seed,
)
from swarmcomm.campaign.schema import (
    _COMMON_KEYS,
    _TASK_KEYS,
    _TOP_KEYS,
    _check_duplicate_keys,
    _fail,
    _integer,
    _mapping,
    _merge,
    _models,
    _primary,
    _section,
    _tasks,
    _type_name,
    _yaml_problem,
)
from swarmcomm.comm.base import get_model
from swarmcomm.config import ConfigError, TrialConfig
from swarmcomm.configure import factor_hint, flat_fields, make_config
from swarmcomm.registry import load_plugins
from swarmcomm.tasks.base import COMBINE, TASKS, check_primary

__all__ = [
    "PAPER",
    "PRESETS",
    "Factor",
    "ModelLevel",
    "TaskDesign",
    "Cell",
    "Trial",
    "Campaign",
    "load_campaign",
    "trial_seed",
    "format_level",
]

#: Largest campaign accepted, in cells and in trials (the paper's is 4,608 cells and 115,200
#: trials): a bigger design is refused before anything is expanded or allocated. Every cell
#: holds a validated configuration (a few kB) and the plan holds every batch, so these bound
#: the driver's memory to about 1 GB.
MAX_CELLS = 100_000
MAX_TRIALS = 10_000_000

#: Trials per simulate_batch call unless the campaign says otherwise: large enough to amortise
#: per-iteration overheads, small enough to balance work over the workers.
DEFAULT_BATCH_SIZE = 32

#: The study's design (docs/model.md section 7): 6 tasks, 6 model levels, 25 trials per cell.
PAPER: dict[str, Any] = {
    "name": "paper",
    "description": "Haque et al. 2018 (RA-L 3(4), arXiv 1801.07327), docs/model.md section 7",
    "seed": 180107327,  # the study's arXiv number
    "trials": 25,
    "common": {
        "factors": {
            "N": [50, 100, 200],
            "r_r": [10, 20],
            "r_o": {"times": "r_r", "levels": [1.5, 2.0]},
            "r_a": {"times": "r_o", "levels": [1.5, 2.0]},
        },
    },
    "tasks": {
        "targets": {"steps": 1000, "factors": {"N_o": [3, 6, 9], "N_t": [10, 20, 30]}},
        "goal": {"steps": 1000, "factors": {"N_o": [3, 6, 9]}},
        "rally": {"steps": 750, "factors": {"p_i": [0.08, 0.16, 0.24], "g": [1, 2, 4]}},
        "disperse": {"steps": 200, "factors": {"N_o": [3, 6, 9], "s": [0.45, 0.90, 1.35]}},
        "avoid": {"steps": 200},
        "follow": {"steps": 2000},
    },
    "models": ["metric", "visual", {"topological": {"n_top": [5, 6, 7, 8]}}],
}

#: Built-in campaigns, by the name given on the command line instead of a file.
PRESETS: dict[str, dict[str, Any]] = {"paper": PAPER}


# ----------------------------------------------------------------------------- campaign
class Campaign:
    """A validated campaign: its tasks, model levels, cells and trials.

    Build it with :meth:`from_dict`, :meth:`from_yaml`, :meth:`preset` or
    :func:`load_campaign`; every problem raises :class:`ConfigError` naming it.

    Parameters
    ----------
    name : str
        The campaign's name.
    seed : int
        The campaign seed.
    trials : int
        Replicates per cell.
    tasks : sequence of TaskDesign
        The tasks and their merged settings.
    models : sequence of ModelLevel
        The communication-model levels.
    batch_size : int
        Most trials per ``simulate_batch`` call.
    description : str
        Free text.
    source : str
        Where the definition came from (for messages).
    validate : bool
        Check names against the registries and build every cell's configuration now (the
        default; names only the campaign's plugins provide wait for :meth:`import_plugins`
        while those are not imported); False keeps the structure only (enough for
        :meth:`counts`).
    plugins : sequence of str
        Plugin modules the campaign needs, recorded here, imported by :meth:`import_plugins`.
    """

    def __init__(self, name: str, seed: int, trials: int, tasks: Sequence[TaskDesign],
                 models: Sequence[ModelLevel], batch_size: int = DEFAULT_BATCH_SIZE,
                 description: str = "", source: str = "campaign", validate: bool = True,
                 plugins: Sequence[str] = (), series: bool = False,
                 primary: dict[str, str] | None = None):
        self.name = name
        #: Task -> the primary metric the campaign file chose for it (the others: declared).
        self.primary = dict(primary or {})
        self.plugins = tuple(plugins)
        self.series = bool(series)
        self.seed = seed
        self.trials = trials
        self.tasks = tuple(tasks)
        self.models = tuple(models)
        self.batch_size = batch_size
        self.description = description
        self.source = source
        self._check_size()
        if validate:
            self._validate()

    def _validate(self) -> None:
        """Everything now, or, while plugins are not imported, all but their names."""
        missing = self.unresolved() if self.pending_plugins else ([], [])
        if not any(missing):
            _ = self.cells
            return
        tasks, models = (set(names) for names in missing)
        _check_registries(self, skip_tasks=tasks, skip_models=models)
        known = [m for m in self.models if m.model not in models]
        for design in self.tasks:
            if design.task not in tasks and known:
                _task_cells(design, known, self.source, 0)  # the values of what is known

    @property
    def pending_plugins(self) -> tuple[str, ...]:
        """The campaign's plugin modules not imported yet in this process."""
        return tuple(p for p in self.plugins if p not in sys.modules)

    def unresolved(self) -> tuple[list[str], list[str]]:
        """The task and model names no registry knows (yet): a plugin's, until imported.

        Returns
        -------
        tuple of (list of str, list of str)
            Unknown task names and unknown communication-model names, in campaign order.
        """
        from swarmcomm import comm

        models = comm.names()
        tasks = [d.task for d in self.tasks if d.task not in TASKS]
        return tasks, list(dict.fromkeys(m.model for m in self.models if m.model not in models))

    def import_plugins(self, paths: Sequence[str | Path] = ()) -> list[str]:
        """Import the campaign's plugins, then validate every name they provide.

        Only commands that run trials call it (``campaign run``, :func:`run_campaign`): reading
        or planning a campaign never imports code.

        Parameters
        ----------
        paths : sequence of path-like
            Folders to import the plugins from first (``--plugin-path``); the current folder
            is never searched unless named here (:func:`swarmcomm.registry.load_plugins`).

        Returns
        -------
        list of str
            The plugin modules.

        Raises
        ------
        ConfigError
            A plugin that cannot be imported, or a name that is still unknown.
        """
        done = load_plugins(self.plugins, paths, source=f"{self.source}: plugins")
        _ = self.cells
        return done

    def _check_size(self) -> None:
        n_cells = sum(n for n, _ in self.counts().values())
        if n_cells > MAX_CELLS or n_cells * self.trials > MAX_TRIALS:
            raise ConfigError(f"{self.source}: {n_cells:,} cells x {self.trials:,} trials is "
                              f"larger than swarmcomm runs (at most {MAX_CELLS:,} cells and "
                              f"{MAX_TRIALS:,} trials; the paper's design has 4,608 and "
                              f"115,200)", field="campaign")

    # --------------------------------------------------------------- construction
    @classmethod
    def from_dict(cls, data: Any, source: str = "campaign", default_name: str = "campaign",
                  validate: bool = True) -> Campaign:
        """Build a campaign from the structure of a campaign file.

        Parameters
        ----------
        data : mapping
            As returned by ``yaml.safe_load`` (see the module docstring for the schema).
        source : str
            Prefix of error messages (the file name).
        default_name : str
            The name when ``data`` has none.
        validate : bool
            See :class:`Campaign`.

        Returns
        -------
        Campaign
        """
        top = _mapping(data, source, "", _TOP_KEYS)
        if not top:
            raise _fail(source, "", "empty campaign")
        for key in ("tasks", "models"):
            if key not in top:
                raise _fail(source, key, "missing (required)")
        name = top.get("name", default_name)
        if not isinstance(name, str) or not name.strip():
            raise _fail(source, "name", f"expected a non-empty string, got {name!r}")
        description = top.get("description", "")
        if not isinstance(description, str):
            raise _fail(source, "description", f"expected a string, got {_type_name(description)}")
        seed = _integer(top.get("seed", 0), source, "seed", 0)
        trials = _integer(top.get("trials", 1), source, "trials", 1)
        batch = _integer(top.get("batch_size", DEFAULT_BATCH_SIZE), source, "batch_size", 1)
        plugins = top.get("plugins", [])
        if isinstance(plugins, str):
            plugins = [plugins]
        if not isinstance(plugins, list) or not all(
                isinstance(p, str) and all(part.isidentifier() for part in p.split("."))
                for p in plugins):
            raise _fail(source, "plugins", f"expected a list of module names, got {plugins!r}")
        # Recorded, never imported here: reading a campaign runs no code (import_plugins).
        series = top.get("series", False)
        if not isinstance(series, bool):
            raise _fail(source, "series", f"expected true or false, got {series!r}")
        common = _section(top.get("common"), source, "common", _COMMON_KEYS)
        designs = []
        primary = {}
        for task, spec in _tasks(top["tasks"], source).items():
            own = _section(spec, source, f"tasks.{task}", _TASK_KEYS)
            fixed, factors = _merge(common, own)
            designs.append(TaskDesign(task, tuple(fixed.items()), tuple(factors)))
            if (chosen := _primary(spec, source, f"tasks.{task}")) is not None:
                primary[task] = chosen
        models = _models(top["models"], source)
        return cls(name.strip(), seed, trials, designs, models, batch, description, source,
                   validate, plugins, series, primary)

    @classmethod
    def from_yaml(cls, path: str | Path, validate: bool = True) -> Campaign:
        """Read a campaign file (``yaml.safe_load``; duplicate keys are an error)."""
        import yaml

        p = Path(path)
        if not p.is_file():
            raise ConfigError(f"campaign file not found: {p}", field="campaign")
        try:
            text = p.read_text(encoding="utf-8")
            _check_duplicate_keys(yaml.compose(text, Loader=yaml.SafeLoader), p.name)
            data = yaml.safe_load(text)
        except yaml.YAMLError as err:
            raise ConfigError(f"{p.name}: not valid YAML: {_yaml_problem(err)}",
                              field="campaign") from None
        except (OSError, UnicodeDecodeError) as err:
            raise ConfigError(f"cannot read campaign file {p}: {err}", field="campaign") from None
        return cls.from_dict(data, source=p.name, default_name=p.stem, validate=validate)

    @classmethod
    def preset(cls, name: str, validate: bool = True) -> Campaign:
        """A built-in campaign of :data:`PRESETS` (``paper``)."""
        if name not in PRESETS:
            raise ConfigError(f"unknown campaign preset {name!r} (known: {', '.join(PRESETS)})",
                              field="campaign")
        return cls.from_dict(PRESETS[name], source=f"preset '{name}'", default_name=name,
                             validate=validate)

    def with_trials(self, trials: int | None) -> Campaign:
        """The same campaign with another number of replicates (None: unchanged)."""
        if trials is None or trials == self.trials:
            return self
        trials = _integer(trials, "--trials", "", 1)
        other = Campaign(self.name, self.seed, trials, self.tasks, self.models, self.batch_size,
                         self.description, self.source, validate=False, plugins=self.plugins,
                         series=self.series, primary=self.primary)
        if "cells" in self.__dict__:
            other.__dict__["cells"] = self.cells
        return other

    # --------------------------------------------------------------- expansion
    @cached_property
    def cells(self) -> tuple[Cell, ...]:
        """Every cell, validated, in plan order (task, factor combination, model level)."""
        _check_registries(self)
        cells: list[Cell] = []
        for design in self.tasks:
            cells += _task_cells(design, self.models, self.source, len(cells))
        keys = [c.key for c in cells]
        if len(set(keys)) != len(keys):  # pragma: no cover - keys are built injectively
            raise ConfigError(f"{self.source}: two cells share a key", field="campaign")
        return tuple(cells)

    def counts(self) -> dict[str, tuple[int, int]]:
        """Cells and trials per task (structure only: no validation needed)."""
        out: dict[str, tuple[int, int]] = {}
        for d in self.tasks:
            n_cells = d.n_combinations * len(self.models)
            out[d.task] = (n_cells, n_cells * self.trials)
        return out

    @property
    def total_trials(self) -> int:
        """Number of trials of the campaign."""
        return sum(t for _, t in self.counts().values())

    def iter_trials(self) -> Iterator[Trial]:
        """Every trial, in plan order (the replicates of a cell together)."""
        for cell in self.cells:
            for rep in range(self.trials):
                key = cell.trial_key(rep)
                yield Trial(key, cell, rep, trial_seed(self.seed, key))

    @property
    def factor_columns(self) -> list[str]:
        """Result columns of every factor and model parameter (without ``n_top``)."""
        cols: dict[str, None] = {}
        for design in self.tasks:
            for f in design.factors:
                cols.update(dict.fromkeys(f.columns))
        for level in self.models:
            cols.update(dict.fromkeys(k for k, _ in level.params if k != "n_top"))
        return list(cols)

    # --------------------------------------------------------------- identity
    def definition(self) -> dict[str, Any]:
        """The campaign as a campaign-file structure (defaults filled in), JSON-ready."""
        return {
            "name": self.name,
            "description": self.description,
            "seed": self.seed,
            "trials": self.trials,
            "batch_size": self.batch_size,
            "tasks": {d.task: {"fixed": dict(d.fixed),
                               "factors": {f.name: f.to_dict() for f in d.factors},
                               **({"primary": self.primary[d.task]}
                                  if d.task in self.primary else {})}
                      for d in self.tasks},
            "models": [m.model if not m.params else {m.model: dict(m.params)}
                       for m in self.models],
            **({"plugins": list(self.plugins)} if self.plugins else {}),
            **({"series": True} if self.series else {}),
        }

    @cached_property
    def fingerprint(self) -> str:
        """SHA-256 of what determines the results: the seed and every cell's configuration.

        Two campaigns with the same fingerprint give the same trial for the same key, however
        their files are written; the number of replicates and the batch size are not part of
        it (results never depend on batching, and a campaign may be extended).
        """
        h = hashlib.sha256(f"seed={self.seed}\n".encode())
        for cell in sorted(self.cells, key=lambda c: c.key):
            h.update(f"{cell.key}\t{cell_config_json(cell.config)}\n".encode())
        return h.hexdigest()

    def __repr__(self) -> str:
        return (f"Campaign(name={self.name!r}, tasks={[d.task for d in self.tasks]}, "
                f"models={[m.label for m in self.models]}, trials={self.trials}, "
                f"total={self.total_trials})")

    def run(self, db_path: str | Path, *, workers: int | None = None,
            scheduler: str | None = None, batch_size: int | None = None,
            progress: bool = False, plugin_path: Sequence[str | Path] = ()) -> Any:
        """Run or resume the campaign into a results database (its plugins imported first,
        from installed packages or ``plugin_path``).

        See :func:`swarmcomm.campaign.runner.run_campaign` (same parameters, same result).
        """
        from swarmcomm.campaign.runner import run_campaign

        return run_campaign(self, db_path, workers=workers, scheduler=scheduler,
                            batch_size=batch_size, progress=progress, plugin_path=plugin_path)


def cell_config_json(cfg: TrialConfig) -> str:
    """A configuration as canonical JSON (``TrialConfig.flat()``, sorted keys)."""
    return json.dumps(cfg.flat(), sort_keys=True, allow_nan=False)


def config_from_json(text: str) -> TrialConfig:
    """Rebuild a configuration from :func:`cell_config_json`."""
    flat = json.loads(text)
    task = flat.pop("task")
    return make_config(task, **flat)


# ----------------------------------------------------------------------------- validation
def _check_registries(campaign: Campaign, skip_tasks: Collection[str] = (),
                      skip_models: Collection[str] = ()) -> None:
    """Tasks, models and parameter names exist; no parameter is set twice.

    ``skip_tasks`` and ``skip_models`` are names left to the campaign's plugins, not imported
    yet: they are not checked.
    """
    from swarmcomm import comm

    src = campaign.source
    known_models = comm.names()
    config_fields = flat_fields(None)
    pending = campaign.pending_plugins
    hint = (f"; the campaign's plugins ({', '.join(pending)}) are not imported: reading a "
            "campaign never imports code, running it does" if pending else "")
    for i, level in enumerate(campaign.models):
        if level.model not in known_models and level.model not in skip_models:
            raise _fail(src, f"models[{i}]", f"unknown communication model '{level.model}' "
                        f"(known: {', '.join(known_models)}){hint}")
        for name, _ in level.params:
            if name not in config_fields:
                raise _fail(src, f"models[{i}].{level.model}.{name}",
                            "unknown parameter (model parameters are configuration fields: "
                            f"{', '.join(sorted(config_fields))})")
    known_tasks = TASKS.names()
    model_params = {name: level.model for level in campaign.models for name, _ in level.params}
    for design in campaign.tasks:
        where = f"tasks.{design.task}"
        if design.task in skip_tasks:
            continue
        try:
            TASKS.get(design.task)  # a registered task, or a combination (goal+avoid)
        except ConfigError as err:
            raise _fail(src, where, (str(err) if COMBINE in design.task else
                        f"unknown task (known: {', '.join(known_tasks)})") + hint) from None
        if design.task in campaign.primary:
            try:
                check_primary(design.task, campaign.primary[design.task])
            except ConfigError as err:
                raise _fail(src, f"{where}.primary", str(err)) from None
        fields = flat_fields(design.task)
        own = [n for n, _ in design.fixed] + [f.name for f in design.factors]
        for name in own + [f.times for f in design.factors if f.times]:
            if name not in fields:
                raise _fail(src, where, f"unknown parameter '{name}' for task '{design.task}'"
                            f"{factor_hint(design.task, name)} (known: "
                            f"{', '.join(sorted(fields))})")
        for name in own:
            if name in model_params:
                raise _fail(src, where, f"'{name}' is set both here (or in common) and by "
                            f"model '{model_params[name]}'")
        _ratio_order(design, src)


def _ratio_order(design: TaskDesign, source: str) -> list[Factor]:
    """Relative factors in an order where each one's base is resolved before it."""
    pending = [f for f in design.factors if f.times]
    ordered: list[Factor] = []
    done = {f.name for f in design.factors if not f.times}
    while pending:
        ready = [f for f in pending if f.times not in {p.name for p in pending}]
        if not ready:
            names = " -> ".join(f"{f.name} (times {f.times})" for f in pending)
            raise _fail(source, f"tasks.{design.task}", f"relative factors form a cycle: {names}")
        for f in ready:
            if f.times == f.name:
                raise _fail(source, f"tasks.{design.task}.factors.{f.name}",
                            "a factor cannot be relative to itself")
            pending.remove(f)
            ordered.append(f)
            done.add(f.name)
    return ordered


def _base_value(name: str, values: dict[str, Any], fields: dict[str, Any]) -> Any:
    if name in values:
        return values[name]
    return fields[name].default


def _cell_overrides(design: TaskDesign, combo: Sequence[Scalar], level: ModelLevel,
                    ratios: list[Factor], fields: dict[str, Any], source: str
                    ) -> tuple[dict[str, Any], dict[str, Scalar]]:
    """The configuration overrides and the key levels of one cell."""
    values: dict[str, Any] = dict(design.fixed) | dict(level.params)
    key_levels: dict[str, Scalar] = {}
    for f, v in zip(design.factors, combo, strict=True):
        key_levels[f.level_column] = v
        if not f.times:
            values[f.name] = v
    for f in ratios:
        base = _base_value(f.times, values, fields)
        if isinstance(base, bool) or not isinstance(base, int | float):
            raise _fail(source, f"tasks.{design.task}.factors.{f.name}",
                        f"'times: {f.times}' needs a numeric value of {f.times}, got {base!r}")
        values[f.name] = key_levels[f.level_column] * base
    values["model"] = level.model
    return values, key_levels


def _task_cells(design: TaskDesign, models: Sequence[ModelLevel], source: str,
                start: int) -> list[Cell]:
    """Every validated cell of one task."""
    from swarmcomm.tasks import get_task

    fields = flat_fields(design.task)
    ratios = _ratio_order(design, source)
    default_steps = get_task(design.task).default_steps
    cells: list[Cell] = []
    for combo in itertools.product(*[f.levels for f in design.factors]):
        for level in models:
            values, key_levels = _cell_overrides(design, combo, level, ratios, fields, source)
            values.setdefault("steps", default_steps)
            factor_part = ",".join(f"{k}={format_level(v)}" for k, v in sorted(key_levels.items()))
            key = f"{design.task}/{level.label}/{factor_part or '-'}"
            try:
                cfg = make_config(design.task, **values)
            except ConfigError as err:
                raise ConfigError(f"{source}: tasks.{design.task}: cell {key}: {err}",
                                  field=err.field) from None
            cells.append(Cell(start + len(cells), key, design.task, level.model,
                              _cell_columns(design, key_levels, level, cfg), cfg))
    return cells


def _cell_columns(design: TaskDesign, key_levels: dict[str, Scalar], level: ModelLevel,
                  cfg: TrialConfig) -> dict[str, Any]:
    flat = cfg.flat()
    cols: dict[str, Any] = {}
    for f in design.factors:
        cols[f.name] = flat[f.name]
        if f.times:
            cols[f.level_column] = key_levels[f.level_column]
    for name, _ in level.params:
        if name != "n_top":
            cols[name] = flat[name]
    # Every model that reads n_top (topological, topological_range ...) records it.
    cols["n_top"] = cfg.comm.n_top if "n_top" in get_model(level.model).params else None
    return cols


# ----------------------------------------------------------------------------- loading
def load_campaign(spec: str | Path, trials: int | None = None,
                  validate: bool = True) -> Campaign:
    """A campaign from a preset name (``paper``) or a YAML file, validated.

    Parameters
    ----------
    spec : str or Path
        A name in :data:`PRESETS`, or the path of a campaign file.
    trials : int, optional
        Replicates per cell, replacing the campaign's (``--trials``).
    validate : bool
        See :class:`Campaign`.

    Returns
    -------
    Campaign

    Raises
    ------
    ConfigError
        Unknown preset, missing file, invalid YAML or any invalid setting.
    """
    if trials is not None:
        _integer(trials, "--trials", "", 1)
    text = str(spec)
    if text in PRESETS and not Path(text).is_file():
        campaign = Campaign.preset(text, validate=validate)
    elif Path(text).is_file() or text.endswith((".yaml", ".yml")):
        campaign = Campaign.from_yaml(text, validate=validate)
    else:
        raise ConfigError(f"no campaign file or preset named {text!r} "
                          f"(presets: {', '.join(PRESETS)})", field="campaign")
    return campaign.with_trials(trials)
