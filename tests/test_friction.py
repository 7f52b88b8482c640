"""Friction settings of Scenario and the model, and the friction study's quick mode."""

import json

import mujoco
import numpy as np
import pytest

from controllers.exceptions import InvalidParameterError
from envs import Scenario, get_task, make_model, simulate
from envs.contact import CONES, FRICTION_CONTACT, REALISTIC_CONTACT
from envs.model import CONTACT_PAIR
from experiments.studies import friction

#: The study's quick task: 5 s, B -> C 0.2 m in 2 s.
SHORT = get_task("wide").scenario.replace(**friction.QUICK)
GAINS = friction.wide_optimum()


@pytest.mark.parametrize(
    ("changes", "field"),
    [
        ({"cone": "round"}, "cone"),
        ({"impratio": 0.0}, "impratio"),
        ({"impratio": -1.0}, "impratio"),
        ({"impratio": float("nan")}, "impratio"),
        ({"noslip_iterations": -1}, "noslip_iterations"),
        ({"noslip_iterations": 2.5}, "noslip_iterations"),
        ({"noslip_iterations": True}, "noslip_iterations"),
        ({"solreffriction": (0.02, -1.0)}, "solreffriction"),
        ({"solreffriction": (0.001, 1.0)}, "solreffriction"),  # timeconst < 2 dt
        ({"solreffriction": (0.0,)}, "solreffriction"),
        ({"solreffriction": (0.0, float("inf"))}, "solreffriction"),
    ],
)
def test_bad_friction_settings_name_the_field(changes, field):
    with pytest.raises(InvalidParameterError, match=field) as err:
        Scenario(**changes)
    assert err.value.field == field


def test_defaults_are_the_measured_ones():
    s = Scenario()
    assert s.cone == FRICTION_CONTACT["cone"] == "elliptic" and s.cone in CONES
    assert (s.impratio, s.noslip_iterations) == (1.0, 0)
    assert s.solreffriction == (0.0, 0.0)
    assert Scenario(solreffriction=(0.0, -30.0)).solreffriction == (0.0, -30.0)
    assert Scenario(solreffriction=(0.02, 1.0)).to_dict()["solreffriction"] == [0.02, 1.0]


def test_options_reach_the_model():
    s = Scenario(friction=0.2, cone="pyramidal", impratio=7.0, noslip_iterations=5)
    m = make_model(s)
    assert m.opt.cone == mujoco.mjtCone.mjCONE_PYRAMIDAL
    assert m.opt.impratio == 7.0 and m.opt.noslip_iterations == 5
    assert make_model(Scenario()).opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC


def test_friction_makes_one_explicit_pair_frictionless_none():
    m0 = make_model(Scenario())
    assert m0.npair == 0 and m0.geom("tip").condim == 1
    s = Scenario(friction=0.3, solreffriction=(0.0, -30.0), solref=(0.01, 1.0))
    m = make_model(s)
    pair = m.pair(CONTACT_PAIR)
    assert m.npair == 1 and pair.dim[0] == 3
    np.testing.assert_allclose(pair.friction[:2], [0.3, 0.3])
    np.testing.assert_allclose(m.pair_solreffriction[pair.id], [0.0, -30.0])
    np.testing.assert_allclose(pair.solref, [0.01, 1.0])
    assert m.geom("tip").contype == 0  # no second, dynamic contact


def test_contact_is_found_once_with_friction():
    s = Scenario(friction=0.1)
    m = make_model(s)
    d = mujoco.MjData(m)
    d.qpos[:] = s.inverse_kinematics(s.point_b + 1e-4 * s.normal)
    mujoco.mj_forward(m, d)
    assert d.ncon == 1 and d.nefc == 3  # elliptic, condim 3: one normal and two friction rows


def test_cone_and_impratio_do_not_touch_a_frictionless_wall():
    """friction = 0 keeps condim 1: cone, impratio and solreffriction change nothing, bit for bit;
    MuJoCo's noslip pass also revisits the normal row, by micronewtons (so its default is off)."""
    base = simulate(GAINS, SHORT)
    for changes in (
        {"cone": "pyramidal"},
        {"impratio": 50.0},
        {"solreffriction": (0.0, -5.0)},
    ):
        tr = simulate(GAINS, SHORT.replace(**changes))
        np.testing.assert_array_equal(tr.fn_raw, base.fn_raw)
        np.testing.assert_array_equal(tr.x, base.x)
    noslip = simulate(GAINS, SHORT.replace(noslip_iterations=20))
    assert 0 < np.max(np.abs(noslip.fn_raw - base.fn_raw)) < 1e-3


def test_friction_settings_change_a_wall_with_friction():
    """The cone and the friction rows' damping act once mu > 0 (losses as the study counts)."""
    s = SHORT.replace(friction=0.1)
    runs = {
        "default": simulate(GAINS, s),
        "pyramidal": simulate(GAINS, s.replace(cone="pyramidal")),
        "clean": simulate(GAINS, s.replace(**REALISTIC_CONTACT)),
    }
    lost = {k: friction.losses(tr.fn_raw, s)[0] for k, tr in runs.items()}
    assert lost["default"] > 10 and lost["pyramidal"] > 10
    assert lost["clean"] == 0
    assert not np.array_equal(runs["default"].fn_raw, runs["pyramidal"].fn_raw)
    # friction slows the slide: the tip lags its path more than on the frictionless wall
    slide = runs["clean"].t >= s.t_slide_start
    lag = [
        np.max(np.abs((tr.x_d - tr.x)[slide] @ s.tangent))
        for tr in (simulate(GAINS, SHORT), runs["clean"])
    ]
    assert lag[1] > 2 * lag[0]


def test_study_quick_mode_writes_record_and_page(tmp_path):
    out, md = tmp_path / "rec.json", tmp_path / "page.md"
    assert friction.main(["--quick", "--out", str(out), "--page", str(md)]) == 0
    rec = json.loads(out.read_text())
    assert rec["quick"] and rec["gains"] == list(GAINS)
    mc = {(r["changes"]["friction"], r["changes"]["cone"]): r for r in rec["mu_cone"]}
    assert mc[(0.0, "elliptic")]["losses"] == 0
    assert mc[(0.1, "elliptic")]["losses"] > 0 and mc[(0.1, "elliptic")]["twin"]["losses"] == 0
    assert rec["recommended"][0]["losses"] == 0
    text = md.read_text()
    assert "Quick mode" in text and rec["command"] in text
    # the page is generated from the record alone
    md2 = tmp_path / "again.md"
    friction.main(["--from-record", str(out), "--page", str(md2)])
    assert md2.read_text() == text


def test_study_cli_rejects_bad_flags(capsys):
    with pytest.raises(SystemExit) as err:
        friction.main(["--bogus"])
    assert err.value.code == 2
    with pytest.raises(SystemExit) as err:
        friction.main(["--from-record", "/nonexistent.json"])
    assert err.value.code == 2
