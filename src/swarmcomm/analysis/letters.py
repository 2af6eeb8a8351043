"""Compact letter display: groups that share a letter do not differ significantly.

The insert-and-absorb algorithm of Piepho (2004), "An algorithm for a letter-based
representation of all-pairwise comparisons", J. Comput. Graph. Stat. 13(2): 456-466. It
starts from one letter shared by every group; for each significant pair, every letter held by
both is split in two (one without each group), and letters whose groups are a subset of
another letter's are absorbed. The letters are then named a, b, c, ... in the order of the
groups given (best first in the report), so the best group always holds ``a``.
"""

from __future__ import annotations

import string
from collections.abc import Iterable, Sequence

__all__ = ["compact_letters"]


def compact_letters(groups: Sequence[str], different: Iterable[tuple[str, str]]
                    ) -> dict[str, str]:
    """Letters per group from the significantly different pairs.

    Parameters
    ----------
    groups : sequence of str
        The groups, in display order (the first holds ``a``).
    different : iterable of (str, str)
        The pairs whose difference is significant (either order).

    Returns
    -------
    dict of str to str
        Group -> its letters (``"a"``, ``"ab"``, ...). Two groups share a letter exactly when
        they are not in ``different`` (the display is exact for any set of pairs).
    """
    order = {name: i for i, name in enumerate(groups)}
    sets: list[frozenset[str]] = [frozenset(groups)] if groups else []
    for a, b in different:
        if a not in order or b not in order or a == b:
            continue
        split = []
        for s in sets:
            if a in s and b in s:
                split += [s - {a}, s - {b}]
            else:
                split.append(s)
        # absorb: drop duplicates and any letter contained in another
        unique = list(dict.fromkeys(split))
        sets = [s for s in unique if s and not any(s < t for t in unique)]
    sets.sort(key=lambda s: sorted(order[x] for x in s))
    names = _letter_names(len(sets))
    out: dict[str, list[str]] = {name: [] for name in groups}
    for letter, s in zip(names, sets, strict=True):  # sets in order: letters come sorted
        for name in s:
            out[name].append(letter)
    return {name: "".join(out[name]) for name in groups}


def _letter_names(k: int) -> list[str]:
    """a..z, then A..Z, then aa, ab, ... (a display with more letters is unreadable anyway)."""
    base = list(string.ascii_lowercase + string.ascii_uppercase)
    out = base[:k]
    i = 0
    while len(out) < k:
        out.append(base[i // len(base)] + base[i % len(base)])
        i += 1
    return out
