"""The paper's tuning step: the Bees Algorithm (Table 1) over a task's box, on batched rollouts."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

import bees
from controllers.paper import TABLE1
from envs.tasks import Task, task_objective


def tune_gains(
    task: Task,
    max_evals: int,
    *,
    seed: int = 0,
    threads: int | None = None,
    callback: Callable[[bees.BeesResult], Any] | None = None,
    state: dict | None = None,
    objective: Callable[[np.ndarray], np.ndarray] | None = None,
) -> bees.BeesResult:
    """Minimises the task's f_obj over its box from its initial parameters ``task.x0``.

    ``callback`` and ``state`` are those of ``bees.minimize`` (checkpoints and resuming);
    ``objective`` scores a batch of parameter vectors (N, dim) another way (default: the
    task's f_obj).
    """
    return bees.minimize(
        objective or (lambda x: task_objective(task, x, threads=threads)),
        task.bounds,
        x0=task.initial_params(),
        **TABLE1,
        max_evals=max_evals,
        seed=seed,
        vectorized=True,
        callback=callback,
        state=state,
    )
