"""A trial recorded for the viewer: the state of every shown iteration, compactly.

:func:`record_trial` steps one trial with :class:`swarmcomm.stepper.Stepper` (the step of every
simulation, so the viewer shows exactly what ``simulate`` computes) and keeps, every ``stride``
iterations and at the last one, what a picture needs: node positions and headings, the
occluding disks, the trial model's neighbour graph N_i(t) (CSR, after link faults), each
agent's colour and the task's glyphs (:mod:`swarmcomm.view.shapes`). A ``cancel`` callback,
asked after every iteration, lets a newer request supersede a running one.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from swarmcomm.config import TrialConfig
from swarmcomm.drawing import obstacles as drawn_obstacles
from swarmcomm.errors import ConfigError
from swarmcomm.render import view_of
from swarmcomm.stepper import Frame, Stepper
from swarmcomm.tasks.base import get_task
from swarmcomm.view.shapes import Palette, frame_shapes

__all__ = ["Recording", "Superseded", "record_trial", "choose_stride", "AGENT_FRAMES"]

#: Agent-iterations kept in a recording by default (positions, headings and links of N agents
#: over T shown iterations, N * T at most this): about 4 MB of positions at float32.
AGENT_FRAMES = 400_000

#: Frames kept for the region of interest (:func:`swarmcomm.render.view_of`).
_ROI_FRAMES = 64


class Superseded(Exception):  # noqa: N818 - a state, not a failure
    """A newer request replaced the run before it finished."""


@dataclass
class Recording:
    """The shown iterations of one trial.

    Attributes
    ----------
    cfg, seed
        The trial's configuration and seed.
    stride : int
        Iterations between two shown frames (the last iteration is always shown).
    t : ndarray [T] int
        The iteration of each frame.
    nodes : ndarray [T, M, 2] float64, px
        Node positions: the N agents, then the task's perceivable bodies (the leader).
    nodes_head : ndarray [T, M] float64, rad
    occ : ndarray [T, K, 3] float64
        The occluding disks of each frame (x, y, radius px): obstacles, predator.
    obstacles : ndarray [K0, 3] float64
        The obstacles drawn grey.
    indptr : ndarray [T, N + 1] int64; indices : list of T ndarray [E_t] int32
        The trial model's N_i(t) of every frame (node indices; >= N: a body).
    colours : ndarray [T, N] uint8
        Each agent's colour, an index into ``palette.colours``.
    shapes : list of list of dict; shape_of : ndarray [T] int
        The task's glyphs (JSON-ready, :func:`swarmcomm.view.shapes.frame_shapes`), each
        distinct list once, and the one of each frame.
    status : list of str
        The task's note of each frame ("found 3/20").
    view : tuple of 4 float
        Region of interest ``(x0, x1, y0, y1)`` px over the whole trial.
    metrics : dict of str to float
        The trial's metrics (docs/model.md section 6).
    """

    cfg: TrialConfig
    seed: int
    stride: int
    t: np.ndarray
    nodes: np.ndarray
    nodes_head: np.ndarray
    occ: np.ndarray
    obstacles: np.ndarray
    indptr: np.ndarray
    indices: list[np.ndarray]
    colours: np.ndarray
    palette: Palette
    shapes: list[list[dict[str, Any]]]
    shape_of: np.ndarray
    status: list[str]
    view: tuple[float, float, float, float]
    metrics: dict[str, float] = field(default_factory=dict)

    @property
    def n(self) -> int:
        """Number of agents N."""
        return int(self.indptr.shape[1] - 1)

    @property
    def n_frames(self) -> int:
        return int(len(self.t))

    def edges(self, k: int) -> np.ndarray:
        """Frame k's directed links [E, 2] (i, j): j in N_i."""
        rows = np.repeat(np.arange(self.n), np.diff(self.indptr[k]))
        return np.column_stack([rows, self.indices[k]])


def choose_stride(steps: int, n: int, budget: int = AGENT_FRAMES) -> int:
    """The smallest stride that keeps ``n`` agents over the shown iterations of a trial of
    ``steps`` within ``budget`` agent-iterations (1: every iteration)."""
    frames = max(2, budget // max(n, 1))
    return max(1, math.ceil((steps + 1) / frames))


def record_trial(cfg: TrialConfig, seed: int, *, stride: int | None = None,
                 cancel: Callable[[], bool] | None = None,
                 progress: Callable[[int], None] | None = None,
                 max_links: int | None = None) -> Recording:
    """Run one trial and record every ``stride``-th iteration and the last.

    Parameters
    ----------
    cfg
        A validated configuration (:func:`swarmcomm.configure.make_config`).
    seed
        The trial's seed.
    stride
        Iterations between shown frames; None: :func:`choose_stride`.
    cancel
        Asked after every iteration; True stops the run with :class:`Superseded`.
    progress
        Called with the iteration reached, after every iteration.
    max_links
        Most links N_i(t) kept over all frames (None: no bound); more stop the run with a
        :class:`~swarmcomm.errors.ConfigError` naming ``stride`` (a dense graph of thousands
        of agents is gigabytes over a few hundred frames).

    Returns
    -------
    Recording
    """
    steps = cfg.steps
    stride = choose_stride(steps, cfg.swarm.N) if stride is None else max(1, int(stride))
    task = get_task(cfg.task)
    run = Stepper(cfg, [seed])
    n = run.n
    shown = list(range(0, steps + 1, stride))
    if shown[-1] != steps:
        shown.append(steps)
    n_frames = len(shown)
    m = n + run.n_extra
    nodes = np.empty((n_frames, m, 2))
    nodes_head = np.empty((n_frames, m))
    occ0 = np.asarray(task.occluders(run.ts), np.float64)
    occ = np.empty((n_frames,) + occ0.shape[1:])
    indptr = np.empty((n_frames, n + 1), np.int64)
    indices: list[np.ndarray] = []
    colours = np.empty((n_frames, n), np.uint8)
    palette = Palette()
    shape_index: dict[str, int] = {}
    shapes: list[list[dict[str, Any]]] = []
    shape_of = np.empty(n_frames, np.int64)
    status: list[str] = []
    roi: list[Frame] = []
    obstacles = np.zeros((0, 3))
    roi_every = max(1, n_frames // _ROI_FRAMES)
    k = kept = 0

    def record(st: Stepper) -> None:
        """Iteration t's frame, when it is shown (the hook of :meth:`Stepper.sense`)."""
        nonlocal k, kept, obstacles
        t = st.t
        if t and progress is not None:
            progress(t)
        if t and cancel is not None and cancel():
            raise Superseded
        if not (k < n_frames and shown[k] == t):
            return
        frame = st.frames()[0]
        nodes[k] = st.nodes_pos[0]
        nodes_head[k] = st.nodes_head[0]
        occ[k] = frame.occluders
        g = st.graph
        indptr[k] = g.indptr[0]
        kept += int(g.indptr[0, -1])
        if max_links is not None and kept > max_links:
            raise ConfigError(f"invalid value for 'stride': the trial's links exceed "
                              f"{max_links:,} over its frames (at frame {k} of {n_frames}):"
                              " raise the stride or narrow the model's range",
                              field="stride")
        indices.append(g.indices[0, : g.indptr[0, -1]].copy())
        glyph_list, colours[k], note = frame_shapes(frame, cfg, palette)
        key = repr(glyph_list)
        shape_of[k] = shape_index.setdefault(key, len(shapes))
        if shape_of[k] == len(shapes):
            shapes.append(glyph_list)
        status.append(note)
        if k == 0:
            obstacles = drawn_obstacles(frame)
        if k % roi_every == 0 or t == steps:
            frame.edges = np.zeros((0, 2), np.int64)  # the region needs no links
            roi.append(frame)
        k += 1

    run.run(record)
    metrics = {name: float(v[0]) for name, v in run.finish().items()}
    return Recording(cfg=cfg, seed=int(seed), stride=stride, t=np.asarray(shown, np.int64),
                     nodes=nodes, nodes_head=nodes_head, occ=occ, obstacles=obstacles,
                     indptr=indptr, indices=indices, colours=colours, palette=palette,
                     shapes=shapes, shape_of=shape_of, status=status, view=view_of(roi, cfg),
                     metrics=metrics)
