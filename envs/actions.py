"""Actions and arguments of ``Impedance2R-v0``: the map between a ``"gains"`` action and a
task's gain box, and the checks of the env's constructor arguments."""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Mapping

import numpy as np

from controllers.exceptions import InvalidParameterError, UnknownNameError
from controllers.gains import ImpedanceGains
from controllers.laws.base import Bounds
from controllers.paper import GAIN_BOUNDS
from controllers.validation import check_int, real_array
from envs.scenario import Scenario
from envs.tasks import Task


def action_to_gains(
    action: np.ndarray | list[float] | tuple[float, ...], bounds: Bounds = GAIN_BOUNDS
) -> np.ndarray:
    """Maps a ``"gains"`` action in [-1, 1]^n affinely onto ``bounds`` (clipped first).

    g = lo + (a + 1) / 2 * (hi - lo), so -1 -> lower bound, +1 -> upper bound; n = len(bounds)
    (3 for the paper's (k, b, i)). Returns the law's parameter vector in float64.

    Raises:
        InvalidParameterError: if the action is not n finite numbers.
    """
    a = np.clip(finite_vector(action, len(bounds), "action"), -1.0, 1.0)
    lo, hi = np.array(bounds, dtype=float).T
    return lo + (a + 1.0) * 0.5 * (hi - lo)


def gains_to_action(
    gains: ImpedanceGains | np.ndarray | list[float] | tuple[float, ...],
    bounds: Bounds = GAIN_BOUNDS,
) -> np.ndarray:
    """The ``"gains"`` action (float64, in [-1, 1]^n) that selects ``gains`` in ``bounds``.

    Raises:
        InvalidParameterError: if a gain is outside ``bounds`` (not reachable by an action).
    """
    n = len(bounds)
    g = gains.as_array() if isinstance(gains, ImpedanceGains) else finite_vector(gains, n, "gains")
    if g.shape != (n,):
        raise InvalidParameterError("gains", g.tolist(), f"{n} numbers (the box's dimension)")
    lo, hi = np.array(bounds, dtype=float).T
    names = "kbi" if n == 3 else [f"gains[{j}]" for j in range(n)]
    for name, value, low, high in zip(names, g.tolist(), lo.tolist(), hi.tolist(), strict=True):
        if not low <= value <= high:
            raise InvalidParameterError(name, value, f"in [{low}, {high}] (the task's box)")
    return 2.0 * (g - lo) / (hi - lo) - 1.0


def real_values(value: object, name: str, allowed: str) -> np.ndarray:
    """``value`` as float64 when every entry is a real number (int or float, NumPy's too).

    A complex, bool or string entry is refused, not converted (NumPy would drop an imaginary
    part or read True as 1).

    Raises:
        InvalidParameterError: naming the entry (``action[1]``).
    """
    if isinstance(value, np.ndarray) and value.dtype.kind in "iuf":  # the fast path of step
        return value.astype(np.float64, copy=False)
    return real_array(value, name, allowed, names=())


def finite_vector(value: object, n: int, name: str) -> np.ndarray:
    """``value`` as a float64 vector of ``n`` finite real numbers.

    Raises:
        InvalidParameterError: naming ``name`` (and the entry that is not a real number).
    """
    arr = real_values(value, name, f"{n} finite real numbers")
    if arr.ndim > 1 or arr.size != n or not np.all(np.isfinite(arr)):
        raise InvalidParameterError(
            name, value, f"shape ({n},), finite numbers (NaN and inf are rejected; others clipped)"
        )
    return arr.reshape(-1)


def check_number(value: object, name: str, *, positive: bool = False) -> None:
    """A finite real number >= 0 (> 0 if ``positive``); a bool, complex or string is refused.

    Raises:
        InvalidParameterError: naming ``name``.
    """
    real = isinstance(value, int | float | np.integer | np.floating)
    if not real or isinstance(value, bool | np.bool_):
        raise InvalidParameterError(name, value, "a finite real number (not a bool or a string)")
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise InvalidParameterError(name, value, "a finite number") from None
    if not math.isfinite(v) or v < 0 or (positive and v == 0):
        raise InvalidParameterError(
            name, value, "a finite number " + ("> 0" if positive else ">= 0")
        )


#: Constructor arguments stored as floats.
FLOAT_ARGUMENTS = (
    "max_offset",
    "max_torque",
    "reset_noise_scale",
    "force_limit_penalty",
    "divergence_penalty",
)


def check_arguments(
    kwargs: dict, names: dict[str, tuple[str, ...]], render_modes: tuple[str | None, ...]
) -> None:
    """Checks the env's constructor arguments, naming the one that is bad.

    Raises:
        UnknownNameError: for a mode or window that does not exist.
        InvalidParameterError: for a number out of its range.
    """
    for name, known in (*names.items(), ("render_mode", render_modes)):
        if kwargs[name] not in known:
            label = name.replace("_", " ")
            raise UnknownNameError(label, str(kwargs[name]), tuple(map(str, known)))
    for name, minimum in (("frame_skip", 1), ("width", 1), ("height", 1), ("max_geom", 100)):
        check_int(kwargs[name], name, minimum)
    for name in FLOAT_ARGUMENTS:
        check_number(kwargs[name], name, positive=name in ("max_offset", "max_torque"))
    if kwargs["force_limit"] is not None:
        check_number(kwargs["force_limit"], "force_limit", positive=True)
    for name in ("terminate_on_force_limit", "overlays"):
        if not isinstance(kwargs[name], bool | np.bool_):
            raise InvalidParameterError(name, kwargs[name], "True or False")
    if kwargs["camera_id"] is not None:
        check_int(kwargs["camera_id"], "camera_id", -1)  # -1: MuJoCo's free camera
    for name in ("camera_name", "xml_file"):
        value = kwargs[name]
        if value is not None and not isinstance(value, str | os.PathLike):
            raise InvalidParameterError(
                name, value, "None or a string" + (" or a path" if name == "xml_file" else "")
            )
    if kwargs["camera_name"] is not None and kwargs["camera_id"] is not None:
        raise InvalidParameterError(
            "camera_id", kwargs["camera_id"], "None when camera_name is given"
        )


def as_scenario(scenario: object, task: Task, split: str) -> Scenario:
    """The env's scenario: ``scenario`` (a ``Scenario`` or a dict of its fields) or the task's.

    Raises:
        InvalidParameterError: for anything else, or a ``split`` other than ``"train"`` where
            there is one wall (a fixed task, or an explicit scenario); UnknownNameError for a
            bad ``split``.
    """
    first = task.scenario_for(0, split)  # checks the split's name
    if split != "train" and (scenario is not None or not task.randomized):
        # A split picks a stream of random walls: on one wall it would be silently ignored.
        raise InvalidParameterError(
            "split",
            split,
            "'train' (the default) here: a split picks a randomized task's stream of walls, and "
            + (
                "an explicit scenario is one wall"
                if scenario is not None
                else f"task '{task.name}' has one wall"
            ),
        )
    if scenario is None:
        return first
    if isinstance(scenario, Mapping):
        unknown = sorted(set(map(str, scenario)) - {f.name for f in dataclasses.fields(Scenario)})
        if unknown:
            raise InvalidParameterError(
                "scenario",
                dict(scenario),
                f"fields of envs.Scenario (unknown: {', '.join(unknown)})",
            )
        return Scenario(**scenario)
    if not isinstance(scenario, Scenario):
        raise InvalidParameterError(
            "scenario", scenario, "a Scenario, a dict of its fields or None"
        )
    return scenario
