"""Neighbour sets of recorded frames: each model's links and one agent's occluded lines of sight.

- :func:`frame_links`: N_i of every agent for a range of a recording's frames under any
  registered model, as CSR (row lengths and node indices). The trial's own model gives the
  graph the swarm used (after link faults, docs/model.md sections 3.5 and 3.9); any other
  model is applied to the same state (its nodes, headings and occluders) through the model
  registry, as :func:`swarmcomm.neighbor_graph` does, a whole range of frames in one batch.
- :func:`occluded_lines`: the lines of sight of one agent that the visual model's condition 3
  removes (docs/model.md section 3.3): nodes j within d_vis and in the field of view of i
  (conditions 1 and 2) that are not in N_i because another body, an obstacle or the predator
  blocks the segment p_i-p_j. Both sets come from the visual model's own kernel: once with the
  true radii (N_i) and once with every disk shrunk to a point, which blocks nothing (the
  candidates), for agent i alone.
"""

from __future__ import annotations

import numpy as np

from swarmcomm.comm.base import CommParams, Graph, Scene, get_model
from swarmcomm.stepper import comm_params
from swarmcomm.view.record import Recording

__all__ = ["frame_links", "link_pairs", "occluded_lines", "visual_row"]


def frame_links(rec: Recording, model: str, start: int, stop: int) -> tuple[np.ndarray,
                                                                             np.ndarray]:
    """N_i of frames ``start:stop`` of a recording under ``model``.

    Parameters
    ----------
    rec
        The recording.
    model
        A registered communication model (:class:`ConfigError` if unknown).
    start, stop
        Frame range, ``0 <= start < stop <= rec.n_frames``.

    Returns
    -------
    deg : ndarray [stop - start, N] int64
        |N_i| of every agent of every frame.
    indices : ndarray [E] int32
        The node indices of every N_i, frame after frame, row after row (>= N: a body).
    """
    spec = get_model(model)  # raises ConfigError for an unknown model
    if model == rec.cfg.comm.model:
        deg = np.diff(rec.indptr[start:stop], axis=1)
        idx = [rec.indices[k] for k in range(start, stop)]
        return deg, np.concatenate(idx).astype(np.int32, copy=False)
    n = rec.n
    scene = Scene(pos=np.ascontiguousarray(rec.nodes[start:stop]),
                  head=np.ascontiguousarray(rec.nodes_head[start:stop]), n_agents=n,
                  occ=np.ascontiguousarray(rec.occ[start:stop]))
    graph = Graph(stop - start, n, rec.nodes.shape[1])
    spec.compute(scene, comm_params(rec.cfg), graph)
    deg = np.diff(graph.indptr, axis=1)
    idx = [graph.indices[b, : graph.indptr[b, -1]] for b in range(stop - start)]
    return deg, np.concatenate(idx).astype(np.int32, copy=False)


def link_pairs(deg: np.ndarray, indices: np.ndarray, n_nodes: int) -> tuple[
        np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Directed links as unordered pairs with their directions, frame by frame (what the page
    draws: one segment per pair, as the PNG renders do).

    Parameters
    ----------
    deg : ndarray [F, N] int
        |N_i| of every agent of every frame (:func:`frame_links`).
    indices : ndarray [E] int
        The members of every N_i, frame after frame, row after row.
    n_nodes : int
        Nodes per frame M (agents and bodies).

    Returns
    -------
    count : ndarray [F] int64
        Pairs per frame.
    a, b : ndarray [P] int64
        The pairs, a < b, frame after frame, sorted.
    way : ndarray [P] uint8
        1: b in N_a, 2: a in N_b, 3: both.
    """
    f, n = deg.shape
    rows = np.repeat(np.tile(np.arange(n), f), deg.reshape(-1))
    frame = np.repeat(np.arange(f), deg.sum(axis=1))
    cols = np.asarray(indices, np.int64)
    lo, hi = np.minimum(rows, cols), np.maximum(rows, cols)
    # (frame, pair) then the direction bit: one sort brings a pair's two directions together
    key = np.sort(((frame * n_nodes + lo) * n_nodes + hi) * 2 + (rows > cols))
    pair = key >> 1
    starts = np.flatnonzero(np.r_[True, pair[1:] != pair[:-1]]) if len(key) else \
        np.zeros(0, np.int64)
    size = np.diff(np.r_[starts, len(key)])
    way = np.where(size == 2, 3, 1 + (key[starts] & 1)).astype(np.uint8)
    fr, rest = np.divmod(pair[starts], n_nodes * n_nodes)
    a, b = np.divmod(rest, n_nodes)
    return np.bincount(fr, minlength=f), a, b, way


def visual_row(nodes: np.ndarray, head: np.ndarray, occ: np.ndarray, i: int, *,
               body_radius: float, d_vis: float, phi: float) -> np.ndarray:
    """N_i of agent i under the visual model (docs/model.md section 3.3), sorted.

    Parameters
    ----------
    nodes : ndarray [M, 2] px
        Every node (agents, then bodies such as the leader): each is a disk of
        ``body_radius`` that can block and be seen.
    head : ndarray [M] rad
        Headings (agent i's is read).
    occ : ndarray [K, 3]
        Disks that block but are not seen (x, y, radius px: obstacles, the predator).
    i
        The viewer, an index into ``nodes``.
    body_radius, d_vis, phi
        px, px, rad.

    Returns
    -------
    ndarray [k] int64: node indices j in N_i.
    """
    m = len(nodes)
    order = np.concatenate([[i], np.delete(np.arange(m), i)])
    scene = Scene(pos=np.ascontiguousarray(nodes[order][None], np.float64),
                  head=np.ascontiguousarray(head[order][None], np.float64), n_agents=1,
                  occ=np.ascontiguousarray(np.asarray(occ, np.float64).reshape(1, -1, 3)))
    graph = Graph(1, 1, m)
    params = CommParams(d_met=0.0, n_top=0, d_vis=float(d_vis), phi=float(phi),
                        body_radius=float(body_radius))
    get_model("visual").compute(scene, params, graph)
    return np.sort(order[graph.indices[0, : graph.indptr[0, 1]]])


def occluded_lines(nodes: np.ndarray, head: np.ndarray, occ: np.ndarray, i: int, *,
                   body_radius: float, d_vis: float, phi: float) -> np.ndarray:
    """The occluded lines of sight of agent i: nodes within d_vis and the field of view of i
    but hidden by a disk on the segment (docs/model.md section 3.3, condition 3).

    Parameters are those of :func:`visual_row`.

    Returns
    -------
    ndarray [k] int64: sorted node indices j, none of them in the visual model's N_i.
    """
    occ = np.asarray(occ, np.float64).reshape(-1, 3)
    points = occ.copy()
    points[:, 2] = 0.0
    seen = visual_row(nodes, head, occ, i, body_radius=body_radius, d_vis=d_vis, phi=phi)
    cand = visual_row(nodes, head, points, i, body_radius=0.0, d_vis=d_vis, phi=phi)
    return np.setdiff1d(cand, seen)
