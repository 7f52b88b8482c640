"""Standard test functions for the Bees Algorithm (and any box-constrained minimizer).

Every function works on one point ``x`` of shape ``(d,)`` (returns a float) or on a batch of
shape ``(N, d)`` (returns ``(N,)``), so it can be used with ``vectorized=True`` or not.
:class:`Problem` bundles a function with its usual bounds and known optimum.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = [
    "ACKLEY_10",
    "BRANIN",
    "GOLDSTEIN_PRICE",
    "MARTIN_GADDY",
    "PROBLEMS",
    "RASTRIGIN_10",
    "ROSENBROCK_2",
    "SPHERE_6",
    "STANDARD",
    "Problem",
    "ackley",
    "branin",
    "goldstein_price",
    "griewank",
    "levy",
    "martin_gaddy",
    "rastrigin",
    "rosenbrock",
    "schwefel",
    "sphere",
    "styblinski_tang",
]


def sphere(x: Any) -> Any:
    """Sphere (De Jong F1): ``sum(x_i^2)``; minimum 0 at the origin."""
    x = np.asarray(x, dtype=float)
    return np.sum(x * x, axis=-1)


def rosenbrock(x: Any) -> Any:
    """Rosenbrock: ``sum(100 (x_{i+1} - x_i^2)^2 + (1 - x_i)^2)``; minimum 0 at ``(1, ..., 1)``."""
    x = np.asarray(x, dtype=float)
    a, b = x[..., :-1], x[..., 1:]
    return np.sum(100.0 * (b - a * a) ** 2 + (1.0 - a) ** 2, axis=-1)


def goldstein_price(x: Any) -> Any:
    """Goldstein–Price (2-D); minimum 3 at ``(0, -1)``."""
    x = np.asarray(x, dtype=float)
    x1, x2 = x[..., 0], x[..., 1]
    s = x1 + x2 + 1.0
    t = 2.0 * x1 - 3.0 * x2
    a = 1.0 + s * s * (19.0 - 14.0 * x1 + 3.0 * x1 * x1 - 14.0 * x2 + 6.0 * x1 * x2 + 3.0 * x2 * x2)
    b = 30.0 + t * t * (
        18.0 - 32.0 * x1 + 12.0 * x1 * x1 + 48.0 * x2 - 36.0 * x1 * x2 + 27.0 * x2 * x2
    )
    return a * b


def branin(x: Any) -> Any:
    """Branin (2-D); minimum 0.397887... at (-pi, 12.275), (pi, 2.275), (9.42478, 2.475)."""
    x = np.asarray(x, dtype=float)
    x1, x2 = x[..., 0], x[..., 1]
    b = 5.1 / (4.0 * np.pi**2)
    c = 5.0 / np.pi
    t = 1.0 / (8.0 * np.pi)
    return (x2 - b * x1 * x1 + c * x1 - 6.0) ** 2 + 10.0 * (1.0 - t) * np.cos(x1) + 10.0


def martin_gaddy(x: Any) -> Any:
    """Martin & Gaddy (2-D): ``(x1 - x2)^2 + ((x1 + x2 - 10) / 3)^2``; minimum 0 at (5, 5)."""
    x = np.asarray(x, dtype=float)
    x1, x2 = x[..., 0], x[..., 1]
    return (x1 - x2) ** 2 + ((x1 + x2 - 10.0) / 3.0) ** 2


def rastrigin(x: Any) -> Any:
    """Rastrigin: ``10 d + sum(x_i^2 - 10 cos(2 pi x_i))``; minimum 0 at the origin."""
    x = np.asarray(x, dtype=float)
    return 10.0 * x.shape[-1] + np.sum(x * x - 10.0 * np.cos(2.0 * np.pi * x), axis=-1)


def ackley(x: Any) -> Any:
    """Ackley (a=20, b=0.2, c=2 pi); minimum 0 at the origin."""
    x = np.asarray(x, dtype=float)
    d = x.shape[-1]
    r = np.sqrt(np.sum(x * x, axis=-1) / d)
    c = np.sum(np.cos(2.0 * np.pi * x), axis=-1) / d
    return -20.0 * np.exp(-0.2 * r) - np.exp(c) + 20.0 + np.e


def griewank(x: Any) -> Any:
    """Griewank: ``1 + sum(x_i^2) / 4000 - prod(cos(x_i / sqrt(i)))``; minimum 0 at the origin."""
    x = np.asarray(x, dtype=float)
    i = np.sqrt(np.arange(1, x.shape[-1] + 1))
    return 1.0 + np.sum(x * x, axis=-1) / 4000.0 - np.prod(np.cos(x / i), axis=-1)


def schwefel(x: Any) -> Any:
    """Schwefel 2.26: ``418.9829 d - sum(x_i sin(sqrt|x_i|))``; minimum ~0 at ``x_i = 420.9687``."""
    x = np.asarray(x, dtype=float)
    return 418.9828872724338 * x.shape[-1] - np.sum(x * np.sin(np.sqrt(np.abs(x))), axis=-1)


def levy(x: Any) -> Any:
    """Levy: minimum 0 at ``(1, ..., 1)`` (Surjanovic & Bingham's form, ``w = 1 + (x - 1) / 4``)."""
    x = np.asarray(x, dtype=float)
    w = 1.0 + (x - 1.0) / 4.0
    w1, wd, wi = w[..., 0], w[..., -1], w[..., :-1]
    inner = np.sum((wi - 1.0) ** 2 * (1.0 + 10.0 * np.sin(np.pi * wi + 1.0) ** 2), axis=-1)
    return np.sin(np.pi * w1) ** 2 + inner + (wd - 1.0) ** 2 * (1.0 + np.sin(2.0 * np.pi * wd) ** 2)


def styblinski_tang(x: Any) -> Any:
    """Styblinski–Tang: ``sum(x_i^4 - 16 x_i^2 + 5 x_i) / 2``; minimum ``-39.166166 d``."""
    x = np.asarray(x, dtype=float)
    return 0.5 * np.sum(x**4 - 16.0 * x * x + 5.0 * x, axis=-1)


@dataclass(frozen=True)
class Problem:
    """A test function with its search box and known optimum.

    Attributes:
        name: Short display name.
        fun: The function (single point or batch, see the module docstring).
        bounds: ``((low, high), ...)``, one pair per dimension.
        f_opt: The global minimum value.
        x_opt: One global minimizer.
    """

    name: str
    fun: Any
    bounds: tuple[tuple[float, float], ...]
    f_opt: float
    x_opt: tuple[float, ...]

    @property
    def dim(self) -> int:
        """Number of dimensions."""
        return len(self.bounds)

    def __call__(self, x: Any) -> Any:
        """Evaluate the function at ``x`` (``(d,)`` or ``(N, d)``)."""
        return self.fun(x)

    def error(self, value: float) -> float:
        """Distance of ``value`` above the optimum, ``value - f_opt``."""
        return float(value) - self.f_opt


def _box(low: float, high: float, d: int) -> tuple[tuple[float, float], ...]:
    return tuple((low, high) for _ in range(d))


SPHERE_6 = Problem("Sphere-6", sphere, _box(-5.12, 5.12, 6), 0.0, (0.0,) * 6)
ROSENBROCK_2 = Problem("Rosenbrock-2", rosenbrock, _box(-5.0, 10.0, 2), 0.0, (1.0, 1.0))
GOLDSTEIN_PRICE = Problem("Goldstein-Price", goldstein_price, _box(-2.0, 2.0, 2), 3.0, (0.0, -1.0))
BRANIN = Problem("Branin", branin, ((-5.0, 10.0), (0.0, 15.0)), 0.39788735772973816, (np.pi, 2.275))
MARTIN_GADDY = Problem("Martin-Gaddy", martin_gaddy, _box(0.0, 10.0, 2), 0.0, (5.0, 5.0))
RASTRIGIN_10 = Problem("Rastrigin-10", rastrigin, _box(-5.12, 5.12, 10), 0.0, (0.0,) * 10)
ACKLEY_10 = Problem("Ackley-10", ackley, _box(-32.768, 32.768, 10), 0.0, (0.0,) * 10)

PROBLEMS: dict[str, Problem] = {
    p.name: p
    for p in (
        SPHERE_6,
        ROSENBROCK_2,
        GOLDSTEIN_PRICE,
        BRANIN,
        MARTIN_GADDY,
        RASTRIGIN_10,
        ACKLEY_10,
    )
}
"""All problems by name."""


_ST_X = -2.903534027771178
"""Styblinski–Tang's minimizer along every axis (root of 4x^3 - 32x + 5 = 0)."""

STANDARD: dict[str, Problem] = {
    p.name: p
    for p in (
        Problem("Ackley-3", ackley, _box(-32.768, 32.768, 3), 0.0, (0.0,) * 3),
        Problem("Rastrigin-3", rastrigin, _box(-5.12, 5.12, 3), 0.0, (0.0,) * 3),
        Problem("Rosenbrock-3", rosenbrock, _box(-5.0, 10.0, 3), 0.0, (1.0,) * 3),
        Problem("Griewank-3", griewank, _box(-600.0, 600.0, 3), 0.0, (0.0,) * 3),
        Problem("Schwefel-2", schwefel, _box(-500.0, 500.0, 2), 0.0, (420.9687463,) * 2),
        Problem("Levy-3", levy, _box(-10.0, 10.0, 3), 0.0, (1.0,) * 3),
        Problem(
            "Styblinski-Tang-3",
            styblinski_tang,
            _box(-5.0, 5.0, 3),
            float(3 * styblinski_tang(np.array([_ST_X]))),
            (_ST_X,) * 3,
        ),
        Problem("Sphere-5", sphere, _box(-5.12, 5.12, 5), 0.0, (0.0,) * 5),
    )
}
"""Standard low-dimensional functions beyond :data:`PROBLEMS` (used to check the defaults
at a small budget: ``benchmarks/bees_benchmark.py --standard``)."""
