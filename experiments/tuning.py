"""The paper's tuning step: the Bees Algorithm (Table 1) over batched rollouts of the gains."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

import bees
from controllers.paper import GAIN_BOUNDS, PAPER_INITIAL, TABLE1
from envs import Scenario, evaluate


def tune_gains(
    scenario: Scenario,
    max_evals: int,
    *,
    feedforward: str = "gravity",
    seed: int = 0,
    threads: int | None = None,
    callback: Callable[[bees.BeesResult], Any] | None = None,
    state: dict | None = None,
) -> bees.BeesResult:
    """Minimises f_obj over the paper's gain box from its initial gains (25, 3, 0).

    ``callback`` and ``state`` are those of ``bees.minimize`` (checkpoints and resuming).
    """

    def fun(x: np.ndarray) -> np.ndarray:
        return evaluate(x, scenario, feedforward=feedforward, threads=threads)

    return bees.minimize(
        fun,
        GAIN_BOUNDS,
        x0=PAPER_INITIAL.as_array(),
        **TABLE1,
        max_evals=max_evals,
        seed=seed,
        vectorized=True,
        callback=callback,
        state=state,
    )
