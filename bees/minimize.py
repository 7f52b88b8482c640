"""``bees.minimize``: a scipy-style driver around :class:`bees.BeesAlgorithm`.

It is a thin loop over ``ask()`` / ``tell()`` (there is only one code path), so a run of
``minimize`` and a hand-written ask/tell loop with the same seed make the same moves.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Literal

import numpy as np

from bees._validation import check_bounds, check_colony, check_int, check_real, same_bounds
from bees.algorithm import DEFAULT_GROW, DEFAULT_SHRINK, DEFAULT_STLIM, BeesAlgorithm
from bees.exceptions import BeesValueError
from bees.result import BeesResult, Status
from bees.schedule import DEFAULT_EVALS_PER_DIM

__all__ = ["DEFAULT_EVALS_PER_DIM", "minimize"]


def _evaluator(
    fun: Callable[..., Any], vectorized: bool, args: tuple[Any, ...]
) -> Callable[[np.ndarray], np.ndarray]:
    if vectorized:

        def evaluate(x: np.ndarray) -> np.ndarray:
            values = np.asarray(fun(x, *args), dtype=float)
            if values.shape != (x.shape[0],):
                if values.shape == (x.shape[0], 1):
                    return values[:, 0]
                raise BeesValueError(
                    f"fun must return shape ({x.shape[0]},) for a ({x.shape[0]}, "
                    f"{x.shape[1]}) batch when vectorized=True, got shape {values.shape}"
                )
            return values

        return evaluate

    def evaluate_rows(x: np.ndarray) -> np.ndarray:
        out = np.empty(x.shape[0])
        for i, row in enumerate(x):
            try:
                value = fun(row, *args)
                if value is None:
                    raise TypeError("fun returned None")
                value = np.asarray(value, dtype=float)
            except (TypeError, ValueError) as exc:
                raise BeesValueError(f"fun must return a real number, got an error: {exc}") from exc
            if value.shape not in ((), (1,)):
                raise BeesValueError(
                    "fun must return a scalar (shape () or (1,)) when vectorized=False, "
                    f"got shape {value.shape}"
                )
            out[i] = value.reshape(-1)[0]
        return out

    return evaluate_rows


def minimize(
    fun: Callable[..., Any],
    bounds: Any,
    *,
    x0: Any = None,
    n: int = 10,
    m: int = 7,
    e: int = 4,
    nep: int = 5,
    nsp: int = 3,
    ngh: float | Any = 0.1,
    ngh_mode: Literal["relative", "absolute"] = "relative",
    shrink: float | str = DEFAULT_SHRINK,
    stlim: int | str | None = DEFAULT_STLIM,
    grow: float | str = DEFAULT_GROW,
    clip: bool = True,
    n_init: int | None = None,
    restart: Literal["scout", "recruits"] = "scout",
    max_evals: int | None = None,
    max_iter: int | None = None,
    target: float | None = None,
    seed: int | np.random.Generator | None = None,
    vectorized: bool = False,
    callback: Callable[[BeesResult], Any] | None = None,
    state: dict[str, Any] | None = None,
    args: tuple[Any, ...] = (),
) -> BeesResult:
    """Minimize ``fun`` over a box with the Bees Algorithm.

    See :mod:`bees.algorithm` for the algorithm, the patch-size convention and the
    evidence behind the ``shrink``/``stlim``/``grow`` defaults.

    Args:
        fun: ``fun(x, *args) -> float`` for ``x`` of shape ``(d,)``; with ``vectorized=True``
            ``fun(X, *args)`` gets a whole ``(N, d)`` batch (one cycle's candidates: all
            recruits, then the scouts; the first batch is the ``n`` initial scouts) and
            returns ``N`` values. NaN and ±inf rank as worst.
        bounds: Sequence of ``(low, high)`` pairs (or an object with ``lb``/``ub``).
        x0: Initial point, evaluated as the first member of the first population.
        n, m, e, nep, nsp: Colony sizes (Pham et al. 2006): scouts, selected sites, elite
            sites, bees per elite patch, bees per other selected patch.
        ngh: Initial patch half-width, a fraction of each dimension's range (or absolute
            units with ``ngh_mode="absolute"``).
        ngh_mode: ``"relative"`` or ``"absolute"``.
        shrink: Patch shrink factor in ``(0, 1]`` after a non-improving cycle (1 = off), or
            ``"auto"`` (default): derived from the budget (:mod:`bees.schedule`).
        stlim: Cycles without improvement before a site is abandoned; ``None`` = never;
            ``"auto"`` (default): the failures that shrink a patch tenfold.
        grow: Widening factor ``>= 1`` of the patch of a site that moved (1 = off), or
            ``"auto"`` (default): ``1 / shrink``.
        clip: Clip recruits of the whole patch to the bounds instead of sampling the patch
            intersected with the box (see :class:`bees.BeesAlgorithm`).
        n_init: Size of the first random population (``>= m``; ``None``: ``n``).
        restart: What replaces an abandoned site, ``"scout"`` or ``"recruits"`` (see
            :class:`bees.BeesAlgorithm`).
        max_evals: Evaluation budget (``>= 1``), never exceeded: the last cycle is cut to fit.
        max_iter: Maximum number of foraging cycles after the initial population (``>= 0``).
            Without ``max_evals`` and ``max_iter``, ``max_evals = 10_000 * d``.
            ``shrink="auto"`` plans for ``max_evals`` when it is given, else for the
            evaluations ``max_iter`` cycles take; a resumed run keeps the plan of its state.
        target: Stop as soon as the best value is ``<= target``.
        seed: ``None``, an int or a ``numpy.random.Generator``.
        vectorized: Whether ``fun`` evaluates a batch per call.
        callback: Called as ``callback(intermediate)`` after the initial population and
            after every cycle with a :class:`BeesResult` snapshot (``status=RUNNING``);
            returning ``True`` stops the run. ``intermediate.state_dict()`` inside the
            callback gives a checkpoint.
        state: Resume from ``BeesResult.state_dict()`` / ``BeesAlgorithm.state_dict()``
            (after ``json.loads`` if you like). The colony parameters, ``x0`` and ``seed``
            then come from the state and are ignored here; ``bounds`` must match.
            ``max_evals`` and ``max_iter`` count the whole run, so a run stopped after some
            cycle and resumed with the original limits is bit-identical to an
            uninterrupted one (a cycle cut by ``max_evals`` is final).
        args: Extra positional arguments for ``fun``.

    Returns:
        A :class:`BeesResult` (``x``, ``fun``, ``nfev``, ``nit``, ``success``, ``message``,
        ``history``, ``status``).

    Raises:
        ValueError: For invalid arguments or a ``fun`` returning the wrong shape.

    Example:
        >>> import bees
        >>> res = bees.minimize(bees.problems.BRANIN, bees.problems.BRANIN.bounds,
        ...                     vectorized=True, max_evals=5000, seed=1)
        >>> bool(abs(res.fun - bees.problems.BRANIN.f_opt) < 1e-3)
        True
    """
    max_evals = None if max_evals is None else check_int("max_evals", max_evals, low=1)
    max_iter = None if max_iter is None else check_int("max_iter", max_iter, low=0)
    if state is None:
        budget = max_evals
        if budget is None and max_iter is not None:  # the budget "auto" shrinking plans for
            n_, m_, e_, nep_, nsp_ = check_colony(n, m, e, nep, nsp)
            first = n_ if n_init is None else n_init
            budget = first + max_iter * (e_ * nep_ + (m_ - e_) * nsp_ + (n_ - m_))
        alg = BeesAlgorithm(
            bounds,
            x0=x0,
            n=n,
            m=m,
            e=e,
            nep=nep,
            nsp=nsp,
            ngh=ngh,
            ngh_mode=ngh_mode,
            shrink=shrink,
            stlim=stlim,
            grow=grow,
            seed=seed,
            budget=budget,
            clip=clip,
            n_init=n_init,
            restart=restart,
        )
    else:
        alg = BeesAlgorithm.from_state(state)
        lower, upper = check_bounds(bounds)
        if not same_bounds(state["params"]["bounds"], lower, upper):
            raise BeesValueError("bounds must equal the bounds stored in state")
    if max_evals is None and max_iter is None:
        max_evals = DEFAULT_EVALS_PER_DIM * alg.dim
    target = None if target is None else check_real("target", target)
    if callback is not None and not callable(callback):
        raise BeesValueError(f"callback must be callable or None, got {callback!r}")
    evaluate = _evaluator(fun, bool(vectorized), tuple(args))

    status: Status
    while True:
        if target is not None and alg.best_f <= target:
            status = Status.TARGET
            break
        if max_iter is not None and alg.started and alg.nit >= max_iter:
            status = Status.MAX_ITER
            break
        if max_evals is not None and alg.nfev >= max_evals:
            status = Status.MAX_EVALS
            break
        x = alg.ask()
        if max_evals is not None and x.shape[0] > max_evals - alg.nfev:
            x = x[: max_evals - alg.nfev]
        alg.tell(x, evaluate(x))
        if callback is not None:
            snapshot = BeesResult.from_algorithm(
                alg, success=True, message="running", status=Status.RUNNING
            )
            if callback(snapshot) is True:
                status = Status.CALLBACK
                break

    messages = {
        Status.TARGET: f"target reached: best value {alg.best_f!r} <= target {target!r}",
        Status.MAX_ITER: f"maximum number of cycles reached (max_iter={max_iter})",
        Status.MAX_EVALS: f"maximum number of evaluations reached (max_evals={max_evals})",
        Status.CALLBACK: "stopped by the callback",
    }
    success = status is Status.TARGET or target is None
    message = messages[status]
    if alg.nfev and not np.isfinite(alg.best_f):
        success = False
        message += "; no evaluation returned a finite value (x is the first point evaluated)"
    return BeesResult.from_algorithm(alg, success=success, message=message, status=status)
