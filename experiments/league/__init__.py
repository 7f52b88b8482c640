"""The optimizer league: ``python -m experiments.league`` (``runner``), its records
(``results``), its report (``report``) and the optimizers behind one interface
(``optimizers``).

The runner's public names are re-exported here (``from experiments.league import Job,
run_league``), imported on first use, so that ``import experiments.league.optimizers`` still
needs only numpy (the BBOB benchmark's environment has no MuJoCo).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from experiments.league.runner import (
        DEFAULT_OPTIMIZERS,
        LEAGUE_TASKS,
        Job,
        LeagueBusyError,
        league_lock,
        main,
        make_jobs,
        ray_job,
        run_job,
        run_league,
        stale_keys,
    )

__all__ = [
    "DEFAULT_OPTIMIZERS",
    "LEAGUE_TASKS",
    "Job",
    "LeagueBusyError",
    "league_lock",
    "main",
    "make_jobs",
    "ray_job",
    "run_job",
    "run_league",
    "stale_keys",
]


def __getattr__(name: str) -> Any:
    """The runner's public names, imported on first use (PEP 562)."""
    if name in __all__:
        return getattr(importlib.import_module("experiments.league.runner"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
