"""controllers.measured: encoders, the velocity estimate, and the law against the Python one."""

import math

import numpy as np
import pytest

from controllers.measured import MeasuredImpedanceLaw
from envs import Scenario, simulate


def _law(scenario, **kw):
    return MeasuredImpedanceLaw(
        scenario.reference(),
        np.array([[25.0, 3.0, 1.0]]),
        scenario.link_lengths,
        scenario.link_masses,
        scenario.gravity,
        **kw,
    )


def test_encoder_quantises_to_its_count():
    law = _law(Scenario(), encoder_counts=1024)
    q = np.array([[0.3001, -1.2345]])
    quantum = 2 * math.pi / 1024
    reading = law.measure(q)
    np.testing.assert_allclose(reading / quantum, np.round(reading / quantum), atol=1e-9)
    assert np.all(np.abs(reading - q) <= quantum / 2 + 1e-15)
    assert np.array_equal(_law(Scenario()).measure(q), q)  # no encoder: exact


def test_velocity_is_the_difference_of_readings_and_starts_at_rest():
    s = Scenario()
    law = _law(s)
    q0 = s.initial_qpos()[None]
    law.torque(q0, 0)
    assert np.all(law.velocity == 0.0)
    law.torque(q0 + 1e-3, 1)
    np.testing.assert_allclose(law.velocity, 1e-3 / s.timestep)
    filtered = _law(s, velocity_filter_hz=10.0)
    filtered.torque(q0, 0)
    filtered.torque(q0 + 1e-3, 1)
    alpha = 1 - math.exp(-2 * math.pi * 10.0 * s.timestep)
    np.testing.assert_allclose(filtered.velocity, alpha * 1e-3 / s.timestep)


def test_ideal_sensors_reproduce_the_python_controller():
    """With exact encoders and no delay, the measured law is the paper's law: the only
    difference is the velocity, a finite difference here (exact for Euler's position update)."""
    short = {"t_contact": 1.0, "t_push": 0.5, "t_slide": 1.0}
    base = Scenario(**short)
    ideal = base.replace(velocity_filter_hz=1e12)  # turns the measured path on, filter ~ none
    a, b = simulate((25.0, 3.0, 1.0), base), simulate((25.0, 3.0, 1.0), ideal)
    assert ideal.measured_arm and not base.measured_arm
    assert b.f_obj == pytest.approx(a.f_obj, rel=1e-6)


def test_noise_enters_the_command():
    s = Scenario()
    noise = np.zeros((s.n_steps, 2))
    noise[0] = [1.0, -2.0]
    quiet, noisy = _law(s), _law(s, noise=noise)
    q0 = s.initial_qpos()[None]
    np.testing.assert_allclose(noisy.torque(q0, 0) - quiet.torque(q0, 0), [[1.0, -2.0]])
