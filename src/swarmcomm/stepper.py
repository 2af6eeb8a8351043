"""A batch of trials advanced one iteration at a time: the step of every simulation.

:class:`Stepper` holds the state of B trials of one configuration (every array ``[B, N, ...]``).
Its :meth:`Stepper.sense`, :meth:`Stepper.step` and :meth:`Stepper.run` are the one definition
of an iteration: :func:`swarmcomm.simulate.simulate_batch`, the reinforcement-learning
environment (:mod:`swarmcomm.env`) and the viewer's recorder (:mod:`swarmcomm.view.record`)
all call them, with a hook where they record. Order of one iteration t (all from the state at
t, synchronous; docs/model.md section 4.5):

1. :meth:`Stepper.communicate`: neighbour graph N_i(t) from the communication model, then link
   faults; a recorder's hook sees the state and graph here;
2. :meth:`Stepper.measure`: graph metrics of the iteration (every ``metric_stride``
   iterations);
3. :meth:`Stepper.events`: task events (discovery, information spread, stickiness ...), then
   the metric plugins' ``observe`` (:class:`swarmcomm.metrics.base.TrialMetric`);
4. :meth:`Stepper.advance`: task force, swarming, environment, noise, turn limit, motion ->
   state at t + 1; motion of task entities (predator, leader); contact: overlapping bodies
   are separated (rigid bodies, docs/model.md section 2).

Steps 1-3 are :meth:`Stepper.sense`; :meth:`Stepper.step` is step 4 of t then 1-3 of t + 1
(a learner chooses its controls between the two halves).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from swarmcomm.comm.base import CommParams, Graph, Scene, get_model
from swarmcomm.config import TrialConfig
from swarmcomm.errors import ConfigError
from swarmcomm.kernels.contact import ContactCache, resolve_batch
from swarmcomm.kernels.dynamics import (
    TURN,
    WEIGHT,
    advance_batch,
    advance_steered,
    heading_vectors,
    motion_of,
)
from swarmcomm.kernels.neighbors import drop_links
from swarmcomm.kernels.radio import radio_links
from swarmcomm.kernels.rng import trial_generator, trial_key
from swarmcomm.metrics.base import metric_plugins
from swarmcomm.metrics.series import record_series
from swarmcomm.tasks.base import get_task

__all__ = ["Stepper", "Frame", "SERIES", "CONTACT_TOL", "comm_params", "solid_disks",
           "seed_sequence", "memory_estimate", "check_batch_memory"]

#: Per-iteration graph series recorded for every task (averaged into the metric of that name).
SERIES = ("NCC", "SCC", "I", "DEG", "POL", "MIL")

#: Overlap depth accepted as contact, px (docs/model.md section 2).
CONTACT_TOL = 1e-6


@dataclass
class Frame:
    """A recorded iteration of one trial (for rendering)."""

    t: int
    pos: np.ndarray  # [N, 2]
    head: np.ndarray  # [N]
    edges: np.ndarray  # [E, 2] (i, j): j in N_i
    bodies: np.ndarray | None  # [E, 2] non-member node positions
    occluders: np.ndarray  # [K, 3]
    task: dict[str, Any] = field(default_factory=dict)
    obstacles: np.ndarray | None = None  # [K, 3] the obstacles alone (drawn grey)


def seed_sequence(seed: int | np.random.SeedSequence) -> np.random.SeedSequence:
    """A trial's SeedSequence (an int seed is its entropy)."""
    if isinstance(seed, np.random.SeedSequence):
        return seed
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise ConfigError(f"seed must be a non-negative integer, got {seed!r}", field="seed")
    return np.random.SeedSequence(int(seed))


#: Bytes per agent and trial of the step's arrays (state, graph, contact, task state), generous.
_AGENT_BYTES = 512
#: Bytes per iteration and trial of per-step arrays (a task's pre-drawn noise, the leader's).
_STEP_BYTES = 8
#: Bytes per recorded series row and trial (six float64 series).
_ROW_BYTES = 8 * len(SERIES)
#: Bytes per agent of a recorded frame (position, heading, its links at a typical degree).
_FRAME_BYTES = 200


def memory_estimate(cfg: TrialConfig, batch: int, frames: int = 0) -> tuple[int, str]:
    """Bytes a batch of ``batch`` trials of ``cfg`` needs, recording ``frames`` iterations,
    and the field that contributes most (``N``, ``steps`` or ``record``).

    An upper estimate of what :class:`Stepper` and :func:`~swarmcomm.simulate.simulate_batch`
    allocate (the neighbour graph's buffer grows with the links and is checked as it grows,
    :meth:`swarmcomm.comm.base.Graph.fill`).
    """
    n, steps = cfg.swarm.N, cfg.steps
    rows = -(-steps // cfg.run.metric_stride)
    parts = {"N": batch * n * _AGENT_BYTES, "steps": batch * (steps * _STEP_BYTES
                                                                + rows * _ROW_BYTES),
             "record": batch * frames * n * _FRAME_BYTES}
    # The dispersion metric D holds every pairwise distance of one trial at a time.
    parts["N"] += 8 * (n * (n - 1) // 2)
    return sum(parts.values()), max(parts, key=lambda k: parts[k])


def check_batch_memory(cfg: TrialConfig, batch: int, frames: int = 0, copies: int = 1) -> None:
    """:class:`ConfigError` when ``copies`` batches of ``batch`` trials of ``cfg`` (one per
    worker process), recording ``frames`` iterations, would not fit the memory available
    (:func:`swarmcomm.bounds.check_memory`), before anything is allocated."""
    from swarmcomm.bounds import check_memory

    need, field = memory_estimate(cfg, batch, frames)
    hint = {"N": "lower N", "steps": "lower steps (or raise metric_stride)",
            "record": "record fewer iterations (--save records every one: lower steps)"}[field]
    if batch > 1 or copies > 1:
        hint += ", the batch size or the number of workers"
    what = (f"{copies} x " if copies > 1 else "") + (
        f"a batch of {batch} trials" if batch > 1 else "a trial") + \
        f" of {cfg.task} with N={cfg.swarm.N}, steps={cfg.steps}" + \
        (f", recording {frames} iterations" if frames else "")
    check_memory(copies * need, what, field, hint)


def comm_params(cfg: TrialConfig) -> CommParams:
    """The communication model's parameters of a configuration (d_top None means d_met)."""
    c = cfg.comm
    return CommParams(d_met=cfg.d_met, n_top=c.n_top, d_vis=cfg.d_vis, phi=c.phi,
                      body_radius=cfg.swarm.body_radius,
                      d_top=cfg.d_met if c.d_top is None else c.d_top, hybrid_a=c.hybrid_a,
                      hybrid_b=c.hybrid_b, hybrid_frac=c.hybrid_frac)


def solid_disks(task, ts, body_radius: float) -> np.ndarray:
    """Disks that agents cannot enter and that do not yield: the task's occluders (obstacles,
    predator) and its bodies (the leader, agent-sized). -> [B, K, 3] (x, y, radius)."""
    occ = np.asarray(task.occluders(ts), np.float64)
    bodies = task.bodies(ts)
    if bodies is None:
        return np.ascontiguousarray(occ)
    xy = np.asarray(bodies[0], np.float64)
    disks = np.concatenate([xy, np.full(xy.shape[:2] + (1,), body_radius)], axis=2)
    return np.ascontiguousarray(np.concatenate([occ.reshape(len(xy), -1, 3), disks], axis=1))


class Stepper:
    """B trials of one configuration, one per seed, stepped together.

    Parameters
    ----------
    cfg
        The validated configuration (see :func:`swarmcomm.configure.make_config`).
    seeds
        One seed per trial: an int or a ``numpy.random.SeedSequence``.

    Attributes
    ----------
    t : int
        The current iteration (0 after construction).
    pos : ndarray [B, N, 2] px; head : ndarray [B, N] rad
        The agents' state at iteration t (rigid-body contact already resolved).
    graph : Graph
        N_i(t) after :meth:`communicate` (CSR over the B trials; nodes ``>= N`` are the task's
        bodies, e.g. the leader).
    hvec : ndarray [B, N, 2]
        The unit heading vectors (cos, sin) of ``head``, kept beside the angles by the motion
        update (docs/model.md section 4.4).
    motion
        The motion update's parameters, bound once from the configuration
        (:func:`swarmcomm.kernels.dynamics.motion_of`).
    nodes_pos : ndarray [B, N + E, 2]
        Every node of the graph: the agents, then the task's bodies.
    task, ts
        The task plugin and its per-batch state.
    series : dict of str to ndarray [B, T]
        The per-iteration series filled by :meth:`measure`.
    """

    def __init__(self, cfg: TrialConfig,
                 seeds: Sequence[int | np.random.SeedSequence]) -> None:
        self.cfg = cfg
        self.task = task = get_task(cfg.task)
        self.model = get_model(cfg.comm.model)
        seqs = [seed_sequence(s) for s in seeds]
        check_batch_memory(cfg, len(seqs))  # before the first array
        gens = [trial_generator(s) for s in seqs]
        self.keys = np.array([trial_key(s) for s in seqs], np.uint64)
        self.ts = ts = task.init(cfg, gens)
        self.pos = np.ascontiguousarray(ts.pos, np.float64)
        self.head = np.ascontiguousarray(ts.head, np.float64)
        self.n_b, self.n = n_b, n = self.head.shape
        self._out_pos = np.empty_like(self.pos)
        self._out_head = np.empty_like(self.head)
        # The motion update's state beside the angles: the unit heading vectors (compiled
        # cos / sin, the same bits on every CPU), and its parameters, bundled once.
        self.hvec = np.empty_like(self.pos)
        heading_vectors(self.head, self.hvec)
        self._hvec_of = self.head
        self._out_hvec = np.empty_like(self.pos)
        self.motion = motion_of(cfg)
        bodies = task.bodies(ts)
        self.n_extra = 0 if bodies is None else bodies[0].shape[1]
        self.nodes_pos = np.empty((n_b, n + self.n_extra, 2))
        self.nodes_head = np.zeros((n_b, n + self.n_extra))
        self.graph = Graph(n_b, n, n + self.n_extra)
        self.params = comm_params(cfg)
        self.t = 0
        self._zero_force = np.zeros((n_b, n, 2))
        self._gm = np.zeros((n_b, 4))
        stride = cfg.run.metric_stride
        # One array, one row per series (SERIES' order), written by one compiled call.
        self._series = np.zeros((len(SERIES), n_b, -(-cfg.steps // stride)))
        self.series = {k: self._series[q] for q, k in enumerate(SERIES)}
        self.overlap = np.zeros(n_b)
        s = cfg.swarm
        # Without rigid bodies no sweep runs, and OVL measures how deep bodies interpenetrate.
        self._sweeps = s.contact_sweeps if s.rigid_bodies else 0
        self._contact = ContactCache(n_b, n)
        self.contact()
        self.plugins = metric_plugins(cfg.task)
        self._states = [m.start(cfg, self.pos, self.head) for m in self.plugins]
        self._watching = [(m, st) for m, st in zip(self.plugins, self._states, strict=True)
                          if m.observes()]

    def contact(self) -> None:
        """Separate overlapping bodies (agents, walls, obstacles, the task's solid disks)."""
        s, a = self.cfg.swarm, self.cfg.arena
        resolve_batch(self.pos, solid_disks(self.task, self.ts, s.body_radius), a.width,
                      a.height, s.body_radius, self._sweeps, CONTACT_TOL, self.overlap,
                      self._contact)

    def scene(self) -> Scene:
        """What the communication model sees at iteration t: agents, bodies, occluders."""
        n = self.n
        self.nodes_pos[:, :n] = self.pos
        self.nodes_head[:, :n] = self.head
        if self.n_extra:
            bodies = self.task.bodies(self.ts)
            self.nodes_pos[:, n:] = bodies[0]
            self.nodes_head[:, n:] = bodies[1]
        return Scene(pos=self.nodes_pos, head=self.nodes_head, n_agents=n,
                     occ=np.ascontiguousarray(self.task.occluders(self.ts), np.float64))

    def communicate(self) -> Graph:
        """N_i(t): the model's graph of iteration t, then link faults (dropped links, radio)."""
        c = self.cfg.comm
        self.model.compute(self.scene(), self.params, self.graph)
        if c.p_drop > 0:
            drop_links(self.graph.indptr, self.graph.indices, self.keys, self.t, c.p_drop)
        if c.d_prr is not None:  # distance-dependent loss (docs/model.md section 3.9)
            radio_links(self.graph.indptr, self.graph.indices, self.nodes_pos, self.keys,
                        self.t, c.d_prr, c.w_prr)
        return self.graph

    def measure(self) -> None:
        """Record the graph series and order parameters of iteration t (every stride)."""
        stride = self.cfg.run.metric_stride
        if self.t % stride:
            return
        if self._hvec_of is not self.head:  # the angles were replaced: their vectors follow
            heading_vectors(self.head, self.hvec)
            self._hvec_of = self.head
        record_series(self.graph.indptr, self.graph.indices, self.n, self.pos, self.hvec,
                      self._gm, self._series, self.t // stride)

    def events(self) -> None:
        """Task events of iteration t, then the metric plugins' observations."""
        self.task.observe(self.ts, self.t, self.pos, self.head, self.graph)
        for m, st in self._watching:
            m.observe(st, self.t, self.pos, self.head, self.graph)

    def advance(self, weight: np.ndarray | None = None, turn: np.ndarray | None = None) -> None:
        """From t to t + 1: task force, swarming, motion, task entities, contact.

        Parameters
        ----------
        weight : ndarray [B, N], optional
            A weight on each agent's swarming direction: d_i = weight_i s_i + F_task,i +
            F_env,i (docs/model.md section 11); 1 everywhere is the rule, bit for bit.
        turn : ndarray [B, N] rad, optional
            Each agent's heading change, replacing the rule's: turn_i + noise, clamped to
            +- max_turn (docs/model.md section 11). At most one of ``weight`` and ``turn``.

        Without either, the rule of docs/model.md section 4 (:func:`advance_batch`).
        """
        ts = self.ts
        f = self.task.force(ts, self.pos, self.head, self.graph)
        if self._hvec_of is not self.head:  # the angles were replaced: their vectors follow
            heading_vectors(self.head, self.hvec)
        state = (self.pos, self.head, self.hvec)
        graph = (self.graph.indptr, self.graph.indices)
        force = self._zero_force if f is None else f
        out = (self._out_pos, self._out_head, self._out_hvec)
        if weight is None and turn is None:
            advance_batch(state, graph, force, ts.obstacles, self.keys, self.t, self.motion, out)
        else:
            if weight is not None and turn is not None:
                raise ConfigError("give a weight or a turn per agent, not both", field="action")
            mode, control = (WEIGHT, weight) if weight is not None else (TURN, turn)
            control = np.ascontiguousarray(control, np.float64)
            if control.shape != (self.n_b, self.n) or not np.isfinite(control).all():
                raise ConfigError(f"the control must be finite with shape ({self.n_b}, "
                                  f"{self.n}), got {control.shape}", field="action")
            advance_steered(state, graph, force, ts.obstacles, self.keys, self.t, self.motion,
                            mode, control, out)
        self.pos, self._out_pos = self._out_pos, self.pos
        self.head, self._out_head = self._out_head, self.head
        self.hvec, self._out_hvec = self._out_hvec, self.hvec
        self._hvec_of = self.head
        self.task.move(ts, self.t)
        self.contact()
        self.t += 1

    def sense(self, hook: Callable[[Stepper], None] | None = None, *,
              measure: bool = True) -> None:
        """The first half of iteration t: what the agents sense before they move.

        N_i(t) (:meth:`communicate`), then ``hook(self)`` (a recorder reads the state and the
        graph here), then, before the final state (t < steps), the series of iteration t
        (:meth:`measure`, unless ``measure`` is false) and its events (:meth:`events`). At
        t = steps only the graph is computed: the final state has no events.
        """
        self.communicate()
        if hook is not None:
            hook(self)
        if self.t < self.cfg.steps:
            if measure:
                self.measure()
            self.events()

    def step(self, weight: np.ndarray | None = None, turn: np.ndarray | None = None, *,
             hook: Callable[[Stepper], None] | None = None, measure: bool = True,
             final_graph: bool = True) -> None:
        """The second half of iteration t and the first of t + 1: :meth:`advance` (by the rule,
        or under per-agent ``weight`` or ``turn`` controls), then :meth:`sense` at t + 1.

        This is the one definition of an iteration that :func:`~swarmcomm.simulate.simulate_batch`,
        the learning environment (:mod:`swarmcomm.env`) and the viewer's recorder
        (:mod:`swarmcomm.view.record`) share, so that the same seed gives the same trial in
        all three. ``final_graph`` false skips the final state's graph (t + 1 = steps), which
        only a recorder needs.
        """
        if self.t >= self.cfg.steps:
            raise ConfigError(f"the trial is over: it has run its {self.cfg.steps} iterations",
                              field="steps")
        self.advance(weight, turn)
        if self.t < self.cfg.steps or final_graph:
            self.sense(hook, measure=measure)

    def run(self, hook: Callable[[Stepper], None] | None = None, *,
            final_graph: bool = True) -> None:
        """Every iteration from t = 0 to the final state by the rule: :meth:`sense`, then
        :meth:`step` until t = steps; ``hook(self)`` sees each iteration's state and graph
        (the final state's only with ``final_graph``)."""
        if self.t != 0:
            raise ConfigError("run starts a trial: this one has already advanced",
                              field="steps")
        if self.cfg.steps > 0 or final_graph:
            self.sense(hook)
        while self.t < self.cfg.steps:
            self.step(hook=hook, final_graph=final_graph)

    def frames(self) -> list[Frame]:
        """Frame of every trial at iteration t (after :meth:`communicate`)."""
        occ = self.task.occluders(self.ts)
        g, n = self.graph, self.n
        out = []
        for b in range(self.n_b):
            lo, hi = g.indptr[b, 0], g.indptr[b, -1]
            rows = np.repeat(np.arange(n), np.diff(g.indptr[b]))
            out.append(Frame(
                t=self.t, pos=self.pos[b].copy(), head=self.head[b].copy(),
                edges=np.column_stack([rows, g.indices[b, lo:hi]]),
                bodies=None if self.n_extra == 0 else self.nodes_pos[b, n:].copy(),
                occluders=occ[b].copy(), task=self.task.snapshot(self.ts, b),
                obstacles=np.asarray(self.ts.obstacles[b]).copy()))
        return out

    def finish(self) -> dict[str, np.ndarray]:
        """Every metric of the trials, each ``[B]``: series means, plugins, OVL, the task's."""
        common = {k: v.mean(1) for k, v in self.series.items()}
        for m, st in zip(self.plugins, self._states, strict=True):
            common[m.name] = np.asarray(m.finish(st, self.pos, self.head),
                                        dtype=float).reshape(self.n_b)
        common["OVL"] = self.overlap
        common.update(self.task.finish(self.ts, self.pos, self.head))
        return common
