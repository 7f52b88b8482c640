"""Detecting a diverging simulation, so it is reported instead of producing silent NaNs."""

from __future__ import annotations

import mujoco
import numpy as np

_WARNINGS = (
    mujoco.mjtWarning.mjWARN_BADQPOS,
    mujoco.mjtWarning.mjWARN_BADQVEL,
    mujoco.mjtWarning.mjWARN_BADQACC,
    mujoco.mjtWarning.mjWARN_BADCTRL,
)
#: Joint speeds above this [rad/s] mean the arm is flailing: no controller of this task asks it.
MAX_JOINT_SPEED = 100.0
#: How often (in physics steps) rollouts check for divergence; MuJoCo's own warnings are sticky.
CHECK_EVERY = 50


def clock_on_time(time: np.ndarray | float, expected: np.ndarray | float) -> np.ndarray | bool:
    """Whether the simulation clock reached ``expected`` (False after MuJoCo's silent reset)."""
    return np.abs(np.asarray(time) - expected) <= 1e-9 + 1e-9 * np.asarray(expected)


def healthy(
    time: np.ndarray, expected_time: np.ndarray | float, qvel: np.ndarray, *state: np.ndarray
) -> np.ndarray:
    """The checks of ``divergence`` for many simulations (or samples) at once, row-wise.

    Args:
        time: (...,) simulation clocks; ``expected_time`` what they should read.
        qvel: (..., nv) joint velocities, bounded by ``MAX_JOINT_SPEED``.
        state: further (..., n) arrays that must be finite (qvel always must).
    """
    ok = clock_on_time(time, expected_time)
    for arr in (qvel, *state):
        ok = ok & np.all(np.isfinite(arr), axis=-1)
    return ok & np.all(np.abs(np.nan_to_num(qvel, nan=np.inf)) <= MAX_JOINT_SPEED, axis=-1)


def divergence(data: mujoco.MjData, expected_time: float | None = None) -> str | None:
    """Why the state in ``data`` is not trustworthy, or None if it is.

    MuJoCo handles a bad qacc by resetting the whole mjData (warning counters included) and
    going on from the initial state, so a clock that went back is the surest sign: pass the
    time the simulation should have reached as ``expected_time``.
    """
    if expected_time is not None and not clock_on_time(data.time, expected_time):
        return (
            f"simulation unstable: MuJoCo reset the state (clock at {data.time:.3f} s, "
            f"expected {expected_time:.3f} s)"
        )
    for warning in _WARNINGS:
        if data.warning[warning].number > 0:
            return f"MuJoCo warning {warning.name} (simulation unstable) by t = {data.time:.3f} s"
    if not (np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))):
        return f"non-finite state at t = {data.time:.3f} s"
    speed = float(np.max(np.abs(data.qvel)))
    if speed > MAX_JOINT_SPEED:
        return f"joint speed {speed:.1f} rad/s > {MAX_JOINT_SPEED} at t = {data.time:.3f} s"
    return None
