"""Counter-based random numbers for compiled kernels.

Every per-iteration draw (heading noise, link faults, leader wander) is a pure function of
``(key, stream, t, i, j)`` where ``key`` is a 64-bit value generated from the trial's
``numpy.random.SeedSequence``. A trial's numbers therefore never depend on the batch it runs in,
on the order of evaluation or on the worker: no generator state is carried between calls.
The mixer is SplitMix64's finaliser (Steele, Lea & Flood 2014), which passes BigCrush when fed
a counter.
"""

from __future__ import annotations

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
def uniform(key, stream, t, i, j):
    """Uniform draw in [0, 1) from the counters."""
    return float(hash4(key, stream, t, i, j) >> uint64(11)) * _TWO53


@njit(cache=True, inline="always")
def normal(key, stream, t, i):
    """Standard normal draw (Box-Muller on two counter-based uniforms)."""
    u1 = 1.0 - uniform(key, stream, t, i, 0)  # in (0, 1]: log is finite
    u2 = uniform(key, stream, t, i, 1)
    return np.sqrt(-2.0 * np.log(u1)) * np.cos(2.0 * np.pi * u2)


def child(seed_seq: np.random.SeedSequence, n: int) -> np.random.SeedSequence:
    """Child ``n`` of a SeedSequence, without mutating it (unlike ``spawn``)."""
    return np.random.SeedSequence(seed_seq.entropy, spawn_key=tuple(seed_seq.spawn_key) + (n,))


def trial_key(seed_seq: np.random.SeedSequence) -> np.uint64:
    """The 64-bit kernel key of a trial: child 0 of its SeedSequence."""
    return np.uint64(child(seed_seq, 0).generate_state(1, dtype=np.uint64)[0])


def trial_generator(seed_seq: np.random.SeedSequence) -> np.random.Generator:
    """The numpy Generator for a trial's initial conditions: child 1 of its SeedSequence."""
    return np.random.default_rng(child(seed_seq, 1))
