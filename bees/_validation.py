"""Argument checks shared by :class:`bees.BeesAlgorithm` and :func:`bees.minimize`.

Every check raises :class:`bees.exceptions.BeesValueError` (a :class:`ValueError`) whose
message names the parameter, the allowed range and the value received.
"""

from __future__ import annotations

import operator
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from bees.exceptions import BeesValueError


def check_int(name: str, value: Any, *, low: int, high: int | None = None) -> int:
    """Return ``value`` as an int in ``[low, high]`` or raise :class:`BeesValueError`."""
    allowed = f"an integer >= {low}" if high is None else f"an integer in [{low}, {high}]"
    if isinstance(value, bool | np.bool_):
        raise BeesValueError(f"{name} must be {allowed}, got {value!r}")
    try:
        number = operator.index(value)
    except TypeError:
        raise BeesValueError(f"{name} must be {allowed}, got {value!r}") from None
    if number < low or (high is not None and number > high):
        raise BeesValueError(f"{name} must be {allowed}, got {number}")
    return number


def check_bool(name: str, value: Any) -> bool:
    """Return ``value`` if it is a bool, else raise :class:`BeesValueError`."""
    if not isinstance(value, bool | np.bool_):
        raise BeesValueError(f"{name} must be True or False, got {value!r}")
    return bool(value)


def check_optional_int(name: str, value: Any, *, low: int) -> int | None:
    """Like :func:`check_int`, but ``None`` passes through unchanged."""
    return None if value is None else check_int(name, value, low=low)


def check_real(name: str, value: Any) -> float:
    """Return ``value`` as a finite float or raise :class:`BeesValueError`."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise BeesValueError(f"{name} must be a finite real number, got {value!r}") from None
    if not np.isfinite(number):
        raise BeesValueError(f"{name} must be a finite real number, got {value!r}")
    return number


def check_bounds(bounds: Any) -> tuple[np.ndarray, np.ndarray]:
    """Return ``(lower, upper)`` float arrays from a sequence of ``(low, high)`` pairs.

    Also accepts any object with ``lb`` and ``ub`` attributes (e.g. ``scipy.optimize.Bounds``).
    """
    if hasattr(bounds, "lb") and hasattr(bounds, "ub"):
        lb = np.atleast_1d(np.asarray(bounds.lb, dtype=float))
        ub = np.atleast_1d(np.asarray(bounds.ub, dtype=float))
        lb, ub = np.broadcast_arrays(lb, ub)
        pairs = np.stack([lb, ub], axis=-1)
    else:
        try:
            pairs = np.asarray(bounds, dtype=float)
        except (TypeError, ValueError):
            raise BeesValueError(
                f"bounds must be a sequence of (low, high) pairs of finite numbers, got {bounds!r}"
            ) from None
    if pairs.ndim != 2 or pairs.shape[1] != 2 or pairs.shape[0] < 1:
        raise BeesValueError(
            "bounds must be a non-empty sequence of (low, high) pairs, "
            f"got an array of shape {pairs.shape}"
        )
    if not np.all(np.isfinite(pairs)):
        i = int(np.flatnonzero(~np.all(np.isfinite(pairs), axis=1))[0])
        raise BeesValueError(f"bounds[{i}] must be finite, got {tuple(pairs[i].tolist())}")
    bad = np.flatnonzero(pairs[:, 0] >= pairs[:, 1])
    if bad.size:
        i = int(bad[0])
        raise BeesValueError(f"bounds[{i}] must satisfy low < high, got {tuple(pairs[i].tolist())}")
    return pairs[:, 0].copy(), pairs[:, 1].copy()


def check_x0(x0: Any, lower: np.ndarray, upper: np.ndarray) -> np.ndarray | None:
    """Return ``x0`` as a float array of length ``d`` inside the bounds (or ``None``)."""
    if x0 is None:
        return None
    d = lower.size
    try:
        x = np.asarray(x0, dtype=float)
    except (TypeError, ValueError):
        raise BeesValueError(f"x0 must be a sequence of {d} finite numbers, got {x0!r}") from None
    if x.shape != (d,):
        raise BeesValueError(f"x0 must have length {d} (one value per bound), got shape {x.shape}")
    if not np.all(np.isfinite(x)):
        raise BeesValueError(f"x0 must be finite, got {x.tolist()}")
    out = np.flatnonzero((x < lower) | (x > upper))
    if out.size:
        i = int(out[0])
        raise BeesValueError(
            f"x0[{i}] must lie in bounds[{i}] = [{lower[i]}, {upper[i]}], got {x[i]}"
        )
    return x.copy()


def check_ngh(ngh: Any, mode: str, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Return the initial patch half-width per dimension (absolute units) for ``ngh``."""
    if mode not in ("relative", "absolute"):
        raise BeesValueError(f"ngh_mode must be 'relative' or 'absolute', got {mode!r}")
    d = lower.size
    try:
        value = np.asarray(ngh, dtype=float)
    except (TypeError, ValueError):
        raise BeesValueError(f"ngh must be a number > 0 or {d} numbers > 0, got {ngh!r}") from None
    if value.shape not in ((), (d,)):
        raise BeesValueError(
            f"ngh must be a number > 0 or a sequence of {d} numbers > 0, got shape {value.shape}"
        )
    if not np.all(np.isfinite(value) & (value > 0)):
        raise BeesValueError(f"ngh must be finite and > 0, got {value.tolist()}")
    span = upper - lower
    half_width = value * span if mode == "relative" else np.broadcast_to(value, (d,)) * 1.0
    return np.asarray(half_width, dtype=float).copy()


def check_colony(n: Any, m: Any, e: Any, nep: Any, nsp: Any) -> tuple[int, int, int, int, int]:
    """Check the colony sizes: ``1 <= m <= n``, ``0 <= e <= m``, ``nep, nsp >= 1``."""
    n = check_int("n", n, low=1)
    m = check_int("m", m, low=1, high=n)
    e = check_int("e", e, low=0, high=m)
    nep = check_int("nep", nep, low=1)
    nsp = check_int("nsp", nsp, low=1)
    return n, m, e, nep, nsp


def _auto_or_number(
    name: str, value: Any, ok: Callable[[float], bool], allowed: str
) -> float | str:
    """``"auto"``, or ``value`` as a float if ``ok`` accepts it; else a BeesValueError."""
    if isinstance(value, str) and value == "auto":
        return "auto"
    try:
        number = float(value)
    except (TypeError, ValueError):
        number = np.nan
    if not ok(number):
        raise BeesValueError(f"{name} must be 'auto' or {allowed}, got {value!r}")
    return number


def check_shrink(shrink: Any) -> float | str:
    """Check ``0 < shrink <= 1`` (1 disables neighbourhood shrinking) or ``"auto"``."""
    return _auto_or_number("shrink", shrink, lambda v: 0.0 < v <= 1.0, "a number in (0, 1]")


def check_grow(grow: Any) -> float | str:
    """Check ``grow >= 1`` (1 disables widening an improving patch) or ``"auto"``."""
    return _auto_or_number("grow", grow, lambda v: 1.0 <= v < np.inf, "a finite number >= 1")


def check_stlim(stlim: Any) -> int | str | None:
    """Check ``stlim >= 1``, ``"auto"`` or ``None`` (``None`` disables site abandonment)."""
    if stlim is None:
        return None
    if isinstance(stlim, str) and stlim == "auto":
        return "auto"
    if isinstance(stlim, str):
        raise BeesValueError(f"stlim must be 'auto', None or an integer >= 1, got {stlim!r}")
    return check_int("stlim", stlim, low=1)


def as_pairs(lower: np.ndarray, upper: np.ndarray) -> list[list[float]]:
    """Bounds as a JSON-friendly list of ``[low, high]`` pairs."""
    return [[float(a), float(b)] for a, b in zip(lower, upper, strict=True)]


def same_bounds(pairs: Sequence[Sequence[float]], lower: np.ndarray, upper: np.ndarray) -> bool:
    """Whether ``pairs`` describes exactly the box ``[lower, upper]``."""
    arr = np.asarray(pairs, dtype=float)
    return arr.shape == (lower.size, 2) and bool(
        np.array_equal(arr[:, 0], lower) and np.array_equal(arr[:, 1], upper)
    )
