"""The task contract and the one registry of tasks.

A task is one file with a subclass of :class:`Task` decorated with :func:`register`. The
simulation loop (:mod:`swarmcomm.simulate`) calls its hooks once per iteration for a whole batch
of trials; every hook works on arrays ``[B, ...]``, never on single agents.

Required
--------
name, Params, default_steps
    Registry name, the pydantic model of the task's factors, the study's trial length.
metrics, primary, description
    The metrics ``finish`` returns (:class:`swarmcomm.metrics.base.Metric`: name, definition,
    unit, direction), the one the recommendation ranks models on, and one line of text.
init(cfg, gens) -> TaskState
    Initial conditions of each trial from its numpy Generator: agents' positions and headings,
    obstacles and task entities.

Optional (defaults do nothing)
------------------------------
check(cfg)
    Refuse, with a :class:`ConfigError` naming the factor, a configuration ``init`` cannot
    build (entities that do not fit the arena), before any trial allocates anything.
bodies(ts) -> (pos [B, E, 2], head [B, E]) or None
    Perceivable bodies that are not swarm members (the leader): nodes of the graph after the
    agents, occluders for the visual model.
occluders(ts) -> [B, K, 3]
    Disks that block sight but are not perceived (obstacles, predator). Default: obstacles.
observe(ts, t, pos, head, graph)
    Events and per-iteration bookkeeping at iteration t (discovery, information spread,
    stickiness), from the state and the neighbour graph of iteration t.
force(ts, pos, head, graph) -> [B, N, 2] or None
    Task force of iteration t, in units of the unit swarming direction.
move(ts, t)
    Motion of task entities (predator, leader) from t to t + 1.
finish(ts, pos, head) -> dict[str, ndarray [B]]
    Task metrics at the end of the trial (see :mod:`swarmcomm.metrics.task`).
snapshot(ts, b) -> dict
    Task entities of trial b for rendering.
glyphs(snap, config) -> list of Glyph
    How the entities of a snapshot are drawn (:mod:`swarmcomm.glyphs`: disks, rings,
    markers, agent tints, each with its legend label); render.py knows no task.
body_name
    What the legend calls the task's perceivable non-member body (``bodies``), in "has the
    <body_name> in N_i" and "link to the <body_name>" (default "body"; follow: "leader").
status(snap, frame) -> str
    A short note for a picture's title ("found 3/20").
sheet_steps, sheet_at(cfg, steps)
    The trial length and the telling iteration of the task's row in the figure of tasks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from pydantic import BaseModel, ConfigDict

from swarmcomm.comm.base import Graph
from swarmcomm.config import TrialConfig
from swarmcomm.errors import ConfigError
from swarmcomm.glyphs import Glyph
from swarmcomm.kernels.pull import pull_batch, pull_point
from swarmcomm.metrics.base import COMMON, Metric, metric_plugins
from swarmcomm.registry import Registry
from swarmcomm.world import place_disks, place_in_disk

__all__ = ["Task", "TaskState", "NoParams", "TASKS", "COMBINE", "TaskRegistry", "register",
           "get_task", "names", "known_tasks", "metric_catalog", "task_metrics", "check_primary",
           "describe_metric", "start_swarm", "check_disks_fit", "PLACEMENT_COVER"]


class NoParams(BaseModel):
    """A task without factors."""

    model_config = ConfigDict(extra="forbid", frozen=True)


@dataclass
class TaskState:
    """Per-batch arrays of a task. A task subclasses it with its own typed fields
    (``@dataclass(kw_only=True) class GoalState(TaskState): goal: np.ndarray ...``), their
    shapes documented, and returns one from ``init``.

    Attributes
    ----------
    pos : [B, N, 2] px, head : [B, N] rad
        Initial state of the agents.
    obstacles : [B, K, 3]
        Obstacle disks (x, y, radius).
    """

    pos: np.ndarray
    head: np.ndarray
    obstacles: np.ndarray


class Task:
    """Base class of tasks (see the module docstring for the hooks)."""

    name: ClassVar[str] = ""
    Params: ClassVar[type[BaseModel]] = NoParams
    default_steps: ClassVar[int] = 1000
    #: The task's own metrics, beside those of every trial (:data:`swarmcomm.metrics.base.COMMON`).
    metrics: ClassVar[tuple[Metric, ...]] = ()
    #: The metric its recommendation ranks models on (declared, with a direction).
    primary: ClassVar[str | None] = None
    description: ClassVar[str] = ""

    def init(self, cfg: TrialConfig, gens: list[np.random.Generator]) -> TaskState:
        raise NotImplementedError

    def check(self, cfg: TrialConfig) -> None:
        """Refuse a configuration ``init`` cannot build, with a :class:`ConfigError` naming
        the factor, before anything is allocated: task entities that do not fit the arena,
        more start groups than agents ... (:func:`swarmcomm.configure.make_config` calls it).
        Default: nothing to check."""
        return None

    def bodies(self, ts: TaskState) -> tuple[np.ndarray, np.ndarray] | None:
        return None

    def occluders(self, ts: TaskState) -> np.ndarray:
        return ts.obstacles

    def observe(self, ts: TaskState, t: int, pos: np.ndarray, head: np.ndarray,
                graph: Graph) -> None:
        return None

    def force(self, ts: TaskState, pos: np.ndarray, head: np.ndarray,
              graph: Graph) -> np.ndarray | None:
        return None

    def move(self, ts: TaskState, t: int) -> None:
        return None

    def finish(self, ts: TaskState, pos: np.ndarray, head: np.ndarray) -> dict[str, np.ndarray]:
        return {}

    def snapshot(self, ts: TaskState, b: int) -> dict[str, np.ndarray]:
        """Task entities of trial b for rendering (targets, goal, informed, predator, leader)."""
        return {}

    #: Trial length of the task's row in the figure of tasks (``swarmcomm figure tasks``).
    sheet_steps: ClassVar[int] = 250
    #: Position in reports and sheets (the study's order for its six tasks; ties by name).
    order: ClassVar[int] = 100
    #: The legend's name of the perceivable non-member body of ``bodies`` (the leader).
    body_name: ClassVar[str] = "body"

    def glyphs(self, snap: dict, config: TrialConfig) -> list[Glyph]:
        """The shapes that draw a snapshot's entities (default: none)."""
        return []

    def status(self, snap: dict, frame: Any) -> str:
        """A short note on the task's state for a picture's title (default: none)."""
        return ""

    def sheet_at(self, config: TrialConfig, steps: int) -> int:
        """The iteration shown in the figure of tasks: 40 % of the trial by default."""
        return min(int(round(0.4 * steps)), steps)


#: Joins the names of a combination of tasks, in the order they run (docs/model.md section 5.8).
COMBINE = "+"


class TaskRegistry(Registry[Task]):
    """The registry of tasks, which also knows every combination of them: registered tasks'
    names joined by ``+`` (``goal+avoid``) name their composite
    (:func:`swarmcomm.tasks.composite.combination`), built the first time it is looked up and
    kept. :meth:`names` lists the registered tasks; :meth:`combinations` the ones built."""

    def __init__(self, kind: str, package: str, group: str, field: str) -> None:
        super().__init__(kind, package, group, field)
        self._combined: dict[str, Task] = {}

    def get(self, name: str) -> Task:
        """The task called ``name``, a registered one or a combination; :class:`ConfigError`
        if there is none."""
        self._ensure_loaded()
        if name in self._items or not (isinstance(name, str) and COMBINE in name):
            return super().get(name)
        if name not in self._combined:
            from swarmcomm.tasks.composite import combination

            self._combined[name] = combination(name.split(COMBINE))()
        return self._combined[name]

    def __contains__(self, name: object) -> bool:
        try:
            self.get(name)  # type: ignore[arg-type]
        except ConfigError:
            return False
        return True

    def combinations(self) -> list[str]:
        """The combinations built so far, in the order they were first named."""
        return list(self._combined)

    def remove(self, name: str) -> None:
        """Forget a registered name and the combinations built with it."""
        super().remove(name)
        for combo in [c for c in self._combined if c == name or name in c.split(COMBINE)]:
            del self._combined[combo]


#: The one registry of tasks (built-ins, entry points ``swarmcomm.tasks``, any task registered
#: by hand, and the combinations of registered tasks).
TASKS: TaskRegistry = TaskRegistry("task", "swarmcomm.tasks", "swarmcomm.tasks", field="task")


def register(cls: type[Task]) -> type[Task]:
    """Class decorator: add a task to the registry under ``cls.name``."""
    return TASKS.register(cls)


def get_task(name: str) -> Task:
    """The registered task called ``name``, or the combination ``a+b`` of registered tasks;
    :class:`ConfigError` if there is none."""
    return TASKS.get(name)


def known_tasks(tasks: Any) -> list[str]:
    """The names among ``tasks`` that name a task (each once, in order). Naming a combination
    builds it, so that its metrics join :func:`metric_catalog` (a results table's tasks are
    named before it is analysed)."""
    return [t for t in dict.fromkeys(str(t) for t in tasks) if t in TASKS]


def names() -> list[str]:
    """Names of every registered task."""
    return TASKS.names()


def task_order(tasks: Any) -> list[str]:
    """Task names by ``Task.order`` then name (unregistered names last, by name)."""
    def key(name: str) -> tuple[int, str]:
        return (TASKS.get(name).order if name in TASKS else 10_000, name)

    return sorted({str(t) for t in tasks}, key=key)


def metric_catalog() -> dict[str, Metric]:
    """Every declared metric, name -> :class:`Metric`: each registered task's own metrics in
    the order of the tasks' names and declarations, those of the combinations built so far
    (``goal.PR``, :meth:`TaskRegistry.combinations`), then the metric plugins' (by name), then
    the graph metrics and order parameters of every trial (the first declaration of a name
    wins)."""
    out: dict[str, Metric] = {}
    for task in names() + TASKS.combinations():
        for m in get_task(task).metrics:
            out.setdefault(m.name, m)
    for plugin in metric_plugins():
        out.setdefault(plugin.name, plugin.declaration)
    for m in COMMON:
        out.setdefault(m.name, m)
    return out


def task_metrics(task: str) -> dict[str, Metric]:
    """The metrics a trial of ``task`` records, name -> :class:`Metric`: its own, the metric
    plugins that apply to it, and the graph metrics and order parameters."""
    spec = get_task(task)
    out = {m.name: m for m in spec.metrics}
    for plugin in metric_plugins(task):
        out.setdefault(plugin.name, plugin.declaration)
    for m in COMMON:
        out.setdefault(m.name, m)
    return out


def check_primary(task: str, metric: str) -> None:
    """:class:`ConfigError` unless ``metric`` is recorded for ``task`` and has a direction,
    so that it can rank models (a primary metric a campaign file chooses)."""
    recorded = task_metrics(task)
    m = recorded.get(metric)
    if m is None:
        _, dot, rest = metric.partition(".")
        if dot and rest in recorded:  # avoid.D: D is one of every trial's metrics
            raise ConfigError(f"'{metric}' is recorded once for the whole swarm: write '{rest}'",
                              field="primary")
        ranked = [n for n, x in recorded.items() if x.higher_is_better is not None]
        raise ConfigError(f"'{metric}' is not a metric of task '{task}' (choose from: "
                          f"{', '.join(ranked)})", field="primary")
    if m.higher_is_better is None:
        raise ConfigError(f"metric '{metric}' has no direction (higher or lower is better): it "
                          "cannot rank models", field="primary")


def describe_metric(name: str) -> str:
    """The definition of a declared metric, or "" for an unknown name."""
    m = metric_catalog().get(name)
    return m.definition if m is not None else ""


# ----------------------------------------------------------------------------- helpers
def random_headings(gen: np.random.Generator, n: int) -> np.ndarray:
    return gen.uniform(-math.pi, math.pi, n)


def start_swarm(cfg: TrialConfig, gen: np.random.Generator, center: tuple[float, float],
                keep: np.ndarray, n: int | None = None, radius: float | None = None) -> np.ndarray:
    """Agent positions [n, 2] in the start disk (sized for the swarm) around ``center``."""
    n = cfg.swarm.N if n is None else n
    radius = cfg.start_radius if radius is None else radius
    return place_in_disk(gen, n, center, radius, cfg.swarm.body_radius, keep)


def obstacles_for(cfg: TrialConfig, gen: np.random.Generator, n_o: int,
                  keep: np.ndarray) -> np.ndarray:
    """``n_o`` obstacles clear of ``keep`` disks and of the walls (so projection stays inside)."""
    a, s = cfg.arena, cfg.swarm
    return place_disks(gen, n_o, a.obstacle_radius, a.width, a.height, keep,
                       gap=4 * s.body_radius, wall_gap=cfg.wall_margin + 4 * s.body_radius)


def stack(rows: list[np.ndarray], width: int) -> np.ndarray:
    """Stack per-trial arrays into one [B, ...] float64 array (``width`` columns when empty)."""
    if not rows or rows[0].size == 0:
        return np.zeros((len(rows), 0, width))
    return np.ascontiguousarray(np.stack(rows), np.float64)


def pull(pos: np.ndarray, point: np.ndarray, weight: float, mask: np.ndarray | None = None,
         away: bool = False, out: np.ndarray | None = None) -> np.ndarray:
    """Force of ``weight`` toward (or ``away`` from) a point for the agents in ``mask``.

    pos [B, N, 2]; point [B, 2] or [B, N, 2]; mask [B, N] bool or None (all) -> [B, N, 2].
    Agents exactly at the point feel nothing (no NaN). Compiled
    (:func:`swarmcomm.kernels.pull.pull_batch`). ``out``, a C-contiguous float64 array
    [B, N, 2], receives the force and is returned (a task keeps one in its state, so that its
    force allocates nothing per iteration); by default a new array.
    """
    pos = np.ascontiguousarray(pos, np.float64)
    if out is None or out.shape != pos.shape or out.dtype != np.float64 or \
            not out.flags.c_contiguous or not out.flags.writeable:
        out = np.empty_like(pos)
    if (mask is None or (type(mask) is np.ndarray and mask.dtype == np.bool_
                         and mask.shape == pos.shape[:2] and mask.flags.c_contiguous)) and \
            type(point) is np.ndarray and point.shape == (pos.shape[0], 2):
        # One point per trial and a full boolean mask: straight to the kernel.
        pull_point(pos, np.ascontiguousarray(point, np.float64), float(weight),
                   _EVERY if mask is None else mask, bool(away), out)
        return out
    target = point[:, None, :] if point.ndim == 2 else point
    if target.shape[0] != pos.shape[0] or target.shape[1] not in (1, pos.shape[1]):
        target = np.broadcast_to(target, pos.shape)  # numpy's broadcasting (or its error)
    mask = None if mask is None else np.asarray(mask)
    boolean = mask is not None and mask.dtype == np.bool_
    # [B, 0] tells the kernel "every agent"; a non-boolean mask weighs the result below.
    kernel_mask = (np.ascontiguousarray(np.broadcast_to(mask, pos.shape[:2])) if boolean
                   else np.zeros((len(pos), 0), np.bool_))
    pull_batch(pos, np.ascontiguousarray(target, np.float64), float(weight), kernel_mask,
               bool(away), out)
    if mask is not None and not boolean:  # a weight per agent: f * mask, as numpy would
        out *= mask[..., None]
    return out


#: The kernels' "every agent" mask ([B, 0] of any B: the kernels read only its width).
_EVERY = np.zeros((1, 0), np.bool_)


#: Largest share of the arena that randomly placed, non-overlapping disks may cover: random
#: sequential placement jams near 55 %; below this it succeeds in a few rounds.
PLACEMENT_COVER = 0.3


def check_disks_fit(n: int, radius: float, width: float, height: float, what: str,
                    field: str) -> None:
    """:class:`ConfigError` naming ``field`` unless ``n`` disks of ``radius`` px (exclusion
    zones: centres at least ``2 * radius`` apart) fit at random in a ``width`` x ``height``
    px region, covering at most :data:`PLACEMENT_COVER` of it; refused at once, instead of
    after the placement's rounds over arrays of ``n`` candidates. ``what`` names the disks
    in the message ("N_t=20 targets at least detect_radius=10 px apart")."""
    if n <= 0:
        return
    area = max(width, 0.0) * max(height, 0.0)
    if area <= 0 or 2 * radius > min(width, height):
        raise ConfigError(f"{what} do not fit in the arena ({width:.4g} x {height:.4g} px "
                          "where they go)", field=field)
    cover = n * math.pi * radius ** 2
    if cover > PLACEMENT_COVER * area:
        raise ConfigError(f"{what} cannot be placed at random: they would cover "
                          f"{cover / area:.1%} of the {width:.4g} x {height:.4g} px where they "
                          f"go (at most {PLACEMENT_COVER:.0%})", field=field)


def inform_fraction(gen: np.random.Generator, n: int, fraction: float) -> np.ndarray:
    """Boolean mask [n] with round(fraction * n) agents (at least one) chosen at random."""
    k = min(n, max(1, int(round(fraction * n))))
    mask = np.zeros(n, bool)
    mask[gen.choice(n, size=k, replace=False)] = True
    return mask
