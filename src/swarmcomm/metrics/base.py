"""What a metric is, and the metrics every trial records.

A metric is declared once, where it is computed: the metrics of every trial below
(:data:`COMMON`), a task's own in that task's file (``Task.metrics``). The analysis, the report,
the store and the command line read the catalogue of both
(:func:`swarmcomm.tasks.base.metric_catalog`), so a plugin task's metrics are analysed like the
built-ins with no other file touched (docs/model.md section 6).
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Metric", "COMMON"]


@dataclass(frozen=True)
class Metric:
    """A per-trial metric.

    Attributes
    ----------
    name : str
        Its column name (``PR``, ``NCC``).
    definition : str
        One sentence.
    unit : str
        ``%``, ``px``, ``iterations``, ``fraction`` ... ("" when dimensionless).
    higher_is_better : bool or None
        The direction in which a model is better, where one exists (a task's primary metric
        needs one); None for a descriptive metric.
    diagnostic : bool
        Checks the simulation rather than measuring the swarm (OVL): the analysis states its
        extreme instead of comparing models on it.
    title : str
        Its full name in a few words (``"agents within reach"``), for figure axes; the name
        when empty.
    """

    name: str
    definition: str
    unit: str = ""
    higher_is_better: bool | None = None
    diagnostic: bool = False
    title: str = ""

    @property
    def label(self) -> str:
        """``definition (unit)`` for axes and help texts."""
        return f"{self.name}: {self.definition}" + (f" ({self.unit})" if self.unit else "")


#: Recorded for every task (graph metrics and order parameters are per-iteration series).
COMMON: tuple[Metric, ...] = (
    Metric("NCC", "number of weakly connected components, averaged over iterations",
           "components", False, title="connected components"),
    Metric("SCC", "mean local clustering coefficient (undirected; degree < 2 counts 0), "
           "averaged", "fraction", title="clustering coefficient"),
    Metric("D", "percent increase of the mean pairwise agent distance, first to last iteration",
           "%", True, title="dispersion increase"),
    Metric("I", "percent of agents whose N_i is empty, averaged", "%", False, title="isolated agents"),
    Metric("POL", "polarisation |mean unit heading|, averaged", "fraction",
           title="polarisation"),
    Metric("MIL", "milling |mean over agents of unit(p_i - centroid) x h_i|, averaged",
           "fraction", title="milling"),
    Metric("DEG", "mean out-degree |N_i| (links per agent), averaged", "links",
           title="mean degree"),
    Metric("OVL", "deepest overlap of two bodies (or a body and a wall or solid) left after "
           "contact resolution in the trial (0 with rigid bodies; without them, how deep "
           "bodies interpenetrate)", "px", None, diagnostic=True,
           title="deepest overlap"),
)
