"""Tests of attainment_lite.validation: scalar checks name the argument, the expectation and the value."""

from __future__ import annotations

import math

import numpy as np
import pytest

from attainment_lite.validation import check_positive_int, check_probability, check_real, check_seed


@pytest.mark.parametrize("value", [-1, 1.5, True, "3", None])
def test_seed_must_be_a_non_negative_integer(value):
    with pytest.raises(ValueError, match=r"my_seed must be a non-negative integer; got"):
        check_seed(value, "my_seed")


def test_seed_accepts_numpy_integers_and_returns_int():
    assert check_seed(np.int64(7)) == 7 and type(check_seed(np.int64(7))) is int


@pytest.mark.parametrize("value, minimum, message", [
    (0, 1, "n must be a positive integer; got 0"),
    (True, 1, "n must be a positive integer; got True"),
    (2.0, 1, "n must be a positive integer; got 2.0"),
    (1, 2, r"n must be an integer >= 2 \(batch norm\); got 1"),
])
def test_counts_are_integers_of_at_least_the_minimum(value, minimum, message):
    with pytest.raises(ValueError, match=message):
        check_positive_int(value, "n", minimum=minimum, why="batch norm" if minimum == 2 else "")


@pytest.mark.parametrize("value, kwargs, message", [
    (math.nan, {}, "x must be a finite number; got nan"),
    (-0.1, {"low": 0.0}, "x must be a finite number >= 0; got -0.1"),
    (0.0, {"low": 0.0, "low_open": True}, "x must be a finite number > 0; got 0.0"),
    (31.0, {"low": 0.0, "high": 30.0, "hint": "(degrees?)"}, r"x must be a finite number in \[0, 30\]; got 31.0 \(degrees\?\)"),
    (1.0, {"low": 0.0, "high": 1.0, "high_open": True}, r"in \[0, 1\)"),
    (True, {}, "x must be a finite number; got True"),
    ("0.5", {}, "x must be a finite number; got '0.5'"),
])
def test_real_numbers_are_finite_and_in_their_interval(value, kwargs, message):
    with pytest.raises(ValueError, match=message):
        check_real(value, "x", **kwargs)


def test_real_numbers_inside_the_interval_pass_as_float():
    assert check_real(np.float32(0.5), "x", low=0.0, high=1.0) == 0.5
    assert check_real(30, "x", low=0.0, high=30.0) == 30.0


@pytest.mark.parametrize("value", [0.0, 1.0, 1.2])
def test_a_probability_level_lies_strictly_between_0_and_1(value):
    with pytest.raises(ValueError, match=r"eta must be a finite number in \(0, 1\)"):
        check_probability(value, "eta")
