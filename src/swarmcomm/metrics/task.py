"""Task metrics and the compiled per-iteration bookkeeping behind them (docs/model.md section 6).

Each metric is one function here; tasks call them from their ``observe`` and ``finish`` hooks on
whole batches and declare what they record in ``Task.metrics``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from swarmcomm.kernels.pull import within_batch
from swarmcomm.metrics.base import Metric

#: Metrics shared by several tasks (each task lists the ones it records in ``Task.metrics``).
#: PR, the study's percent reached: "the fraction of the swarm that reached the goal (50 pixels
#: around goal's center)", every agent that was within the reach radius at least once (the
#: primary metric of goal and rally; docs/model.md sections 6 and 8).
PR = Metric("PR", "percent of agents within the reach radius of the goal / rally point at "
            "least once during the trial (any iteration, or the final state): the study's "
            "percent reached", "%", True, title="agents within reach")
#: PR_end, the final state alone, kept as a diagnostic beside PR (still compared across models:
#: ``diagnostic`` stays False): a disk of the study's 50 px cannot hold most of a spaced swarm
#: at one time, so it measures the area's capacity more than the task.
PR_END = Metric("PR_end", "percent of agents within the reach radius of the goal / rally "
                "point in the final state (a diagnostic beside PR: a 50 px disk cannot hold "
                "most of a spaced swarm at one time)", "%", True,
                title="agents within reach at the end")
DINF = Metric("DINF", "fraction of uninformed agents linked (either direction) to an informed "
              "agent, averaged over iterations that have both", "fraction", True,
              title="uninformed linked to informed")


@njit(cache=True)
def discover(pos, targets, found, radius):
    """Mark targets within ``radius`` of any agent as found (for good).

    pos [B, N, 2]; targets [B, T, 2]; found [B, T] bool (updated in place).
    """
    r2 = radius * radius
    for b in range(pos.shape[0]):
        for q in range(targets.shape[1]):
            if found[b, q]:
                continue
            tx = targets[b, q, 0]
            ty = targets[b, q, 1]
            for i in range(pos.shape[1]):
                dx = pos[b, i, 0] - tx
                dy = pos[b, i, 1] - ty
                if dx * dx + dy * dy <= r2:
                    found[b, q] = True
                    break


@njit(cache=True)
def spread(indptr, indices, informed, n):
    """One hop of information along links: i becomes informed if some j in N_i is informed.

    Synchronous: reads the informed state before the hop. informed [B, N] bool, in place.
    """
    for b in range(informed.shape[0]):
        before = informed[b].copy()
        for i in range(n):
            if before[i]:
                continue
            for s in range(indptr[b, i], indptr[b, i + 1]):
                j = indices[b, s]
                if j < n and before[j]:
                    informed[b, i] = True
                    break


@njit(cache=True)
def direct_influence(indptr, indices, informed, n, out):
    """Fraction of uninformed agents linked (either direction) to an informed agent.

    out [B] receives the fraction, or NaN when the trial has no informed or no uninformed agent.
    """
    for b in range(informed.shape[0]):
        linked = np.zeros(n, np.bool_)
        n_inf = 0
        for i in range(n):
            if informed[b, i]:
                n_inf += 1
            for s in range(indptr[b, i], indptr[b, i + 1]):
                j = indices[b, s]
                if j >= n:
                    continue
                if informed[b, j] and not informed[b, i]:
                    linked[i] = True
                elif informed[b, i] and not informed[b, j]:
                    linked[j] = True
        n_un = n - n_inf
        if n_inf == 0 or n_un == 0:
            out[b] = np.nan
        else:
            out[b] = linked.sum() / n_un


@njit(cache=True)
def reaches(indptr, indices, n, target, sees, reached):
    """Agents with a directed path of links to node ``target`` (the leader).

    sees [B, N] bool receives "target in N_i"; reached [B, N] bool receives "some path
    i -> ... -> target" (breadth-first search over reversed links).
    """
    for b in range(indptr.shape[0]):
        ip = indptr[b]
        ix = indices[b]
        # Reverse adjacency among agents: rev[j] lists i with j in N_i.
        cnt = np.zeros(n + 1, np.int64)
        for i in range(n):
            for s in range(ip[i], ip[i + 1]):
                j = ix[s]
                if j < n:
                    cnt[j + 1] += 1
        for j in range(n):
            cnt[j + 1] += cnt[j]
        rev = np.empty(cnt[n], np.int64)
        fill = cnt[:-1].copy()
        queue = np.empty(n, np.int64)
        head = 0
        tail = 0
        for i in range(n):
            sees[b, i] = False
            reached[b, i] = False
            for s in range(ip[i], ip[i + 1]):
                j = ix[s]
                if j < n:
                    rev[fill[j]] = i
                    fill[j] += 1
                elif j == target:
                    sees[b, i] = True
        for i in range(n):
            if sees[b, i]:
                reached[b, i] = True
                queue[tail] = i
                tail += 1
        while head < tail:
            j = queue[head]
            head += 1
            for s in range(cnt[j], cnt[j + 1]):
                i = rev[s]
                if not reached[b, i]:
                    reached[b, i] = True
                    queue[tail] = i
                    tail += 1


def percent_found(found: np.ndarray) -> np.ndarray:
    """PF: percent of targets found, per trial. found [B, T] bool -> [B]."""
    if found.shape[1] == 0:
        return np.full(found.shape[0], np.nan)
    return 100.0 * found.mean(axis=1)


def within(pos: np.ndarray, point: np.ndarray, radius: float) -> np.ndarray:
    """[B, N] bool: agents within ``radius`` (inclusive) of ``point`` [B, 2]. pos [B, N, 2]."""
    out = np.empty(pos.shape[:2], np.bool_)
    point = np.broadcast_to(point, (pos.shape[0], 2))  # numpy's broadcasting (or its error)
    within_batch(np.ascontiguousarray(pos, np.float64), np.ascontiguousarray(point, np.float64),
                 float(radius), out)
    return out


def percent_reached(pos: np.ndarray, point: np.ndarray, radius: float) -> np.ndarray:
    """PR_end: percent of agents within ``radius`` of ``point`` [B, 2] now. pos [B, N, 2] -> [B]."""
    return 100.0 * within(pos, point, radius).mean(axis=1)


def percent_ever(ever: np.ndarray) -> np.ndarray:
    """PR: percent of agents that were ever within the reach radius (the iterations' events
    and the final state). ever [B, N] bool -> [B]."""
    return 100.0 * ever.mean(axis=1)


def latency(first: np.ndarray, everyone: np.ndarray, steps: int) -> np.ndarray:
    """L: iterations from the first informed agent to all informed; ``steps`` if never.

    first, everyone [B] int: iteration of the first informed agent / of everyone informed,
    -1 when it never happened.
    """
    return np.where((first >= 0) & (everyone >= 0), everyone - first, steps).astype(float)


def nan_mean(total: np.ndarray, count: np.ndarray) -> np.ndarray:
    """Mean of accumulated values over the iterations that counted (0 when none did)."""
    return np.where(count > 0, total / np.maximum(count, 1), 0.0)
