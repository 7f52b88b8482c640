"""The optimizer league: ``python -m experiments.league`` (``runner``, the command line), its
runs (``jobs``), its records (``results``), its report (``report``), the optimizers behind one
interface (``optimizers``) and the frozen suites (``suite``, ``scorecard``, ``suite_cli``).

The modules import downward only: ``optimizers``, ``external``, ``results`` and ``report`` at
the bottom, then ``jobs``, ``suite``, ``scorecard``, ``suite_cli`` and ``runner`` on top.

The public names of the runs and of the command line are re-exported here (``from
experiments.league import Job, run_league``), imported on first use, so that ``import
experiments.league.optimizers`` still needs only numpy (the BBOB benchmark's environment has no
MuJoCo).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from experiments.league.jobs import (
        DEFAULT_OPTIMIZERS,
        LEAGUE_TASKS,
        Job,
        LeagueBusyError,
        league_lock,
        make_jobs,
        ray_job,
        run_job,
        run_league,
        stale_keys,
    )
    from experiments.league.runner import main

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

#: The module each re-exported name lives in.
_HOME = {**dict.fromkeys(__all__, "experiments.league.jobs"), "main": "experiments.league.runner"}


def __getattr__(name: str) -> Any:
    """The public names of ``jobs`` and ``runner``, imported on first use (PEP 562)."""
    if name in _HOME:
        return getattr(importlib.import_module(_HOME[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
