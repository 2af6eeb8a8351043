"""The assumptions of the one-way ANOVA, checked per task and metric.

Two checks, both from :mod:`scipy.stats`:

- **Equal variances**: Levene's test centred on the group medians (Brown and Forsythe 1974),
  robust to the skewed, bounded metrics of a swarm study.
- **Normal residuals**: the residuals (each value minus its group's mean) by Shapiro-Wilk up
  to 5,000 observations, by D'Agostino and Pearson's K-squared beyond (Shapiro-Wilk's p-value
  is not reliable there), with their skewness and excess kurtosis. With thousands of trials
  these tests reject trivial departures; the skewness and kurtosis say how large they are.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import asdict, dataclass

import numpy as np
from scipy import stats as sps

__all__ = ["Assumptions", "check_assumptions", "SHAPIRO_MAX_N"]

#: Largest sample tested with Shapiro-Wilk; larger ones use D'Agostino-Pearson.
SHAPIRO_MAX_N: int = 5000


@dataclass(frozen=True)
class Assumptions:
    """The checks of one ANOVA.

    Attributes
    ----------
    n : int
        Observations.
    levene_W, levene_p : float
        Brown-Forsythe (median-centred Levene) statistic and p-value.
    normality_test : str
        ``"Shapiro-Wilk"``, ``"D'Agostino-Pearson"`` or ``""`` (too few residuals).
    normality_stat, normality_p : float
        Its statistic and p-value.
    skew, excess_kurtosis : float
        Of the residuals (0 and 0 for a normal sample).
    """

    n: int
    levene_W: float
    levene_p: float
    normality_test: str
    normality_stat: float
    normality_p: float
    skew: float
    excess_kurtosis: float

    def as_dict(self) -> dict[str, float | int | str]:
        """Return the fields as a plain dictionary."""
        return asdict(self)


def check_assumptions(values: np.ndarray, groups: np.ndarray) -> Assumptions:
    """Levene (median-centred) and residual normality of a one-way layout.

    Parameters
    ----------
    values : array_like of float, shape (n,)
        Observations (finite).
    groups : array_like, shape (n,)
        Group label of each observation.

    Returns
    -------
    Assumptions
        Statistics NaN where undefined (a single group, fewer than 3 residuals, no
        variance).
    """
    y = np.asarray(values, dtype=float)
    g = np.asarray(groups).astype(str)
    labels, inverse = np.unique(g, return_inverse=True)
    n = int(y.size)
    nan = math.nan
    w = lp = nan
    samples = [y[inverse == i] for i in range(labels.size)]
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")
        if labels.size >= 2 and all(s.size >= 2 for s in samples) and np.ptp(y) > 0:
            res = sps.levene(*samples, center="median")
            w, lp = float(res.statistic), float(res.pvalue)
        resid = y - (np.bincount(inverse, weights=y) / np.bincount(inverse))[inverse] \
            if n else y
        if n < 3 or np.ptp(resid) <= 1e-12 * max(float(np.max(np.abs(y))), 1e-300):
            return Assumptions(n, w, lp, "", nan, nan, nan, nan)
        if n <= SHAPIRO_MAX_N:
            test, res = "Shapiro-Wilk", sps.shapiro(resid)
        elif n >= 8:
            test, res = "D'Agostino-Pearson", sps.normaltest(resid)
        skew = float(sps.skew(resid))
        kurt = float(sps.kurtosis(resid))
    return Assumptions(n, w, lp, test, float(res.statistic), float(res.pvalue), skew, kurt)
