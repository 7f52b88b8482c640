"""Impedance gains (k, b, i) of Eq. 7 and their validation.

A batch of gains is checked by the paper's law: ``validate_gain_batch`` lives in
``controllers.laws``, above this module (the laws read ``controllers.paper``, whose gains are
built here).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from controllers.exceptions import InvalidParameterError
from controllers.validation import is_real, real_array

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
            if not is_real(value):  # float() would take True as 1 and a numeric string
                raise InvalidParameterError(name, value, "a finite number >= 0")
            value = float(value)
            if not math.isfinite(value) or value < 0.0:
                raise InvalidParameterError(name, value, "a finite number >= 0")
            object.__setattr__(self, name, value)

    @classmethod
    def from_array(cls, x: np.ndarray | tuple[float, ...] | list[float]) -> ImpedanceGains:
        """Builds gains from a length-3 sequence (k, b, i)."""
        allowed = "a sequence of three numbers (k, b, i)"
        arr = real_array(x, "gains", allowed, GAIN_NAMES).reshape(-1)
        if arr.shape != (3,):
            raise InvalidParameterError("gains", x, allowed)
        return cls(*arr.tolist())

    def as_array(self) -> np.ndarray:
        """Returns (k, b, i) as a float array."""
        return np.array([self.k, self.b, self.i])
