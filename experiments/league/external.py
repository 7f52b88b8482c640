"""Any method on the suite: ``--optimizer MODULE:NAME``, loaded, checked and run on a budget.

NAME is either

* a function ``minimize(fun, bounds, max_evals, seed) -> x_best``: ``fun`` takes an (n, d)
  array and returns (n,) values, ``bounds`` is a (d, 2) array; or
* a class built as ``NAME(bounds, seed)`` with ``ask() -> (n, d) or (d,)`` and
  ``tell(x, f)`` (the points asked, as an (n, d) array, and their (n,) values).

Either way every evaluation goes through the league's ``Counter``: it cuts the budget exactly
(the run ends when it is spent, however the method is written), keeps the best point evaluated
and records the best-so-far history, so the method is measured as the baselines are. What a
function returns is not trusted: the best point it evaluated is its result.
"""

from __future__ import annotations

import importlib
import inspect
from collections.abc import Callable
from typing import Any

import numpy as np

from controllers.exceptions import InvalidParameterError
from experiments.league.optimizers import BudgetExhausted, Counter, Outcome

__all__ = ["is_external", "load_optimizer", "run_external"]


def is_external(name: str) -> bool:
    """Whether an optimizer name is ``MODULE:NAME`` (not one of the league's)."""
    return ":" in name


def load_optimizer(spec: str) -> Callable[..., Any] | type:
    """The function or class ``MODULE:NAME`` names, checked for its shape.

    Raises:
        InvalidParameterError: not MODULE:NAME, a module that does not import, a missing
            NAME, or a NAME that is neither ``minimize(fun, bounds, max_evals, seed)`` nor a
            class ``NAME(bounds, seed)`` with ``ask()`` and ``tell(x, f)``.
    """
    module_name, sep, name = spec.partition(":")
    if not sep or not module_name or not name:
        raise InvalidParameterError("optimizer", spec, "MODULE:NAME (e.g. mypkg.opt:RandomSearch)")
    try:
        module = importlib.import_module(module_name)
    except Exception as err:  # any failure to import is the user module's to report
        raise InvalidParameterError(
            "optimizer", spec, f"an importable MODULE ({type(err).__name__}: {err})"
        ) from None
    obj = module
    for part in name.split("."):
        if not hasattr(obj, part):
            raise InvalidParameterError("optimizer", spec, f"a NAME defined in {module_name}")
        obj = getattr(obj, part)
    shape = "a function minimize(fun, bounds, max_evals, seed) or a class NAME(bounds, seed) "
    shape += "with ask() and tell(x, f)"
    if inspect.isclass(obj):
        missing = [m for m in ("ask", "tell") if not callable(getattr(obj, m, None))]
        if missing or not _accepts(obj, 2):
            raise InvalidParameterError("optimizer", spec, shape)
        return obj
    if callable(obj) and _accepts(obj, 4):
        return obj
    raise InvalidParameterError("optimizer", spec, shape)


def _accepts(obj: Any, n: int) -> bool:
    """Whether ``obj`` can be called with ``n`` positional arguments."""
    try:
        inspect.signature(obj).bind(*range(n))
    except TypeError:
        return False
    except ValueError:  # no signature to read (a builtin): let the call say
        return True
    return True


def run_external(
    spec: str, fun: Callable[[np.ndarray], np.ndarray], bounds: Any, *, max_evals: int, seed: int
) -> Outcome:
    """Runs the method ``MODULE:NAME`` on a vectorized ``fun`` within ``max_evals``.

    Raises:
        InvalidParameterError: the method's shape (see ``load_optimizer``), an ``ask``
            that returns points of the wrong dimension, or a method that evaluated nothing.
    """
    method = load_optimizer(spec)
    box = np.asarray(bounds, dtype=float)
    counter = Counter(fun, box.shape[0], int(max_evals), vectorized=True)

    def counted(x: Any) -> np.ndarray:
        try:
            return counter(x)
        except InvalidParameterError as err:  # a point the task cannot score: the method's
            raise InvalidParameterError(
                "optimizer", spec, f"a method whose points the task can score ({err})"
            ) from err

    try:
        if inspect.isclass(method):
            opt = method(box.copy(), int(seed))
            while True:
                x = np.atleast_2d(np.asarray(opt.ask(), dtype=float))
                if x.shape[1] != box.shape[0]:
                    raise InvalidParameterError(
                        "ask()", f"shape {x.shape}", f"(n, {box.shape[0]}) points"
                    )
                opt.tell(x, counted(x))
        else:
            method(counted, box.copy(), int(max_evals), int(seed))
    except BudgetExhausted:
        pass
    if counter.nfev == 0:  # nothing to score: its result is the best point it evaluated
        raise InvalidParameterError(
            "optimizer", spec, "a method that evaluates fun at least once (it made no evaluation)"
        )
    return counter.outcome()
