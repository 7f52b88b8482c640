"""Impedance gains (k, b, i) of Eq. 7 and their validation."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from controllers.exceptions import InvalidParameterError

GAIN_NAMES: tuple[str, str, str] = ("k", "b", "i")


@dataclass(frozen=True)
class ImpedanceGains:
    """Spring k [N/m], damper b [N s/m] and integral gain i [N/(m s)] of Eq. 7.

    Any finite non-negative value is accepted (the paper's bounds only limit the search).
    """

    k: float
    b: float
    i: float = 0.0

    def __post_init__(self) -> None:
        for name in GAIN_NAMES:
            value = getattr(self, name)
            try:
                value = float(value)
            except (TypeError, ValueError):
                raise InvalidParameterError(name, value, "a finite number >= 0") from None
            if not math.isfinite(value) or value < 0.0:
                raise InvalidParameterError(name, value, "a finite number >= 0")
            object.__setattr__(self, name, value)

    @classmethod
    def from_array(cls, x: np.ndarray | tuple[float, ...] | list[float]) -> ImpedanceGains:
        """Builds gains from a length-3 sequence (k, b, i)."""
        arr = np.asarray(x, dtype=float).reshape(-1)
        if arr.shape != (3,):
            raise InvalidParameterError("gains", x, "a sequence of three numbers (k, b, i)")
        return cls(*arr.tolist())

    def as_array(self) -> np.ndarray:
        """Returns (k, b, i) as a float array."""
        return np.array([self.k, self.b, self.i])


def validate_gain_batch(gains: np.ndarray | list) -> np.ndarray:
    """Checks a batch of gains of shape (N, 3): finite and >= 0; returns it as a float array.

    Raises:
        InvalidParameterError: naming the shape problem, or the gain and row that is bad.
    """
    arr = np.asarray(gains, dtype=float)
    if arr.ndim == 1 and arr.shape == (3,):
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != 3 or arr.shape[0] == 0:
        raise InvalidParameterError("gains", f"array of shape {arr.shape}", "shape (N, 3), N >= 1")
    bad = ~np.isfinite(arr) | (arr < 0.0)
    if bad.any():
        row, col = map(int, np.argwhere(bad)[0])
        raise InvalidParameterError(
            f"gains[{row}].{GAIN_NAMES[col]}", float(arr[row, col]), "a finite number >= 0"
        )
    return arr
