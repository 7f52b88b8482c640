"""The budget-adaptive defaults of the Bees Algorithm: ``shrink``, ``stlim`` and ``grow="auto"``.

A patch that fails to improve its site shrinks by ``shrink``; after ``stlim`` failures in a row
the site is abandoned. How fast a patch may shrink depends on how many cycles the budget
allows: with a fixed ``shrink = 0.95`` a half-width of ``0.1 * range`` needs ``ln(1e-4) /
ln(0.95) ~ 180`` failed cycles to reach ``1e-5 * range``, while 5 000 evaluations of the
Table 1 colony (32 per cycle) are only 155 cycles, so small budgets never converge. The rule:

* ``shrink`` is chosen so that ``SHRINK_CYCLES_FRACTION`` of the budget's cycles of
  consecutive failures shrink a patch by ``REDUCTION``:
  ``shrink = REDUCTION ** (1 / (SHRINK_CYCLES_FRACTION * cycles))``, clipped to
  ``SHRINK_RANGE``;
* ``stlim`` is the number of failures that shrink a patch by ``ABANDON_AT``:
  ``stlim = ceil(ln(ABANDON_AT) / ln(shrink))``, so a site is dropped once its patch has
  shrunk tenfold without finding anything (``shrink = 1`` keeps every site: ``stlim=None``);
* ``grow = 1 / shrink``: a patch whose cycle improved its site widens by as much as a failed
  cycle narrows it, so a patch keeps its size where half of its cycles succeed, narrows where
  fewer do (near an optimum) and widens where more do (on a slope, along a valley). This is
  the step-size control of evolution strategies (Rechenberg's success rule) applied per patch;
  it replaces the plain Bees Algorithm's patch, which can only narrow.

At 5 000 evaluations of the Table 1 colony (155 cycles) this gives ``shrink ~ 0.89,
stlim = 20, grow ~ 1.13``; at 2 000 (62 cycles) ``0.74, 8, 1.35``; from about 11 500
evaluations on it stops at the ``SHRINK_RANGE`` ceiling ``0.95, 45, 1.053``. The shrink
constants were chosen on BBOB instances 71-72 and ``grow`` on instances 71-80
(``python benchmarks/bbob.py --tune``; the published tables use instances 1-5 and 81-90) and
checked on ``bees.problems.STANDARD`` at 5 000 evaluations; the evidence is in
``docs/bbob.md`` and ``benchmarks/README.md``.
"""

from __future__ import annotations

import math

__all__ = [
    "ABANDON_AT",
    "DEFAULT_EVALS_PER_DIM",
    "REDUCTION",
    "SHRINK_CYCLES_FRACTION",
    "SHRINK_RANGE",
    "auto_grow",
    "auto_shrink",
    "auto_stlim",
]

DEFAULT_EVALS_PER_DIM = 10_000
"""Without a budget (``max_evals``/``max_iter``, or ``budget=`` for ask/tell) a run is assumed
to last ``10_000 * d`` evaluations, which is also ``bees.minimize``'s default budget."""

REDUCTION = 1e-4
"""Factor by which a patch must be able to shrink within the cycles below."""

SHRINK_CYCLES_FRACTION = 0.5
"""Fraction of the budget's cycles in which consecutive failures shrink a patch by REDUCTION."""

SHRINK_RANGE = (0.5, 0.95)
"""Bounds of the automatic shrink factor (never faster than halving, never slower than 0.95)."""

ABANDON_AT = 0.1
"""A site is abandoned once its patch has shrunk by this factor without an improvement."""


def auto_shrink(
    cycles: int,
    *,
    reduction: float = REDUCTION,
    fraction: float = SHRINK_CYCLES_FRACTION,
    shrink_range: tuple[float, float] = SHRINK_RANGE,
) -> float:
    """The shrink factor for a run of ``cycles`` foraging cycles.

    Args:
        cycles: Foraging cycles the budget allows (values below 1 count as 1).
        reduction: See :data:`REDUCTION` (the keywords exist to study other choices).
        fraction: See :data:`SHRINK_CYCLES_FRACTION`.
        shrink_range: See :data:`SHRINK_RANGE`.

    Returns:
        ``reduction ** (1 / (fraction * cycles))`` clipped to ``shrink_range``.
    """
    exponent = math.log(reduction) / (fraction * max(int(cycles), 1))
    low, high = shrink_range
    return float(min(max(math.exp(exponent), low), high))


def auto_stlim(shrink: float, *, abandon_at: float = ABANDON_AT) -> int | None:
    """The abandonment limit that goes with ``shrink`` (``None`` for ``shrink == 1``).

    The smallest number of consecutive failures after which ``shrink ** stlim <= abandon_at``.
    """
    if shrink >= 1.0:
        return None
    return max(1, math.ceil(math.log(abandon_at) / math.log(shrink) - 1e-9))


def auto_grow(shrink: float) -> float:
    """The widening factor of an improving patch that goes with ``shrink``: ``1 / shrink``.

    Growth and shrinking then balance at a success rate of one improving cycle in two.
    """
    return 1.0 / float(shrink)
