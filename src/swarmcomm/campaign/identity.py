"""The identity of a campaign's trials: the design's structures, trial keys and seeds.

A trial's key names its task, model level, factor levels and replicate; its seed derives from
(campaign seed, key) through numpy's SeedSequence, so a trial never depends on how or where it
runs (docs/model.md section 7).
"""

from __future__ import annotations

import hashlib
import math
import struct
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from swarmcomm.config import TrialConfig

__all__ = ["Scalar", "Factor", "ModelLevel", "TaskDesign", "Cell", "Trial", "trial_seed",
           "seed_key", "PAIRED_SEPARATOR", "format_level"]

Scalar = int | float | str | bool | None


#: Separates a cell key's paired part from its factors:
#: ``goal/metric/N=50,N_o=3@reading=spread=push``. The levels of a paired factor (a
#: robustness study's reading, :mod:`swarmcomm.campaign.robustness`) share their seeds: a
#: trial's seed derives from its key less the paired part (:func:`seed_key`). Only such keys
#: hold the character; the key of every other campaign is its own seed key.
PAIRED_SEPARATOR = "@"


def seed_key(key: str) -> str:
    """The key a trial's seed derives from: the key less its paired part, if any.

    Parameters
    ----------
    key : str
        A trial key, ``task/model/factors[@paired]/replicate``.

    Returns
    -------
    str
        ``task/model/factors/replicate``: the key itself when it has no paired part.

    Examples
    --------
    >>> seed_key("goal/metric/N_o=3@reading=spread=push/0")
    'goal/metric/N_o=3/0'
    >>> seed_key("goal/metric/N_o=3/0")
    'goal/metric/N_o=3/0'
    """
    head, slash, replicate = key.rpartition("/")
    cell, sep, last = head.rpartition("/")
    if PAIRED_SEPARATOR not in last:
        return key
    return f"{cell}{sep}{last.partition(PAIRED_SEPARATOR)[0]}{slash}{replicate}"


def trial_seed(campaign_seed: int, key: str) -> int:
    """The seed of a trial: a 63-bit integer drawn from ``SeedSequence(campaign seed, key)``.

    The SeedSequence has the campaign seed as entropy and the eight 32-bit words of the
    SHA-256 of the key as spawn key; a key's paired part is left out (:func:`seed_key`), so
    the levels of a paired factor run with the same seeds. The returned integer is what the trial runs with
    (``simulate_batch(cfg, [seed])``), so ``swarmcomm simulate --seed SEED`` with the cell's
    configuration reproduces it; it fits a signed 64-bit database column.

    Parameters
    ----------
    campaign_seed : int
        The campaign's seed (non-negative).
    key : str
        The trial's key (see the module docstring).

    Returns
    -------
    int
        The seed, in ``[0, 2**63)``.

    Examples
    --------
    >>> trial_seed(1, "flock/metric/-/0") == trial_seed(1, "flock/metric/-/0")
    True
    """
    words = struct.unpack("<8I", hashlib.sha256(seed_key(key).encode("utf-8")).digest())
    seq = np.random.SeedSequence(entropy=int(campaign_seed), spawn_key=words)
    state = seq.generate_state(2, dtype=np.uint32)
    return int((int(state[1]) << 32 | int(state[0])) & (2**63 - 1))


def format_level(value: Scalar) -> str:
    """A level as written in trial keys: equal numbers alike (``10`` and ``10.0`` are ``10``).

    Parameters
    ----------
    value : int, float, str, bool or None
        The level.

    Returns
    -------
    str
        ``none``, ``true``/``false``, an integer, ``repr`` of a float, or the string itself.
    """
    if value is None:
        return "none"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isfinite(value) and value.is_integer() and abs(value) < 1e15:
            return str(int(value))
        return repr(value)
    return str(value)


# ----------------------------------------------------------------------------- structures
@dataclass(frozen=True)
class Factor:
    """A swept parameter.

    Attributes
    ----------
    name : str
        The configuration field (flat name).
    levels : tuple
        Its levels: values, or multiples of ``times`` for a relative factor.
    times : str or None
        For a relative factor, the parameter the levels multiply.
    """

    name: str
    levels: tuple[Scalar, ...]
    times: str | None = None

    @property
    def level_column(self) -> str:
        """The name of the level in keys and results: ``name`` or ``name_ratio``."""
        return f"{self.name}_ratio" if self.times else self.name

    @property
    def columns(self) -> tuple[str, ...]:
        """Result columns of the factor: the value, and the ratio for a relative factor."""
        return (self.name, self.level_column) if self.times else (self.name,)

    def to_dict(self) -> Any:
        """The factor as written in a campaign file."""
        if self.times:
            return {"times": self.times, "levels": list(self.levels)}
        return list(self.levels)


@dataclass(frozen=True)
class ModelLevel:
    """One communication-model level: a model and the parameters it is run with."""

    model: str
    params: tuple[tuple[str, Scalar], ...] = ()

    @property
    def label(self) -> str:
        """The model part of a trial key: ``topological,n_top=5``."""
        return ",".join([self.model] + [f"{k}={format_level(v)}" for k, v in self.params])


@dataclass(frozen=True)
class TaskDesign:
    """A task's merged settings: fixed values and factors (common ones first)."""

    task: str
    fixed: tuple[tuple[str, Scalar], ...]
    factors: tuple[Factor, ...]

    @property
    def n_combinations(self) -> int:
        """Number of factor-level combinations."""
        return math.prod(len(f.levels) for f in self.factors)


@dataclass(frozen=True)
class Cell:
    """One combination of factor levels and one model level of a task, validated.

    Attributes
    ----------
    index : int
        Position in the campaign's plan.
    key : str
        ``task/model/factors`` (trial keys add ``/replicate``).
    task, model : str
        The task and the communication model.
    columns : dict
        Result columns of the cell: factor values (relative factors also under their
        ``_ratio`` name), model parameters, and ``n_top`` (None unless topological).
    config : TrialConfig
        The validated configuration of the cell's trials.
    """

    index: int
    key: str
    task: str
    model: str
    columns: dict[str, Any] = field(hash=False)
    config: TrialConfig = field(hash=False)

    def trial_key(self, replicate: int) -> str:
        """The key of the cell's trial ``replicate``."""
        return f"{self.key}/{replicate}"


@dataclass(frozen=True)
class Trial:
    """One trial: its key, cell, replicate number and seed."""

    key: str
    cell: Cell
    replicate: int
    seed: int
