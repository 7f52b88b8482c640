"""Tests for bees._validation: every bad argument raises a ValueError naming it."""

from __future__ import annotations

import numpy as np
import pytest

import bees
from bees import BeesAlgorithm, BeesValueError

GOOD = [(-1.0, 1.0), (0.0, 30.0)]


@pytest.mark.parametrize(
    "bounds",
    [
        [(1.0, 1.0)],
        [(2.0, 1.0)],
        [(0.0, np.inf)],
        [(np.nan, 1.0)],
        [],
        [(0.0, 1.0, 2.0)],
        "abc",
        [[0.0, 1.0], [0.0]],
    ],
)
def test_bad_bounds(bounds) -> None:
    with pytest.raises(ValueError, match="bounds"):
        BeesAlgorithm(bounds)


def test_the_error_is_public_and_a_value_error() -> None:
    from bees.exceptions import BeesValueError as Public

    assert Public is BeesValueError
    assert issubclass(BeesValueError, ValueError)
    assert "BeesValueError" in bees.__all__


def test_bounds_message_names_the_offending_pair() -> None:
    with pytest.raises(BeesValueError, match=r"bounds\[1\] must satisfy low < high"):
        BeesAlgorithm([(0.0, 1.0), (3.0, 2.0)])


def test_bounds_object_with_lb_ub() -> None:
    class B:
        lb = (0.0, -1.0)
        ub = (1.0, 1.0)

    np.testing.assert_array_equal(BeesAlgorithm(B()).bounds, [[0.0, 1.0], [-1.0, 1.0]])


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"n": 0}, r"n must be an integer >= 1"),
        ({"n": 2.5}, r"n must be an integer"),
        ({"n": True}, r"n must be an integer"),
        ({"m": 0}, r"m must be an integer in \[1, 10\]"),
        ({"m": 11}, r"m must be an integer in \[1, 10\]"),
        ({"e": 8}, r"e must be an integer in \[0, 7\]"),
        ({"e": -1}, r"e must be an integer in \[0, 7\]"),
        ({"nep": 0}, r"nep must be an integer >= 1"),
        ({"nsp": 0}, r"nsp must be an integer >= 1"),
        ({"ngh": 0.0}, r"ngh must be finite and > 0"),
        ({"ngh": -0.1}, r"ngh must be finite and > 0"),
        ({"ngh": [0.1, 0.1, 0.1]}, r"ngh must be a number > 0 or a sequence of 2"),
        ({"ngh": "x"}, r"ngh must be"),
        ({"ngh_mode": "percent"}, r"ngh_mode must be 'relative' or 'absolute'"),
        ({"shrink": 0.0}, r"shrink must be 'auto' or a number in \(0, 1\]"),
        ({"shrink": 1.5}, r"shrink must be 'auto' or a number in \(0, 1\]"),
        ({"shrink": None}, r"shrink must be 'auto' or a number in \(0, 1\]"),
        ({"shrink": "fast"}, r"shrink must be 'auto' or a number in \(0, 1\]"),
        ({"stlim": 0}, r"stlim must be an integer >= 1"),
        ({"grow": 0.9}, r"grow must be 'auto' or a finite number >= 1, got 0.9"),
        ({"grow": float("inf")}, r"grow must be 'auto' or a finite number >= 1"),
        ({"grow": "wide"}, r"grow must be 'auto' or a finite number >= 1, got 'wide'"),
        ({"stlim": "never"}, r"stlim must be 'auto', None or an integer >= 1"),
        ({"budget": 0}, r"budget must be an integer >= 1"),
        ({"clip": 1}, r"clip must be True or False"),
        ({"n_init": 6}, r"n_init must be an integer >= 7"),
        ({"x0": [0.0]}, r"x0 must have length 2"),
        ({"x0": [2.0, 0.0]}, r"x0\[0\] must lie in bounds\[0\] = \[-1.0, 1.0\]"),
        ({"x0": [0.0, np.nan]}, r"x0 must be finite"),
        ({"seed": "abc"}, r"seed must be"),
    ],
)
def test_bad_parameters(kwargs, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        BeesAlgorithm(GOOD, **kwargs)


def test_minimize_validates_the_same_way() -> None:
    with pytest.raises(BeesValueError, match="e must be"):
        bees.minimize(np.sum, GOOD, e=8)
    with pytest.raises(BeesValueError, match=r"max_evals must be an integer >= 1"):
        bees.minimize(np.sum, GOOD, max_evals=0)


def test_valid_edge_cases() -> None:
    BeesAlgorithm(GOOD, n=1, m=1, e=0, nep=1, nsp=1, shrink=1.0, stlim=None, grow=1.0)
    BeesAlgorithm(GOOD, x0=[1.0, 0.0], ngh=[0.1, 2.0])
    BeesAlgorithm(GOOD, nep=1, nsp=5)  # nep < nsp is allowed (elite patches get fewer bees)
