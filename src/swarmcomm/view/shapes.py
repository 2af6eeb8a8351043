"""What a frame shows, as JSON the page draws: the task's glyphs, the agents' colours, the legend.

The page draws the same shapes as the PNG renders (:mod:`swarmcomm.render`): a task declares
them (:mod:`swarmcomm.glyphs`: disks, rings, markers, agent tints, each with its legend label),
:func:`swarmcomm.legend.agent_colours` colours the agents (plain, the task's tints, those that
perceive the leader), and this module turns them into plain dictionaries, so that the page,
like render.py, knows no task.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from swarmcomm import glyphs
from swarmcomm.config import TrialConfig
from swarmcomm.legend import AGENT_LABEL, LINK_LABEL, OBSTACLE_LABEL, agent_colours
from swarmcomm.stepper import Frame
from swarmcomm.tasks.base import get_task

__all__ = ["Palette", "frame_shapes", "glyph_json", "legend_entries", "OCCLUDED",
           "OCCLUDED_LABEL", "FOCUS", "MODEL_COLOURS", "MORE_COLOURS", "style"]

#: Colour and label of the occluded lines of sight (as in ``swarmcomm figure models``).
OCCLUDED = "#d62728"
OCCLUDED_LABEL = "occluded line of sight: in range and view, blocked by a body"
#: Colour of the clicked agent's N_i (its rays and rings).
FOCUS = "#1b2733"
#: Link colours of the models other than the trial's (whose links are grey, glyphs.LINK): the
#: built-ins by name, saturated enough to tell apart from grey at a link's alpha; plugin models
#: take :data:`MORE_COLOURS` in turn.
MODEL_COLOURS = {"metric": "#2ca02c", "topological": "#9467bd", "visual": "#17becf",
                 "delaunay": "#bcbd22", "topological_range": "#e377c2",
                 "visual_topological": "#1f77b4", "hybrid": "#ff7f0e"}
MORE_COLOURS = ("#8c564b", "#7f7f7f", "#d62728")

#: Outline of the obstacles (as in the PNG renders).
OBSTACLE_EDGE = "#6e6e6e"

_DIGITS = 2  # glyph coordinates are rounded to 0.01 px


def style() -> dict[str, str]:
    """The colours the page draws with besides the task's (one place: here and the palette)."""
    return {"agent": glyphs.AGENT, "link": glyphs.LINK, "leader_link": glyphs.LEADER_LINK,
            "obstacle": glyphs.OBSTACLE, "obstacle_edge": OBSTACLE_EDGE, "occluded": OCCLUDED,
            "focus": FOCUS}


class Palette:
    """The agents' colours of a trial, each once, with the legend label of each."""

    def __init__(self) -> None:
        self.colours: list[str] = []
        self.labels: list[str] = []

    def index(self, colour: str, label: str) -> int:
        if colour not in self.colours:
            if len(self.colours) >= 255:
                raise ValueError("more than 255 agent colours")
            self.colours.append(colour)
            self.labels.append(label)
        return self.colours.index(colour)


def _xy(xy: Any) -> list[list[float]]:
    return np.round(np.asarray(xy, float).reshape(-1, 2), _DIGITS).tolist()


def glyph_json(g: glyphs.Glyph) -> dict[str, Any] | None:
    """One disk, ring or marker as a dictionary (None for a tint: it colours agents)."""
    if isinstance(g, glyphs.Disk):
        return {"kind": "disk", "xy": _xy(g.xy), "r": float(g.radius), "face": g.face,
                "edge": g.edge, "lw": float(g.lw), "alpha": float(g.alpha), "z": float(g.z),
                "min_size": float(g.min_size), "label": g.label}
    if isinstance(g, glyphs.Ring):
        return {"kind": "ring", "xy": _xy(g.xy), "r": float(g.radius), "colour": g.colour,
                "lw": float(g.lw), "dashed": bool(g.dashed), "alpha": float(g.alpha),
                "z": float(g.z), "label": g.label}
    if isinstance(g, glyphs.Marker):
        return {"kind": "marker", "xy": _xy(g.xy), "marker": g.marker, "colour": g.colour,
                "size": float(g.size), "edge": g.edge, "edge_width": float(g.edge_width),
                "z": float(g.z), "label": g.label}
    return None


def frame_shapes(frame: Frame, cfg: TrialConfig,
                 palette: Palette) -> tuple[list[dict[str, Any]], np.ndarray, str]:
    """The glyphs, agent colours and task note of one frame.

    Parameters
    ----------
    frame
        A frame of the trial (:meth:`swarmcomm.stepper.Stepper.frames`).
    cfg
        The trial's configuration.
    palette
        The trial's agent colours, extended with the frame's.

    Returns
    -------
    shapes : list of dict
        The task's disks, rings and markers (:func:`glyph_json`), by z-order.
    colours : ndarray [N] uint8
        Each agent's colour, an index into ``palette.colours``.
    note : str
        The task's status ("found 3/20"), "" when it has none.
    """
    task = get_task(cfg.task)
    shapes = task.glyphs(frame.task, cfg) if frame.task else []
    names = {glyphs.AGENT: AGENT_LABEL,
             glyphs.SEES: f"has the {getattr(task, 'body_name', 'body')} in N_i"}
    for g in shapes:
        if isinstance(g, glyphs.Tint) and g.label:
            names[g.colour] = g.label
    per_agent = agent_colours(frame, shapes)
    colours = np.empty(len(per_agent), np.uint8)
    for c in dict.fromkeys(per_agent.tolist()):
        colours[per_agent == c] = palette.index(c, names.get(c, ""))
    out = [j for j in (glyph_json(g) for g in shapes) if j is not None and j["xy"]]
    out.sort(key=lambda j: j["z"])
    note = task.status(frame.task, frame) if frame.task else ""
    return out, colours, note


def legend_entries(shape_lists: list[list[dict[str, Any]]], palette: Palette,
                   used: np.ndarray, *, links: bool, bodies: bool, obstacles: bool,
                   body_name: str) -> list[dict[str, Any]]:
    """The legend of a trial: everything it shows, each label once, drawn as it is drawn.

    Parameters
    ----------
    shape_lists
        The distinct glyph lists of the trial's frames.
    palette
        The agents' colours; ``used`` [C] bool says which appear.
    links, bodies, obstacles
        Whether the trial has links, a non-member body (the leader), obstacles.
    body_name
        The task's name of its body ("leader").

    Returns
    -------
    list of dict
        ``{"label": str, "swatches": [style dicts]}``: agent colours (``kind`` "agent"),
        the task's glyphs (their own dictionaries), lines (``kind`` "line").
    """
    out: dict[str, list[dict[str, Any]]] = {}
    for c, label, seen in zip(palette.colours, palette.labels, used, strict=True):
        if seen and label:
            out.setdefault(label, [{"kind": "agent", "face": c}])
    for shapes in shape_lists:
        for s in shapes:
            if s["label"]:
                have = out.setdefault(s["label"], [])
                if not any(h["kind"] == s["kind"] and h.get("z") == s["z"] for h in have):
                    have.append(s)
    if links:
        out[LINK_LABEL] = [{"kind": "line", "colour": glyphs.LINK, "dashed": False}]
    if bodies:
        out[f"link to the {body_name}"] = [{"kind": "line", "colour": glyphs.LEADER_LINK,
                                            "dashed": False}]
    out["N_i of the clicked agent"] = [{"kind": "line", "colour": FOCUS, "dashed": False}]
    out[OCCLUDED_LABEL + " (clicked agent)"] = [{"kind": "line", "colour": OCCLUDED,
                                                 "dashed": True}]
    if obstacles:
        out[OBSTACLE_LABEL] = [{"kind": "disk", "face": glyphs.OBSTACLE, "edge": OBSTACLE_EDGE,
                                "alpha": 1.0, "lw": 0.8}]
    return [{"label": k, "swatches": v} for k, v in out.items()]
