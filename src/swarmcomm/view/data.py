"""A recorded trial as the JSON the page reads: typed arrays in base64, glyphs, legend.

Arrays travel as ``{"dtype": "f32" | "u8" | "u16" | "u32", "shape": [...], "b64": ...}``
(little-endian; the page views them as typed arrays without parsing numbers): positions and
headings as float32, agent colours as uint8, links as unordered pairs with their directions
(:func:`swarmcomm.view.links.link_pairs`) in the smallest unsigned type that holds them. The
links of a frame range come separately
(:func:`links_json`): the server sends them in chunks as the page plays, and a self-contained
file embeds the trial model's for every frame (:func:`trial_json` with ``links=True``), thinning
the frames when they would not fit its budget.
"""

from __future__ import annotations

import base64
import math
from dataclasses import replace
from typing import Any

import numpy as np

from swarmcomm.comm.base import names as model_names
from swarmcomm.tasks.base import get_task
from swarmcomm.view.links import frame_links, link_pairs
from swarmcomm.view.record import Recording
from swarmcomm.view.shapes import MODEL_COLOURS, MORE_COLOURS, legend_entries, style

__all__ = ["pack", "trial_json", "links_json", "thin", "LINK_BUDGET", "model_colours"]

#: Node indices embedded in a self-contained file at most (2 bytes each below 65,536 nodes).
LINK_BUDGET = 6_000_000


def pack(a: np.ndarray) -> dict[str, Any]:
    """An array as base64 of its little-endian bytes, with its dtype tag and shape."""
    a = np.asarray(a)
    if a.dtype.kind == "f":
        kind, data = "f32", a.astype("<f4")
    else:
        top = int(a.max(initial=0))
        if a.size and int(a.min()) < 0:
            raise ValueError("pack: negative integers")
        kind, dtype = (("u8", "<u1") if top < 2**8 else ("u16", "<u2") if top < 2**16
                       else ("u32", "<u4"))
        data = a.astype(dtype)
    return {"dtype": kind, "shape": list(a.shape),
            "b64": base64.b64encode(np.ascontiguousarray(data).tobytes()).decode("ascii")}


def _num(x: Any) -> Any:
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def model_colours(trial_model: str) -> dict[str, str]:
    """Link colour of every registered model: the trial's grey, as in the PNG renders."""
    from swarmcomm.glyphs import LINK

    out = {trial_model: LINK}
    plugins = [m for m in model_names() if m != trial_model and m not in MODEL_COLOURS]
    for m in model_names():
        if m != trial_model:
            out[m] = MODEL_COLOURS.get(m) or MORE_COLOURS[plugins.index(m) % len(MORE_COLOURS)]
    return out


def links_json(rec: Recording, model: str, start: int, stop: int) -> dict[str, Any]:
    """N_i of frames ``start:stop`` under ``model`` (:func:`swarmcomm.view.links.frame_links`)
    as unordered pairs (:func:`swarmcomm.view.links.link_pairs`): ``{"model", "start",
    "stop", "count": [F], "a": [P], "b": [P], "way": [P]}``."""
    deg, idx = frame_links(rec, model, start, stop)
    count, a, b, way = link_pairs(deg, idx, rec.nodes.shape[1])
    return {"model": model, "start": int(start), "stop": int(stop), "count": pack(count),
            "a": pack(a), "b": pack(b), "way": pack(way)}


def thin(rec: Recording, every: int) -> Recording:
    """Every ``every``-th frame of a recording, and its last."""
    keep = np.arange(0, rec.n_frames, max(1, int(every)))
    if keep[-1] != rec.n_frames - 1:
        keep = np.append(keep, rec.n_frames - 1)
    used = sorted({int(rec.shape_of[k]) for k in keep})
    remap = {old: new for new, old in enumerate(used)}
    return replace(rec, stride=rec.stride * max(1, int(every)), t=rec.t[keep],
                   nodes=rec.nodes[keep], nodes_head=rec.nodes_head[keep], occ=rec.occ[keep],
                   indptr=rec.indptr[keep], indices=[rec.indices[k] for k in keep],
                   colours=rec.colours[keep], shapes=[rec.shapes[k] for k in used],
                   shape_of=np.array([remap[int(rec.shape_of[k])] for k in keep], np.int64),
                   status=[rec.status[k] for k in keep])


def trial_json(rec: Recording, *, links: bool = False, run: str | None = None) -> dict[str, Any]:
    """Everything the page needs to play a recording.

    Parameters
    ----------
    rec
        The recording (:func:`swarmcomm.view.record.record_trial`).
    links
        Embed the trial model's links of every frame (a self-contained file), thinning the
        frames to :data:`LINK_BUDGET`; False: the page asks the server for them.
    run
        The server's id of the run, or None.

    Returns
    -------
    dict, JSON-ready.
    """
    if links:
        total = sum(len(x) for x in rec.indices)
        if total > LINK_BUDGET:
            rec = thin(rec, math.ceil(total / LINK_BUDGET))
    cfg = rec.cfg
    task = get_task(cfg.task)
    n, m = rec.n, rec.nodes.shape[1]
    used = np.zeros(len(rec.palette.colours), bool)
    used[np.unique(rec.colours)] = True
    has_links = any(len(x) for x in rec.indices)
    flat = {k: _num(v) for k, v in cfg.flat().items()}
    out: dict[str, Any] = {
        "run": run, "task": cfg.task, "model": cfg.comm.model, "seed": rec.seed,
        "N": n, "M": m, "steps": cfg.steps, "stride": rec.stride,
        "t": rec.t.tolist(), "frames": rec.n_frames,
        "arena": [cfg.arena.width, cfg.arena.height], "body_radius": cfg.swarm.body_radius,
        "d_vis": cfg.d_vis, "phi": cfg.comm.phi, "d_met": cfg.d_met, "r_a": cfg.zones.r_a,
        "config": flat, "view": [float(v) for v in rec.view],
        "nodes": pack(rec.nodes), "head": pack(rec.nodes_head[:, :n]), "occ": pack(rec.occ),
        "obstacles": np.round(rec.obstacles, 3).tolist(),
        "colours": pack(rec.colours), "palette": rec.palette.colours,
        "shapes": rec.shapes, "shape_of": rec.shape_of.tolist(), "status": rec.status,
        "legend": legend_entries(rec.shapes, rec.palette, used, links=has_links,
                                 bodies=m > n, obstacles=len(rec.obstacles) > 0,
                                 body_name=getattr(task, "body_name", "body")),
        "body_name": getattr(task, "body_name", "body"),
        "metrics": {k: _num(v) for k, v in rec.metrics.items()}, "primary": task.primary,
        "models": [cfg.comm.model] + [x for x in model_names() if x != cfg.comm.model],
        "model_colours": model_colours(cfg.comm.model), "style": style(),
        "links": {},
    }
    if links:
        out["links"][cfg.comm.model] = links_json(rec, cfg.comm.model, 0, rec.n_frames)
    return out
