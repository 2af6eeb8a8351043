"""The figure of communication models: one swarm, its neighbour graph under each model.

``swarmcomm figure models``: the study's core idea in one picture (Haque et al., IEEE RA-L
2018: the same swarm, different communication models, different networks). One swarm state is
drawn once per model, side by side on the same axes limits, with that model's links; the panel
of a model with occlusion (the visual model, docs/model.md section 3.3) also draws, faintly, the
lines of sight that other bodies block.

The swarm state is a free-swarming trial (task ``flock``, docs/model.md section 5.7) of ``N``
agents and ``seed`` at iteration ``at``. At the default ``at = 0`` it is the trial's start, the
same whatever the model: positions uniform in a disk at the study's starting density (one agent
per start_spacing² of area, default r_r² = 100 px², rigid bodies not overlapping) and headings
uniform at random. A later ``at`` runs the trial that far under the
``driver`` model first.

Each model is applied to that state through :func:`swarmcomm.comm.graph.neighbor_graph` with the
configuration's parameters (d_met, n_top, d_vis, phi, body_radius), so the links drawn are
exactly the model's N_i. A pair is drawn as a link when j is in N_i or i in N_j. The occluded
lines of sight of a model are the pairs it links when the bodies are points (body_radius 0) but
not at their true radius: for the visual model, exactly the pairs in range and in the field of
view of one of the two whose segment another body blocks (condition 3 of docs/model.md section
3.3); a plugin model that occludes gets the layer too, one that does not (metric, topological,
Delaunay) draws none.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import scipy.sparse as sp

from swarmcomm import glyphs, legend
from swarmcomm.bounds import field_limits
from swarmcomm.comm.base import get_model
from swarmcomm.comm.graph import neighbor_graph
from swarmcomm.config import ConfigError, RunConfig, TrialConfig
from swarmcomm.drawing import pair_segments, polyline, triangles
from swarmcomm.figure_tasks import check_formats, write_figure

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["ModelPanel", "swarm_state", "model_panels", "draw_models", "figure_models",
           "LINK_LABEL", "OCCLUDED_LABEL", "OCCLUDED"]

#: Legend labels of the two line styles.
LINK_LABEL = "link: j in N_i or i in N_j"
OCCLUDED_LABEL = "occluded line of sight: in range and view, blocked by a body"
#: Colour of the occluded lines of sight (drawn faint).
OCCLUDED = "#d62728"

_LAYOUT_DPI = 100
_TITLE_LINE_PX = 15  # one line of 9 pt title above a panel, layout px
_HEADER_PX = 26  # the line above the panels, layout px


@dataclass(frozen=True)
class ModelPanel:
    """One model's neighbour graph of the swarm state.

    Attributes
    ----------
    model : str
        Registered model name.
    params : str
        The parameters the model reads, as used (``"d_met = 40 px"``).
    adjacency : scipy.sparse.csr_array [N, N] bool
        ``A[i, j]`` iff j is in N_i.
    links : ndarray [E, 2] int
        The pairs drawn as links, i < j, j in N_i or i in N_j, sorted.
    occluded : ndarray [K, 2] int
        The occluded lines of sight drawn faintly, i < j, sorted: pairs linked by the model
        when the bodies are points but not at their true radius, and not links.
    mean_degree : float
        Mean out-degree |N_i|, links per agent (the DEG metric of docs/model.md section 6).
    """

    model: str
    params: str
    adjacency: sp.csr_array
    links: np.ndarray
    occluded: np.ndarray
    mean_degree: float


def swarm_state(N: int = 50, seed: int = 1, *, at: int = 0, driver: str = "metric",
                **factors: Any) -> tuple[TrialConfig, np.ndarray, np.ndarray]:
    """The swarm state drawn: a free-swarming trial (task ``flock``) at iteration ``at``.

    Parameters
    ----------
    N, seed
        Swarm size and the trial's seed.
    at
        Iteration, >= 0; 0 is the trial's start (the same under every model).
    driver
        The model the trial runs under up to ``at`` (unused at 0).
    **factors
        Configuration fields by flat name (``r_r``, ``start_spacing``, ``d_met``, ``n_top``,
        ``d_vis``, ``phi``, ``body_radius`` ...).

    Returns
    -------
    config : TrialConfig
        The trial's configuration (the models' parameters are read from it).
    pos : ndarray [N, 2], px
    head : ndarray [N], rad
    """
    from swarmcomm.simulate import simulate

    top = field_limits(RunConfig, "steps")[1]  # the trial runs `at` iterations
    if isinstance(at, bool) or int(at) != at or not 0 <= at <= top:
        raise ConfigError(f"at must be an integer from 0 to {top:,.0f} (the longest trial), "
                          f"got {at}", field="at")
    at = int(at)
    r = simulate("flock", model=driver, seed=seed, N=N, steps=max(at, 1), record=[at],
                 **factors)
    frame = r.frames[0]
    return r.config, np.asarray(frame.pos, float), np.asarray(frame.head, float)


def _model_params(config: TrialConfig) -> dict[str, Any]:
    """Every model parameter of ``config``, resolved (d_met, d_vis, d_top in px)."""
    c = config.comm
    return {"d_met": config.d_met, "n_top": c.n_top, "d_vis": config.d_vis, "phi": c.phi,
            "d_top": config.d_met if c.d_top is None else c.d_top, "hybrid_a": c.hybrid_a,
            "hybrid_b": c.hybrid_b, "hybrid_frac": c.hybrid_frac}


def _params_text(model: str, config: TrialConfig) -> str:
    values = {**_model_params(config), "body_radius": config.swarm.body_radius}
    flat = config.flat()
    parts = []
    for name in get_model(model).params:
        v = values.get(name, flat.get(name))
        if name in ("d_met", "d_vis", "d_top", "body_radius"):
            parts.append(f"{name} = {v:.4g} px")
        elif name == "phi":
            parts.append(f"phi = {math.degrees(v):.4g}°")
        else:
            parts.append(f"{name} = {v:.4g}" if isinstance(v, float) else f"{name} = {v}")
    return ", ".join(parts)


def _pairs(matrix: sp.csr_array) -> np.ndarray:
    """[E, 2] sorted pairs i < j of the nonzeros of a symmetric sparse matrix."""
    upper = sp.triu(matrix, k=1).tocoo()
    pairs = np.column_stack([upper.row, upper.col]).astype(np.int64).reshape(-1, 2)
    return pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]


def model_panels(config: TrialConfig, pos: np.ndarray, head: np.ndarray,
                 models: Sequence[str]) -> list[ModelPanel]:
    """Each model's neighbour graph of one state (see the module's docstring).

    Parameters
    ----------
    config
        Supplies the models' parameters (d_met, n_top, d_vis, phi) and the body radius.
    pos : ndarray [N, 2], px
    head : ndarray [N], rad
    models
        Registered model names.

    Returns
    -------
    list of ModelPanel, one per model, in order.
    """
    kw = _model_params(config)
    n = len(pos)
    out = []
    for model in models:
        a = neighbor_graph(model, pos, head, body_radius=config.swarm.body_radius, **kw)
        points = neighbor_graph(model, pos, head, body_radius=0.0, **kw)
        a8 = a.astype(np.int8)
        linked = (a8 + a8.T) > 0
        blocked = (points.astype(np.int8) - a8) > 0
        blocked = ((blocked.astype(np.int8) + blocked.T.astype(np.int8)) > 0).astype(np.int8)
        blocked = (blocked - linked.astype(np.int8)) > 0
        out.append(ModelPanel(model=model, params=_params_text(model, config),
                              adjacency=sp.csr_array(a), links=_pairs(sp.csr_array(linked)),
                              occluded=_pairs(sp.csr_array(blocked)),
                              mean_degree=float(a.sum()) / n if n else 0.0))
    return out


def _view(pos: np.ndarray, body: float) -> tuple[float, float, float, float]:
    """A square ``(x0, x1, y0, y1)`` px around the swarm, padded by 6 % (at least 4 bodies)."""
    lo, hi = pos.min(axis=0), pos.max(axis=0)
    ext = float(max(hi - lo))
    ext += 2 * max(0.06 * ext, 4 * body)
    c = (lo + hi) / 2
    return c[0] - ext / 2, c[0] + ext / 2, c[1] - ext / 2, c[1] + ext / 2


def _draw_panel(ax: Axes, config: TrialConfig, pos: np.ndarray, head: np.ndarray,
                panel: ModelPanel, view: tuple[float, float, float, float],
                width_px: float) -> None:
    from matplotlib.collections import PolyCollection
    from matplotlib.patches import Rectangle

    x0, x1, y0, y1 = view
    box = ax.get_position().transformed(ax.figure.transFigure)
    px = max(min(box.width, box.height), 50.0)
    body = float(config.swarm.body_radius)
    size = max(1.2 * body, 4.5 * (x1 - x0) / px)  # as render.draw_frame sizes the agents
    ax.add_patch(Rectangle((0, 0), config.arena.width, config.arena.height, fill=False,
                           lw=1.2, ec="black", zorder=0.5))
    dense = len(panel.links) / (3.0 * max(len(pos), 1))
    alpha = 0.7 if dense <= 1 else max(0.3, 0.7 / math.sqrt(dense))
    if len(panel.occluded):
        ax.add_line(polyline(pair_segments(pos, panel.occluded), color=OCCLUDED, lw=0.4,
                             alpha=0.22, zorder=3, gid="occluded"))
    if len(panel.links):
        ax.add_line(polyline(pair_segments(pos, panel.links), color=glyphs.LINK, lw=0.55,
                             alpha=alpha, zorder=4, gid="links"))
    if len(pos):
        ax.add_collection(PolyCollection(triangles(pos, head, size), facecolors=glyphs.AGENT,
                                         edgecolors="black", linewidths=0.25, zorder=5))
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_title("\n".join(_title_lines(panel, width_px)), fontsize=9)


def _title_lines(panel: ModelPanel, width_px: float) -> list[str]:
    """A panel's title: the model and its parameters, wrapped to the panel's width, then its
    degree and link counts."""
    import textwrap

    extra = f" · {len(panel.occluded)} occluded" if len(panel.occluded) else ""
    head_line = f"{panel.model} ({panel.params})" if panel.params else panel.model
    lines = textwrap.wrap(head_line, max(int(width_px / 6.5), 20))
    return lines + [f"mean degree |N_i| = {panel.mean_degree:.1f} · {len(panel.links)} "
                    f"links{extra}"]


def draw_models(fig: Figure, config: TrialConfig, pos: np.ndarray, head: np.ndarray,
                panels: Sequence[ModelPanel], *, panel: int = 400,
                header: str = "") -> list[Axes]:
    """Lay out and draw the panels side by side on ``fig`` (resized to fit), one legend strip
    below them and ``header`` above.

    Parameters
    ----------
    fig
        A matplotlib Figure with a canvas (its size is set here).
    config, pos, head, panels
        From :func:`swarm_state` and :func:`model_panels`: pos [N, 2] px, head [N] rad.
    panel
        Panel width (title included), pixels at 100 dpi.
    header
        One line of text above the panels.

    Returns
    -------
    The axes, one per panel.
    """
    k = len(panels)
    width = panel * k
    fig.set_size_inches(width / _LAYOUT_DPI, panel / _LAYOUT_DPI)
    entries: legend.Entries = {legend.AGENT_LABEL: legend.Entry(
        legend.AGENTS, (legend.agent_proxy(glyphs.AGENT),))}
    if any(len(p.links) for p in panels):
        entries[LINK_LABEL] = legend.Entry(legend.LINKS, (legend.line_proxy(glyphs.LINK,
                                                                            lw=1.0),))
    if any(len(p.occluded) for p in panels):
        entries[OCCLUDED_LABEL] = legend.Entry(legend.LINKS, (legend.line_proxy(
            OCCLUDED, lw=1.0, alpha=0.35),))
    leg = legend.add_legend(fig, entries, width=0.98 * width, loc="upper center",
                            frameon=False, borderaxespad=0.0)
    strip = math.ceil(leg.get_window_extent(fig.canvas.get_renderer()).height) + 8
    top_px = _HEADER_PX if header else 4
    height = top_px + panel + strip
    fig.set_size_inches(width / _LAYOUT_DPI, height / _LAYOUT_DPI)
    title_px = 16 + _TITLE_LINE_PX * max(len(_title_lines(p, panel)) for p in panels)
    side = panel - title_px - 4
    view = _view(pos, float(config.swarm.body_radius)) if len(pos) else (
        0.0, config.arena.width, 0.0, config.arena.height)
    axes = []
    for col, p in enumerate(panels):
        ax = fig.add_axes(((col * panel + (panel - side) / 2) / width,
                           (strip + 2) / height, side / width, side / height))
        _draw_panel(ax, config, pos, head, p, view, panel)
        axes.append(ax)
    leg.set_bbox_to_anchor((0.5, strip / height), transform=fig.transFigure)
    if header:
        fig.text(0.5, 1 - 6 / height, header, ha="center", va="top", fontsize=10)
    return axes


def figure_models(out: str | Path, *, N: int = 50, seed: int = 1,
                  models: Sequence[str] = ("metric", "topological", "visual"), at: int = 0,
                  driver: str = "metric", formats: Sequence[str] | None = None,
                  dpi: int = 200, panel: int = 400, **factors: Any) -> Path:
    """Write the figure of communication models (see the module's docstring).

    Parameters
    ----------
    out
        Path to write; its suffix is the format unless ``formats`` is given.
    N, seed, at, driver, **factors
        The swarm state (:func:`swarm_state`); ``factors`` also set the models' parameters
        (``d_met``, ``n_top``, ``d_vis``, ``phi``, ``body_radius``).
    models
        The panels, left to right: any registered models.
    formats
        Formats to write (``png``, ``pdf``, ``svg``), each as ``out`` with its suffix replaced;
        default: ``out``'s suffix.
    dpi
        Resolution of raster files, dots per inch.
    panel
        Panel width, pixels at 100 dpi: the figure is ``panel * len(models)`` wide.

    Returns
    -------
    The path written (of the first format).

    Raises
    ------
    ConfigError
        An unknown model or format, no model, a bad N, seed, at or configuration field.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    out = Path(out)
    formats = check_formats(out, formats, "the figure of models")
    models = list(models)
    if not models:
        raise ConfigError("figure_models needs at least one model", field="models")
    for m in models:
        get_model(m)  # unknown: a ConfigError naming the known ones
    if isinstance(dpi, bool) or int(dpi) != dpi or not 1 <= dpi <= 10_000:
        raise ConfigError(f"dpi must be an integer from 1 to 10000, got {dpi!r}", field="dpi")
    panel = int(panel)
    if panel < 100:
        raise ConfigError(f"panel must be >= 100 px, got {panel}", field="panel")
    config, pos, head = swarm_state(N, seed, at=at, driver=driver, **factors)
    panels = model_panels(config, pos, head, models)
    state = "t = 0, the trial's start" if at == 0 else f"t = {at} under the {driver} model"
    header = (f"the same {len(pos)} agents under each communication model (free swarming, "
              f"seed {seed}, {state})")
    fig = Figure(dpi=_LAYOUT_DPI, facecolor="white")
    FigureCanvasAgg(fig)
    draw_models(fig, config, pos, head, panels, panel=panel, header=header)
    return write_figure(fig, out, formats, int(dpi))
