"""Tests for bees.problems, and that bees.minimize solves them with its defaults."""

from __future__ import annotations

import numpy as np
import pytest

import bees
from bees.problems import (
    BRANIN,
    GOLDSTEIN_PRICE,
    MARTIN_GADDY,
    PROBLEMS,
    ROSENBROCK_2,
    SPHERE_6,
    STANDARD,
)

ALL = {**PROBLEMS, **STANDARD}

SOLVE_BUDGET = 10_000
"""Documented budget: every low-dimensional problem within 1e-3 in >= 9 of 10 seeds."""


@pytest.mark.parametrize("problem", ALL.values(), ids=list(ALL))
def test_known_optimum(problem) -> None:
    np.testing.assert_allclose(problem(np.array(problem.x_opt)), problem.f_opt, atol=1e-12)
    lower, upper = np.array(problem.bounds).T
    x = lower + np.random.default_rng(0).random((200, problem.dim)) * (upper - lower)
    f = problem(x)
    assert f.shape == (200,)
    assert np.all(f >= problem.f_opt - 1e-12)
    np.testing.assert_array_equal(f[:3], [problem(row) for row in x[:3]])


def test_branin_has_three_global_minima() -> None:
    pts = np.array([[-np.pi, 12.275], [np.pi, 2.275], [9.42478, 2.475]])
    np.testing.assert_allclose(BRANIN(pts), BRANIN.f_opt, atol=1e-5)


def test_error_is_distance_above_optimum() -> None:
    assert GOLDSTEIN_PRICE.error(3.5) == pytest.approx(0.5)
    assert SPHERE_6.dim == 6


@pytest.mark.parametrize(
    "problem",
    [SPHERE_6, ROSENBROCK_2, GOLDSTEIN_PRICE, BRANIN, MARTIN_GADDY],
    ids=lambda p: p.name,
)
def test_defaults_solve_standard_problems(problem) -> None:
    solved = 0
    for seed in range(10):
        res = bees.minimize(
            problem,
            problem.bounds,
            max_evals=SOLVE_BUDGET,
            target=problem.f_opt + 1e-3,
            seed=seed,
            vectorized=True,
        )
        solved += res.fun - problem.f_opt <= 1e-3
    assert solved >= 9, f"{problem.name}: {solved}/10 seeds within 1e-3"


def test_standard_optima_are_local_minima() -> None:
    # A step of 1e-3 along any axis from x_opt never goes lower: x_opt is where it is claimed.
    for problem in STANDARD.values():
        x = np.array(problem.x_opt)
        steps = np.concatenate([np.eye(problem.dim), -np.eye(problem.dim)]) * 1e-3
        assert np.all(problem(x + steps) >= problem(x) - 1e-12), problem.name
