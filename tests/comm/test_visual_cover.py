"""The visual kernel's angular cover (swarmcomm.kernels.cover) against what it replaces.

From :data:`swarmcomm.kernels.visual.GATHER_MIN` nodes a viewer gathers only the nodes its
cover leaves open; below, it looks at every disk (the kernel as it was before the cover, and
checked against the brute-force reference in tests/comm/test_models.py). Forced either way,
the two paths must give the same graphs, row for row, on random states: clustered groups,
scattered swarms, obstacles, non-member bodies, blind spots of every width and ranges from
tiny to unbounded. The cover's certificates are also checked directly against the visual
model's float test (``segment_blocked``) and view rule.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from swarmcomm.kernels import visual
from swarmcomm.kernels.cover import (
    COVER_BINS,
    blind_cover,
    box_extent,
    cover_disk,
    hidden_in_bin,
    pseudo_angle,
)

SETTINGS = settings(max_examples=60, deadline=None)


#: A gather_min no swarm reaches: every viewer looks at every disk.
SWEEP = 2**62


def _graphs(pos, head, n_src, occ, body_r, d_vis, phi, gather_min=None, wit=None):
    """The visual kernel's graphs; ``gather_min`` 0 gathers for any swarm size, :data:`SWEEP`
    never (by default only large swarms gather); ``wit`` a witness table (default none)."""
    b, n = head.shape
    indptr = np.zeros((b, n_src + 1), np.int64)
    indices = np.zeros((b, max(16, n * n)), np.int32)
    nnz = np.zeros(b, np.int64)
    wit = np.zeros((b, 0, 0), np.int32) if wit is None else wit
    args = (pos, head, n_src, occ, body_r, d_vis, phi, wit, indptr, indices, nnz)
    visual.visual_batch(*args) if gather_min is None else visual.visual_batch(*args, gather_min)
    return indptr, [indices[k, : nnz[k]].copy() for k in range(b)]


@st.composite
def scenes(draw, max_n=120):
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    n = draw(st.integers(1, max_n))
    side = draw(st.sampled_from([30.0, 150.0, 600.0]))
    layout = draw(st.sampled_from(["uniform", "groups", "packed"]))
    body_r = draw(st.sampled_from([0.5, 3.0, 5.0]))
    if layout == "uniform":
        pos = rng.uniform(0, side, (n, 2))
    elif layout == "groups":
        centres = rng.uniform(0, side, (int(rng.integers(1, 5)), 2))
        pos = centres[rng.integers(0, len(centres), n)] + rng.normal(0, 4 * body_r, (n, 2))
    else:  # a hexagonal patch, bodies almost touching, with jitter
        k = int(math.ceil(math.sqrt(n)))
        ij = np.array([(i, j) for i in range(k) for j in range(k)][:n], float)
        pos = np.column_stack([ij[:, 0] + 0.5 * (ij[:, 1] % 2), ij[:, 1] * math.sqrt(3) / 2])
        pos = pos * 2.1 * body_r + rng.normal(0, 0.2 * body_r, (n, 2))
    head = rng.uniform(-math.pi, math.pi, n)
    n_occ = draw(st.integers(0, 3))
    occ = np.column_stack([rng.uniform(pos.min(), pos.max() + 1, (n_occ, 2)),
                           rng.uniform(0, 25, n_occ)]) if n_occ else np.zeros((0, 3))
    n_src = n - draw(st.integers(0, min(1, n - 1)))  # the last node may be a body (a leader)
    d_vis = draw(st.sampled_from([5.0, 40.0, 200.0, 1e9]))
    phi = draw(st.sampled_from([0.0, 0.3, 2 * math.pi / 3, math.pi - 1e-4, math.pi]))
    return pos[None], head[None], n_src, occ[None], body_r, d_vis, phi


@SETTINGS
@given(scenes())
def test_cover_kernel_equals_the_full_sweep(scene):
    pos, head, n_src, occ, body_r, d_vis, phi = scene
    ptr_b, idx_b = _graphs(pos, head, n_src, occ, body_r, d_vis, phi, SWEEP)
    for gather_min in (0, None):  # gathering, and the size rule's choice
        ptr_a, idx_a = _graphs(pos, head, n_src, occ, body_r, d_vis, phi, gather_min)
        assert np.array_equal(ptr_a, ptr_b)
        assert all(np.array_equal(a, b) for a, b in zip(idx_a, idx_b, strict=True))


@settings(max_examples=8, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_cover_kernel_equals_the_full_sweep_on_large_fragmented_swarms(seed):
    # Several groups far apart in a large arena: rings stop, cells are skipped, far groups
    # are seen through gaps.
    rng = np.random.default_rng(seed)
    n = 600
    centres = rng.uniform(0, 2000, (6, 2))
    pos = centres[rng.integers(0, 6, n)] + rng.normal(0, 25, (n, 2))
    head = rng.uniform(-math.pi, math.pi, n)
    occ = np.column_stack([rng.uniform(0, 2000, (3, 2)), np.full(3, 30.0)])[None]
    for phi in (2 * math.pi / 3, math.pi):
        a = _graphs(pos[None], head[None], n, occ, 3.0, 1414.0, phi, 0)
        b = _graphs(pos[None], head[None], n, occ, 3.0, 1414.0, phi, SWEEP)
        assert np.array_equal(a[0], b[0]) and np.array_equal(a[1][0], b[1][0])


@SETTINGS
@given(scenes(max_n=80), st.lists(st.sampled_from([0.0, 0.5, 2.0, 10.0]), min_size=2,
                                  max_size=5), st.booleans())
def test_witnesses_kept_over_iterations_change_no_graph(scene, moves, garbage):
    """A witness table kept from call to call while the swarm moves (and, with ``garbage``,
    one filled with arbitrary disk indices) gives the graphs of no table at all, on both the
    sweep and the gathering path."""
    pos, head, n_src, occ, body_r, d_vis, phi = scene
    m = pos.shape[1] + occ.shape[1]
    rng = np.random.default_rng(len(moves))
    for gather_min in (SWEEP, 0):
        wit = (rng.integers(-3, m + 3, (1, n_src, m)).astype(np.int32) if garbage
               else np.full((1, n_src, m), -1, np.int32))
        p, h = pos.copy(), head.copy()
        for step in moves:
            p = p + rng.normal(0.0, step + 1e-12, p.shape)
            h = h + rng.normal(0.0, 0.1, h.shape)
            a = _graphs(p, h, n_src, occ, body_r, d_vis, phi, gather_min, wit)
            b = _graphs(p, h, n_src, occ, body_r, d_vis, phi, gather_min)
            assert np.array_equal(a[0], b[0]) and np.array_equal(a[1][0], b[1][0])


def _segment_blocked(px, py, qx, qy, cx, cy, r):
    return visual.segment_blocked(px, py, qx, qy, cx, cy, r)


def _direction(psi):
    """A unit direction of pseudo-angle psi (the inverse of pseudo_angle)."""
    if psi < 2.0:
        t = psi - 1.0
        x, y = 1.0 - abs(t), t
    else:
        t = 3.0 - psi
        x, y = -(1.0 - abs(t)), t
    n = math.hypot(x, y)
    return x / n, y / n


@settings(max_examples=300, deadline=None)
@given(st.floats(-1e3, 1e3), st.floats(-1e3, 1e3), st.integers(0, 2**32 - 1),
       st.integers(1, 12))
def test_a_point_the_cover_hides_is_blocked_by_some_disk(xi, yi, seed, n_disks):
    # Disks around the viewer, some overlapping in angle (their parts of a bin merge).
    rng = np.random.default_rng(seed)
    cover = np.empty(COVER_BINS)
    part = np.empty((4, COVER_BINS))
    left = blind_cover(1.0, 0.0, math.pi, cover, part)
    disks = []
    base = rng.uniform(0, 2 * math.pi)
    for _ in range(n_disks):
        r = float(rng.uniform(0.5, 20.0))
        d = r * float(1.0 + 1e-3 + rng.exponential(5.0))
        ang = base + float(rng.normal(0, 0.3))
        dx, dy = d * math.cos(ang), d * math.sin(ang)
        left = cover_disk(dx, dy, math.hypot(dx, dy), r, cover, part, left)
        disks.append((xi + dx, yi + dy, r))
    assert left == int(np.isinf(cover).sum())
    hidden = 0
    for psi in rng.uniform(0, COVER_BINS, 400):
        f = min(int(psi), COVER_BINS - 1)
        reach = [v for v in (cover[f], part[1, f], part[3, f]) if 0 < v < np.inf]
        if not reach:
            continue
        ux, uy = _direction(psi * 4.0 / COVER_BINS)
        dist = max(reach) * float(rng.uniform(1.0, 3.0))
        if not hidden_in_bin(psi, dist, cover, part):
            continue
        hidden += 1
        qx, qy = xi + dist * ux, yi + dist * uy
        assert any(_segment_blocked(xi, yi, qx, qy, cx, cy, r) for cx, cy, r in disks)


@pytest.mark.parametrize("offset", [0.0, 0.1234, 1.0])
def test_overlapping_cones_close_the_circle(offset):
    # Eight bodies around the viewer, cones overlapping: bins straddling two cones are covered
    # by their merged parts, so the whole circle is covered beyond the ring.
    cover = np.empty(COVER_BINS)
    part = np.empty((4, COVER_BINS))
    left = blind_cover(1.0, 0.0, math.pi, cover, part)
    r, d = 3.0, 6.3
    for k in range(8):
        a = offset + 2 * math.pi * k / 8
        left = cover_disk(d * math.cos(a), d * math.sin(a), d, r, cover, part, left)
    assert left == 0
    assert cover.max() <= d * (1 + 1e-9) + 1e-9


@settings(max_examples=300, deadline=None)
@given(st.floats(-math.pi, math.pi), st.floats(0.0, math.pi))
def test_blind_bins_hold_no_direction_in_view(h, phi):
    hx, hy = math.cos(h), math.sin(h)
    cover = np.empty(COVER_BINS)
    part = np.empty((4, COVER_BINS))
    left = blind_cover(hx, hy, phi, cover, part)
    assert left == int(np.isinf(cover).sum())
    for f in np.flatnonzero(cover == 0.0):
        for w in (0.0, 0.5, 1.0 - 1e-12):
            ux, uy = _direction((f + w) * 4.0 / COVER_BINS)
            # The view rule of the visual model (docs/model.md section 3.3), with its tolerance.
            assert hx * ux + hy * uy < math.cos(phi) - 1e-9


@settings(max_examples=300, deadline=None)
@given(st.floats(-100, 100), st.floats(-100, 100), st.floats(0.1, 50), st.floats(0.1, 50),
       st.floats(0, 1), st.floats(0, 1))
def test_box_extent_holds_every_direction_to_the_box(x0, y0, w, h, u, v):
    lo, hi, dist = box_extent(x0, y0, x0 + w, y0 + h, 0.0, 0.0, COVER_BINS)
    px, py = x0 + u * w, y0 + v * h
    if dist < 0:
        assert x0 <= 0.0 <= x0 + w and y0 <= 0.0 <= y0 + h
        return
    assert math.hypot(px, py) >= dist * (1 - 1e-12)
    a = pseudo_angle(px, py) * COVER_BINS / 4.0
    assert any(lo <= a + k * COVER_BINS <= hi + 1 for k in (0, 1))
