"""Summary numbers of a rollout that the paper reports: the force band and the tracking error."""

from __future__ import annotations

import math

import numpy as np

from envs.scenario import Scenario

#: Time after the end of the force ramp before the force band is measured [s].
SETTLE = 0.5


def force_band(fn: np.ndarray, scenario: Scenario, settle: float = SETTLE) -> tuple[float, float]:
    """(min, max) of Fn on B -> C from ``settle`` s after the force ramp ends (paper Fig. 7)."""
    t = scenario.times()
    mask = t >= scenario.t_slide_start + settle
    return float(fn[mask].min()), float(fn[mask].max())


def window_mask(scenario: Scenario, t1: float | None) -> np.ndarray:
    """Boolean mask of the objective window [t1, t2) on the control grid (empty if t1 is None)."""
    t = scenario.times()
    if t1 is None:
        return np.zeros(t.shape, bool)
    return t >= t1 - 0.5 * scenario.timestep


def max_position_error(x: np.ndarray, scenario: Scenario, t1: float | None) -> float:
    """Largest |x_d - x| on the objective window [t1, t2) [m]; inf when the window is empty."""
    mask = window_mask(scenario, t1)
    if not mask.any():
        return math.inf
    ref = scenario.reference()
    return float(np.max(np.linalg.norm(ref.x[mask] - x[mask], axis=1)))
