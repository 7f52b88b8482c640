"""One interface over the optimizers of the league (and of the BBOB benchmark).

``run_optimizer(name, fun, bounds, max_evals=..., seed=...)`` runs one optimizer on a box and
returns an :class:`Outcome`. Every optimizer sees the objective through one :class:`Counter`,
which counts every evaluation, keeps the best point, records the best-so-far history and cuts
the budget exactly at ``max_evals`` (a batch that would cross it is evaluated up to the budget,
then the run is stopped by :class:`BudgetExhausted`), so budgets, "evaluations to reach" and
best values are measured identically for all of them.

Each peer runs with its own defaults or its authors' recommended settings, not ours
(``SETTINGS`` says which, per name):

* ``bees``: ``bees.minimize`` with Table 1's colony (``controllers.paper.TABLE1``) and the
  package's shrink/stlim/grow defaults;
* ``bees-pypi``: the PyPI ``bees-algorithm`` package (GPL-3.0, imported only here) with
  ``BeesParameters()`` and ``SearchSpace``'s default neighbourhood (the whole box);
* ``niapy-bees``: NiaPy's ``BeesAlgorithm`` with its defaults;
* ``mealpy-bees``: mealpy's ``OriginalBeesA`` with its defaults;
* ``cmaes``: ``cma.fmin2`` with IPOP restarts (``restarts=9, incpopsize=2``), sigma0 = 0.3 of
  each coordinate's range (``CMA_stds``), the box as ``bounds``, each restart from a uniform
  random point (the first from ``x0`` when given);
* ``de``: ``scipy.optimize.differential_evolution`` with its defaults, ``polish=False`` and
  ``maxiter`` from the budget;
* ``tpe``: optuna's ``TPESampler(seed=seed)`` with its defaults, one trial per evaluation;
* ``random``: uniform random search.

The heavy packages are imported inside their adapters, so ``import experiments.league.optimizers``
needs only numpy; ``pip install -e ".[league]"`` installs them all.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from controllers.exceptions import InvalidParameterError, UnknownNameError
from controllers.paper import TABLE1
from controllers.validation import check_int, check_seed

__all__ = [
    "OPTIMIZERS",
    "SETTINGS",
    "BudgetExhausted",
    "Counter",
    "Outcome",
    "run_optimizer",
]

OPTIMIZERS: tuple[str, ...] = (
    "bees",
    "bees-pypi",
    "niapy-bees",
    "mealpy-bees",
    "cmaes",
    "de",
    "tpe",
    "random",
)

SETTINGS: dict[str, str] = {
    "bees": "bees.minimize, Table 1 colony (n=10 m=7 e=4 nep=5 nsp=3 ngh=0.1), "
    "package shrink/stlim/grow defaults",
    "bees-pypi": "bees-algorithm BeesParameters() defaults (10 scouts, 5 sites, 1 elite, "
    "15/10 foragers, stlim 10, shrink 0.2), initial_ngh = whole box (its default)",
    "niapy-bees": "niapy BeesAlgorithm defaults (population 40, m=5, e=4, nep=4, nsp=2, ngh=1)",
    "mealpy-bees": "mealpy OriginalBeesA defaults (pop 100, site ratios 0.5/0.4, bee ratios "
    "0.1/2.0, dance_radius 0.1, reduction 0.99)",
    "cmaes": "cma.fmin2 IPOP (restarts=9, incpopsize=2), sigma0 = 0.3 x range per coordinate, "
    "bounds, uniform random start per restart",
    "de": "scipy differential_evolution defaults (best1bin, popsize 15, latinhypercube), "
    "polish=False, maxiter from the budget",
    "tpe": "optuna TPESampler(seed) defaults (10 startup trials), one trial per evaluation",
    "random": "uniform random search in the box, batches of 100",
}

_NO_X0 = ("bees-pypi", "niapy-bees", "mealpy-bees")
"""Peers whose API has no way to seed the first population with a given point."""


class BudgetExhausted(Exception):
    """Raised by :class:`Counter` once the budget is spent; adapters stop on it."""


@dataclass
class Outcome:
    """The result of one optimizer run.

    Attributes:
        best_x: best point evaluated, shape (d,).
        best_f: its objective value (``inf`` if every evaluation was non-finite).
        evaluations: objective evaluations spent (never more than ``max_evals``).
        history: ``(nfev, best_f)`` at the first evaluation and at every evaluation that
            improved the best, plus the last one: the best-so-far curve as a step function,
            losslessly.
    """

    best_x: np.ndarray
    best_f: float
    evaluations: int
    history: list[tuple[int, float]] = field(default_factory=list)


class Counter:
    """Wraps the objective: counts evaluations, cuts at the budget, tracks the best.

    ``counter(X)`` takes an (N, d) batch and returns N values (non-finite values count as
    ``inf``); if fewer than N evaluations are left it evaluates that many, records them and
    raises :class:`BudgetExhausted`, as it does on a call with no budget left.
    """

    def __init__(
        self, fun: Callable[..., Any], dim: int, max_evals: int, *, vectorized: bool
    ) -> None:
        self.fun = fun
        self.dim = dim
        self.max_evals = max_evals
        self.vectorized = vectorized
        self.nfev = 0
        self.best_f = math.inf
        self.best_x = np.full(dim, np.nan)
        self.history: list[tuple[int, float]] = []

    def _values(self, x: np.ndarray) -> np.ndarray:
        if self.vectorized:
            f = np.asarray(self.fun(x), dtype=float).reshape(-1)
            if f.shape != (x.shape[0],):
                raise InvalidParameterError(
                    "fun", f"shape {f.shape}", f"({x.shape[0]},) values for a vectorized batch"
                )
            return f
        return np.array([float(self.fun(row)) for row in x])

    def __call__(self, x: Any) -> np.ndarray:
        x = np.atleast_2d(np.asarray(x, dtype=float))
        room = self.max_evals - self.nfev
        if room <= 0:
            raise BudgetExhausted
        cut = x.shape[0] > room
        if cut:
            x = x[:room]
        f = self._values(x)
        f = np.where(np.isfinite(f), f, np.inf)
        # Each evaluation that improves the best is recorded at its own index in the batch,
        # so batch and row-by-row optimizers are measured at the same resolution.
        for i in range(f.shape[0]):
            if f[i] < self.best_f or not self.history:
                # the first point stands as best until a finite value: best_x is never NaN
                self.best_f = min(self.best_f, float(f[i]))
                self.best_x = x[i].copy()
                self.history.append((self.nfev + i + 1, self.best_f))
        self.nfev += x.shape[0]
        if cut:
            raise BudgetExhausted
        return f

    def scalar(self, x: Any) -> float:
        """One point in, one value out (for optimizers that call row by row)."""
        return float(self(np.asarray(x, dtype=float)[None, :])[0])

    def outcome(self) -> Outcome:
        history = list(self.history)
        if history and history[-1][0] != self.nfev:
            history.append((self.nfev, self.best_f))
        return Outcome(self.best_x.copy(), self.best_f, self.nfev, history)


def _check(name: str, bounds: Any, max_evals: Any, seed: Any) -> np.ndarray:
    if name not in OPTIMIZERS:
        raise UnknownNameError("optimizer", name, OPTIMIZERS)
    box = np.asarray(bounds, dtype=float)
    if box.ndim != 2 or box.shape[1] != 2 or box.shape[0] < 1:
        raise InvalidParameterError("bounds", bounds, "a sequence of (low, high) pairs")
    if not np.all(np.isfinite(box)) or np.any(box[:, 0] >= box[:, 1]):
        raise InvalidParameterError("bounds", bounds, "finite pairs with low < high")
    check_int(max_evals, "max_evals", 1)
    check_seed(seed, required=True)
    return box


def run_optimizer(
    name: str,
    fun: Callable[..., Any],
    bounds: Sequence[tuple[float, float]] | np.ndarray,
    *,
    max_evals: int,
    seed: int,
    x0: Sequence[float] | np.ndarray | None = None,
    vectorized: bool = False,
) -> Outcome:
    """Minimises ``fun`` over ``bounds`` with the optimizer ``name``, within ``max_evals``.

    Args:
        name: one of ``OPTIMIZERS``.
        fun: ``fun(x) -> float`` for x of shape (d,), or with ``vectorized=True``
            ``fun(X) -> (N,)`` for a batch X of shape (N, d).
        bounds: (d, 2) box.
        max_evals: evaluation budget, cut exactly for every optimizer.
        seed: int >= 0; the same seed gives the same run.
        x0: a start point, for the optimizers that accept one (bees, cmaes, de, tpe, random
            evaluate it first); the three peer Bees packages have no such option and refuse it.
        vectorized: whether ``fun`` takes batches.

    Returns:
        The :class:`Outcome` measured by the counter.

    Raises:
        UnknownNameError: for a name not in ``OPTIMIZERS`` (the message lists them).
        InvalidParameterError: for bad bounds, budget, seed or x0.
    """
    box = _check(name, bounds, max_evals, seed)
    start = None
    if x0 is not None:
        if name in _NO_X0:
            raise InvalidParameterError("x0", x0, f"None for {name} (its API takes no start)")
        start = np.asarray(x0, dtype=float)
        if start.shape != (box.shape[0],) or np.any(start < box[:, 0]) or np.any(start > box[:, 1]):
            raise InvalidParameterError("x0", x0, f"a point of shape ({box.shape[0]},) in bounds")
    counter = Counter(fun, box.shape[0], int(max_evals), vectorized=vectorized)
    try:
        _ADAPTERS[name](counter, box, int(seed), start)
    except BudgetExhausted:
        pass
    # Optimizers that stop on their own before the budget (a converged DE) are topped up by
    # nothing: the outcome reports what they spent.
    return counter.outcome()


# ---------------------------------------------------------------------------- adapters


def _bees(counter: Counter, box: np.ndarray, seed: int, x0: np.ndarray | None) -> None:
    import bees

    bees.minimize(
        counter,
        box.tolist(),
        x0=x0,
        **TABLE1,
        max_evals=counter.max_evals,
        seed=seed,
        vectorized=True,
    )


def _bees_pypi(counter: Counter, box: np.ndarray, seed: int, x0: np.ndarray | None) -> None:
    from bees_algorithm import BeesAlgorithm, SearchSpace

    space = SearchSpace(lower=box[:, 0], upper=box[:, 1])
    alg = BeesAlgorithm(counter, space, direction="minimize", vectorized=True, seed=seed)
    while True:
        alg.step()


def _niapy_bees(counter: Counter, box: np.ndarray, seed: int, x0: np.ndarray | None) -> None:
    from niapy.algorithms.basic import BeesAlgorithm
    from niapy.problems import Problem
    from niapy.task import Task

    class _Wrapped(Problem):
        def __init__(self) -> None:
            super().__init__(dimension=box.shape[0], lower=box[:, 0], upper=box[:, 1])

        def _evaluate(self, x: np.ndarray) -> float:
            return counter.scalar(x)

    # NiaPy's own stop is set one past ours so the counter, not NiaPy, cuts the budget.
    task = Task(problem=_Wrapped(), max_evals=counter.max_evals + 1)
    BeesAlgorithm(seed=seed).run(task)


def _mealpy_bees(counter: Counter, box: np.ndarray, seed: int, x0: np.ndarray | None) -> None:
    from mealpy import FloatVar
    from mealpy.swarm_based.BeesA import OriginalBeesA

    problem = {
        "obj_func": counter.scalar,
        "bounds": FloatVar(lb=box[:, 0].tolist(), ub=box[:, 1].tolist()),
        "minmax": "min",
        "log_to": None,
    }
    # Epoch cap far above any budget: the counter ends the run.
    OriginalBeesA(epoch=100_000).solve(problem, seed=seed)


def _cmaes(counter: Counter, box: np.ndarray, seed: int, x0: np.ndarray | None) -> None:
    import cma

    lower, upper = box[:, 0], box[:, 1]
    rng = np.random.default_rng(seed)
    first = [x0]

    def start() -> np.ndarray:
        if first[0] is not None:
            point, first[0] = first[0], None
            return point
        return lower + rng.random(box.shape[0]) * (upper - lower)

    opts = {
        "bounds": [lower.tolist(), upper.tolist()],
        "CMA_stds": (upper - lower).tolist(),
        "seed": seed + 1,  # cma treats seed 0 as "from the clock"
        "verbose": -9,
        "maxfevals": counter.max_evals,
    }
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        cma.fmin2(
            None,
            start,
            0.3,
            opts,
            parallel_objective=lambda xs: counter(np.array(xs)).tolist(),
            restarts=9,
            incpopsize=2,
        )


def _de(counter: Counter, box: np.ndarray, seed: int, x0: np.ndarray | None) -> None:
    from scipy.optimize import differential_evolution

    popsize = 15 * box.shape[0]  # scipy's default popsize=15 is per dimension
    differential_evolution(
        counter.scalar,
        box.tolist(),
        maxiter=counter.max_evals // popsize + 1,
        polish=False,
        x0=x0,
        rng=np.random.default_rng(seed),
    )


def _tpe(counter: Counter, box: np.ndarray, seed: int, x0: np.ndarray | None) -> None:
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    names = [f"x{i}" for i in range(box.shape[0])]
    study = optuna.create_study(sampler=optuna.samplers.TPESampler(seed=seed))
    if x0 is not None:
        study.enqueue_trial(dict(zip(names, map(float, x0), strict=True)))

    def objective(trial: Any) -> float:
        x = [trial.suggest_float(n, lo, hi) for n, (lo, hi) in zip(names, box, strict=True)]
        value = counter.scalar(x)
        # optuna fails a trial whose value is not finite; the worst finite float ranks it last.
        return value if math.isfinite(value) else float(np.finfo(float).max)

    study.optimize(objective, n_trials=counter.max_evals)


def _random(counter: Counter, box: np.ndarray, seed: int, x0: np.ndarray | None) -> None:
    rng = np.random.default_rng(seed)
    if x0 is not None:
        counter(x0[None, :])
    lower, upper = box[:, 0], box[:, 1]
    while True:
        counter(lower + rng.random((100, box.shape[0])) * (upper - lower))


_ADAPTERS: dict[str, Callable[[Counter, np.ndarray, int, np.ndarray | None], None]] = {
    "bees": _bees,
    "bees-pypi": _bees_pypi,
    "niapy-bees": _niapy_bees,
    "mealpy-bees": _mealpy_bees,
    "cmaes": _cmaes,
    "de": _de,
    "tpe": _tpe,
    "random": _random,
}
assert tuple(_ADAPTERS) == OPTIMIZERS
