"""The scenario: geometry of A, B, C on the 65 deg wall, timing, inverse kinematics, validation."""

import numpy as np
import pytest

from controllers import InvalidParameterError
from envs import Scenario


def test_wall_geometry(scenario):
    n, t = scenario.normal, scenario.tangent
    np.testing.assert_allclose(n, [np.cos(np.radians(25)), np.sin(np.radians(25))])
    assert np.degrees(np.arctan2(t[1], t[0])) == pytest.approx(115.0)  # 65 deg to the ground
    line = scenario.wall_distance - scenario.tip_radius
    assert scenario.point_b @ n == pytest.approx(line)
    assert scenario.point_c @ n == pytest.approx(line)
    assert (scenario.point_c - scenario.point_b) @ t == pytest.approx(0.8)
    np.testing.assert_allclose(scenario.point_b - scenario.point_a, 0.4 * n)


def test_desired_path_hits_the_waypoints_at_rest(scenario):
    x, v, a = scenario.desired_tip(np.array([0.0, 5.0, 6.0, 7.0, 12.0]))
    np.testing.assert_allclose(
        x,
        [scenario.point_a, scenario.point_b, scenario.point_b, scenario.point_b, scenario.point_c],
        atol=1e-12,
    )
    np.testing.assert_allclose(v, 0.0, atol=1e-12)
    np.testing.assert_allclose(a, 0.0, atol=1e-12)


def test_force_ramp(scenario):
    f = scenario.desired_force(np.array([0.0, 4.999, 5.0, 6.0, 7.0, 9.0, 12.0]))
    np.testing.assert_allclose(f, [0, 0, 0, 25, 50, 50, 50], atol=1e-9)
    fine = scenario.desired_force(np.linspace(5, 7, 2001))
    assert np.all(np.diff(fine) >= 0)


def test_phase(scenario):
    np.testing.assert_array_equal(
        scenario.phase(np.array([0.0, 4.99, 5.0, 6.99, 7.0, 11.9])), [0, 0, 1, 1, 2, 2]
    )


def test_path_never_crosses_the_wall_before_b(scenario):
    x, _, _ = scenario.desired_tip(scenario.times())
    line = scenario.wall_distance - scenario.tip_radius
    assert np.all(x @ scenario.normal <= line + 1e-12)


def test_reference_is_consistent(scenario):
    ref = scenario.reference()
    np.testing.assert_allclose(scenario.forward_kinematics(ref.q), ref.x, atol=1e-12)
    xdot = np.einsum("kij,kj->ki", scenario.jacobian(ref.q), ref.qdot)
    np.testing.assert_allclose(xdot, ref.xdot, atol=1e-12)
    # qddot by finite differences of qdot
    fd = np.gradient(ref.qdot, ref.dt, axis=0)
    np.testing.assert_allclose(ref.qddot[1:-1], fd[1:-1], atol=2e-3)
    assert ref.n == 12000 and ref.dt == pytest.approx(1e-3)
    assert scenario.reference() is ref  # cached


def test_elbow_up_keeps_links_above_ground(scenario):
    ref = scenario.reference()
    elbow_y = np.sin(ref.q[:, 0])
    assert elbow_y.min() > 0.5
    assert np.all(ref.q[:, 1] < 0)
    down = Scenario(elbow="down")
    assert np.all(down.reference().q[:, 1] > 0)


def test_reference_is_read_only(scenario):
    with pytest.raises(ValueError):
        scenario.reference().x[0, 0] = 1.0


@pytest.mark.parametrize(
    ("changes", "field"),
    [
        ({"wall_distance": 2.5}, "point"),
        ({"approach": -0.1}, "approach"),
        ({"t_contact": 0.0}, "t_contact"),
        ({"t_slide": -1.0}, "t_slide"),
        ({"t_push": float("nan")}, "t_push"),
        ({"wall_angle_deg": 90.0}, "wall_angle_deg"),
        ({"wall_angle_deg": 0.0}, "wall_angle_deg"),
        ({"wall_angle_deg": 120.0}, "wall_angle_deg"),
        ({"timestep": 0.0}, "timestep"),
        ({"integrator": "RK9"}, "integrator"),
        ({"solref": (0.0, 1.0)}, "solref"),
        ({"solimp": (0.99, 0.9, 0.001, 0.5, 2)}, "solimp"),
        ({"force": -50.0}, "force"),
        ({"friction": -0.1}, "friction"),
        ({"elbow": "sideways"}, "elbow"),
        ({"link_lengths": (1.0, 0.0)}, "link_lengths"),
        ({"link_masses": (5.0, -1.0)}, "link_masses"),
        ({"force_filter_hz": 0.0}, "force_filter_hz"),
        ({"position_weight": -1.0}, "position_weight"),
        ({"c_above": 2.0}, "point C"),
        # strings, bools and complex numbers are not numbers, whatever float() makes of them
        ({"gravity": "9.81"}, "gravity"),
        ({"force": True}, "force"),
        ({"friction": 0.1j}, "friction"),
        ({"link_lengths": ("1", 1.0)}, "link_lengths"),
        ({"link_masses": 5.0}, "link_masses"),
        ({"solref": (0.02, "1")}, "solref"),
        ({"torque_limit": "5"}, "torque_limit"),
        ({"ft_range": True}, "ft_range"),
    ],
)
def test_bad_scenarios_name_the_field(changes, field):
    with pytest.raises(InvalidParameterError, match=field) as err:
        Scenario(**changes)
    assert isinstance(err.value, ValueError)


def test_to_dict_round_trips_fields(scenario):
    d = scenario.to_dict()
    assert d["wall_angle_deg"] == 65.0 and d["force"] == 50.0 and d["t_end"] == 12.0
    fields = {
        k: (tuple(v) if isinstance(v, list) else v)
        for k, v in d.items()
        if k in Scenario.__dataclass_fields__
    }
    assert Scenario(**fields) == scenario
