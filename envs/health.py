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


def divergence(data: mujoco.MjData, expected_time: float | None = None) -> str | None:
    """Why the state in ``data`` is not trustworthy, or None if it is.

    MuJoCo handles a bad qacc by resetting the whole mjData (warning counters included) and
    going on from the initial state, so a clock that went back is the surest sign: pass the
    time the simulation should have reached as ``expected_time``.
    """
    if expected_time is not None and abs(data.time - expected_time) > 1e-9 + 1e-9 * expected_time:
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
