"""Bounds of values given outside a configuration, and of the memory a run may take.

A configuration field carries its own bounds (pydantic ``Field`` in :mod:`swarmcomm.config`
and in each task's ``Params``). The values that are not fields — a command's ``--workers``,
``--seconds``, ``--every``, ``--at``, a library function's counts — are checked here, with
the same rules: integers within int64 (what numpy, numba and the results database hold),
reals finite, and each within the range it can be used in. Every refusal is one
:class:`~swarmcomm.errors.ConfigError` naming the option, before any work.
"""

from __future__ import annotations

import math
import numbers
import os
from typing import Any

from swarmcomm.errors import ConfigError

__all__ = ["MAX_INT", "MEMORY_SHARE", "check_count", "check_real", "field_limits", "max_workers",
           "available_memory", "check_memory", "gib"]

#: The largest integer anything here stores (int64).
MAX_INT = 2**63 - 1

#: A run may plan to use at most this share of the memory available when it starts: the
#: rest is for the interpreter, the kernels' scratch space and other programs.
MEMORY_SHARE = 0.5
#: Bytes below which a run is never refused for memory.
SMALL = 64 * 2**20


def _field(name: str) -> str:
    """``--batch-size`` -> ``batch_size``: the field of an option's ConfigError."""
    return name.lstrip("-").replace("-", "_")


def check_count(value: Any, name: str, lo: int = 0, hi: int = MAX_INT) -> int:
    """``value`` as an ``int`` in ``[lo, hi]``; :class:`ConfigError` naming ``name`` otherwise.

    Parameters
    ----------
    value
        An integer (a bool, a float or text is refused).
    name
        The option or argument, as the message shows it (``--workers``).
    lo, hi
        The bounds, both included.
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ConfigError(f"{name} must be an integer, got {value!r}", field=_field(name))
    if not lo <= int(value) <= hi:
        top = "2**63 - 1" if hi == MAX_INT else f"{hi:,}"
        raise ConfigError(f"{name} must be an integer from {lo:,} to {top}, got {value}",
                          field=_field(name))
    return int(value)


def check_real(value: Any, name: str, lo: float = -math.inf, hi: float = math.inf, *,
               lo_open: bool = False) -> float:
    """``value`` as a finite ``float`` in ``[lo, hi]`` (``(lo, hi]`` with ``lo_open``);
    :class:`ConfigError` naming ``name`` otherwise (NaN and infinities included)."""
    field = _field(name)
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ConfigError(f"{name} must be a number, got {value!r}", field=field)
    x = float(value)
    below = x <= lo if lo_open else x < lo
    if not math.isfinite(x) or below or x > hi:
        left = "(" if lo_open else "["
        raise ConfigError(f"{name} must be a finite number in {left}{lo:g}, {hi:g}], got "
                          f"{value}", field=field)
    return x


def field_limits(model: Any, name: str) -> tuple[float, float, bool]:
    """``(lo, hi, lo_open)`` of a pydantic model's field, from its ``Field`` bounds
    (``-inf`` / ``inf`` where it has none): an option that stands for a field gets its
    bounds from there, never from a second copy."""
    lo, hi, lo_open = -math.inf, math.inf, False
    for m in model.model_fields[name].metadata:
        if getattr(m, "ge", None) is not None:
            lo = m.ge
        elif getattr(m, "gt", None) is not None:
            lo, lo_open = m.gt, True
        if getattr(m, "le", None) is not None:
            hi = m.le
    return lo, hi, lo_open


def max_workers() -> int:
    """The most local worker processes a command starts: four per usable core (a worker is
    a whole interpreter with numpy and the kernels loaded; more only share the same cores)."""
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        cores = os.cpu_count() or 1
    return 4 * max(1, cores)


def available_memory() -> int | None:
    """Bytes of memory available to a new allocation now (Linux ``MemAvailable``, else the
    physical memory), or None when the system does not say."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return int(os.sysconf("SC_PHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    except (AttributeError, ValueError, OSError):  # pragma: no cover - not POSIX
        return None


def gib(n_bytes: float) -> str:
    """``n_bytes`` in GiB for a message (``"14.9 GiB"``)."""
    return f"{n_bytes / 2**30:.1f} GiB"


def check_memory(need: float, what: str, field: str, hint: str) -> None:
    """Refuse a run that would need more than :data:`MEMORY_SHARE` of the available memory.

    Parameters
    ----------
    need
        Estimated bytes.
    what
        What needs them, for the message ("a batch of 32 trials with N=200, steps=1000").
    field
        The field or option to lower, for :attr:`ConfigError.field`.
    hint
        What to lower, for the message ("lower steps or the batch size").
    """
    if need <= SMALL:  # every machine has that: not worth reading /proc for each batch
        return
    have = available_memory()
    if have is None or need <= MEMORY_SHARE * have:
        return
    raise ConfigError(f"{what} would need about {gib(need)} of memory, more than "
                      f"{MEMORY_SHARE:.0%} of the {gib(have)} available: {hint}", field=field)
