"""controllers.kinematics: Eq. 8, 9 and the gravity model agree with MuJoCo's own numbers."""

import mujoco
import numpy as np

from controllers.kinematics import forward_kinematics, gravity_torque, jacobian
from envs import Scenario, make_model


def test_gravity_model_is_mujocos_bias_at_rest():
    s = Scenario(link_masses=(4.0, 2.5), link_lengths=(0.9, 1.1))
    m = make_model(s)
    d = mujoco.MjData(m)
    for q in np.random.default_rng(0).uniform(-np.pi, np.pi, size=(5, 2)):
        d.qpos[:] = q
        d.qvel[:] = 0.0
        mujoco.mj_forward(m, d)
        np.testing.assert_allclose(
            gravity_torque(q, s.link_lengths, s.link_masses, s.gravity), d.qfrc_bias, atol=1e-10
        )


def test_a_payload_is_what_the_gravity_model_misses():
    s = Scenario(payload=0.5)
    m = make_model(s)
    d = mujoco.MjData(m)
    d.qpos[:] = s.initial_qpos()
    mujoco.mj_forward(m, d)
    missing = d.qfrc_bias - gravity_torque(d.qpos, s.link_lengths, s.link_masses, s.gravity)
    jac = jacobian(d.qpos, s.link_lengths)
    np.testing.assert_allclose(missing, jac.T @ np.array([0.0, 0.5 * s.gravity]), atol=1e-9)


def test_forward_kinematics_and_jacobian_match_the_model():
    s = Scenario()
    m = make_model(s)
    d = mujoco.MjData(m)
    d.qpos[:] = [0.7, -1.2]
    mujoco.mj_forward(m, d)
    np.testing.assert_allclose(forward_kinematics(d.qpos, s.link_lengths), d.site("tip").xpos[:2])
    jac = np.zeros((3, 2))
    mujoco.mj_jacSite(m, d, jac, None, m.site("tip").id)
    np.testing.assert_allclose(jacobian(d.qpos, s.link_lengths), jac[:2], atol=1e-12)
