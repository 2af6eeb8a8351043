"""Step 0 of the visual kernel: gather the nodes a viewer's angular cover leaves open.

The nodes of a trial are bucketed once in a grid of cells, grouped in blocks of
:data:`BLOCK` x :data:`BLOCK` cells. For one viewer, blocks are visited in rings around its own
block; a block, or a cell in it, whose every direction is covered (:mod:`swarmcomm.kernels.cover`)
nearer than the block itself (widened by a body radius) is skipped: its nodes are hidden, and
a disk there could only block points beyond the cover, which are hidden already. Every other
node is *looked at* (:func:`look`, step 1 of :func:`swarmcomm.kernels.visual.visual_trial`) and
lowers the cover. The rings stop once every node left is farther than a body radius beyond
d_vis, or beyond the farthest cover.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from swarmcomm.kernels.cover import box_extent, cover_disk

__all__ = ["BLOCK", "NEAR", "look", "look_all", "ring_cells", "block_counts", "gather_nodes"]

#: Cells per side of a block.
BLOCK = 4

#: Cells around the viewer's own visited one by one, in rings, before the blocks.
NEAR = 2 * BLOCK - 1

_EPS = 1e-9
_HALF_DIAGONAL = 0.7071067811865476 * (1.0 + 1e-12)


@njit(cache=True, error_model="numpy")
def _look_values(dx, dy, r, r2, isn, hx, hy, full_view, cphi, dv2, lim_vis, inv_sh, nsh, scl):
    """What step 1 records of a disk of radius r at offset (dx, dy) from the viewer.

    A function of scalars only, so that a loop over disks that calls it (:func:`look_all`)
    compiles to vector instructions. Returns (d2, d, near edge d - r, pseudo-angle in bins,
    half-width in bins or 1e9, candidate flag, shell, contains the viewer)."""
    d2 = dx * dx + dy * dy
    dot = hx * dx + hy * dy
    d = math.sqrt(d2)
    s1 = abs(dx) + abs(dy)
    inv = 1.0 / max(s1, 1e-300)
    t = dy * inv
    a = (3.0 - t) if dx < 0.0 else (1.0 + t)
    q = r * inv
    e = 1.41422 * q
    e = e + e * e * e * 0.5
    w = q * (1.0 + e * (2.0 + 5.0 * e)) * (1.0 + 1e-9) + 1e-12
    inview = full_view | (dot >= d * cphi - _EPS * d)
    fl = isn if (d2 <= dv2) & inview else 0.0
    lhs = dot + 1.6 * r * (1.0 + 1e-6) + 4e-9 * d + 1e-12
    ovis = full_view | (lhs >= d * cphi)
    inside = d2 <= r2
    isocc = (r > 0.0) & (d - r <= lim_vis) & (ovis | inside)
    sh = min((d - r) * inv_sh, nsh - 1.0)
    sh = nsh if inside else sh
    sh = sh if isocc else nsh + 1.0
    return d2, d, d - r, a * scl, (w * scl if e < 0.25 else 1e9), fl, sh, inside


@njit(cache=True, inline="always")
def look(k, xi, yi, hx, hy, ox, oy, orad, isnode, rr2, full_view, cphi, dv2, lim_vis, inv_sh,
         nsh, scl, d2a, da, ea, ang, wid, fla, sha):
    """Step 1 of the visual kernel for disk k seen from (xi, yi): its distance, pseudo-angle,
    conservative half-width, whether it is a candidate and its shell (see
    :func:`swarmcomm.kernels.visual.visual_trial`). Returns (dx, dy, d, contains the viewer)."""
    dx = ox[k] - xi
    dy = oy[k] - yi
    d2, d, ea[k], ang[k], wid[k], fla[k], sha[k], inside = _look_values(
        dx, dy, orad[k], rr2[k], isnode[k], hx, hy, full_view, cphi, dv2, lim_vis, inv_sh, nsh,
        scl)
    d2a[k] = d2
    da[k] = d
    return dx, dy, d, inside


@njit(cache=True, error_model="numpy")
def look_all(m, xi, yi, hx, hy, ox, oy, orad, isnode, rr2, full_view, cphi, dv2, lim_vis,
             inv_sh, nsh, scl, d2a, da, ea, ang, wid, fla, sha):
    """:func:`look` for disks 0..m-1 (the same values), as one loop of vector instructions:
    several disks per instruction (four doubles with AVX2), about 2.5 times faster than a
    loop over :func:`look`, whose array stores the compiler does not vectorise."""
    for k in range(m):
        d2a[k], da[k], ea[k], ang[k], wid[k], fla[k], sha[k], _ = _look_values(
            ox[k] - xi, oy[k] - yi, orad[k], rr2[k], isnode[k], hx, hy, full_view, cphi, dv2,
            lim_vis, inv_sh, nsh, scl)


@njit(cache=True, inline="always")
def _covered(lo, hi, lim, cover):
    """Whether bins lo..hi (not wrapped) are all covered nearer than ``lim``."""
    nb = cover.shape[0]
    if hi - lo >= nb:
        lo = 0
        hi = nb - 1
    for f in range(lo, hi + 1):
        if not cover[f & (nb - 1)] < lim:
            return False
    return True


@njit(cache=True, inline="always")
def _disk_bins(dx, dy, d, big_r, csc):
    """Bins [lo, hi] (not wrapped) holding the directions of the disk of radius big_r centred
    at (dx, dy), distance d, from the viewer, by the conservative half-width of step 1; hi < lo
    when the disk is too near for that bound (e >= 1/4)."""
    s1 = abs(dx) + abs(dy)
    if not d > 1.001 * big_r:
        return 0, -1
    q = big_r / s1
    e = 1.41422 * q
    e = e + e * e * e * 0.5
    if not e < 0.25:
        return 0, -1
    t = dy / s1
    a = (3.0 - t) if dx < 0.0 else (1.0 + t)
    w = q * (1.0 + e * (2.0 + 5.0 * e)) * (1.0 + 1e-9) + 1e-12
    return int(math.floor((a - w) * csc)), int(math.floor((a + w) * csc))


@njit(cache=True)
def _hidden_box(x0, y0, side, xi, yi, cover):
    """Whether every direction from (xi, yi) into the square [x0, x0 + side]**2 is covered
    nearer than the square."""
    nb = cover.shape[0]
    dx = x0 + 0.5 * side - xi
    dy = y0 + 0.5 * side - yi
    big_r = side * _HALF_DIAGONAL  # the square lies in this disk around its centre
    d = math.sqrt(dx * dx + dy * dy)
    lo, hi = _disk_bins(dx, dy, d, big_r, nb / 4.0)
    if hi >= lo:
        return _covered(lo, hi, (d - big_r) * (1.0 - 1e-9) - 1e-9, cover)
    lo, hi, dist = box_extent(x0, y0, x0 + side, y0 + side, xi, yi, nb)
    if dist < 0.0:
        return False
    return _covered(lo, hi, dist * (1.0 - 1e-9) - 1e-9, cover)


@njit(cache=True)
def block_counts(start, gnx, gny):
    """Nodes per block of the grid (``start``: the grid's cell offsets), ``[nby * nbx]``."""
    nbx = (gnx + BLOCK - 1) // BLOCK
    nby = (gny + BLOCK - 1) // BLOCK
    counts = np.zeros(nbx * nby, np.int64)
    for gy in range(gny):
        for gx in range(gnx):
            g = gy * gnx + gx
            counts[(gy // BLOCK) * nbx + gx // BLOCK] += start[g + 1] - start[g]
    return counts


@njit(cache=True, inline="always")
def ring_cells(cx, cy, ring, nx, ny, out):
    """The cells (x, y) of a grid ``nx`` x ``ny`` at Chebyshev distance ``ring`` from (cx, cy),
    written to ``out`` [:, 2]; returns their number."""
    count = 0
    for y in range(max(cy - ring, 0), min(cy + ring, ny - 1) + 1):
        if y == cy - ring or y == cy + ring:  # a whole row at the ring's top or bottom
            for x in range(max(cx - ring, 0), min(cx + ring, nx - 1) + 1):
                out[count, 0] = x
                out[count, 1] = y
                count += 1
        else:  # two cells on the rows between
            for x in (cx - ring, cx + ring):
                if 0 <= x < nx:
                    out[count, 0] = x
                    out[count, 1] = y
                    count += 1
    return count


@njit(cache=True, inline="always")
def _beyond(bound, lim_vis, left, cover, br):
    """Whether every node farther than ``bound`` is out of range or behind the cover: more
    than a body radius beyond d_vis or beyond the farthest cover."""
    need = lim_vis
    if left == 0:
        far = 0.0
        for f in range(cover.shape[0]):
            far = max(far, cover[f])
        need = min(need, far)
    return bound * (1.0 - 1e-9) > (need + br) * (1.0 + 1e-9) + 1e-9


@njit(cache=True)
def gather_nodes(i, xi, yi, hx, hy, ox, oy, orad, isnode, rr2, full_view, cphi, dv2, lim_vis,
                 inv_sh, nsh, scl, d2a, da, ea, ang, wid, fla, sha, cs, gx_min, gy_min, gnx,
                 gny, cell, start, gorder, bcount, br, cover, part, left, gath, n_g, ring_buf):
    """Look at the nodes of viewer i's open view (module docstring): the cells within
    :data:`NEAR` of its own in rings, nearest first, so that the cover grows from the nearest
    bodies; then the blocks beyond, in rings.

    Appends them to ``gath`` from position ``n_g``; returns the new ``n_g`` and the number of
    cover bins still open. ``ring_buf`` is scratch of at least 8 max(gnx, gny) + 8 rows.
    """
    c = cell[i]
    cx = c % gnx
    cy = c // gnx
    for phase in range(2):
        if phase == 0:
            last = min(NEAR, max(cx, gnx - 1 - cx, cy, gny - 1 - cy))
            ux0, uy0, unx, uny, side = cx, cy, gnx, gny, cs
        else:
            unx = (gnx + BLOCK - 1) // BLOCK
            uny = (gny + BLOCK - 1) // BLOCK
            ux0, uy0, side = cx // BLOCK, cy // BLOCK, BLOCK * cs
            last = max(ux0, unx - 1 - ux0, uy0, uny - 1 - uy0)
        # Blocks of rings 0 and 1 lie within NEAR cells of the viewer's: visited already.
        first = 0 if phase == 0 else 2
        for ring in range(first, last + 1):
            n_ring = ring_cells(ux0, uy0, ring, unx, uny, ring_buf)
            for q in range(n_ring):
                ux = ring_buf[q, 0]
                uy = ring_buf[q, 1]
                if phase == 0:
                    gx_a, gx_b, gy_a, gy_b = ux, ux + 1, uy, uy + 1
                else:
                    if bcount[uy * unx + ux] == 0:
                        continue
                    if _hidden_box(gx_min + ux * side - br, gy_min + uy * side - br,
                                   side + 2.0 * br, xi, yi, cover):
                        continue
                    gx_a, gy_a = ux * BLOCK, uy * BLOCK
                    gx_b, gy_b = min(gx_a + BLOCK, gnx), min(gy_a + BLOCK, gny)
                for gy in range(gy_a, gy_b):
                    for gx in range(gx_a, gx_b):
                        g = gy * gnx + gx
                        s0 = start[g]
                        s1 = start[g + 1]
                        cheb = max(abs(gx - cx), abs(gy - cy))
                        if s1 == s0 or (phase == 1 and cheb <= NEAR):
                            continue  # empty, or visited in the near phase
                        if cheb >= 2 and _hidden_box(gx_min + gx * cs - br, gy_min + gy * cs - br,
                                                     cs + 2.0 * br, xi, yi, cover):
                            continue
                        for s_ in range(s0, s1):
                            k = gorder[s_]
                            if k == i:
                                continue
                            dx, dy, d, inside = look(k, xi, yi, hx, hy, ox, oy, orad, isnode,
                                                     rr2, full_view, cphi, dv2, lim_vis, inv_sh,
                                                     nsh, scl, d2a, da, ea, ang, wid, fla, sha)
                            gath[n_g] = k
                            n_g += 1
                            if not inside:
                                left = cover_disk(dx, dy, d, br, cover, part, left)
            # Every node not yet met is at least ring * side away.
            if _beyond(ring * side, lim_vis, left, cover, br):
                return n_g, left
    return n_g, left
