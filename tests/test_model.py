"""The MJCF model against the paper: Eq. 6 inverse dynamics, Eq. 8 kinematics, masses, wall pose."""

import copy

import mujoco
import numpy as np
import pytest

from envs import Scenario, make_model
from envs.model import sensor_slice
from experiments.studies.analytic_twin import eq6_torques  # the corrected Eq. 6 (module docstring)


def _inverse(model, q, qd, qdd):
    m = copy.copy(model)
    m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT  # a random pose may be in the wall
    d = mujoco.MjData(m)
    d.qpos[:], d.qvel[:], d.qacc[:] = q, qd, qdd
    mujoco.mj_inverse(m, d)
    return d.qfrc_inverse.copy()


def test_inverse_dynamics_matches_eq6(model):
    rng = np.random.default_rng(0)
    for _ in range(200):
        q, qd, qdd = rng.uniform(-np.pi, np.pi, 2), rng.normal(0, 3, 2), rng.normal(0, 10, 2)
        np.testing.assert_allclose(
            _inverse(model, q, qd, qdd), eq6_torques(q, qd, qdd, Scenario()), rtol=1e-9, atol=1e-9
        )


def test_inverse_dynamics_matches_eq6_for_other_links():
    s = Scenario(
        link_lengths=(0.8, 0.6),
        link_masses=(3.0, 2.0),
        wall_distance=0.9,
        b_below=0.1,
        c_above=0.3,
        approach=0.3,
    )
    model = make_model(s)
    rng = np.random.default_rng(1)
    for _ in range(50):
        q, qd, qdd = rng.uniform(-np.pi, np.pi, 2), rng.normal(0, 3, 2), rng.normal(0, 10, 2)
        np.testing.assert_allclose(
            _inverse(model, q, qd, qdd),
            eq6_torques(q, qd, qdd, s),
            rtol=1e-9,
            atol=1e-9,
        )


def test_printed_eq6_typo_would_fail(model):
    """The printed tau2 (theta2_dot^2 as its last term) is measurably not the model's dynamics."""
    q, qd, qdd = np.array([0.3, -1.1]), np.array([0.5, 2.0]), np.array([1.0, 3.0])
    fixed = eq6_torques(q, qd, qdd, Scenario())
    printed_tau2 = fixed[1] - 5.0 / 3.0 * qdd[1] + 5.0 / 3.0 * qd[1] ** 2
    assert abs(printed_tau2 - _inverse(model, q, qd, qdd)[1]) > 1.0


def test_links_are_uniform_rods(model):
    for body in ("link1", "link2"):
        b = model.body(body)
        assert b.mass[0] == pytest.approx(5.0)
        np.testing.assert_allclose(b.ipos, [0.5, 0.0, 0.0])
        assert b.inertia[2] == pytest.approx(5.0 / 12.0, rel=1e-12)  # about the hinge axis z
    np.testing.assert_array_equal(model.dof_damping, 0.0)
    np.testing.assert_array_equal(model.dof_armature, 0.0)
    np.testing.assert_allclose(model.opt.gravity, [0.0, -9.81, 0.0])


def test_tip_site_is_eq8(model, scenario):
    d = mujoco.MjData(model)
    rng = np.random.default_rng(2)
    for _ in range(20):
        d.qpos[:] = rng.uniform(-np.pi, np.pi, 2)
        mujoco.mj_fwdPosition(model, d)
        np.testing.assert_allclose(
            d.site("tip").xpos[:2], scenario.forward_kinematics(d.qpos), atol=1e-12
        )
        jac = np.zeros((3, 2))
        mujoco.mj_jacSite(model, d, jac, None, model.site("tip").id)
        np.testing.assert_allclose(jac[:2], scenario.jacobian(d.qpos), atol=1e-12)


def test_only_tip_and_wall_collide(model):
    collide = [
        model.geom(g).name
        for g in range(model.ngeom)
        if model.geom_contype[g] or model.geom_conaffinity[g]
    ]
    assert sorted(collide) == ["tip", "wall"]


def test_wall_face_is_the_scenario_plane(model, scenario):
    """A tip centre on the contact line is at distance 0 from the wall; 1 mm out is 1 mm away."""
    d = mujoco.MjData(model)
    for p, expected in (
        (scenario.point_b, 0.0),
        (scenario.point_c, 0.0),
        (scenario.point_b - 1e-3 * scenario.normal, 1e-3),
    ):
        d.qpos[:] = scenario.inverse_kinematics(p)
        mujoco.mj_kinematics(model, d)
        dist = mujoco.mj_geomDistance(
            model, d, model.geom("tip").id, model.geom("wall").id, 0.1, None
        )
        assert dist == pytest.approx(expected, abs=1e-9)


def test_frictionless_by_default_and_friction_option():
    assert make_model(Scenario()).geom("tip").condim[0] == 1
    m = make_model(Scenario(friction=0.3))
    assert m.geom("tip").condim[0] == 3
    assert m.geom("tip").friction[0] == pytest.approx(0.3)


def test_scenario_drives_timestep_integrator_contact():
    s = Scenario(timestep=5e-4, integrator="implicitfast", solref=(0.01, 0.9))
    m = make_model(s)
    assert m.opt.timestep == 5e-4
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    np.testing.assert_allclose(m.geom("wall").solref, [0.01, 0.9])


def test_sensors_and_camera_exist(model):
    assert sensor_slice(model, "wall_contact").stop - sensor_slice(model, "wall_contact").start == 4
    assert model.camera("side").id >= 0
    assert model.nu == 2  # the model of simulate has only the joint motors
