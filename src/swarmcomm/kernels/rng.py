"""Counter-based random numbers for compiled kernels.

Every per-iteration draw (heading noise, link faults, leader wander) is a pure function of
``(key, stream, t, i, j)`` where ``key`` is a 64-bit value generated from the trial's
``numpy.random.SeedSequence``. A trial's numbers therefore never depend on the batch it runs in,
on the order of evaluation or on the worker: no generator state is carried between calls.
The mixer is SplitMix64's finaliser (Steele, Lea & Flood 2014), which passes BigCrush when fed
a counter.

The hash is a chain, one mix per counter, so a kernel that draws for every agent of an
iteration can hash ``(key, stream, t)`` once (:func:`counter_prefix`) and finish each draw
from that prefix (:func:`hash_from`): the same 64 bits as :func:`hash4`, with two mixes per
draw instead of four. :func:`ziggurat_normal` turns them into standard normal draws (the
heading noise).
"""

from __future__ import annotations

import decimal
import math

import numpy as np
from numba import njit, uint64

_GOLDEN = uint64(0x9E3779B97F4A7C15)
_M1 = uint64(0xBF58476D1CE4E5B9)
_M2 = uint64(0x94D049BB133111EB)
_TWO53 = 1.0 / 9007199254740992.0

# Stream identifiers: one per kind of draw, so that draws never collide.
NOISE = 1
LINK = 2
WANDER = 3


@njit(cache=True, inline="always")
def mix64(z):
    z = uint64(z)
    z = (z ^ (z >> uint64(30))) * _M1
    z = (z ^ (z >> uint64(27))) * _M2
    return z ^ (z >> uint64(31))


@njit(cache=True, inline="always")
def hash4(key, stream, t, i, j):
    """64-bit hash of a key and four non-negative integer counters."""
    h = mix64(uint64(key) + _GOLDEN * uint64(stream + 1))
    h = mix64(h + _GOLDEN * uint64(t + 1))
    h = mix64(h + _GOLDEN * uint64(i + 1))
    return mix64(h + _GOLDEN * uint64(j + 1))


@njit(cache=True, inline="always")
def counter_prefix(key, stream, t):
    """The first two links of :func:`hash4`'s chain, shared by every draw of ``(key, stream,
    t)``: ``hash_from(counter_prefix(key, stream, t), i, j) == hash4(key, stream, t, i, j)``."""
    h = mix64(uint64(key) + _GOLDEN * uint64(stream + 1))
    return mix64(h + _GOLDEN * uint64(t + 1))


@njit(cache=True, inline="always")
def hash_from(prefix, i, j):
    """:func:`hash4` finished from its :func:`counter_prefix`."""
    h = mix64(prefix + _GOLDEN * uint64(i + 1))
    return mix64(h + _GOLDEN * uint64(j + 1))


@njit(cache=True, inline="always")
def _unit_float(h):
    """The top 53 bits of a hash as a float in [0, 1)."""
    return float(h >> uint64(11)) * _TWO53


@njit(cache=True, inline="always")
def uniform(key, stream, t, i, j):
    """Uniform draw in [0, 1) from the counters."""
    return _unit_float(hash4(key, stream, t, i, j))


@njit(cache=True, inline="always")
def normal(key, stream, t, i):
    """Standard normal draw (Box-Muller on two counter-based uniforms)."""
    u1 = 1.0 - uniform(key, stream, t, i, 0)  # in (0, 1]: log is finite
    u2 = uniform(key, stream, t, i, 1)
    return np.sqrt(-2.0 * np.log(u1)) * np.cos(2.0 * np.pi * u2)


def _ziggurat_tables(n: int = 256) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The ziggurat of Marsaglia & Tsang (2000) for the standard normal, with n layers of equal
    area and 52-bit abscissae: (ki [n] uint64, wi [n], fi [n]).

    Their ``zigset`` recursion, with their r and v for 256 layers (the ones numpy's
    ``standard_normal`` uses), in 40-digit decimal arithmetic: :mod:`decimal`'s exp, ln and
    sqrt are correctly rounded on every machine, so the tables have the same bits everywhere
    (libm's exp and log need not). The top layer's area is v to 1e-9 relative.
    """
    d = decimal.Decimal
    with decimal.localcontext() as ctx:
        ctx.prec = 40
        r, v, m1 = d("3.6541528853610088"), d("0.00492867323399"), d(2) ** 52

        def f(x):
            return (d(-0.5) * x * x).exp()

        ki = np.zeros(n, np.uint64)
        wi = np.zeros(n)
        fi = np.zeros(n)
        q = v / f(r)
        ki[0] = int(r / q * m1)
        wi[0] = float(q / m1)
        wi[n - 1] = float(r / m1)
        fi[0] = 1.0
        fi[n - 1] = float(f(r))
        dn = tn = r
        for i in range(n - 2, 0, -1):
            dn = (-2 * (v / dn + f(dn)).ln()).sqrt()
            ki[i + 1] = int(dn / tn * m1)
            tn = dn
            fi[i] = float(f(dn))
            wi[i] = float(dn / m1)
    return ki, wi, fi


ZIG_KI, ZIG_WI, ZIG_FI = _ziggurat_tables()
#: The ziggurat's base abscissa r and 1 / r.
ZIG_R = 3.6541528853610088
_ZIG_INV_R = 1.0 / ZIG_R
_LOW52 = uint64(0x000FFFFFFFFFFFFF)
_BYTE = uint64(0xFF)
_ONE = uint64(1)
#: Counter offset of the tail's uniforms (the layer draws count from 0).
_TAIL = 1 << 40


@njit(cache=True)
def ziggurat_normal(prefix, i):
    """A standard normal draw for counter ``i`` of a :func:`counter_prefix`: Marsaglia &
    Tsang's ziggurat, as in numpy's ``standard_normal``, driven by the counter-based hash.

    Attempt a takes the 64 bits of ``hash_from(prefix, i, 2a)``: 8 for the layer, 1 for the
    sign, 52 for the abscissa. About 99 % of draws end at the first comparison; the rest test
    the wedge (uniform ``2a + 1``, one libm exp) or sample the tail beyond r (Marsaglia's
    method, uniforms from ``_TAIL + 2b``, two libm logs per try). A pure function of
    ``(prefix, i)``.
    """
    a = 0
    while True:
        h = hash_from(prefix, i, 2 * a)
        idx = int(h & _BYTE)  # the layer
        h = h >> uint64(8)
        neg = (h & _ONE) != 0
        rabs = (h >> _ONE) & _LOW52
        x = float(rabs) * ZIG_WI[idx]
        if neg:
            x = -x
        if rabs < ZIG_KI[idx]:
            return x
        if idx == 0:  # the tail beyond r, sampled until accepted
            b = 0
            while True:
                u1 = 1.0 - _unit_float(hash_from(prefix, i, _TAIL + 2 * b))  # in (0, 1]
                u2 = 1.0 - _unit_float(hash_from(prefix, i, _TAIL + 2 * b + 1))
                xx = -math.log(u1) * _ZIG_INV_R
                yy = -math.log(u2)
                if yy + yy > xx * xx:
                    return -(ZIG_R + xx) if neg else ZIG_R + xx
                b += 1
        u = _unit_float(hash_from(prefix, i, 2 * a + 1))
        if (ZIG_FI[idx - 1] - ZIG_FI[idx]) * u + ZIG_FI[idx] < math.exp(-0.5 * x * x):
            return x
        a += 1


def child(seed_seq: np.random.SeedSequence, n: int) -> np.random.SeedSequence:
    """Child ``n`` of a SeedSequence, without mutating it (unlike ``spawn``)."""
    return np.random.SeedSequence(seed_seq.entropy, spawn_key=tuple(seed_seq.spawn_key) + (n,))


def trial_key(seed_seq: np.random.SeedSequence) -> np.uint64:
    """The 64-bit kernel key of a trial: child 0 of its SeedSequence."""
    return np.uint64(child(seed_seq, 0).generate_state(1, dtype=np.uint64)[0])


def trial_generator(seed_seq: np.random.SeedSequence) -> np.random.Generator:
    """The numpy Generator for a trial's initial conditions: child 1 of its SeedSequence."""
    return np.random.default_rng(child(seed_seq, 1))
