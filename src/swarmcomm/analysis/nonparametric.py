"""The non-parametric companion of the one-way ANOVA: Kruskal-Wallis with Dunn's test.

Bounded, zero-inflated metrics (a percentage found, a fraction of the swarm) are far from the
normal errors the ANOVA assumes; the rank tests make no such assumption. The statistics come
from the libraries: :func:`scipy.stats.kruskal` (H corrected for ties) and
:func:`scikit_posthocs.posthoc_dunn` (z tests of mean ranks, tie-corrected).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from itertools import combinations

import numpy as np
import pandas as pd
from scipy import stats as sps

__all__ = ["KruskalResult", "kruskal_wallis", "dunn", "DUNN_COLUMNS"]

#: Columns of :func:`dunn`'s result.
DUNN_COLUMNS: list[str] = ["model_a", "model_b", "mean_rank_a", "mean_rank_b", "n_a", "n_b",
                           "p"]


@dataclass(frozen=True)
class KruskalResult:
    """A Kruskal-Wallis H test.

    Attributes
    ----------
    H, df, p : float
        The tie-corrected statistic, its chi-squared degrees of freedom (k - 1) and p-value
        (NaN when undefined: fewer than two groups, or every value tied).
    epsilon_sq : float
        Effect size epsilon squared, H / (n - 1) (Tomczak and Tomczak 2014).
    n, k : int
        Number of observations and of groups.
    """

    H: float
    df: float
    p: float
    epsilon_sq: float
    n: int
    k: int

    def as_dict(self) -> dict[str, float]:
        """Return the fields as a plain dictionary."""
        return asdict(self)


def kruskal_wallis(values: np.ndarray, groups: np.ndarray) -> KruskalResult:
    """Kruskal-Wallis test of ``values`` by ``groups``.

    Parameters
    ----------
    values : array_like of float, shape (n,)
        Observations (finite).
    groups : array_like, shape (n,)
        Group label of each observation.

    Returns
    -------
    KruskalResult
    """
    y = np.asarray(values, dtype=float)
    g = np.asarray(groups).astype(str)
    labels = np.unique(g)
    n, k = int(y.size), int(labels.size)
    if k < 2 or n <= k or np.ptp(y) == 0:
        return KruskalResult(math.nan, float(max(k - 1, 0)), math.nan, math.nan, n, k)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = sps.kruskal(*[y[g == m] for m in labels])
    h = float(res.statistic)
    return KruskalResult(h, float(k - 1), float(res.pvalue), h / (n - 1), n, k)


def dunn(values: np.ndarray, groups: np.ndarray, p_adjust: str | None = None,
         order: Sequence[str] | None = None) -> pd.DataFrame:
    """Dunn's test of every pair of groups (mean ranks of the pooled sample).

    Parameters
    ----------
    values : array_like of float, shape (n,)
        Observations (finite).
    groups : array_like of str, shape (n,)
        Group label of each observation.
    p_adjust : str, optional
        A :func:`statsmodels.stats.multitest.multipletests` method (``"holm"``); None: none.
    order : sequence of str, optional
        Order of the groups; pairs are (earlier, later). Default: sorted labels.

    Returns
    -------
    pandas.DataFrame
        One row per pair, columns :data:`DUNN_COLUMNS` (p NaN when every value is tied).
    """
    import scikit_posthocs as sp

    y = np.asarray(values, dtype=float)
    g = np.asarray(groups).astype(str)
    frame = pd.DataFrame({"y": y, "g": g, "rank": sps.rankdata(y)})
    by = frame.groupby("g")["rank"].agg(["count", "mean"])
    names = [m for m in (order if order is not None else sorted(by.index)) if m in by.index]
    pm = None
    if len(names) >= 2 and np.ptp(y) > 0:
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore")
            pm = sp.posthoc_dunn(frame, val_col="y", group_col="g", p_adjust=p_adjust)
    rows = [{"model_a": a, "model_b": b, "mean_rank_a": float(by.loc[a, "mean"]),
             "mean_rank_b": float(by.loc[b, "mean"]), "n_a": int(by.loc[a, "count"]),
             "n_b": int(by.loc[b, "count"]),
             "p": float(pm.loc[a, b]) if pm is not None else math.nan}
            for a, b in combinations(names, 2)]
    return pd.DataFrame(rows, columns=DUNN_COLUMNS)
