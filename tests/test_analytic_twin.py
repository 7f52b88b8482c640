"""The analytic twin: mass matrix, wall laws, contact events, fidelity (its Eq. 6: test_model)."""

import mujoco
import numpy as np
import pytest

from controllers.exceptions import InvalidParameterError
from controllers.paper import PAPER_INITIAL, PAPER_OPTIMUM
from envs import Scenario, make_model, simulate
from experiments.studies.analytic_twin import (
    KelvinVoigtWall,
    MujocoSoftWall,
    compare_with_mujoco,
    effective_mass,
    eq6_terms,
    mujoco_equivalent_kc,
    twin_simulate,
)

#: A shortened task (3 s instead of 12 s) for the Kelvin-Voigt tests; same geometry and push.
SHORT = Scenario(t_contact=1.5, t_push=0.5, t_slide=1.0)


def test_eq6_mass_matrix_is_mujocos():
    s = Scenario()
    model, rng = make_model(s), np.random.default_rng(4)
    d = mujoco.MjData(model)
    for _ in range(20):
        d.qpos[:] = rng.uniform(-np.pi, np.pi, 2)
        mujoco.mj_forward(model, d)
        full = np.zeros((2, 2))
        mujoco.mj_fullM(model, d, full)
        (m11, m12, m22), _, _ = eq6_terms(tuple(d.qpos), (0.0, 0.0), s)
        np.testing.assert_allclose(full, [[m11, m12], [m12, m22]], rtol=1e-12, atol=1e-12)


def test_soft_wall_regulariser_is_mujocos():
    """MuJoCo's efc_R, a_ref at a penetrating state: the twin's (1 - d)/d A0, b p' + k d p."""
    s = Scenario()
    wall = MujocoSoftWall.from_scenario(s)
    model = make_model(s)
    d = mujoco.MjData(model)
    for depth, speed in ((2e-4, 0.05), (6e-4, -0.1), (3e-3, 0.0)):
        d.qpos[:] = s.inverse_kinematics(s.point_b + depth * s.normal)
        jac = s.jacobian(d.qpos)
        d.qvel[:] = np.linalg.solve(jac, speed * s.normal)  # p' = speed
        mujoco.mj_forward(model, d)
        assert d.nefc == 1
        imp = wall.impedance(depth)
        assert d.efc_KBIP[0, 2] == pytest.approx(imp, rel=1e-9)
        assert d.efc_R[0] == pytest.approx((1 - imp) / imp * wall.diag_approx, rel=1e-9)
        assert d.efc_aref[0] == pytest.approx(wall.b * speed + wall.k * imp * depth, rel=1e-7)


def test_twin_agrees_with_simulate_at_several_gains():
    """The stated tolerance on the full task: f_obj within 2.5 %, same t1, tip within 0.1 mm,
    Fn on the slide within 0.01 N (MuJoCo integrates 1 ms steps; the twin is continuous)."""
    for gains in (PAPER_INITIAL, PAPER_OPTIMUM, (30.0, 5.0, 2.0)):
        gap = compare_with_mujoco(gains, Scenario())
        assert gap["f_rel_gap"] < 0.025, (gains, gap)
        assert gap["t1_twin"] == pytest.approx(gap["t1_mujoco"], abs=2e-3)
        assert gap["max_dx"] < 1e-4, (gains, gap)
        assert gap["max_dfn_slide"] < 1e-2, (gains, gap)


def test_no_force_when_apart_and_kelvin_voigt_law_when_pressing():
    wall = KelvinVoigtWall(2e4, 300.0)
    tr = twin_simulate((25.0, 3.0, 0.0), SHORT, wall=wall)
    n = SHORT.normal
    p = tr.x @ n - (SHORT.wall_distance - SHORT.tip_radius)
    pdot = np.einsum("kij,kj->ki", SHORT.jacobian(tr.q), tr.qdot) @ n
    assert np.all(tr.fn[p <= 0] == 0.0)
    assert np.any(p <= 0) and np.any(p > 0)
    pressing = tr.fn > 0
    np.testing.assert_allclose(
        tr.fn[pressing], (wall.stiffness * p + wall.damping * pdot)[pressing], rtol=1e-9
    )
    assert np.all(tr.fn >= 0)
    assert tr.events and tr.events[0] == pytest.approx(tr.t1, abs=SHORT.timestep)
    np.testing.assert_array_equal(tr.in_contact, p > 0)


def test_contact_onset_event_is_located_between_samples():
    tr = twin_simulate((25.0, 3.0, 0.0), SHORT, wall=KelvinVoigtWall(2e4, 300.0))
    k1 = int(np.flatnonzero(tr.in_contact)[0])
    assert tr.t[k1 - 1] < tr.events[0] <= tr.t[k1]


def test_mujoco_equivalent_wall():
    s = Scenario()
    kc = mujoco_equivalent_kc(s)
    assert kc["K"] * kc["penetration"] == pytest.approx(s.force, rel=1e-9)
    assert kc["added_mass"] == pytest.approx(1.0 / kc["regulariser"])
    # The tip's effective mass along n against MuJoCo's mass matrix at B.
    model = make_model(s)
    d = mujoco.MjData(model)
    d.qpos[:] = s.inverse_kinematics(s.point_b)
    mujoco.mj_forward(model, d)
    full = np.zeros((2, 2))
    mujoco.mj_fullM(model, d, full)
    jn = s.normal @ s.jacobian(d.qpos)
    assert effective_mass(s) == pytest.approx(1.0 / (jn @ np.linalg.solve(full, jn)), rel=1e-12)
    # MuJoCo holding B at the end of the ramp (~50 N, at rest): the equivalent wall's stiffness.
    tr = simulate(PAPER_INITIAL, s)
    hold = (tr.t > s.t_slide_start - 0.2) & (tr.t < s.t_slide_start)
    pen = tr.x[hold] @ s.normal - (s.wall_distance - s.tip_radius)
    assert np.median(tr.fn[hold] / pen) == pytest.approx(kc["K"], rel=0.02)


def test_invalid_walls_and_tolerances():
    with pytest.raises(InvalidParameterError, match="stiffness"):
        KelvinVoigtWall(0.0, 1.0)
    with pytest.raises(InvalidParameterError, match="damping"):
        KelvinVoigtWall(1.0, -1.0)
    with pytest.raises(InvalidParameterError, match="rtol"):
        twin_simulate((25.0, 3.0, 0.0), SHORT, rtol=0.0)
