"""Compiled ``observe`` of the goal and rally tasks (docs/model.md sections 5.2, 5.3 and 6).

One call per iteration for a whole batch does what the numpy hooks did in five: one hop of
information along links (goal only; pulled along N_i or pushed along reversed links, the
goal's ``spread``), who is inside the area, the DINF bookkeeping and the
first / all-informed iterations. The float arithmetic is the numpy form's, in the same order
(libm's hypot, then ``<=``; DINF summed only where it is defined), so the results are equal to
it bit for bit (``tests/reference/tasks_ref.py``).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

__all__ = ["InformedArrays", "informed_observe", "hop", "push_hop", "direct_influence"]


class InformedArrays(NamedTuple):
    """The arrays of :class:`swarmcomm.tasks.goal.InformedState` that ``observe`` updates (in
    place), bundled for the kernel.

    informed, ever : [B, N] bool
        Informed agents; agents ever inside the area.
    dinf_now, dinf_sum, dinf_n : [B] float64
        This iteration's DINF (NaN where undefined), its sum and the number of iterations
        that counted.
    first, everyone : [B] int64
        Iteration of the first informed agent and of all informed (-1 until then).
    """

    informed: np.ndarray
    ever: np.ndarray
    dinf_now: np.ndarray
    dinf_sum: np.ndarray
    dinf_n: np.ndarray
    first: np.ndarray
    everyone: np.ndarray


@njit(cache=True)
def _before_hop(informed, b, n, before):
    """Copy trial b's informed agents into ``before`` [n] (the state the hop reads); False when
    nobody or everybody is informed, which a hop cannot change."""
    n_inf = 0
    for i in range(n):
        before[i] = informed[b, i]
        if before[i]:
            n_inf += 1
    return 0 < n_inf < n


@njit(cache=True)
def hop(indptr, indices, informed, n):
    """One hop of information along links: :func:`swarmcomm.metrics.task.spread` (i becomes
    informed if some j in N_i was informed before the hop), skipping the trials where nobody
    or everybody is informed, which a hop cannot change. informed [B, N] bool, in place."""
    before = np.empty(n, np.bool_)
    for b in range(informed.shape[0]):
        if not _before_hop(informed, b, n, before):
            continue
        for i in range(n):
            if before[i]:
                continue
            for s in range(indptr[b, i], indptr[b, i + 1]):
                j = indices[b, s]
                if j < n and before[j]:
                    informed[b, i] = True
                    break


@njit(cache=True)
def push_hop(indptr, indices, informed, n):
    """One hop of information along reversed links (goal's ``spread: push``, docs/model.md
    section 5.2): every agent in N_j of an agent j informed before the hop becomes informed,
    skipping the trials where nobody or everybody is informed. informed [B, N] bool, in place.
    """
    before = np.empty(n, np.bool_)
    for b in range(informed.shape[0]):
        if not _before_hop(informed, b, n, before):
            continue
        for j in range(n):
            if not before[j]:
                continue
            for s in range(indptr[b, j], indptr[b, j + 1]):
                i = indices[b, s]
                if i < n:
                    informed[b, i] = True


@njit(cache=True)
def direct_influence(indptr, indices, informed, n, out):
    """DINF of one iteration: :func:`swarmcomm.metrics.task.direct_influence`, the same
    fractions, with less work: a trial with no informed or no uninformed agent is NaN without
    reading its links, and an uninformed agent's row stops at its first informed neighbour.

    indptr [B, n + 1], indices [B, C]; informed [B, N] bool; out [B] float64.
    """
    linked = np.zeros(n, np.bool_)
    for b in range(informed.shape[0]):
        n_inf = 0
        for i in range(n):
            if informed[b, i]:
                n_inf += 1
        n_un = n - n_inf
        if n_inf == 0 or n_un == 0:
            out[b] = np.nan
            continue
        linked[:] = False
        for i in range(n):
            if informed[b, i]:  # its uninformed neighbours are linked to an informed agent
                for s in range(indptr[b, i], indptr[b, i + 1]):
                    j = indices[b, s]
                    if j < n and not informed[b, j]:
                        linked[j] = True
            elif not linked[i]:  # linked once it has an informed neighbour
                for s in range(indptr[b, i], indptr[b, i + 1]):
                    j = indices[b, s]
                    if j < n and informed[b, j]:
                        linked[i] = True
                        break
        count = 0
        for i in range(n):
            if linked[i]:
                count += 1
        out[b] = count / n_un


@njit(cache=True)
def informed_observe(indptr, indices, pos, point, radius, spread, push, t, st):
    """The events of iteration t of goal (``spread``) or rally (not ``spread``), in place.

    Parameters
    ----------
    indptr : [B, N + 1] int64; indices : [B, C] int32
        The neighbour graph N_i(t) (nodes >= N, task bodies, are ignored).
    pos : [B, N, 2] float64, px
    point : [B, 2] float64, px
        The goal or rally point.
    radius : float, px
        An agent within it (inclusive) is inside the area.
    spread : bool
        Goal: information first spreads one hop along links (:func:`hop`), and agents inside
        become informed. Rally: the informed agents stay those of the start.
    push : bool
        With ``spread``: the hop runs along reversed links (:func:`push_hop`, an informed j
        informs the agents in N_j) instead of i learning from N_i.
    t : int
        The iteration.
    st : InformedArrays
        Updated: informed (goal), ever |= inside, DINF of iteration t (summed where defined),
        first and everyone.
    """
    n_b, n = pos.shape[0], pos.shape[1]
    informed = st.informed
    if spread:
        if push:
            push_hop(indptr, indices, informed, n)
        else:
            hop(indptr, indices, informed, n)
    for b in range(n_b):
        px = point[b, 0]
        py = point[b, 1]
        for i in range(n):
            if math.hypot(pos[b, i, 0] - px, pos[b, i, 1] - py) <= radius:
                st.ever[b, i] = True
                if spread:
                    informed[b, i] = True
    direct_influence(indptr, indices, informed, n, st.dinf_now)
    for b in range(n_b):
        now = st.dinf_now[b]
        if not np.isnan(now):
            st.dinf_sum[b] += now
            st.dinf_n[b] += 1.0
        anyone = False
        everyone = True
        for i in range(n):
            if informed[b, i]:
                anyone = True
            else:
                everyone = False
        if st.first[b] < 0 and anyone:
            st.first[b] = t
        if st.everyone[b] < 0 and everyone:
            st.everyone[b] = t
