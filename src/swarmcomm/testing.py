"""Conformance checks for plugin authors, in the spirit of scikit-learn's ``check_estimator``.

Run them in your plugin's test suite::

    from swarmcomm.testing import check_comm_model, check_metric, check_task

    def test_my_model():
        check_comm_model(MyModel, reference=my_brute_force)   # reference is optional

    def test_my_task():
        check_task(MyTask)

    def test_my_metric():
        check_metric(MyMetric, reference=my_plain_function)   # reference is optional

Each raises :class:`AssertionError` with a message naming the class and what is wrong; it
returns None when the plugin conforms. The built-in models, tasks and metric plugins pass them in
swarmcomm's own test suite.
"""

from __future__ import annotations

import math
import tempfile
from collections.abc import Callable
from pathlib import Path

import numpy as np
from pydantic import BaseModel

from swarmcomm.comm.base import CommModel, CommParams, Graph, Scene
from swarmcomm.glyphs import Disk, Marker, Ring, Tint
from swarmcomm.metrics.base import COMMON, METRICS, Metric, TrialMetric, metric_plugins
from swarmcomm.tasks.base import Task

__all__ = ["check_comm_model", "check_task", "check_metric", "random_scene"]

#: A reference: (positions [M, 2], headings [M], n_agents, occluders [K, 3], params) ->
#: adjacency [n_agents, M] bool, A[i, j] = j in N_i.
Reference = Callable[[np.ndarray, np.ndarray, int, np.ndarray, CommParams], np.ndarray]

PARAMS = CommParams(d_met=40.0, n_top=5, d_vis=300.0, phi=2 * math.pi / 3, body_radius=3.0)


def _fail(cls: type, what: str) -> AssertionError:
    return AssertionError(f"{cls.__module__}.{cls.__qualname__}: {what}")


def random_scene(rng: np.random.Generator, batch: int, n_agents: int, n_bodies: int = 0,
                 n_occ: int = 0, side: float = 200.0) -> Scene:
    """A batch of random scenes: agents (and non-member bodies) not overlapping by much,
    random headings, a few occluding disks. Positions in [0, side]^2 px."""
    m = n_agents + n_bodies
    pos = rng.uniform(0.0, side, (batch, m, 2))
    head = rng.uniform(-math.pi, math.pi, (batch, m))
    occ = np.column_stack([rng.uniform(0, side, batch * n_occ), rng.uniform(0, side, batch * n_occ),
                           rng.uniform(3.0, 15.0, batch * n_occ)]).reshape(batch, n_occ, 3)
    return Scene(pos=pos, head=head, n_agents=n_agents, occ=np.ascontiguousarray(occ))


def _rows(graph: Graph, b: int) -> list[list[int]]:
    ip = graph.indptr[b]
    return [graph.indices[b, ip[i]:ip[i + 1]].tolist() for i in range(graph.n_agents)]


def _compute(model: CommModel, scene: Scene, params: CommParams) -> Graph:
    graph = Graph(scene.pos.shape[0], scene.n_agents, scene.pos.shape[1])
    model.compute(scene, params, graph)
    return graph


def _subscene(scene: Scene, b: int) -> Scene:
    return Scene(pos=scene.pos[b:b + 1].copy(), head=scene.head[b:b + 1].copy(),
                 n_agents=scene.n_agents, occ=scene.occ[b:b + 1].copy())


def check_comm_model(cls: type[CommModel], reference: Reference | None = None, *,
                     params: CommParams = PARAMS, seed: int = 0) -> None:
    """Check a communication model against the contract of :class:`CommModel`.

    Checks, on random scenes (N = 0, 1, 2, 7, 40 agents, with and without a non-member body
    and occluders): a name and a tuple of parameter names; a valid graph (one row per agent,
    node indices in range, no self-link, no repeated link); the same graph on a second call
    (determinism); the same graph for a trial alone as in a batch (batch independence); and,
    when ``reference`` is given, the same neighbour sets as the reference.
    """
    if not isinstance(cls, type) or not issubclass(cls, CommModel):
        raise AssertionError(f"{cls!r} is not a subclass of swarmcomm.comm.CommModel")
    if not isinstance(cls.name, str) or not cls.name:
        raise _fail(cls, "has no name (a non-empty str class attribute)")
    if not isinstance(cls.params, tuple) or not all(isinstance(p, str) for p in cls.params):
        raise _fail(cls, f"params must be a tuple of field names, got {cls.params!r}")
    model = cls()
    rng = np.random.default_rng(seed)
    for n, bodies, occ in [(0, 0, 0), (1, 0, 0), (2, 0, 1), (7, 1, 2), (40, 0, 3), (40, 1, 0)]:
        scene = random_scene(rng, 3, n, bodies, occ)
        graph = _compute(model, scene, params)
        m = scene.pos.shape[1]
        for b in range(3):
            ip = graph.indptr[b]
            if ip[0] != 0 or (np.diff(ip) < 0).any():
                raise _fail(cls, f"indptr of trial {b} is not a valid CSR row pointer (N={n})")
            for i, row in enumerate(_rows(graph, b)):
                if any(j < 0 or j >= m for j in row):
                    raise _fail(cls, f"agent {i} links to a node outside [0, {m}) (N={n})")
                if i in row:
                    raise _fail(cls, f"agent {i} links to itself (N={n})")
                if len(set(row)) != len(row):
                    raise _fail(cls, f"agent {i} lists a neighbour twice (N={n})")
        again = _compute(model, scene, params)
        if [_rows(graph, b) for b in range(3)] != [_rows(again, b) for b in range(3)]:
            raise _fail(cls, f"not deterministic: two calls on the same scene gave different "
                        f"graphs (N={n})")
        for b in range(3):
            alone = _compute(model, _subscene(scene, b), params)
            if _rows(alone, 0) != _rows(graph, b):
                raise _fail(cls, f"trial {b} alone gives another graph than in its batch (N={n})")
            if reference is not None:
                want = np.asarray(reference(scene.pos[b], scene.head[b], n, scene.occ[b],
                                            params), bool)
                got = np.zeros((n, m), bool)
                for i, row in enumerate(_rows(graph, b)):
                    got[i, row] = True
                if want.shape != got.shape or (want != got).any():
                    bad = np.argwhere(want != got) if want.shape == got.shape else []
                    raise _fail(cls, f"differs from the reference (N={n}, trial {b}, first "
                                f"differing links {[tuple(x) for x in bad[:3]]})")


def check_task(cls: type[Task], *, model: str = "metric", N: int = 16, steps: int = 12) -> None:
    """Check a task against the contract of :class:`Task`.

    Checks its declarations (name, ``Params`` a pydantic model, ``default_steps``, ``metrics``
    as :class:`~swarmcomm.metrics.base.Metric` with distinct names, a ``primary`` among them
    with a direction); then, on short trials: finite initial state inside the arena, every
    metric ``finish`` returns is declared and every declared one is returned, the same numbers
    on a second run (determinism) and for a trial alone as in a batch (batch independence),
    that ``glyphs`` returns drawable shapes and ``status`` a str, and that a recorded frame
    renders to a PNG. The task must be registered.
    """
    from swarmcomm.configure import make_config
    from swarmcomm.render import render
    from swarmcomm.simulate import simulate_batch
    from swarmcomm.tasks.base import TASKS

    if not isinstance(cls, type) or not issubclass(cls, Task):
        raise AssertionError(f"{cls!r} is not a subclass of swarmcomm.tasks.Task")
    if not isinstance(cls.name, str) or not cls.name:
        raise _fail(cls, "has no name (a non-empty str class attribute)")
    if cls.name not in TASKS or type(TASKS.get(cls.name)) is not cls:
        raise _fail(cls, f"is not the registered task {cls.name!r} (decorate it with "
                    "@swarmcomm.tasks.register)")
    if not (isinstance(cls.Params, type) and issubclass(cls.Params, BaseModel)):
        raise _fail(cls, "Params must be a pydantic BaseModel subclass")
    if not isinstance(cls.default_steps, int) or cls.default_steps < 1:
        raise _fail(cls, f"default_steps must be a positive int, got {cls.default_steps!r}")
    if not all(isinstance(m, Metric) for m in cls.metrics):
        raise _fail(cls, "metrics must be a tuple of swarmcomm.metrics.base.Metric")
    own = [m.name for m in cls.metrics]
    common = {m.name for m in COMMON} | {m.name for m in metric_plugins()}
    if len(set(own)) != len(own) or set(own) & common:
        raise _fail(cls, f"metric names must be distinct and not those of every trial "
                    f"({sorted(common)}), got {own}")
    if cls.primary is not None:
        declared = {m.name: m for m in (*cls.metrics, *COMMON)} | {
            m.name: m.declaration for m in metric_plugins(cls.name)}
        if cls.primary not in declared:
            raise _fail(cls, f"primary metric {cls.primary!r} is not declared in metrics")
        if declared[cls.primary].higher_is_better is None:
            raise _fail(cls, f"primary metric {cls.primary!r} has no direction "
                        "(higher_is_better)")
    cfg = make_config(cls.name, model=model, N=N, steps=steps)
    seeds = [11, 12, 13]
    batch = simulate_batch(cfg, seeds, record=[0, steps])
    for r in batch:
        p = r.frames[0].pos
        a = cfg.arena
        if not np.isfinite(p).all() or (p < 0).any() or (p[:, 0] > a.width).any() or (
                p[:, 1] > a.height).any():
            raise _fail(cls, "init placed agents outside the arena or at non-finite positions")
        extra = set(r.metrics) - set(own) - common
        if extra:
            raise _fail(cls, f"finish returns undeclared metric(s) {sorted(extra)}: declare "
                        "them in metrics")
        missing = set(own) - set(r.metrics)
        if missing:
            raise _fail(cls, f"declares metric(s) {sorted(missing)} that finish never returns")
    again = simulate_batch(cfg, seeds)
    for a_, b_ in zip(batch, again, strict=True):
        if not _same(a_.metrics, b_.metrics):
            raise _fail(cls, "not deterministic: the same seed gave other metrics")
    alone = simulate_batch(cfg, seeds[1:2])[0]
    if not _same(alone.metrics, batch[1].metrics):
        raise _fail(cls, "a trial alone gives other metrics than in its batch (per-trial state "
                    "must not depend on the batch)")
    frame = batch[0].frames[-1]
    shapes = TASKS.get(cls.name).glyphs(frame.task, cfg)
    if not isinstance(shapes, list) or not all(
            isinstance(g, Disk | Ring | Marker | Tint) for g in shapes):
        raise _fail(cls, "glyphs must return a list of swarmcomm.glyphs shapes (Disk, Ring, "
                    "Marker, Tint)")
    if not isinstance(TASKS.get(cls.name).status(frame.task, frame), str):
        raise _fail(cls, "status must return a str")
    with tempfile.TemporaryDirectory() as tmp:
        out = render(batch[0], Path(tmp) / "frame.png", at=steps)
        if not out.exists() or out.stat().st_size == 0:
            raise _fail(cls, "a recorded frame did not render")


def _same(a: dict[str, float], b: dict[str, float]) -> bool:
    return a.keys() == b.keys() and all(
        (x == y) or (math.isnan(x) and math.isnan(y)) for x, y in ((a[k], b[k]) for k in a))


#: A metric reference: (final positions [N, 2], final headings [N], the trial's recorded
#: frames) -> the metric's value, computed the plain way.
MetricReference = Callable[[np.ndarray, np.ndarray, list], float]


def check_metric(cls: type[TrialMetric], reference: MetricReference | None = None, *,
                 task: str | None = None, model: str = "metric", N: int = 16,
                 steps: int = 12) -> None:
    """Check a metric plugin against the contract of :class:`~swarmcomm.metrics.base.TrialMetric`.

    Checks its declaration (a registered name not used by another metric, a definition, a
    unit, a direction of True, False or None, ``tasks`` naming registered tasks); then, on
    short trials of ``task`` (default: its first task, else ``flock``): a finite value per
    trial, the same numbers on a second run (determinism) and for a trial alone as in a batch
    (batch independence), and, with ``reference``, agreement with the author's plain
    computation from the final state and every recorded frame (to 1e-9, relative).
    """
    from swarmcomm.configure import make_config
    from swarmcomm.simulate import simulate_batch
    from swarmcomm.tasks.base import TASKS, metric_catalog

    if not isinstance(cls, type) or not issubclass(cls, TrialMetric):
        raise AssertionError(f"{cls!r} is not a subclass of swarmcomm.metrics.TrialMetric")
    if not isinstance(cls.name, str) or not cls.name:
        raise _fail(cls, "has no name (a non-empty str class attribute)")
    if cls.name not in METRICS or type(METRICS.get(cls.name)) is not cls:
        raise _fail(cls, f"is not the registered metric {cls.name!r} (decorate it with "
                    "@swarmcomm.metrics.register_metric)")
    if metric_catalog().get(cls.name) != METRICS.get(cls.name).declaration:
        raise _fail(cls, f"the name {cls.name!r} is already declared by a task or the graph "
                    "metrics")
    if not isinstance(cls.definition, str) or not cls.definition:
        raise _fail(cls, "has no definition (one sentence)")
    if not isinstance(cls.unit, str):
        raise _fail(cls, f"unit must be a str, got {cls.unit!r}")
    if cls.higher_is_better not in (True, False, None):
        raise _fail(cls, f"higher_is_better must be True, False or None, got "
                    f"{cls.higher_is_better!r}")
    if not isinstance(cls.tasks, tuple) or any(t not in TASKS for t in cls.tasks):
        raise _fail(cls, f"tasks must be a tuple of registered task names, got {cls.tasks!r}")
    task = task or (cls.tasks[0] if cls.tasks else "flock")
    cfg = make_config(task, model=model, N=N, steps=steps)
    seeds = [21, 22, 23]
    frames = list(range(steps + 1))
    batch = simulate_batch(cfg, seeds, record=frames if reference is not None else None)
    values = [r.metrics.get(cls.name) for r in batch]
    if any(v is None for v in values):
        raise _fail(cls, f"is not recorded for task {task!r}")
    if not all(math.isfinite(v) for v in values):
        raise _fail(cls, f"finish returned non-finite values {values}")
    again = simulate_batch(cfg, seeds)
    if [r.metrics[cls.name] for r in again] != values:
        raise _fail(cls, "not deterministic: the same seeds gave other values")
    alone = simulate_batch(cfg, seeds[1:2])[0].metrics[cls.name]
    if alone != values[1]:
        raise _fail(cls, "a trial alone gives another value than in its batch (state must be "
                    "per trial)")
    if reference is not None:
        for r, v in zip(batch, values, strict=True):
            want = float(reference(r.pos, r.head, r.frames))
            if not math.isclose(v, want, rel_tol=1e-9, abs_tol=1e-12):
                raise _fail(cls, f"differs from the reference: {v!r} != {want!r}")
