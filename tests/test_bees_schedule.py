"""Tests for bees.schedule: the budget-adaptive shrink/stlim defaults."""

from __future__ import annotations

import math

import numpy as np
import pytest

import bees
from bees import BeesAlgorithm
from bees.problems import STANDARD
from bees.schedule import ABANDON_AT, SHRINK_RANGE, auto_shrink, auto_stlim
from controllers.paper import TABLE1

BATCH = 32  # Table 1: 4*5 + 3*3 + 3


def test_shrink_reaches_the_reduction_within_the_fraction_of_cycles() -> None:
    cycles = (5000 - 10) // BATCH  # 155
    s = auto_shrink(cycles)
    assert s == pytest.approx(0.888, abs=1e-3)
    assert s ** (cycles / 2) == pytest.approx(1e-4, rel=1e-9)
    assert auto_stlim(s) == 20


def test_shrink_grows_with_the_budget_inside_its_range() -> None:
    values = [auto_shrink(c) for c in (1, 10, 60, 155, 300, 1000, 10**6)]
    assert values == sorted(values)
    assert values[0] == SHRINK_RANGE[0] and values[-1] == SHRINK_RANGE[1]
    assert auto_shrink(0) == auto_shrink(1)


@pytest.mark.parametrize("shrink", [0.5, 0.6, 0.788, 0.9, 0.95, 0.99])
def test_stlim_is_the_first_count_that_shrinks_tenfold(shrink: float) -> None:
    k = auto_stlim(shrink)
    assert shrink**k <= ABANDON_AT * (1 + 1e-12)
    assert k == 1 or shrink ** (k - 1) > ABANDON_AT
    assert auto_stlim(1.0) is None


def test_algorithm_resolves_auto_from_its_budget() -> None:
    bounds = [(-1.0, 1.0)] * 3
    small = BeesAlgorithm(bounds, budget=5000)
    assert small.shrink == auto_shrink((5000 - 10) // BATCH) and small.stlim == 20
    # Without a budget: 10_000 * d, which is also bees.minimize's default budget.
    assert BeesAlgorithm(bounds).shrink == auto_shrink((30_000 - 10) // BATCH)
    fixed = BeesAlgorithm(bounds, budget=5000, shrink=0.9, stlim="auto")
    assert fixed.shrink == 0.9 and fixed.stlim == math.ceil(math.log(0.1) / math.log(0.9))
    assert BeesAlgorithm(bounds, shrink="auto", stlim=None).stlim is None


def test_minimize_spends_exactly_its_budget_with_auto() -> None:
    for budget in (7, 10, 11, 999, 5000):
        res = bees.minimize(
            lambda x: (x**2).sum(axis=1), [(-3, 3)] * 2, max_evals=budget, seed=1, vectorized=True
        )
        assert res.nfev == budget


def _solved(problem, seeds: int, **kwargs) -> int:
    hits = 0
    for seed in range(seeds):
        res = bees.minimize(
            problem, problem.bounds, max_evals=5000, seed=seed, vectorized=True, **TABLE1, **kwargs
        )
        hits += res.fun - problem.f_opt <= 1e-3
    return hits


def test_ackley3_at_5000_evaluations_issue_11() -> None:
    # The issue's case: Table 1 colony, 5000 evaluations, success within 1e-3. The fixed
    # defaults of before (0.95, 30) solved it in 1/10 seeds; the budget-adaptive ones must
    # solve at least 9/10 (the bees-algorithm package: 10/10).
    ackley = STANDARD["Ackley-3"]
    assert _solved(ackley, 10) >= 9
    assert _solved(ackley, 10, shrink=0.95, stlim=30) <= 3


def test_auto_resume_keeps_the_plan_of_the_state() -> None:
    bounds = [(-2.0, 2.0)] * 2
    ref = BeesAlgorithm(bounds, budget=3000, seed=4)
    opt = BeesAlgorithm(bounds, budget=3000, seed=4)
    for alg, cycles in ((ref, 40), (opt, 15)):
        for _ in range(cycles):
            x = alg.ask()
            alg.tell(x, (x**2).sum(axis=1))
    resumed = BeesAlgorithm.from_state(opt.state_dict())
    assert (resumed.shrink, resumed.stlim, resumed.budget) == (ref.shrink, ref.stlim, 3000)
    for _ in range(25):
        x = resumed.ask()
        resumed.tell(x, (x**2).sum(axis=1))
    np.testing.assert_array_equal(resumed.history, ref.history)
