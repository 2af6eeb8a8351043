"""Plain references of the built-in tasks' per-iteration hooks (docs/model.md section 5).

These are the hooks as they were written in numpy before they were compiled (issue 23): every
function here is a verbatim copy of the old code, kept so that the compiled hooks can be tested
equal to them, bit for bit, on random states (``tests/tasks/test_tasks_fast.py``); the one
addition, :func:`push_ref`, is the goal's ``spread: push`` hop written plainly. They call
only the kernels that were already compiled then (the graph bookkeeping of
:mod:`swarmcomm.metrics.task`, :func:`swarmcomm.kernels.pull.pull_batch`,
:func:`swarmcomm.tasks.predators.keep_apart`; ``largest_component`` as it was is copied here).

:func:`reference` wraps a task so that its hooks are these while ``init``, ``finish`` and the
rest stay the task's own: a whole trial run through it is today's trial.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from swarmcomm.comm.base import Graph
from swarmcomm.kernels.pull import pull_batch
from swarmcomm.metrics.task import direct_influence, discover, reaches, spread, within
from swarmcomm.tasks import predators as pr
from swarmcomm.tasks.base import Task
from swarmcomm.tasks.composite import Composite, own_links

__all__ = ["pull_ref", "push_ref", "record_ref", "largest_component_ref", "HOOKS", "reference",
           "place_ref", "place_disks_ref", "place_in_disk_ref"]

TOUCH = 0.05
PRED_SWEEPS = 50


# ----------------------------------------------------------------------------- kernels
@njit(cache=True)
def _root(parent, i):
    while parent[i] != i:
        parent[i] = parent[parent[i]]
        i = parent[i]
    return i


@njit(cache=True)
def largest_component_ref(indptr, indices, n, out):
    """``swarmcomm.tasks.predators.largest_component`` as it was (every link visited)."""
    parent = np.empty(n, np.int64)
    size = np.empty(n, np.int64)
    for b in range(indptr.shape[0]):
        for i in range(n):
            parent[i] = i
            size[i] = 1
        best = 1 if n > 0 else 0
        for i in range(n):
            for s in range(indptr[b, i], indptr[b, i + 1]):
                j = indices[b, s]
                if j >= n:
                    continue
                ri = _root(parent, i)
                rj = _root(parent, j)
                if ri == rj:
                    continue
                if size[ri] < size[rj]:
                    ri, rj = rj, ri
                parent[rj] = ri
                size[ri] += size[rj]
                if size[ri] > best:
                    best = size[ri]
        out[b] = best / n if n > 0 else 0.0


# ----------------------------------------------------------------------------- base.pull
def pull_ref(pos, point, weight, mask=None, away=False):
    """``swarmcomm.tasks.base.pull`` as it was."""
    pos = np.ascontiguousarray(pos, np.float64)
    target = point[:, None, :] if point.ndim == 2 else point
    if target.shape[0] != pos.shape[0] or target.shape[1] not in (1, pos.shape[1]):
        target = np.broadcast_to(target, pos.shape)
    mask = None if mask is None else np.asarray(mask)
    boolean = mask is not None and mask.dtype == np.bool_
    kernel_mask = (np.ascontiguousarray(np.broadcast_to(mask, pos.shape[:2])) if boolean
                   else np.zeros((len(pos), 0), np.bool_))
    out = np.empty_like(pos)
    pull_batch(pos, np.ascontiguousarray(target, np.float64), float(weight), kernel_mask,
               bool(away), out)
    if mask is not None and not boolean:
        out *= mask[..., None]
    return out


# ----------------------------------------------------------------------------- goal, rally
def record_ref(ts, t, graph):
    """``Informed.record`` as it was."""
    inf = ts.informed
    direct_influence(graph.indptr, graph.indices, inf, inf.shape[1], ts.dinf_now)
    ok = ~np.isnan(ts.dinf_now)
    ts.dinf_sum[ok] += ts.dinf_now[ok]
    ts.dinf_n[ok] += 1
    anyone = inf.any(axis=1)
    ts.first[(ts.first < 0) & anyone] = t
    ts.everyone[(ts.everyone < 0) & inf.all(axis=1)] = t


def push_ref(indptr, indices, informed, n):
    """One hop along reversed links (goal's ``spread: push``), in plain Python: i becomes
    informed when some j informed before the hop has i in N_j. informed [B, N], in place."""
    for b in range(informed.shape[0]):
        before = informed[b].copy()
        for j in range(n):
            if before[j]:
                for s in range(indptr[b, j], indptr[b, j + 1]):
                    if indices[b, s] < n:
                        informed[b, indices[b, s]] = True


def goal_observe(ts, t, pos, head, graph):
    if ts.spread == "push":
        push_ref(graph.indptr, graph.indices, ts.informed, pos.shape[1])
    else:
        spread(graph.indptr, graph.indices, ts.informed, pos.shape[1])
    inside = within(pos, ts.goal, ts.radius)
    ts.informed |= inside
    ts.ever |= inside
    record_ref(ts, t, graph)


def goal_force(ts, pos, head, graph):
    return pull_ref(pos, ts.goal, ts.omega, ts.informed)


def rally_observe(ts, t, pos, head, graph):
    ts.ever |= within(pos, ts.point, ts.radius)
    record_ref(ts, t, graph)


def rally_force(ts, pos, head, graph):
    return pull_ref(pos, ts.point, ts.omega, ts.informed)


# ----------------------------------------------------------------------------- targets, disperse
def targets_observe(ts, t, pos, head, graph):
    discover(pos, ts.targets, ts.found, ts.radius)


def disperse_force(ts, pos, head, graph):
    return pull_ref(pos, ts.centre, ts.s, away=True)


# ----------------------------------------------------------------------------- follow
def follow_observe(ts, t, pos, head, graph):
    n = pos.shape[1]
    reaches(graph.indptr, graph.indices, n, n, ts.sees, ts.reached)
    ts.astk += ts.sees
    ts.sstk += ts.sees.any(axis=1)
    ts.ever |= ts.reached


def follow_force(ts, pos, head, graph):
    return pull_ref(pos, ts.leader[:, 0, :], ts.omega, ts.sees)


def follow_move(ts, t):
    th = ts.lhead[:, 0] + ts.noise[:, t]
    x = ts.leader[:, 0, 0] + ts.speed * np.cos(th)
    y = ts.leader[:, 0, 1] + ts.speed * np.sin(th)
    lo, hx, hy = ts.body, ts.width - ts.body, ts.height - ts.body
    hit_x = (x < lo) | (x > hx)
    hit_y = (y < lo) | (y > hy)
    vx = np.where(hit_x, -np.cos(th), np.cos(th))
    vy = np.where(hit_y, -np.sin(th), np.sin(th))
    th = np.arctan2(vy, vx)
    ts.leader[:, 0, 0] = np.clip(np.where(hit_x, ts.leader[:, 0, 0], x), lo, hx)
    ts.leader[:, 0, 1] = np.clip(np.where(hit_y, ts.leader[:, 0, 1], y), lo, hy)
    ts.lhead[:, 0] = th


def follow_bodies(ts):
    return ts.leader, ts.lhead


# ----------------------------------------------------------------------------- avoid
def free_centroid(pos, captured):
    free = ~captured
    free = np.where(free.any(axis=1, keepdims=True), free, True)
    w = free[..., None].astype(np.float64)
    return (pos * w).sum(axis=1) / w.sum(axis=1)


def nearest_free(q, pos, captured):
    d2 = ((pos[:, None, :, :] - q[:, :, None, :]) ** 2).sum(axis=-1)  # [B, P, N]
    blocked = captured & ~captured.all(axis=1, keepdims=True)
    d2 = np.where(blocked[:, None, :], np.inf, d2)
    j = np.argmin(d2, axis=2)  # [B, P]
    return np.take_along_axis(pos, j[..., None], axis=1)


def ring_aims(centre, u, radius):
    r = np.asarray(radius, np.float64)
    if r.ndim:
        r = r[..., None]
    return centre[:, None, :] + u * r


def encircle_aims(q, centre, u, step, rho_min):
    rho = np.hypot(q[..., 0] - centre[:, None, 0], q[..., 1] - centre[:, None, 1])
    return ring_aims(centre, u, np.maximum(rho - step, rho_min))


def relay_attackers(t, period, n_b, n_pred):
    out = np.zeros((n_b, n_pred), bool)
    out[:, (t // period) % n_pred] = True
    return out


def steer(q, psi, aim, speed, turn):
    v = aim - q
    dist = np.hypot(v[..., 0], v[..., 1])
    want = np.arctan2(v[..., 1], v[..., 0])
    delta = np.mod(want - psi + math.pi, 2.0 * math.pi) - math.pi
    psi += np.where(dist > 0, np.clip(delta, -turn, turn), 0.0)
    psi[:] = np.mod(psi + math.pi, 2.0 * math.pi) - math.pi
    step = np.minimum(speed, dist)
    q[..., 0] += step * np.cos(psi)
    q[..., 1] += step * np.sin(psi)


def avoid_inside(ts):
    x, y = ts.pred[..., 0], ts.pred[..., 1]
    return (x >= -ts.body) & (x <= ts.width + ts.body) & (y >= -ts.body) & (
        y <= ts.height + ts.body)


def avoid_occluders(ts):
    disk = np.zeros(ts.pred.shape[:2] + (3,))
    disk[..., :2] = ts.pred
    disk[..., 2] = np.where(avoid_inside(ts), ts.body, 0.0)
    return disk


def avoid_aim(ts, t, pos):
    centre = free_centroid(pos, ts.captured)
    if ts.strategy == "encircle":
        n_p = ts.pred.shape[1]
        rho_min = 0.0 if n_p == 1 else pr.PAIR_GAP * ts.body / (2 * math.sin(math.pi / n_p))
        ts.aim = encircle_aims(ts.pred, centre, ts.bearing, ts.speed, rho_min)
        return
    chase = (np.broadcast_to(centre[:, None, :], ts.pred.shape) if ts.target == "centroid"
             else nearest_free(ts.pred, pos, ts.captured))
    if ts.strategy == "pursue":
        ts.aim = chase
        return
    ts.attacking = relay_attackers(t, ts.period, *ts.pred.shape[:2])
    wait = ring_aims(centre, ts.bearing, ts.standoff)
    ts.aim = np.where(ts.attacking[..., None], chase, wait)


def avoid_observe(ts, t, pos, head, graph):
    inside = avoid_inside(ts)
    d = np.hypot(pos[:, None, :, 0] - ts.pred[:, :, None, 0],
                 pos[:, None, :, 1] - ts.pred[:, :, None, 1])  # [B, P, N]
    touch = ((d < (2 + TOUCH) * ts.body) & inside[..., None]).any(axis=1)
    ts.caught |= touch
    ts.near = (d < ts.r_a) & inside[..., None]
    ts.hold = np.where(touch, ts.hold + 1, 0)
    new = (ts.hold >= ts.capture_k) & ~ts.captured
    ts.captured |= new
    ts.t_cap = np.where((ts.t_cap < 0) & new.any(axis=1), t, ts.t_cap)
    largest_component_ref(graph.indptr, graph.indices, pos.shape[1], ts.lcc_now)
    attacked = inside.any(axis=1)
    ts.lcc_sum += np.where(attacked, ts.lcc_now, 0.0)
    ts.lcc_n += attacked
    if ts.strategy != "line":
        avoid_aim(ts, t, pos)


def avoid_force(ts, pos, head, graph):
    f = pull_ref(pos, ts.pred[:, 0], ts.push, ts.near[:, 0], away=True)
    for j in range(1, ts.pred.shape[1]):
        f += pull_ref(pos, ts.pred[:, j], ts.push, ts.near[:, j], away=True)
    return f


def avoid_move(ts, t):
    if ts.strategy == "line":
        ts.pred = ts.pred + ts.vel
        return
    steer(ts.pred, ts.phead, ts.aim, ts.speed, ts.turn)
    pr.keep_apart(ts.pred, ts.width, ts.height, ts.body, PRED_SWEEPS)


#: Task name -> its reference hooks (the hooks not named are the base class's defaults).
HOOKS = {
    "targets": {"observe": targets_observe},
    "goal": {"observe": goal_observe, "force": goal_force},
    "rally": {"observe": rally_observe, "force": rally_force},
    "disperse": {"force": disperse_force},
    "avoid": {"occluders": avoid_occluders, "observe": avoid_observe, "force": avoid_force,
              "move": avoid_move},
    "follow": {"bodies": follow_bodies, "observe": follow_observe, "force": follow_force,
               "move": follow_move},
    "flock": {},
}


# ----------------------------------------------------------------------------- composite
class _CompositeRef:
    """The composite's hooks as they were, over reference components."""

    def __init__(self, task: Composite):
        self.task = task
        self.parts = [reference(t) for t in task.tasks]

    def bodies(self, ts):
        if not sum(ts.sizes):
            return None
        got = [t.bodies(p) for t, p, k in zip(self.parts, ts.parts, ts.sizes, strict=True) if k]
        return (np.concatenate([np.asarray(g[0], np.float64) for g in got], axis=1),
                np.concatenate([np.asarray(g[1], np.float64) for g in got], axis=1))

    def occluders(self, ts):
        b = len(ts.pos)
        return np.concatenate([np.asarray(t.occluders(p), np.float64).reshape(b, -1, 3)
                               for t, p in zip(self.parts, ts.parts, strict=True)], axis=1)

    def _graphs(self, ts, graph):
        total = sum(ts.sizes)
        n = graph.n_agents
        lo = n
        for k, size in enumerate(ts.sizes):
            if size == total:
                ts.views[k] = graph
            else:
                view = ts.views[k]
                if view is None or view.indices.shape[1] < graph.indices.shape[1]:
                    view = Graph(graph.batch, n, n + size, cap=graph.indices.shape[1])
                own_links(graph.indptr, graph.indices, n, lo, lo + size, view.indptr,
                          view.indices)
                view.nnz[:] = view.indptr[:, -1]
                ts.views[k] = view
            lo += size
        return list(ts.views)

    def observe(self, ts, t, pos, head, graph):
        views = self._graphs(ts, graph)
        for task, part, g in zip(self.parts, ts.parts, views, strict=True):
            task.observe(part, t, pos, head, g)
        ts.fresh = True

    def force(self, ts, pos, head, graph):
        views = ts.views if ts.fresh else self._graphs(ts, graph)
        ts.fresh = False
        total = None
        for task, part, g, w in zip(self.parts, ts.parts, views, ts.weights, strict=True):
            f = task.force(part, pos, head, g)
            if f is None or w == 0:
                continue
            term = f if w == 1 else w * np.asarray(f)
            total = term if total is None else total + term
        return total

    def move(self, ts, t):
        for task, part in zip(self.parts, ts.parts, strict=True):
            task.move(part, t)


def reference(task: Task) -> Task:
    """A copy of ``task`` whose per-iteration hooks are the references above (a composite's
    route to its components' references); the other hooks stay the task's own."""
    ref = type(task).__new__(type(task))
    ref.__dict__.update(task.__dict__)
    if isinstance(task, Composite):
        comp = _CompositeRef(task)
        for hook in ("bodies", "occluders", "observe", "force", "move"):
            setattr(ref, hook, getattr(comp, hook))
        return ref
    hooks = HOOKS[task.name]
    for hook in ("bodies", "occluders", "observe", "force", "move"):
        base = getattr(Task, hook)
        setattr(ref, hook, hooks.get(hook, base.__get__(ref)))
    return ref


# ----------------------------------------------------------------------------- world._place
def place_ref(gen, n, radius, draw, keep, gap, what, tries=200):
    """``swarmcomm.world._place`` as it was (its ``_accept`` kernel is unchanged)."""
    from swarmcomm.config import ConfigError
    from swarmcomm.world import _accept

    placed = np.zeros((n, 2))
    count = 0
    keep = np.ascontiguousarray(keep, np.float64).reshape(-1, 3)
    for _ in range(tries):
        if count >= n:
            break
        count = _accept(draw(gen, max(64, 2 * (n - count))), radius, placed, count, keep, gap, n)
    if count < n:
        raise ConfigError(f"could not place {n} {what} without overlap; lower the count or "
                          f"enlarge the arena", field=what)
    return placed


def place_disks_ref(gen, n, radius, width, height, keep, gap, wall_gap, what="obstacles"):
    """``swarmcomm.world.place_disks`` as it was (numpy draws, a Python loop of rounds)."""
    from swarmcomm.config import ConfigError

    if n == 0:
        return np.zeros((0, 3))
    lo = radius + wall_gap

    def draw(g, m):
        return np.column_stack([g.uniform(lo, width - lo, m), g.uniform(lo, height - lo, m)])

    if width - 2 * lo <= 0 or height - 2 * lo <= 0:
        raise ConfigError(f"{what} of radius {radius} do not fit in the arena", field=what)
    xy = place_ref(gen, n, radius, draw, keep, gap, what)
    return np.column_stack([xy, np.full(n, radius)])


def place_in_disk_ref(gen, n, center, radius, body_radius, keep):
    """``swarmcomm.world.place_in_disk`` as it was."""
    cx, cy = center

    def draw(g, m):
        r = radius * np.sqrt(g.uniform(0.0, 1.0, m))
        a = g.uniform(0.0, 2 * math.pi, m)
        return np.column_stack([cx + r * np.cos(a), cy + r * np.sin(a)])

    return place_ref(gen, n, body_radius, draw, keep, 0.0, "agents")
