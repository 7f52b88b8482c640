"""Tests for bees.minimize (stopping, budgets, batching, determinism, resuming, validation)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import bees
from bees import BeesAlgorithm, Status
from bees.problems import BRANIN, GOLDSTEIN_PRICE, sphere

BOUNDS = [(-5.0, 5.0)] * 3


class Counting:
    """Objective that records every call and every row it sees."""

    def __init__(self, fun=sphere, vectorized: bool = False) -> None:
        self.fun = fun
        self.calls = 0
        self.rows = 0
        self.batches: list[int] = []
        self.vectorized = vectorized

    def __call__(self, x: np.ndarray):
        self.calls += 1
        self.rows += x.shape[0] if self.vectorized else 1
        self.batches.append(x.shape[0] if self.vectorized else 1)
        return self.fun(x)


def test_returns_a_result_with_scipy_like_fields() -> None:
    res = bees.minimize(sphere, BOUNDS, max_evals=500, seed=0)
    assert res.x.shape == (3,)
    assert res.fun == pytest.approx(sphere(res.x))
    assert res.nfev == 500
    assert res.success
    assert res.status is Status.MAX_EVALS
    assert "max_evals" in res.message
    assert res.history.shape == (res.nit + 1, 2)
    np.testing.assert_array_equal(res.history[-1], [500, res.fun])
    assert res["fun"] == res.fun


@pytest.mark.parametrize("budget", [1, 5, 10, 11, 41, 42, 43, 1000])
@pytest.mark.parametrize("vectorized", [False, True])
def test_max_evals_is_never_exceeded_and_nfev_is_exact(budget: int, vectorized: bool) -> None:
    fun = Counting(vectorized=vectorized)
    res = bees.minimize(fun, BOUNDS, max_evals=budget, seed=1, vectorized=vectorized)
    assert fun.rows == res.nfev == budget
    if vectorized:
        assert fun.calls == res.nit + 1  # one batch per cycle plus the first population
    else:
        assert fun.calls == budget


def test_vectorized_gets_one_batch_per_cycle() -> None:
    fun = Counting(vectorized=True)
    bees.minimize(fun, BOUNDS, max_iter=4, seed=2, vectorized=True)
    assert fun.batches == [10, 32, 32, 32, 32]


def test_vectorized_and_scalar_give_identical_results() -> None:
    a = bees.minimize(sphere, BOUNDS, max_evals=3000, seed=7, vectorized=False)
    b = bees.minimize(sphere, BOUNDS, max_evals=3000, seed=7, vectorized=True)
    np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_array_equal(a.history, b.history)
    assert a.fun == b.fun and a.nfev == b.nfev and a.nit == b.nit


def test_same_seed_same_result_and_generator_seed() -> None:
    a = bees.minimize(sphere, BOUNDS, max_evals=2000, seed=3, vectorized=True)
    b = bees.minimize(sphere, BOUNDS, max_evals=2000, seed=3, vectorized=True)
    c = bees.minimize(
        sphere, BOUNDS, max_evals=2000, seed=np.random.default_rng(3), vectorized=True
    )
    d = bees.minimize(sphere, BOUNDS, max_evals=2000, seed=4, vectorized=True)
    np.testing.assert_array_equal(a.history, b.history)
    np.testing.assert_array_equal(a.history, c.history)
    assert not np.array_equal(a.x, d.x)


def test_minimize_matches_a_hand_written_ask_tell_loop() -> None:
    res = bees.minimize(sphere, BOUNDS, max_iter=20, seed=9, vectorized=True)
    opt = BeesAlgorithm(BOUNDS, seed=9, budget=10 + 20 * 32)  # the budget max_iter implies
    for _ in range(21):
        x = opt.ask()
        opt.tell(x, sphere(x))
    np.testing.assert_array_equal(res.x, opt.best_x)
    np.testing.assert_array_equal(res.history, opt.history)


def test_x0_is_evaluated_first() -> None:
    seen = []

    def fun(x):
        seen.append(np.array(x))
        return sphere(x)

    bees.minimize(fun, [(0, 30), (0, 5), (0, 5)], x0=[25, 3, 0], max_evals=3, seed=0)
    np.testing.assert_array_equal(seen[0], [25.0, 3.0, 0.0])


def test_history_never_increases() -> None:
    res = bees.minimize(
        GOLDSTEIN_PRICE, GOLDSTEIN_PRICE.bounds, max_evals=3000, seed=0, vectorized=True
    )
    assert np.all(np.diff(res.history[:, 1]) <= 0)
    assert np.all(np.diff(res.history[:, 0]) > 0)


def test_stop_on_max_iter() -> None:
    res = bees.minimize(sphere, BOUNDS, max_iter=5, seed=0)
    assert res.nit == 5 and res.nfev == 10 + 5 * 32
    assert res.status is Status.MAX_ITER and res.success
    res0 = bees.minimize(sphere, BOUNDS, max_iter=0, seed=0)
    assert res0.nit == 0 and res0.nfev == 10


def test_stop_on_target() -> None:
    res = bees.minimize(sphere, BOUNDS, target=1e-2, max_evals=100_000, seed=0, vectorized=True)
    assert res.status is Status.TARGET and res.success
    assert res.fun <= 1e-2
    assert res.nfev < 100_000
    assert res.history[-2, 1] > 1e-2  # stopped at the first cycle that reached it


def test_target_not_reached_is_not_success() -> None:
    res = bees.minimize(sphere, BOUNDS, target=-1.0, max_evals=300, seed=0)
    assert not res.success and res.status is Status.MAX_EVALS


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_a_run_with_no_finite_value_returns_a_real_point_and_says_so(bad: float) -> None:
    """x was NaN (a point never evaluated) and success True when every value was bad."""
    seen = []

    def fun(x: np.ndarray) -> float:
        seen.append(np.array(x))
        return bad

    res = bees.minimize(fun, BOUNDS, max_evals=50, seed=0)
    assert res.fun == np.inf and not res.success
    np.testing.assert_array_equal(res.x, seen[0])
    assert "no evaluation returned a finite value" in res.message
    # a finite value later replaces it as usual
    res = bees.minimize(lambda x: np.inf if x[0] < 0 else 1.0, BOUNDS, max_evals=200, seed=0)
    assert res.fun == 1.0 and res.success and res.x[0] >= 0


def test_callback_gets_snapshots_and_can_stop() -> None:
    snaps = []

    def cb(r: bees.BeesResult) -> bool:
        snaps.append((r.nfev, r.nit, r.fun, r.status))
        return r.nit == 3

    res = bees.minimize(sphere, BOUNDS, max_evals=10_000, seed=0, callback=cb)
    assert res.status is Status.CALLBACK and res.nit == 3
    assert [s[1] for s in snaps] == [0, 1, 2, 3]
    assert all(s[3] is Status.RUNNING for s in snaps)
    assert [s[0] for s in snaps] == [10, 42, 74, 106]


def test_resume_from_state_is_bit_identical() -> None:
    full = bees.minimize(BRANIN, BRANIN.bounds, max_evals=2000, seed=5, vectorized=True)
    # The first leg knows the whole budget (shrink="auto" plans for max_evals) and stops early.
    part = bees.minimize(
        BRANIN, BRANIN.bounds, max_evals=2000, max_iter=20, seed=5, vectorized=True
    )
    assert part.nit == 20
    state = json.loads(json.dumps(part.state_dict()))
    rest = bees.minimize(BRANIN, BRANIN.bounds, max_evals=2000, state=state, vectorized=True)
    np.testing.assert_array_equal(rest.x, full.x)
    np.testing.assert_array_equal(rest.history, full.history)
    assert (rest.fun, rest.nfev, rest.nit) == (full.fun, full.nfev, full.nit)


def test_checkpoint_inside_callback() -> None:
    checkpoints = {}

    def cb(r: bees.BeesResult) -> None:
        if r.nit == 7:
            checkpoints["s"] = json.dumps(r.state_dict())

    full = bees.minimize(sphere, BOUNDS, max_iter=15, seed=2, callback=cb)
    rest = bees.minimize(sphere, BOUNDS, max_iter=15, state=json.loads(checkpoints["s"]))
    np.testing.assert_array_equal(rest.history, full.history)


def test_resume_rejects_other_bounds() -> None:
    part = bees.minimize(sphere, BOUNDS, max_iter=2, seed=0)
    with pytest.raises(ValueError, match="bounds"):
        bees.minimize(sphere, [(-1.0, 1.0)] * 3, state=part.state_dict())


def test_non_finite_values_never_become_best() -> None:
    def fun(x):
        return np.where(x[:, 0] > 0, np.nan, np.where(x[:, 1] > 0, -np.inf, sphere(x)))

    res = bees.minimize(fun, BOUNDS, max_evals=2000, seed=0, vectorized=True)
    assert np.isfinite(res.fun)
    assert res.x[0] <= 0 and res.x[1] <= 0
    assert np.all(np.isfinite(res.history[:, 1]))


def test_default_budget_is_10000_per_dimension() -> None:
    res = bees.minimize(sphere, [(-1.0, 1.0)], seed=0, vectorized=True)
    assert res.nfev == 10_000


@pytest.mark.parametrize(
    ("fun", "vectorized"),
    [
        (lambda x: np.zeros(2), False),
        (lambda x: np.zeros(x.shape[0] + 1), True),
        (lambda x: np.zeros((x.shape[0], 2)), True),
        (lambda x: 0.0, True),
        (lambda x: None, False),
    ],
)
def test_wrong_output_shape_raises(fun, vectorized: bool) -> None:
    with pytest.raises(ValueError, match="fun must return"):
        bees.minimize(fun, BOUNDS, max_evals=50, vectorized=vectorized)


def test_column_vector_output_is_accepted() -> None:
    res = bees.minimize(lambda x: sphere(x)[:, None], BOUNDS, max_evals=50, vectorized=True)
    assert res.nfev == 50


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"max_evals": 0}, "max_evals"),
        ({"max_iter": -1}, "max_iter"),
        ({"target": float("nan")}, "target"),
        ({"callback": 3}, "callback"),
        ({"m": 11}, "m"),
    ],
)
def test_invalid_arguments(kwargs, name: str) -> None:
    with pytest.raises(ValueError, match=name):
        bees.minimize(sphere, BOUNDS, **kwargs)


@settings(max_examples=25, deadline=None)
@given(
    d=st.integers(1, 4),
    budget=st.integers(1, 300),
    seed=st.integers(0, 1000),
    data=st.data(),
)
def test_property_budget_and_bounds(d: int, budget: int, seed: int, data: st.DataObject) -> None:
    lows = np.array(data.draw(st.lists(st.floats(-100, 100), min_size=d, max_size=d)))
    widths = np.array(data.draw(st.lists(st.floats(1e-3, 100), min_size=d, max_size=d)))
    bounds = list(zip(lows, lows + widths, strict=True))
    lower, upper = np.array(bounds).T
    seen = []

    def fun(x):
        seen.append(x.copy())
        return np.sum(np.cos(x), axis=1)

    res = bees.minimize(fun, bounds, max_evals=budget, seed=seed, vectorized=True)
    xs = np.concatenate(seen)
    assert xs.shape[0] == res.nfev == budget
    assert np.all((xs >= lower) & (xs <= upper))
    assert np.all((res.x >= lower) & (res.x <= upper))
    assert np.all(np.diff(res.history[:, 1]) <= 0)
