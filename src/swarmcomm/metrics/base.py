"""What a metric is, the metrics every trial records, and metric plugins.

A metric is declared once, where it is computed: the graph metrics and order parameters of
every trial below (:data:`COMMON`, computed in the step loop), a task's own in that task's file
(``Task.metrics``), and a metric plugin in its own file: a :class:`TrialMetric` subclass whose
hooks compute it for a batch of trials, registered in :data:`METRICS` (the built-ins are the
modules of this package, such as ``dispersion.py``; third-party ones come through the
``swarmcomm.metrics`` entry points or ``--plugin MODULE``). The analysis, the report, the
store and the command line read the catalogue of all three
(:func:`swarmcomm.tasks.base.metric_catalog`), so a plugin's metrics are analysed like the
built-ins with no other file touched (docs/model.md section 6).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from swarmcomm.registry import Registry

if TYPE_CHECKING:  # pragma: no cover - types only
    from swarmcomm.config import TrialConfig

__all__ = ["Metric", "COMMON", "TrialMetric", "METRICS", "register_metric", "metric_plugins"]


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
    censored : bool
        A time to an event that is set to the trial length (``steps``, iterations) when the
        event never happens: right-censored there. The analysis treats it as a time
        (Kaplan-Meier, log-rank), never with an ANOVA (docs/model.md section 7.1).
    """

    name: str
    definition: str
    unit: str = ""
    higher_is_better: bool | None = None
    diagnostic: bool = False
    title: str = ""
    censored: bool = False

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


class TrialMetric:
    """Base class of metric plugins: one metric, computed by hooks over a batch of trials.

    Declare the metric with the class attributes (as :class:`Metric` names them) and
    implement :meth:`finish`; :meth:`start` and :meth:`observe` are optional. The step loop
    (:func:`swarmcomm.simulate.simulate_batch`) calls them for every trial of a task the
    metric applies to; plain numpy is enough (a per-iteration ``observe`` in Python costs
    about a microsecond per call, so it is called only when a subclass defines it).

    Attributes
    ----------
    name, definition, unit, higher_is_better, title, censored
        The declaration (see :class:`Metric`).
    tasks : tuple of str
        The tasks it is recorded for; empty: every task.
    """

    name: ClassVar[str] = ""
    definition: ClassVar[str] = ""
    unit: ClassVar[str] = ""
    higher_is_better: ClassVar[bool | None] = None
    title: ClassVar[str] = ""
    censored: ClassVar[bool] = False
    tasks: ClassVar[tuple[str, ...]] = ()

    @property
    def declaration(self) -> Metric:
        """The metric as the catalogue lists it."""
        return Metric(self.name, self.definition, self.unit, self.higher_is_better,
                      title=self.title, censored=self.censored)

    def applies_to(self, task: str) -> bool:
        """Whether trials of ``task`` record this metric."""
        return not self.tasks or task in self.tasks

    def start(self, cfg: TrialConfig, pos: np.ndarray, head: np.ndarray) -> Any:
        """The metric's state for a batch, from the initial state.

        Parameters
        ----------
        cfg : TrialConfig
            The batch's configuration.
        pos : ndarray, shape (B, N, 2)
            Positions, px, after the first contact resolution (iteration 0).
        head : ndarray, shape (B, N)
            Headings, rad.
        """
        return None

    def observe(self, state: Any, t: int, pos: np.ndarray, head: np.ndarray,
                graph: Any) -> None:
        """Called at every iteration ``t`` before the agents move, with that iteration's
        neighbour graph (:class:`swarmcomm.comm.base.Graph`: CSR rows per trial)."""
        return None

    def finish(self, state: Any, pos: np.ndarray, head: np.ndarray) -> np.ndarray:
        """The metric per trial, shape (B,), from the final state (``pos`` (B, N, 2) px,
        ``head`` (B, N) rad)."""
        raise NotImplementedError

    def observes(self) -> bool:
        """Whether the subclass defines :meth:`observe` (else the loop skips the call)."""
        return type(self).observe is not TrialMetric.observe


#: The one registry of metric plugins (built-ins, entry points ``swarmcomm.metrics``, and any
#: metric registered by hand).
METRICS: Registry[TrialMetric] = Registry("metric", "swarmcomm.metrics", "swarmcomm.metrics",
                                          field="metrics")


def register_metric(cls: type[TrialMetric]) -> type[TrialMetric]:
    """Class decorator: add a metric plugin to the registry under ``cls.name``."""
    if not (isinstance(cls, type) and issubclass(cls, TrialMetric)):
        raise TypeError(f"{cls!r} is not a swarmcomm.metrics.TrialMetric subclass")
    return METRICS.register(cls)


def metric_plugins(task: str | None = None) -> list[TrialMetric]:
    """The registered metric plugins (those recorded for ``task`` if given), by name."""
    out = [METRICS.get(n) for n in METRICS.names()]
    return [m for m in out if task is None or m.applies_to(task)]
