"""Detecting a diverging simulation, so it is reported instead of producing silent NaNs."""

from __future__ import annotations

import warnings

import mujoco
import numpy as np

from controllers import native
from controllers.exceptions import MuJoCoWarning

#: MuJoCo's warnings that mean the simulation diverged.
DIVERGENCE_WARNINGS = (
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
    for warning in DIVERGENCE_WARNINGS:
        if data.warning[warning].number > 0:
            return f"MuJoCo warning {warning.name} (simulation unstable) by t = {data.time:.3f} s"
    if not (np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))):
        return f"non-finite state at t = {data.time:.3f} s"
    speed = float(np.max(np.abs(data.qvel)))
    if speed > MAX_JOINT_SPEED:
        return f"joint speed {speed:.1f} rad/s > {MAX_JOINT_SPEED} at t = {data.time:.3f} s"
    return None


class _Quiet:
    """The context manager of ``quiet_mujoco`` (a class: entered on every env step). The
    reference count and the saved configuration live in ``env_step.c`` (impedance2r_quiet_*),
    one lock around both: two calls per block, where MjLogConfig's get and set were three
    Python-level calls and a Python lock."""

    __slots__ = ("_enter", "_exit")

    def __init__(self) -> None:
        self._enter = self._exit = None

    def __enter__(self) -> None:
        if self._enter is None:  # the compiled library, loaded on first use
            lib = native.library()
            self._enter, self._exit = lib.impedance2r_quiet_enter, lib.impedance2r_quiet_exit
        self._enter()

    def __exit__(self, *exc: object) -> None:
        self._exit()


_QUIET = _Quiet()


def quiet_mujoco() -> _Quiet:
    """Turns MuJoCo's own warning output (stderr and ``MUJOCO_LOG.TXT``) off inside the block.

    The warnings still count in ``MjData.warning``; callers report them with
    ``report_warnings``. Reference counted: nested or concurrent blocks (threads) restore the
    user's log configuration once, when the last one exits.
    """
    return _QUIET


def warning_counts(data: mujoco.MjData) -> np.ndarray:
    """(mjNWARNING,) MuJoCo's warning counters of one simulation."""
    return np.array([w.number for w in data.warning], dtype=np.int64)


def report_warnings(numbers: np.ndarray, call: str, stacklevel: int = 3) -> None:
    """One ``MuJoCoWarning`` for the warnings MuJoCo counted during ``call`` (none if zero).

    Args:
        numbers: (nsim, mjNWARNING) or (mjNWARNING,) warnings counted per simulation and kind.
        call: what ran (``"evaluate"``), named in the message.
        stacklevel: passed to ``warnings.warn`` (the user's line, from the public function).
    """
    counts = np.asarray(numbers, dtype=np.int64).reshape(-1, int(mujoco.mjtWarning.mjNWARNING))
    total = int(counts.sum())
    if total == 0:
        return
    sims = int(np.count_nonzero(counts.sum(axis=1)))
    kinds = ", ".join(
        f"{mujoco.mjtWarning(j).name} x{int(c)}" for j, c in enumerate(counts.sum(axis=0)) if c
    )
    warnings.warn(
        f"{call}: MuJoCo warned {total} time{'s' if total > 1 else ''} ({kinds}) in {sims} of "
        f"{len(counts)} simulation{'s' if len(counts) > 1 else ''}: unstable, scored as "
        "diverged (MuJoCo's own stderr and MUJOCO_LOG.TXT output is suppressed)",
        MuJoCoWarning,
        stacklevel=stacklevel,
    )
