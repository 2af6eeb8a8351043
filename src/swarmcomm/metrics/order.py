"""Order parameters of collective motion: polarisation and milling (docs/model.md section 6).

Both are the standard order parameters of Couzin et al. (2002) and Tunstrøm et al. (2013):

- polarisation ``POL = |(1/N) sum_i h_i|``, 1 when every agent heads the same way;
- milling ``MIL = |(1/N) sum_i unit(p_i - c) x h_i|`` with ``c`` the swarm's centroid and ``x``
  the 2D cross product, 1 when the swarm rotates as a ring about its centre, about 0 for a
  translating or disordered swarm. An agent exactly at the centroid contributes 0.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["order_parameters", "order_parameters_vec"]


@njit(cache=True)
def order_parameters_vec(pos, hvec, pol, mil, r):
    """POL and MIL of every trial of a batch at one iteration, from the unit heading vectors.

    Parameters
    ----------
    pos : [B, N, 2] px; hvec : [B, N, 2]
        Positions and unit heading vectors h_i (the :class:`~swarmcomm.stepper.Stepper`'s
        ``hvec``: no cosine or sine to take).
    pol, mil : [B, R] float64
        Receive column ``r`` (the recorded iteration).
    """
    n_b = pos.shape[0]
    n = pos.shape[1]
    for b in range(n_b):
        if n == 0:
            pol[b, r] = 0.0
            mil[b, r] = 0.0
            continue
        cx = 0.0
        cy = 0.0
        for i in range(n):
            cx += pos[b, i, 0]
            cy += pos[b, i, 1]
        cx /= n
        cy /= n
        hx = 0.0
        hy = 0.0
        m = 0.0
        for i in range(n):
            c = hvec[b, i, 0]
            s = hvec[b, i, 1]
            hx += c
            hy += s
            dx = pos[b, i, 0] - cx
            dy = pos[b, i, 1] - cy
            d = math.sqrt(dx * dx + dy * dy)
            if d > 0.0:
                m += (dx * s - dy * c) / d
        pol[b, r] = math.sqrt(hx * hx + hy * hy) / n
        mil[b, r] = abs(m) / n


@njit(cache=True)
def order_parameters(pos, head, pol, mil, r):
    """POL and MIL of every trial of a batch at one iteration, from the heading angles:
    :func:`order_parameters_vec` of (cos, sin) of ``head``.

    Parameters
    ----------
    pos : [B, N, 2] px; head : [B, N] rad
    pol, mil : [B, R] float64
        Receive column ``r`` (the recorded iteration).
    """
    hvec = np.empty(head.shape + (2,))
    for b in range(head.shape[0]):
        for i in range(head.shape[1]):
            hvec[b, i, 0] = math.cos(head[b, i])
            hvec[b, i, 1] = math.sin(head[b, i])
    order_parameters_vec(pos, hvec, pol, mil, r)
