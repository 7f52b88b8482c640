"""Which controller runs a scenario, and the seeded noise of a real arm.

A scenario with no real-arm imperfection runs the Python controller of
``controllers.impedance`` (state read from MuJoCo); one with any (``Scenario.measured_arm``)
runs ``controllers.measured``, which reads the joints through encoders and adds the seeded
torque noise. ``simulate``, ``evaluate`` and the env all build their controller here.
"""

from __future__ import annotations

import mujoco
import numpy as np

from controllers.exceptions import InvalidParameterError
from controllers.gains import ImpedanceGains
from controllers.impedance import ImpedanceController
from controllers.measured import MeasuredController, MeasuredImpedanceLaw
from envs.scenario import Scenario


def torque_noise(scenario: Scenario, seed: int | None) -> np.ndarray | None:
    """(n_steps, 2) white torque noise of ``scenario`` for ``seed`` (None when it has none).

    The sequence depends on the seed and the scenario only, never on the batch position or the
    thread count, so one seed scores every candidate against the same noise.

    Raises:
        InvalidParameterError: when the scenario has noise and ``seed`` is not an int >= 0.
    """
    if scenario.torque_noise == 0:
        return None
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise InvalidParameterError("seed", seed, "an int >= 0 (the scenario has torque noise)")
    rng = np.random.default_rng(np.random.SeedSequence(int(seed)))
    return rng.normal(0.0, scenario.torque_noise, size=(scenario.n_steps, 2))


def measured_law(scenario: Scenario, gains: np.ndarray, seed: int | None) -> MeasuredImpedanceLaw:
    """The encoder-reading law of ``scenario`` for a batch of gains (nsim, 3)."""
    return MeasuredImpedanceLaw(
        scenario.reference(),
        gains,
        scenario.link_lengths,
        scenario.link_masses,
        scenario.gravity,
        encoder_counts=scenario.encoder_counts,
        velocity_filter_hz=scenario.velocity_filter_hz,
        noise=torque_noise(scenario, seed),
    )


def make_controller(
    model: mujoco.MjModel,
    scenario: Scenario,
    gains: ImpedanceGains,
    feedforward: str,
    seed: int | None = None,
) -> ImpedanceController | MeasuredController:
    """The controller that runs ``scenario`` on one ``MjData`` (``simulate``, the env).

    Raises:
        InvalidParameterError: for a real arm with a feedforward other than ``"gravity"`` (its
            controller only has its own gravity model).
    """
    if not scenario.measured_arm:
        return ImpedanceController(model, scenario.reference(), gains, feedforward=feedforward)
    check_measured_feedforward(feedforward)
    return MeasuredController(measured_law(scenario, gains.as_array()[None], seed), gains)


def check_measured_feedforward(feedforward: str) -> None:
    """A real arm's controller knows gravity only: its feedforward must be ``"gravity"``."""
    if feedforward != "gravity":
        raise InvalidParameterError(
            "feedforward", feedforward, "'gravity' for a scenario with real-arm imperfections"
        )
