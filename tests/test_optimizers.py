"""experiments.league.optimizers: one counter, exact budgets, determinism, name and input checks."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest

from controllers.exceptions import InvalidParameterError, UnknownNameError
from experiments.league.optimizers import OPTIMIZERS, Counter, run_optimizer

BOUNDS = [(-5.0, 5.0), (-2.0, 3.0), (0.0, 10.0)]
CENTRE = np.array([0.3, 1.0, 7.0])
_MODULE = {
    "bees-pypi": "bees_algorithm",
    "niapy-bees": "niapy",
    "mealpy-bees": "mealpy",
    "cmaes": "cma",
    "de": "scipy",
    "tpe": "optuna",
}
AVAILABLE = [n for n in OPTIMIZERS if importlib.util.find_spec(_MODULE.get(n, "numpy"))]


def sphere_batch(x: np.ndarray) -> np.ndarray:
    return np.sum((x - CENTRE) ** 2, axis=1)


def sphere(x: np.ndarray) -> float:
    return float(np.sum((np.asarray(x) - CENTRE) ** 2))


@pytest.mark.parametrize("name", AVAILABLE)
def test_budget_is_cut_exactly_and_history_is_the_best_so_far(name: str) -> None:
    calls = []

    def counted(x: np.ndarray) -> np.ndarray:
        calls.append(x.shape[0])
        return sphere_batch(x)

    out = run_optimizer(name, counted, BOUNDS, max_evals=263, seed=3, vectorized=True)
    assert out.evaluations == sum(calls) == 263  # an odd budget: every optimizer is cut
    assert out.best_f == pytest.approx(sphere(out.best_x))
    nfev, best = np.array(out.history).T
    assert nfev[-1] == 263 and best[-1] == out.best_f
    assert np.all(np.diff(nfev) > 0) and np.all(np.diff(best) <= 0)
    assert out.best_f < sphere(np.array([5.0, -2.0, 0.0]))  # it searched at all


@pytest.mark.parametrize("name", AVAILABLE)
def test_same_seed_same_run_and_vectorized_is_the_same_run(name: str) -> None:
    a = run_optimizer(name, sphere_batch, BOUNDS, max_evals=150, seed=7, vectorized=True)
    b = run_optimizer(name, sphere, BOUNDS, max_evals=150, seed=7)
    c = run_optimizer(name, sphere, BOUNDS, max_evals=150, seed=8)
    assert a.best_f == b.best_f and a.history == b.history
    np.testing.assert_array_equal(a.best_x, b.best_x)
    assert c.history != a.history


def test_unknown_name_lists_the_names() -> None:
    with pytest.raises(UnknownNameError) as err:
        run_optimizer("pso", sphere, BOUNDS, max_evals=10, seed=0)
    for name in OPTIMIZERS:
        assert name in str(err.value)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"max_evals": 0}, "max_evals"),
        ({"max_evals": 2.5}, "max_evals"),
        ({"seed": -1}, "seed"),
        ({"x0": [9.0, 0.0, 0.0]}, "x0"),
        ({"x0": [0.0, 0.0]}, "x0"),
    ],
)
def test_bad_inputs_name_the_field(kwargs: dict, field: str) -> None:
    args = {"max_evals": 10, "seed": 0, **kwargs}
    with pytest.raises(InvalidParameterError) as err:
        run_optimizer("random", sphere, BOUNDS, **args)
    assert err.value.field == field


def test_bad_bounds_and_x0_for_a_peer_without_one() -> None:
    with pytest.raises(InvalidParameterError, match="bounds"):
        run_optimizer("random", sphere, [(1.0, 0.0)], max_evals=10, seed=0)
    with pytest.raises(InvalidParameterError, match="x0"):
        run_optimizer("bees-pypi", sphere, BOUNDS, max_evals=10, seed=0, x0=CENTRE)


@pytest.mark.parametrize("name", [n for n in ("bees", "de", "tpe", "random") if n in AVAILABLE])
def test_x0_is_evaluated_first(name: str) -> None:
    seen = []

    def spy(x: np.ndarray) -> np.ndarray:
        seen.append(np.array(x))
        return sphere_batch(x)

    out = run_optimizer(name, spy, BOUNDS, max_evals=40, seed=0, x0=CENTRE, vectorized=True)
    np.testing.assert_allclose(seen[0][0], CENTRE)
    assert out.best_f == pytest.approx(0.0, abs=1e-24)


@pytest.mark.skipif("cmaes" not in AVAILABLE, reason="cma not installed")
def test_cmaes_starts_its_first_mean_at_x0() -> None:
    corner = np.array([-4.5, -1.5, 0.5])

    def first_batch_mean(x0: np.ndarray | None) -> np.ndarray:
        seen = []

        def spy(x: np.ndarray) -> np.ndarray:
            seen.append(np.array(x))
            return sphere_batch(x)

        run_optimizer("cmaes", spy, BOUNDS, max_evals=20, seed=0, x0=x0, vectorized=True)
        return seen[0].mean(axis=0)

    span = np.ptp(np.array(BOUNDS), axis=1)
    near = np.abs(first_batch_mean(corner) - corner) / span
    cold = np.abs(first_batch_mean(None) - corner) / span
    assert near.max() < 0.3 and near.sum() < cold.sum()


def test_counter_maps_non_finite_to_inf_and_cuts_a_batch() -> None:
    counter = Counter(lambda x: np.array([np.nan, 2.0, 1.0])[: len(x)], 1, 2, vectorized=True)
    from experiments.league.optimizers import BudgetExhausted

    with pytest.raises(BudgetExhausted):
        counter(np.zeros((3, 1)))
    assert counter.nfev == 2 and counter.best_f == 2.0


@pytest.mark.parametrize("name", AVAILABLE)
def test_a_run_with_no_finite_value_returns_a_point_it_evaluated(name: str) -> None:
    """best_x was NaN (no point) when every evaluation was non-finite."""
    seen = []

    def bad(x: np.ndarray) -> np.ndarray:
        seen.extend(np.array(x))
        return np.full(x.shape[0], np.nan)

    out = run_optimizer(name, bad, BOUNDS, max_evals=40, seed=0, vectorized=True)
    assert out.best_f == np.inf and out.evaluations == 40
    np.testing.assert_array_equal(out.best_x, seen[0])
