"""envs.arm: which controller runs a scenario, and the seeded torque noise."""

import numpy as np
import pytest

from controllers import ImpedanceController, ImpedanceGains, InvalidParameterError
from controllers.measured import MeasuredController
from envs import Scenario, make_model
from envs.arm import make_controller, torque_noise


def test_noise_depends_on_the_seed_only():
    s = Scenario(torque_noise=0.1)
    a, b, c = torque_noise(s, 3), torque_noise(s, 3), torque_noise(s, 4)
    assert a.shape == (s.n_steps, 2) and np.array_equal(a, b) and not np.array_equal(a, c)
    assert abs(a.std() - 0.1) < 0.005
    assert torque_noise(Scenario(), None) is None  # noise-free: no seed needed
    for bad in (None, -1, 1.5, True):
        with pytest.raises(InvalidParameterError, match="seed"):
            torque_noise(s, bad)


def test_controller_choice():
    g = ImpedanceGains(25.0, 3.0, 0.0)
    plain, real = Scenario(), Scenario(payload=0.5)
    assert isinstance(make_controller(make_model(plain), plain, g, "gravity"), ImpedanceController)
    assert isinstance(make_controller(make_model(real), real, g, "gravity"), MeasuredController)
    with pytest.raises(InvalidParameterError, match="feedforward"):
        make_controller(make_model(real), real, g, "bias")


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("encoder_counts", 3),
        ("encoder_counts", 1.5),
        ("velocity_filter_hz", 0.0),
        ("actuation_delay", 0.0015),
        ("actuation_delay", -0.001),
        ("torque_limit", -1.0),
        ("payload", -0.1),
        ("torque_noise", float("nan")),
    ],
)
def test_real_arm_fields_are_validated(field, value):
    with pytest.raises(InvalidParameterError, match=field):
        Scenario(**{field: value})


def test_torque_limit_and_delay_are_in_the_model():
    m = make_model(Scenario(torque_limit=87.0, actuation_delay=0.002))
    for name in ("shoulder", "elbow"):
        act = m.actuator(name)
        assert act.forcerange.tolist() == [-87.0, 87.0]
        assert m.actuator_delay[act.id] == pytest.approx(0.002)
