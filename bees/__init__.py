"""The Bees Algorithm (Pham et al. 2006; Pham & Castellani 2009) for box-constrained minimization.

Quick start::

    import bees

    res = bees.minimize(lambda x: ((x - 1.0) ** 2).sum(), [(-5, 5), (-5, 5)], seed=0)
    res.x, res.fun, res.nfev

``bees.minimize`` is the scipy-style entry point; :class:`bees.BeesAlgorithm` offers
``ask()`` / ``tell()`` for driving the loop yourself (and ``state_dict()`` / ``from_state()``
for checkpoints); :mod:`bees.problems` holds standard test functions; :mod:`bees.schedule`
the budget-adaptive ``shrink``/``stlim``/``grow`` defaults; :class:`bees.BeesValueError`
(:mod:`bees.exceptions`) is the error every bad argument raises.
"""

from bees import problems, schedule
from bees.algorithm import DEFAULT_GROW, DEFAULT_SHRINK, DEFAULT_STLIM, BeesAlgorithm
from bees.exceptions import BeesValueError
from bees.minimize import minimize
from bees.result import BeesResult, Status

__all__ = [
    "DEFAULT_GROW",
    "DEFAULT_SHRINK",
    "DEFAULT_STLIM",
    "BeesAlgorithm",
    "BeesResult",
    "BeesValueError",
    "Status",
    "minimize",
    "problems",
    "schedule",
]
