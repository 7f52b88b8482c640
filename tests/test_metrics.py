"""envs.metrics: each contact-quality metric reacts to the behaviour it measures.

Synthetic signals pin every definition to a known answer; short real rollouts show that a
bouncing or frictional contact raises the losses, an impact the overshoot, a soft gain the path
error, and that simulate, evaluate's records and the env compute the same metrics.
"""

import json
import math

import gymnasium as gym
import numpy as np
import pytest

import envs
from controllers.exceptions import InvalidParameterError, SimulationDivergedError
from envs import Scenario, evaluate, simulate
from envs.metrics import (
    CONTACT_FORCE_MIN,
    FORCE_TOLERANCE,
    TOUCHDOWN_WINDOW,
    ContactMetrics,
    batch_contact_metrics,
    contact_metrics,
    max_position_error,
)
from envs.registration import episode_steps

gym.register_envs(envs)

#: 5 s, 5000 steps: approach 0.1 m in 1 s, ramp 1 s, slide 0.4 m in 3 s (0 losses at WIDE).
SHORT = Scenario(t_contact=1.0, t_push=1.0, t_slide=3.0, approach=0.1, c_above=0.2)
WIDE = (683.0, 52.2, 0.0)  # the wide task's optimum


# -- synthetic signals ----------------------------------------------------------------------
def _perfect(s: Scenario = SHORT, t1: float = 1.0):
    """A rollout on its path with Fn = F_d from t1 on and the flag set from t1 on."""
    ref = s.reference()
    fn = ref.force.copy()
    flag = ref.t >= t1 - 0.5 * s.timestep
    return fn, flag, ref.x.copy(), ref


def _slide_index(s: Scenario, t: float) -> int:
    return round(t / s.timestep)


def test_a_perfect_rollout_scores_no_loss_no_overshoot_and_settles_at_once():
    fn, flag, x, ref = _perfect()
    m = contact_metrics(fn, flag, x, ref.x, ref.force, SHORT, 1.0)
    assert (m.loss_count, m.loss_time_s, m.loss_fraction) == (0, 0.0, 0.0)
    assert m.overshoot_N == 0.0 and m.settling_time_s == 0.0
    assert m.rms_force_error_N == 0.0 and m.rms_path_error_m == 0.0 and m.max_path_error_m == 0.0
    assert m.t1 == 1.0 and m.peak_time_s == pytest.approx(1.0 + TOUCHDOWN_WINDOW - 0.001)


def test_losses_count_each_separation_and_its_time():
    fn, flag, x, ref = _perfect()
    i = _slide_index(SHORT, SHORT.t_slide_start + 0.5)
    flag[i] = False  # one single-sample separation
    fn[i + 100] = 0.2 * CONTACT_FORCE_MIN  # flag on but no force: a loss too
    flag[i + 200 : i + 205] = False  # one 5-sample separation
    fn[i + 300] = 2 * CONTACT_FORCE_MIN  # a low force above the threshold: not a loss
    m = contact_metrics(fn, flag, x, ref.x, ref.force, SHORT, 1.0)
    assert m.loss_count == 3
    assert m.loss_time_s == pytest.approx(7 * SHORT.timestep)
    n_slide = round(SHORT.t_slide / SHORT.timestep)
    assert m.loss_fraction == pytest.approx(7 / n_slide)
    # A separation before B -> C is not counted; one spanning its start counts once.
    fn2, flag2, _, _ = _perfect()
    j = _slide_index(SHORT, SHORT.t_slide_start)
    flag2[j - 50] = False
    flag2[j - 3 : j + 2] = False
    m2 = contact_metrics(fn2, flag2, x, ref.x, ref.force, SHORT, 1.0)
    assert (m2.loss_count, m2.loss_time_s) == (0, pytest.approx(2 * SHORT.timestep))
    flag2[j - 1] = True
    assert contact_metrics(fn2, flag2, x, ref.x, ref.force, SHORT, 1.0).loss_count == 1


@pytest.mark.parametrize("amplitude", [3.0, 30.0])
def test_overshoot_is_the_peak_above_the_target_at_the_peak(amplitude):
    fn, flag, x, ref = _perfect()
    k = _slide_index(SHORT, 1.05)  # inside the touch-down window
    fn[k] += amplitude
    m = contact_metrics(fn, flag, x, ref.x, ref.force, SHORT, 1.0)
    assert m.overshoot_time_s == pytest.approx(1.05)
    assert m.peak_force_N == pytest.approx(max(ref.force[k] + amplitude, ref.force[k + 199]))
    assert m.overshoot_N == pytest.approx(amplitude)
    assert m.overshoot_pct == pytest.approx(amplitude / SHORT.force * 100)


def test_no_overshoot_below_the_target_or_after_the_touch_down_window():
    fn, flag, x, ref = _perfect()
    fn[_slide_index(SHORT, 1.0) : _slide_index(SHORT, 1.3)] *= 0.5  # lags the ramp
    fn[_slide_index(SHORT, 1.0 + TOUCHDOWN_WINDOW + 0.1)] += 40.0  # a spike after the window
    m = contact_metrics(fn, flag, x, ref.x, ref.force, SHORT, 1.0)
    assert m.overshoot_N == 0.0 and m.peak_force_N < SHORT.force


def test_settling_time_is_when_fn_enters_the_band_for_good():
    fn, flag, x, ref = _perfect()
    k = _slide_index(SHORT, 2.5)
    fn[:k] += 1.5 * FORCE_TOLERANCE  # outside the band until t = 2.5 s
    fn[k : k + 100] += 0.9 * FORCE_TOLERANCE  # inside, near its edge
    m = contact_metrics(fn, flag, x, ref.x, ref.force, SHORT, 1.0)
    assert m.settling_time_s == pytest.approx(2.5 - 1.0)
    fn[-1] += 2 * FORCE_TOLERANCE  # out of the band at the end: never settled
    m = contact_metrics(fn, flag, x, ref.x, ref.force, SHORT, 1.0)
    assert m.settling_time_s == math.inf
    assert m.to_dict()["settling_time_s"] is None
    assert ContactMetrics.from_dict(m.to_dict()).settling_time_s == math.inf


def test_rms_errors_are_those_of_b_to_c_only():
    fn, flag, x, ref = _perfect()
    j = _slide_index(SHORT, SHORT.t_slide_start)
    fn[j:] += 0.7  # a constant force error on B -> C
    fn[j - 10 : j] += 20.0  # and a large one before it, which the RMS must not see
    x[j:] += np.array([0.003, -0.004])  # 5 mm off the path on B -> C
    x[j - 1, 0] += 0.05  # 50 mm off just before B -> C (on [t1, t2): the max sees it)
    m = contact_metrics(fn, flag, x, ref.x, ref.force, SHORT, 1.0)
    assert m.rms_force_error_N == pytest.approx(0.7)
    assert m.rms_path_error_m == pytest.approx(0.005)
    assert m.max_path_error_m == pytest.approx(0.05)
    assert m.max_path_error_m == pytest.approx(max_position_error(x, SHORT, 1.0))


def test_a_rollout_that_never_touched_has_explicit_non_finite_metrics():
    ref = SHORT.reference()
    none = np.zeros(ref.n)
    m = contact_metrics(none, none > 0, ref.x, ref.x, ref.force, SHORT, None)
    assert m.t1 is None and m.loss_count == 0 and m.loss_fraction == 1.0
    assert math.isnan(m.peak_force_N) and math.isnan(m.overshoot_N)
    assert m.settling_time_s == math.inf and m.max_path_error_m == math.inf
    d = m.to_dict()
    json.dumps(d, allow_nan=False)  # strict JSON
    back = ContactMetrics.from_dict(d)
    assert back.settling_time_s == math.inf and math.isnan(back.peak_force_N)
    assert back.loss_count == 0 and back.t1 is None


def test_the_batch_is_the_rollouts_one_by_one():
    rows = []
    for t1, bump in ((1.0, 0.0), (1.2, 15.0), (None, 0.0)):
        fn, flag, x, ref = _perfect(t1=1.0 if t1 is None else t1)
        fn[_slide_index(SHORT, 1.3)] += bump
        flag[_slide_index(SHORT, 3.0)] = t1 is None
        rows.append((fn, flag, x, t1))
    fn, flag, x, t1 = (list(c) for c in zip(*rows, strict=True))
    batch = batch_contact_metrics(
        np.array(fn), np.array(flag), np.array(x), ref.x, ref.force, SHORT, t1
    )
    single = [
        contact_metrics(a, b, c, ref.x, ref.force, SHORT, d)
        for a, b, c, d in zip(fn, flag, x, t1, strict=True)
    ]
    assert [m.to_dict() for m in batch] == [m.to_dict() for m in single]
    assert batch[0].loss_count == 1 and batch[1].overshoot_N == pytest.approx(15.0)


def test_a_record_cut_short_is_measured_on_its_samples():
    fn, flag, x, ref = _perfect()
    k = _slide_index(SHORT, SHORT.t_slide_start + 1.0)
    flag[k - 10] = False
    m = contact_metrics(fn[:k], flag[:k], x[:k], ref.x[:k], ref.force[:k], SHORT, 1.0)
    assert m.loss_count == 1 and m.loss_fraction == pytest.approx(1 / 1000)


@pytest.mark.parametrize(
    ("fn", "flag", "x", "t1"),
    [
        (np.zeros(10), np.zeros(11, bool), np.zeros((10, 2)), [None]),
        (np.zeros(10), np.zeros(10, bool), np.zeros((10, 3)), [None]),
        (np.zeros(SHORT.n_steps + 1), np.zeros(SHORT.n_steps + 1, bool), None, [None]),
        (np.zeros(10), np.zeros(10, bool), np.zeros((10, 2)), [None, None]),
        (np.zeros(10), np.zeros(10, bool), np.zeros((10, 2)), [0.5]),  # t1 after the record
        (np.zeros(10), np.zeros(10, bool), np.zeros((10, 2)), [-0.5]),
    ],
)
def test_bad_shapes_are_refused_by_name(fn, flag, x, t1):
    x = np.zeros((len(fn), 2)) if x is None else x
    with pytest.raises(InvalidParameterError):
        batch_contact_metrics(fn[None], flag[None], x[None], 0.0, 0.0, SHORT, t1)


# -- real rollouts --------------------------------------------------------------------------
@pytest.fixture(scope="module")
def base():
    return simulate(WIDE, SHORT).metrics()


def test_frictional_sliding_raises_the_losses(base):
    rough = simulate(WIDE, SHORT.replace(friction=0.3)).metrics()
    assert base.loss_count == 0 and base.loss_fraction == 0.0  # measured: 0
    assert rough.loss_count > 100  # measured: 226 separations, 11 % of B -> C
    assert rough.loss_fraction > 0.05
    assert rough.rms_force_error_N > 10 * base.rms_force_error_N  # measured: 18.4 vs 0.57 N


def test_a_bouncing_contact_raises_the_losses(base):
    # A stiffer contact with a damping ratio of 0.1: the tip chatters on the wall.
    bouncy = simulate(WIDE, SHORT.replace(solref=(0.01, 0.1))).metrics()
    assert bouncy.loss_count > 100  # measured: 750
    assert bouncy.loss_fraction > 0.1  # measured: 0.25
    assert base.loss_count == 0


def test_an_impact_raises_the_overshoot(base):
    # The same gains and approach time from 0.4 m instead of 0.1 m: 4x the approach speed.
    fast = simulate(WIDE, SHORT.replace(approach=0.4)).metrics()
    assert fast.overshoot_N > 3 * base.overshoot_N  # measured: 33.8 vs 8.2 N
    assert fast.peak_force_N > 3 * base.peak_force_N
    assert fast.overshoot_pct == pytest.approx(fast.overshoot_N / SHORT.force * 100)


def test_a_soft_gain_raises_the_path_error(base):
    soft = simulate((5.0, 1.0, 0.0), SHORT).metrics()
    assert soft.rms_path_error_m > 50 * base.rms_path_error_m  # measured: 155 vs 1.6 mm
    assert soft.max_path_error_m > 50 * base.max_path_error_m
    assert base.rms_path_error_m < 0.005


def test_the_metrics_are_the_trajectory_s(base):
    tr = simulate(WIDE, SHORT)
    m = tr.metrics()
    assert m.max_path_error_m == tr.max_position_error()
    assert m.t1 == tr.t1
    w = tr.t >= SHORT.t_slide_start - 0.5 * SHORT.timestep
    e = tr.fn[w] - tr.f_d[w]
    assert m.rms_force_error_N == pytest.approx(float(np.sqrt(np.mean(e * e))), rel=1e-12)
    assert 0 < m.settling_time_s < SHORT.t_end  # measured: 0.072 s


@pytest.mark.parametrize("feedforward", ["gravity", "bias"])
def test_simulate_and_evaluate_records_agree(feedforward):
    s = SHORT.replace(friction=0.3)  # losses to count
    gains = np.array([WIDE, (3000.0, 5.0, 0.0)])
    _, records = evaluate(gains, s, feedforward=feedforward, records=2)
    for rec in records:
        a = simulate(rec.gains, s, feedforward=feedforward).metrics().to_dict()
        b = rec.metrics().to_dict()
        assert a["loss_count"] == b["loss_count"] > 100
        for key, value in a.items():
            assert b[key] == pytest.approx(value, rel=1e-9, abs=1e-12), key


def test_the_env_reports_the_same_metrics_at_the_episode_s_end():
    s = SHORT.replace(friction=0.3)
    env = gym.make(
        "Impedance2R-v0",
        scenario=s,
        action_mode="offset",
        fixed_gains=WIDE,
        max_episode_steps=episode_steps(s),
    )
    env.reset(seed=0)
    steps, info, done = 0, {}, False
    while not done:
        _, _, terminated, truncated, info = env.step(np.zeros(2))
        steps += 1
        done = terminated or truncated
        assert ("metrics" in info) == done
    env.close()
    expected = simulate(WIDE, s).metrics().to_dict()
    assert info["metrics"] == expected and expected["loss_count"] > 100


@pytest.mark.filterwarnings("ignore::controllers.exceptions.MuJoCoWarning")  # diverges on purpose
def test_a_diverged_rollout_has_no_metrics():
    tr = simulate(WIDE, SHORT.replace(solref=(0.002, 0.05)))  # measured: diverges
    assert tr.diverged
    with pytest.raises(SimulationDivergedError):
        tr.metrics()


def test_a_league_record_carries_its_best_point_s_metrics(tmp_path):
    from controllers.paper import GAIN_BOUNDS
    from envs import Task
    from experiments.league.jobs import Job, run_job

    task = Task("short", SHORT, GAIN_BOUNDS, "a short task (tests only)")
    record = run_job(Job("short", "random", 0, 8), task)
    expected = simulate(record["best_x"], SHORT).metrics().to_dict()
    assert record["best_metrics"].keys() == expected.keys()
    for key, value in expected.items():
        assert record["best_metrics"][key] == pytest.approx(value, rel=1e-9, abs=1e-12), key
