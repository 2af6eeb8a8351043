"""Compact letter display (Piepho 2004) on planted cases and random significance patterns."""

from __future__ import annotations

from itertools import combinations

from hypothesis import given, settings
from hypothesis import strategies as st

from swarmcomm.analysis.letters import compact_letters


def test_planted_three_groups_two_differ_one_between():
    letters = compact_letters(["A", "B", "C"], [("A", "C")])
    assert letters == {"A": "a", "B": "ab", "C": "b"}


def test_no_difference_one_letter_and_all_different_distinct_letters():
    assert compact_letters(["x", "y", "z"], []) == {"x": "a", "y": "a", "z": "a"}
    assert compact_letters(["x", "y", "z"], [("x", "y"), ("y", "z"), ("z", "x")]) == {
        "x": "a", "y": "b", "z": "c"}


def test_first_group_holds_a_and_unknown_pairs_ignored():
    out = compact_letters(["best", "mid", "worst"], [("worst", "best"), ("ghost", "best")])
    assert out["best"].startswith("a") and out == {"best": "a", "mid": "ab", "worst": "b"}


@settings(max_examples=200, deadline=None)
@given(st.integers(2, 7).flatmap(lambda k: st.tuples(
    st.just(k), st.lists(st.booleans(), min_size=k * (k - 1) // 2, max_size=k * (k - 1) // 2))))
def test_share_a_letter_exactly_when_not_different(case):
    k, flags = case
    groups = [f"g{i}" for i in range(k)]
    pairs = list(combinations(groups, 2))
    different = {p for p, f in zip(pairs, flags) if f}
    letters = compact_letters(groups, different)
    for a, b in pairs:
        share = bool(set(letters[a]) & set(letters[b]))
        assert share == ((a, b) not in different), (letters, different)
    assert all(letters[g] for g in groups)
