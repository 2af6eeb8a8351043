"""Task combinations (docs/model.md section 5.8): several tasks run on one swarm, through their hooks.

A combination is named by its components joined with ``+``, in the order they run:
``goal+avoid``. The task registry (:data:`swarmcomm.tasks.base.TASKS`) builds it with
:func:`combination` the first time the name is looked up, so the name works wherever a task's
does (``simulate``, ``make_config``, ``swarmcomm simulate goal+avoid``, campaign files, the
analysis). A plugin may also register a combination under a name of its own:
``register(combination(["goal", "avoid"], name="hunt"))``.

Every component is an unchanged task; the composite only routes the step loop's hooks to them:

- start: the first component's agents (positions and headings). Every component's ``init``
  runs, in the listed order, on the trial's generator, so the first draws what it draws alone;
  a later component places its entities as if the swarm started where its own ``init`` puts
  it, and its agents are discarded;
- entities: obstacles, occluders and bodies are the union, concatenated in the listed order. A
  component sees the neighbour graph with its own bodies at node indices n, n + 1, ... and no
  link to another component's bodies;
- force: the sum over components of ``<component>.weight`` x its force (default 1; a weight of
  0 drops it);
- events: ``observe`` and ``move`` run component by component, in the listed order;
- metrics: each component's own under ``<component>.<metric>`` (``goal.PR``); the metrics of
  every trial (graph metrics, order parameters, metric plugins such as D) once, unprefixed;
- factors: a component's factor keeps its flat name where no other component has that name and
  is ``<component>.<name>`` where several do (``goal.N_o`` and ``targets.N_o`` in
  ``goal+targets``); each factor has exactly one spelling.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from copy import copy
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numba import njit
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    PrivateAttr,
    ValidationError,
    create_model,
    model_validator,
)

from swarmcomm.comm.base import Graph
from swarmcomm.config import TrialConfig
from swarmcomm.errors import ConfigError
from swarmcomm.glyphs import Glyph
from swarmcomm.metrics.base import Metric
from swarmcomm.tasks.base import COMBINE, TASKS, Task, TaskState

__all__ = ["Composite", "CompositeParams", "CompositeState", "combination", "own_links"]

#: Largest weight of a component's force (a weight multiplies a force of at most a few units).
MAX_WEIGHT = 1e6


class CompositeParams(BaseModel):
    """The factors of a combination: every component's, under their flat names, and a weight per
    component. Subclasses are built by :func:`combination`; ``part`` gives a component's own
    ``Params``, validated by that task's model."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    #: Per component, in the listed order: (name, its Params model, ((factor, flat name), ...)).
    layout: ClassVar[tuple[tuple[str, type[BaseModel], tuple[tuple[str, str], ...]], ...]] = ()
    _parts: dict[str, BaseModel] = PrivateAttr(default_factory=dict)

    @model_validator(mode="after")
    def _components(self) -> CompositeParams:
        # The component's own model checks what its fields alone cannot (cross-field rules).
        for comp, params, names in self.layout:
            try:
                self._parts[comp] = params(**{f: getattr(self, flat) for f, flat in names})
            except ValidationError as err:
                raise ValueError(f"{comp}: {err.errors()[0].get('msg', err)}") from None
        return self

    def part(self, comp: str) -> BaseModel:
        """The ``Params`` of component ``comp``."""
        return self._parts[comp]

    def weight(self, comp: str) -> float:
        """The weight of component ``comp``'s force."""
        return float(getattr(self, f"{comp}.weight"))

    @classmethod
    def hint(cls, name: str) -> str:
        """How a name that is not a field is written here ("" when it is no component's)."""
        comp, dot, factor = name.partition(".")
        for c, _, names in cls.layout:
            if dot and c == comp:
                flat = dict(names).get(factor)
                if flat is not None:
                    return f": {comp}'s factor {factor} is written '{flat}' (no other component has it)"
        owners = [(c, dict(names)[name]) for c, _, names in cls.layout if name in dict(names)]
        if len(owners) > 1:
            return (f": several components have it ({', '.join(c for c, _ in owners)}); write "
                    f"{' or '.join(repr(flat) for _, flat in owners)}")
        return ""


@dataclass(kw_only=True)
class CompositeState(TaskState):
    """The components' states and how their bodies sit in the graph.

    parts : list of TaskState, one per component; sizes : bodies per component (nodes n + offset
    ... of the graph, in the listed order); weights : per component; views : the graph each
    component saw at the last ``observe`` (None until then); fresh : ``force`` may reuse them.
    """

    parts: list[TaskState]
    sizes: list[int]
    weights: list[float]
    views: list[Graph | None]
    fresh: bool = False


@njit(cache=True)
def own_links(indptr, indices, n, lo, hi, out_indptr, out_indices):
    """Keep the links to agents (j < n) and to nodes lo <= j < hi, renumbered n + j - lo.

    indptr [B, n + 1], indices [B, C] (CSR rows of the agents); out_indptr [B, n + 1],
    out_indices [B, >= C] receive the component's graph.
    """
    for b in range(indptr.shape[0]):
        k = 0
        out_indptr[b, 0] = 0
        for i in range(n):
            for s in range(indptr[b, i], indptr[b, i + 1]):
                j = indices[b, s]
                if j < n:
                    out_indices[b, k] = j
                    k += 1
                elif lo <= j < hi:
                    out_indices[b, k] = n + j - lo
                    k += 1
            out_indptr[b, i + 1] = k


class Composite(Task):
    """Base of task combinations (see the module docstring); :func:`combination` builds them."""

    #: The component tasks' names and instances, in the order their hooks run.
    components: ClassVar[tuple[str, ...]] = ()
    tasks: ClassVar[tuple[Task, ...]] = ()
    order = 1000  # after the single tasks in reports

    def configs(self, cfg: TrialConfig) -> list[TrialConfig]:
        """Each component's configuration: the trial's, with the component's own factors and
        the trial's length. :class:`ConfigError` names a component the configuration does not
        fit (its obstacles cannot be placed, ...)."""
        out = []
        for comp in self.components:
            try:
                sub = TrialConfig(task=comp, params=cfg.params.part(comp), arena=cfg.arena,
                                  swarm=cfg.swarm, zones=cfg.zones, comm=cfg.comm, run=cfg.run)
            except ValidationError as err:
                msg = err.errors()[0].get("msg", str(err)).removeprefix("Value error, ")
                raise ConfigError(f"component {comp} of {self.name}: {msg}", field="task") from None
            sub._default_steps = cfg.steps
            out.append(sub)
        return out

    def check(self, cfg: TrialConfig) -> None:
        """Each component's configuration must hold and fit (:meth:`Task.check`)."""
        for task, sub in zip(self.tasks, self.configs(cfg), strict=True):
            try:
                task.check(sub)
            except ConfigError as err:
                raise ConfigError(f"component {task.name} of {self.name}: {err}",
                                  field=err.field) from None

    def init(self, cfg: TrialConfig, gens: list[np.random.Generator]) -> TaskState:
        parts = [t.init(c, gens) for t, c in zip(self.tasks, self.configs(cfg), strict=True)]
        b = len(gens)
        sizes = []
        for t, p in zip(self.tasks, parts, strict=True):
            bodies = t.bodies(p)
            sizes.append(0 if bodies is None else int(np.asarray(bodies[0]).shape[1]))
        obstacles = np.concatenate(
            [np.asarray(p.obstacles, np.float64).reshape(b, -1, 3) for p in parts], axis=1)
        return CompositeState(pos=parts[0].pos, head=parts[0].head,
                              obstacles=np.ascontiguousarray(obstacles), parts=parts, sizes=sizes,
                              weights=[cfg.params.weight(c) for c in self.components],
                              views=[None] * len(parts))

    def bodies(self, ts):
        if not sum(ts.sizes):
            return None
        got = [t.bodies(p) for t, p, k in zip(self.tasks, ts.parts, ts.sizes, strict=True) if k]
        if len(got) == 1:  # one component has bodies: its own arrays, not a copy
            return np.asarray(got[0][0], np.float64), np.asarray(got[0][1], np.float64)
        return (np.concatenate([np.asarray(g[0], np.float64) for g in got], axis=1),
                np.concatenate([np.asarray(g[1], np.float64) for g in got], axis=1))

    def occluders(self, ts):
        b = len(ts.pos)
        occ = [np.asarray(t.occluders(p), np.float64).reshape(b, -1, 3)
               for t, p in zip(self.tasks, ts.parts, strict=True)]
        some = [o for o in occ if o.shape[1]]
        if len(some) <= 1:  # at most one component has any: its own array, not a copy
            return some[0] if some else occ[0]
        return np.concatenate(some, axis=1)

    def _graphs(self, ts: CompositeState, graph: Graph) -> list[Graph]:
        """The graph each component sees: its own bodies only, numbered from n."""
        total = sum(ts.sizes)
        n = graph.n_agents
        lo = n
        for k, size in enumerate(ts.sizes):
            if size == total:  # no bodies, or the only component with any: already at n ...
                ts.views[k] = graph
            else:
                view = ts.views[k]
                if view is None or view.indices.shape[1] < graph.indices.shape[1]:
                    view = Graph(graph.batch, n, n + size, cap=graph.indices.shape[1])
                own_links(graph.indptr, graph.indices, n, lo, lo + size, view.indptr,
                          view.indices)
                view.nnz[:] = view.indptr[:, -1]
                ts.views[k] = view
            lo += size
        return list(ts.views)

    def observe(self, ts, t, pos, head, graph):
        views = self._graphs(ts, graph)
        for task, part, g in zip(self.tasks, ts.parts, views, strict=True):
            task.observe(part, t, pos, head, g)
        ts.fresh = True

    def force(self, ts, pos, head, graph):
        views = ts.views if ts.fresh else self._graphs(ts, graph)
        ts.fresh = False
        total = None
        for task, part, g, w in zip(self.tasks, ts.parts, views, ts.weights, strict=True):
            f = task.force(part, pos, head, g)  # called at weight 0 too: a task may keep state
            if f is None or w == 0:
                continue
            term = f if w == 1 else w * np.asarray(f)
            total = term if total is None else total + term
        return total

    def move(self, ts, t):
        for task, part in zip(self.tasks, ts.parts, strict=True):
            task.move(part, t)

    def finish(self, ts, pos, head):
        return {f"{c}.{k}": v
                for c, task, part in zip(self.components, self.tasks, ts.parts, strict=True)
                for k, v in task.finish(part, pos, head).items()}

    def snapshot(self, ts, b):
        return {c: task.snapshot(part, b)
                for c, task, part in zip(self.components, self.tasks, ts.parts, strict=True)}

    def glyphs(self, snap, config) -> list[Glyph]:
        out: list[Glyph] = []
        for c, task, sub in zip(self.components, self.tasks, self.configs(config), strict=True):
            if snap.get(c):
                out += task.glyphs(snap[c], sub)
        return out

    def status(self, snap, frame) -> str:
        notes = [task.status(snap[c], frame) for c, task in zip(self.components, self.tasks,
                                                                 strict=True) if snap.get(c)]
        return ", ".join(n for n in notes if n)

    def sheet_at(self, config, steps):
        return self.tasks[0].sheet_at(self.configs(config)[0], steps)


def _params(label: str, comps: Sequence[str], tasks: Sequence[Task]) -> type[CompositeParams]:
    """The combination's Params: each component's factors (prefixed where names are shared)
    and its weight."""
    counts = Counter(f for t in tasks for f in t.Params.model_fields)
    fields: dict[str, Any] = {}
    layout = []
    for comp, task in zip(comps, tasks, strict=True):
        if "weight" in task.Params.model_fields:
            raise ConfigError(f"task {comp} has a factor named 'weight', the name of a "
                              f"component's weight in a combination: it cannot be combined",
                              field="task")
        names = []
        for f, info in task.Params.model_fields.items():
            flat = f if counts[f] == 1 else f"{comp}.{f}"
            fields[flat] = (info.annotation, copy(info))
            names.append((f, flat))
        fields[f"{comp}.weight"] = (float, Field(
            1.0, ge=0, le=MAX_WEIGHT, description=f"weight of {comp}'s task force in the sum of "
            "the components' forces (docs/model.md section 5.8: 1; 0 drops it)"))
        layout.append((comp, task.Params, tuple(names)))
    model = create_model(f"Params[{label}]", __base__=CompositeParams, **fields)
    model.layout = tuple(layout)
    return model


def _primary(comps: Sequence[str], tasks: Sequence[Task]) -> str | None:
    """The first component's primary metric that exists, under the name it is recorded as."""
    for comp, task in zip(comps, tasks, strict=True):
        if task.primary is not None:
            own = {m.name for m in task.metrics}
            return f"{comp}.{task.primary}" if task.primary in own else task.primary
    return None


def combination(components: Sequence[str], name: str | None = None) -> type[Composite]:
    """The task that runs registered tasks on one swarm (docs/model.md section 5.8).

    Parameters
    ----------
    components : sequence of str
        At least two distinct registered tasks, in the order their hooks run; the first gives
        the swarm's start, the trial length and (by default) the primary metric.
    name : str, optional
        The task's name; default the components joined by ``+`` (``goal+avoid``).

    Returns
    -------
    type[Composite]
        A new subclass (not registered: :data:`~swarmcomm.tasks.base.TASKS` keeps the ones it
        builds for ``+`` names; register a named one with ``@register`` or ``register(cls)``).

    Raises
    ------
    ConfigError
        Fewer than two components, a repeated one, an unknown task or a component that is a
        combination itself.
    """
    comps = tuple(components)
    label = name or COMBINE.join(comps)
    if len(comps) < 2:
        raise ConfigError(f"task '{label}': a combination names at least two tasks joined by "
                          f"'{COMBINE}' (goal{COMBINE}avoid)", field="task")
    if len(set(comps)) != len(comps):
        raise ConfigError(f"task '{label}': a task appears twice in the combination",
                          field="task")
    tasks = []
    for comp in comps:
        try:
            task = TASKS.get(comp)
        except ConfigError as err:
            raise ConfigError(f"in the combination '{label}': {err}", field="task") from None
        if isinstance(task, Composite):
            raise ConfigError(f"in the combination '{label}': '{comp}' is a combination itself; "
                              "list its components instead", field="task")
        tasks.append(task)
    metrics = tuple(Metric(f"{c}.{m.name}", f"{c}: {m.definition}", m.unit, m.higher_is_better,
                           m.diagnostic, title=m.title, censored=m.censored)
                    for c, t in zip(comps, tasks, strict=True) for m in t.metrics)
    bodied = [t.body_name for t in tasks if type(t).bodies is not Task.bodies]
    attrs = {
        "name": label, "components": comps, "tasks": tuple(tasks),
        "Params": _params(label, comps, tasks), "metrics": metrics,
        "primary": _primary(comps, tasks), "default_steps": tasks[0].default_steps,
        "sheet_steps": tasks[0].sheet_steps,
        "description": f"{', then '.join(comps)} on one swarm: "
                       + "; ".join(t.description for t in tasks),
        "body_name": " or ".join(dict.fromkeys(bodied)) or Task.body_name,
        "__module__": __name__, "__doc__": f"The combination {label} (docs/model.md section 5.8).",
    }
    return type(f"Composite[{label}]", (Composite,), attrs)
