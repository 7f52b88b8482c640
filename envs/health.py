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


def divergence(data: mujoco.MjData) -> str | None:
    """Why the state in ``data`` is not trustworthy, or None if it is.

    MuJoCo resets the state itself on a bad qacc and only raises a warning counter, so the
    counters are checked as well as the state.
    """
    for warning in _WARNINGS:
        if data.warning[warning].number > 0:
            return f"MuJoCo warning {warning.name} (simulation unstable) by t = {data.time:.3f} s"
    if not (np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))):
        return f"non-finite state at t = {data.time:.3f} s"
    speed = float(np.max(np.abs(data.qvel)))
    if speed > MAX_JOINT_SPEED:
        return f"joint speed {speed:.1f} rad/s > {MAX_JOINT_SPEED} at t = {data.time:.3f} s"
    return None
