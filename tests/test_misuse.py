"""Misuse gets a clear error, never a silently wrong number (issue 29).

Each test failed before its fix: frame_skip and the time limit, a batch given to ``simulate``,
64-bit seeds, ``copy.deepcopy`` mid-episode, MuJoCo's warnings on stderr and in
``MUJOCO_LOG.TXT``, and one rule for the small types at every entry point (fuzzed last).
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import os
import pickle
import threading

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import envs
from controllers import native
from controllers.exceptions import Impedance2RError, InvalidParameterError, MuJoCoWarning
from controllers.laws import get_law, register
from controllers.validation import check_seed, check_threads
from envs import Scenario, evaluate, get_task, simulate, task_objective
from envs.health import quiet_mujoco
from envs.impedance2r_env import EnvironmentClosedError, Impedance2REnv
from envs.registration import ENV_ID, check_frame_skip
from envs.vector_env import Impedance2RVectorEnv

gym.register_envs(envs)

#: 0.8 s episodes (800 physics steps): cheap real calls.
SHORT = Scenario(t_contact=0.3, t_push=0.2, t_slide=0.3, approach=0.05)
#: The laws' normal draws (seed, control period, channel) -> bits. The draws are libm-free
#: (controllers/native/laws.c), so these hold on every CPU; a seed below 2**53 must keep its
#: noise bit for bit now that seeds take 64 bits.
PINNED_DRAWS = {
    (3, 17, 0): "-0x1.25c88dc1c7be1p+0",
    (3, 17, 1): "-0x1.45010392f3b5ep-2",
    (3, 5000, 2): "0x1.754147b8cbdc3p+0",
    (2**52 + 7, 17, 2): "0x1.2207015378b04p-3",
    (2**53 - 1, 11999, 0): "-0x1.4e80eaddf4f61p-3",
    (0, 0, 0): "0x1.c96051cd28382p-3",
}
#: The paper's law far stiffer than any box: diverges in a few periods (mjWARN_BADQACC).
STIFF = register(
    dataclasses.replace(
        get_law("impedance"),
        name="misuse_stiff_impedance",
        boxes={"wide": ((1e6, 1e7), (0.0, 1.0), (0.0, 1.0))},
        x0=(1e6, 0.0, 0.0),
    )
)
#: An undamped admittance corner of the ``wide`` box (m_a 0.1, b_a 0): MuJoCo reports it
#: unstable (mjWARN_BADQACC); its filter has no damping, so this is the law, not the step.
DIVERGING = [0.1, 0.0, 0.0, 1e4, 0.0]


# -- 1. frame_skip and the time limit ---------------------------------------------------------
@pytest.mark.parametrize("frame_skip", [5, 7, 20])
def test_episode_ends_at_t_end_for_any_accepted_frame_skip(frame_skip):
    steps_needed = -(-12000 // frame_skip)  # the step that reaches t_end (7: past it)
    env = gym.make(ENV_ID, frame_skip=frame_skip)
    assert env.spec.max_episode_steps == steps_needed
    env.reset(seed=0)
    steps, info = 0, {}
    truncated = False
    while not truncated:
        _, _, terminated, truncated, info = env.step(np.zeros(3))
        steps += 1
        assert not terminated
        assert ("metrics" in info) == truncated
    assert steps == steps_needed
    assert 12.0 - 1e-9 <= info["time"] < 12.0 + frame_skip * 1e-3
    assert info["metrics"] is not None
    env.close()


def test_frame_skip_off_the_control_grid_is_refused():
    scenario = SHORT.replace(control_period=0.002)  # 2 physics steps per control period
    with pytest.raises(InvalidParameterError, match=r"frame_skip=5.*\(2, 4, 6, \.\.\.") as err:
        gym.make(ENV_ID, scenario=scenario, frame_skip=5)
    assert "control period" in str(err.value)
    with pytest.raises(InvalidParameterError, match="frame_skip"):
        Impedance2RVectorEnv(2, scenario=scenario, frame_skip=3)
    for bad in (0, -1, True, 2.0, "10", np.float64(10)):
        with pytest.raises(InvalidParameterError, match="frame_skip"):
            Impedance2REnv(frame_skip=bad)


def test_vector_env_truncates_at_t_end_for_another_frame_skip():
    vec = gym.make_vec(
        ENV_ID, num_envs=2, vectorization_mode="vector_entry_point", scenario=SHORT, frame_skip=20
    )
    assert vec.unwrapped.max_episode_steps == 40
    vec.reset(seed=0)
    for k in range(40):
        _, _, terminated, truncated, info = vec.step(np.zeros((2, 3)))
        assert not terminated.any()
        assert truncated.all() == (k == 39)
    assert info["_metrics"].all() and info["time"] == pytest.approx([0.8, 0.8])
    vec.close()


# -- 2. simulate given a batch -----------------------------------------------------------------
def test_simulate_refuses_a_batch_and_points_to_evaluate():
    with pytest.raises(InvalidParameterError, match=r"shape \(2, 3\).*envs\.evaluate"):
        simulate([[25, 3, 0], [1, 1, 1]])
    with pytest.raises(InvalidParameterError, match=r"shape \(1, 3\)"):
        simulate(np.array([[25.0, 3.0, 0.0]]))
    # too few values: the allowed shape is simulate's one vector, not evaluate's batch
    with pytest.raises(
        InvalidParameterError, match=r"shape \(2,\).*one parameter vector of shape \(3,\)"
    ):
        simulate((25, 3))


# -- 3. seeds ----------------------------------------------------------------------------------
def test_seeds_below_2_53_keep_their_noise():
    for (seed, period, channel), bits in PINNED_DRAWS.items():
        assert native.normal(seed, period, channel).hex() == bits
        assert native.normal(np.uint64(seed), period, channel).hex() == bits
    task = get_task("realistic")
    a = simulate((700, 40, 0), task.scenario, seed=3).f_obj
    assert simulate((700, 40, 0), task.scenario, seed=np.uint64(3)).f_obj == a


def test_a_noisy_scenario_without_a_seed_says_why_it_needs_one():
    noisy = dataclasses.replace(SHORT, torque_noise=0.1)
    for call in (
        lambda: simulate((25, 3, 0), noisy),
        lambda: evaluate([(25, 3, 0)], noisy),
    ):
        with pytest.raises(InvalidParameterError, match=r"seed=None.*required: .*torque_noise"):
            call()
    assert np.isfinite(simulate((25, 3, 0), SHORT).f_obj)  # a noiseless one needs none


def test_every_64_bit_seed_is_its_own():
    assert native.normal(2**53, 5, 0) != native.normal(2**53 + 1, 5, 0)
    assert native.normal(2**64 - 1, 5, 0) != native.normal(0, 5, 0)
    assert native.normal(2**32, 5, 0) != native.normal(0, 5, 0)
    task = get_task("realistic")
    f = [
        float(evaluate([(700, 40, 0)], SHORT.replace(torque_noise=0.1), seed=s, threads=1)[0])
        for s in (2**53, 2**53 + 1, 2**64 - 1, 0)
    ]
    assert len(set(f)) == 4, f
    with pytest.raises(InvalidParameterError, match=r"seed=18446744073709551616.*2\*\*64"):
        evaluate([(700, 40, 0)], task.scenario, seed=2**64)


def test_one_seed_rule_everywhere():
    bad = (2**64, -1, np.int64(-1), 1.5, 2.0, True, np.bool_(True), "3", np.array(3), [3])
    env = Impedance2REnv(scenario=SHORT)
    vec = Impedance2RVectorEnv(2, scenario=SHORT, max_episode_steps=5)
    for seed in bad:
        for call in (
            lambda s: simulate((25, 3, 0), SHORT, seed=s),
            lambda s: evaluate([(25, 3, 0)], SHORT, seed=s),
            lambda s: env.reset(seed=s),
            lambda s: get_task("randomized").scenario_for(s),
            lambda s: task_objective("randomized", [(700, 40, 0)], seed=s),
        ):
            with pytest.raises(InvalidParameterError, match="seed"):
                call(seed)
        if not isinstance(seed, list):
            with pytest.raises(InvalidParameterError, match="seed"):
                vec.reset(seed=seed)
    with pytest.raises(InvalidParameterError, match=r"seed of env 1"):
        vec.reset(seed=[0, 2**64])
    with pytest.raises(InvalidParameterError, match=r"seed \+ 1 < 2\*\*64"):
        vec.reset(seed=2**64 - 1)  # env 1 would get 2**64
    vec.reset(seed=np.uint64(2**64 - 2))
    assert vec.get_attr("episode_seed") == (2**64 - 2, 2**64 - 1)
    env.reset(seed=np.uint64(2**63))
    env.close()
    vec.close()


def test_env_noise_follows_the_full_seed():
    scenario = get_task("realistic").scenario.replace(
        t_contact=0.3, t_push=0.2, t_slide=0.3, approach=0.05
    )
    vec = Impedance2RVectorEnv(2, task="realistic", scenario=scenario, max_episode_steps=20)
    vec.reset(seed=[2**53, 2**53 + 1])
    for _ in range(5):
        obs, *_ = vec.step(np.zeros((2, 3)))
    assert not np.array_equal(obs[0], obs[1])
    single = Impedance2REnv(task="realistic", scenario=scenario)
    single.reset(seed=2**53 + 1)
    for _ in range(5):
        one, *_ = single.step(np.zeros(3, np.float32))
    np.testing.assert_array_equal(one, obs[1])
    vec.close()


# -- 4. deepcopy and pickle mid-episode ----------------------------------------------------------
def _finish(env, action):
    total, steps = 0.0, 0
    while True:
        _, reward, terminated, truncated, info = env.step(action)
        total += reward
        steps += 1
        if terminated or truncated:
            return total, steps, info


# pickle keeps the state too: an unpickled env of gym.make continues (its wrappers' step count
# travels with it, so a fresh env under them would be stepped unreset and truncated early)
COPIES = {"deepcopy": copy.deepcopy, "pickle": lambda env: pickle.loads(pickle.dumps(env))}


@pytest.mark.parametrize("how", COPIES)
def test_a_copy_mid_episode_continues_identically(how):
    env = gym.make(ENV_ID, task="realistic")
    env.reset(seed=4)
    action = np.array([0.3, -0.2, -1.0], np.float32)
    for _ in range(450):
        env.step(action)
    twin = COPIES[how](env)
    assert twin.unwrapped.data.time == env.unwrapped.data.time
    a, b = _finish(env, action), _finish(twin, action)
    assert a[0] == b[0] and a[1] == b[1] == 750
    assert a[2]["metrics"] == b[2]["metrics"]
    env.close()
    twin.close()


@pytest.mark.parametrize("how", COPIES)
def test_a_copy_of_the_vector_env_continues_identically(how):
    vec = Impedance2RVectorEnv(2, task="realistic", scenario=SHORT, max_episode_steps=60)
    vec.reset(seed=1)
    actions = np.full((2, 3), 0.1)
    for _ in range(30):
        vec.step(actions)
    twin = COPIES[how](vec)
    for _ in range(40):
        a, b = vec.step(actions), twin.step(actions)
        for x, y in zip(a[:4], b[:4], strict=True):
            np.testing.assert_array_equal(x, y)
    vec.close()
    twin.close()


# -- 5. MuJoCo's warnings ----------------------------------------------------------------------
def test_mujoco_warnings_become_one_python_warning(tmp_path, monkeypatch, capfd):
    monkeypatch.chdir(tmp_path)
    task = get_task("wide@admittance")
    with pytest.warns(MuJoCoWarning) as caught:
        f = evaluate([DIVERGING, DIVERGING], task.scenario, controller=task.controller, threads=1)
    assert np.all(np.isinf(f))
    assert len(caught) == 1
    assert "warned 2 times" in str(caught[0].message) and "in 2 of 2" in str(caught[0].message)
    assert caught[0].filename == __file__  # the user's line, not ours
    with pytest.warns(MuJoCoWarning, match="simulate: MuJoCo warned 1 time"):
        simulate(DIVERGING, task.scenario, controller=task.controller)
    assert not os.path.exists(tmp_path / "MUJOCO_LOG.TXT")
    assert "WARNING" not in capfd.readouterr().err


def test_quiet_mujoco_restores_the_users_log_config_nested_and_across_threads():
    saved = mujoco.MjLogConfig.get()
    try:
        user = mujoco.MjLogConfig.get()
        user.logto_console, user.logto_file, user.logfile = True, False, "mine.txt"
        user.set()
        with quiet_mujoco():
            inside = mujoco.MjLogConfig.get()
            assert not inside.logto_console and not inside.logto_file
            with quiet_mujoco():
                pass
            assert not mujoco.MjLogConfig.get().logto_console  # the inner exit keeps it off

        def enter_exit() -> None:
            for _ in range(2000):
                with quiet_mujoco():
                    assert not mujoco.MjLogConfig.get().logto_console

        threads = [threading.Thread(target=enter_exit) for _ in range(4)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        after = mujoco.MjLogConfig.get()
        assert (after.logto_console, after.logto_file, after.logfile) == (True, False, "mine.txt")
    finally:
        saved.set()


def test_env_steps_turn_mujoco_warnings_into_one_python_warning(tmp_path, monkeypatch, capfd):
    monkeypatch.chdir(tmp_path)
    # The paper's law far stiffer than any box (k = 1e7 N/m at a 1 kHz loop) runs away within
    # 20 ms: inside one env step of 200 physics steps MuJoCo itself warns (mjWARN_BADQACC)
    # before the env's own health check can end the episode.
    kwargs = dict(task="wide", controller=STIFF.name, frame_skip=200)
    vec = Impedance2RVectorEnv(4, **kwargs)
    vec.reset(seed=0)
    action = np.tile(np.array([1.0, -1.0, -1.0], np.float32), (4, 1))  # k = 1e7, b = i = 0
    with pytest.warns(MuJoCoWarning) as caught:
        _, _, terminated, _, _ = vec.step(action)
    assert terminated.all()
    assert len(caught) == 1 and "in 4 of 4 simulations" in str(caught[0].message)
    single = Impedance2REnv(**kwargs)
    single.reset(seed=0)
    with pytest.warns(MuJoCoWarning, match=r"Impedance2REnv.step: MuJoCo warned \d+ time"):
        assert single.step(action[0])[2]
    assert not os.path.exists(tmp_path / "MUJOCO_LOG.TXT")
    assert "WARNING" not in capfd.readouterr().err
    vec.close()


# -- 6. one rule for the small types ------------------------------------------------------------
def test_threads_one_rule():
    assert check_threads(np.int64(2)) == 2
    evaluate([(25, 3, 0)], SHORT, threads=np.int64(1))
    for bad in (1.5, "2", True, 0, -1, np.float64(2.0)):
        with pytest.raises(InvalidParameterError, match="threads"):
            evaluate([(25, 3, 0)], SHORT, threads=bad)
        with pytest.raises(InvalidParameterError, match="threads"):
            Impedance2RVectorEnv(1, scenario=SHORT, threads=bad)


def test_complex_and_bool_actions_are_refused_in_both_envs():
    env = Impedance2REnv(scenario=SHORT)
    env.reset(seed=0)
    vec = Impedance2RVectorEnv(2, scenario=SHORT, max_episode_steps=5)
    vec.reset(seed=0)
    for bad in (np.array([0.1 + 1j, 0, 0]), [0.1, 0, 1j], np.array([True, False, True])):
        with pytest.raises(InvalidParameterError, match="action"):
            env.step(bad)
        with pytest.raises(InvalidParameterError, match="actions"):
            vec.step(np.stack([bad, bad]))
    env.close()
    vec.close()


def test_task_objective_takes_a_name():
    gains = np.array([[25.0, 3.0, 0.0]])
    np.testing.assert_array_equal(
        task_objective("paper", gains, threads=1), task_objective(get_task("paper"), gains)
    )
    with pytest.raises(Impedance2RError, match="unknown task"):
        task_objective("nope", gains)
    with pytest.raises(Impedance2RError, match="unknown task"):
        task_objective(3, gains)


def test_closed_envs_raise_gymnasiums_closed_error():
    env = gym.make(ENV_ID, scenario=SHORT, render_mode="rgb_array", width=32, height=24)
    env.reset(seed=0)
    env.close()
    env.close()  # a second close does nothing, as Gymnasium's
    for call in (lambda: env.reset(seed=0), lambda: env.step(np.zeros(3)), env.render):
        with pytest.raises(EnvironmentClosedError, match="after close"):
            call()
    assert issubclass(EnvironmentClosedError, gym.error.ClosedEnvironmentError)
    vec = Impedance2RVectorEnv(2, scenario=SHORT, max_episode_steps=5)
    vec.reset(seed=0)
    vec.close()
    for call in (lambda: vec.reset(seed=0), lambda: vec.step(np.zeros((2, 3)))):
        with pytest.raises(EnvironmentClosedError):
            call()


@pytest.mark.parametrize(
    ("make", "field"),
    [
        (lambda: Impedance2REnv(scenario=SHORT, camera_name=None, camera_id=1.5), "camera_id"),
        (lambda: Impedance2REnv(scenario=SHORT, camera_name=3), "camera_name"),
        (lambda: Impedance2REnv(scenario={"bad": 1}), "scenario"),
        (lambda: Impedance2REnv(scenario=SHORT, force_limit=True), "force_limit"),
        (lambda: Impedance2REnv(scenario=SHORT, max_offset=1j), "max_offset"),
        (lambda: Impedance2REnv(scenario=SHORT, overlays="no"), "overlays"),
        (lambda: Impedance2REnv(scenario=SHORT, terminate_on_force_limit=1), "terminate_on"),
        (lambda: Impedance2REnv(scenario=SHORT, xml_file=3), "xml_file"),
        (lambda: Impedance2RVectorEnv(2, scenario=SHORT, render_envs=[1.5]), r"render_envs\[0\]"),
        (lambda: Impedance2RVectorEnv(2, scenario=SHORT, render_envs="01"), "render_envs"),
        (lambda: Impedance2RVectorEnv(2, scenario=SHORT, max_episode_steps=2.5), "max_episode"),
        (lambda: Impedance2RVectorEnv(np.float64(2), scenario=SHORT), "num_envs"),
        (lambda: Impedance2RVectorEnv(2, scenario=SHORT).reset(options=[1]), "options"),
        (lambda: Impedance2RVectorEnv(2, scenario=SHORT).set_state(3), "state"),
        (lambda: simulate((25, 3, 0), SHORT, python_controller="yes"), "python_controller"),
        (lambda: simulate((25, 3, 0), SHORT, python_controller=True, model=3), "model"),
        (lambda: evaluate([(25, 3, 0)], SHORT, records=1.0), "records"),
    ],
)
def test_arguments_no_item_names_get_clear_errors(make, field):
    with pytest.raises(InvalidParameterError, match=field):
        make()


@pytest.mark.parametrize(
    ("make", "why"),
    [
        (lambda: Impedance2REnv(task="realistic", split="ood"), "task 'realistic' has one wall"),
        (lambda: Impedance2RVectorEnv(2, task="paper", split="test"), "task 'paper' has one"),
        (
            lambda: Impedance2REnv(task="randomized", scenario=SHORT, split="test"),
            "an explicit scenario is one wall",
        ),
    ],
)
def test_a_split_where_there_is_one_wall_is_refused_not_ignored(make, why):
    with pytest.raises(InvalidParameterError, match=f"split.*{why}"):
        make()


def test_the_default_split_works_on_every_task_and_a_randomized_split_draws():
    for task in ("paper", "realistic", "randomized"):
        Impedance2REnv(task=task, split="train").close()
    env = Impedance2REnv(task="randomized", split="ood")
    env.reset(seed=4)
    assert env.scenario == env.task.scenario_for(4, "ood") != env.task.scenario_for(4, "train")
    env.close()


def test_autoreset_mode_next_step_is_taken_and_the_others_are_refused():
    from gymnasium.vector import AutoresetMode

    make = functools.partial(
        gym.make_vec, ENV_ID, num_envs=2, vectorization_mode="vector_entry_point", scenario=SHORT
    )
    for ok in (AutoresetMode.NEXT_STEP, "NextStep"):
        vec = make(autoreset_mode=ok)
        assert vec.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP
        vec.close()
    for bad in (AutoresetMode.SAME_STEP, AutoresetMode.DISABLED, "same", 1):
        with pytest.raises(
            InvalidParameterError, match=r"autoreset_mode.*vectorization_mode='sync'"
        ):
            make(autoreset_mode=bad)


def test_step_before_reset_is_gymnasiums_reset_needed_under_our_root():
    vec = Impedance2RVectorEnv(2, scenario=SHORT)
    with pytest.raises(gym.error.ResetNeeded) as err:
        vec.step(np.zeros((2, 3)))
    assert isinstance(err.value, Impedance2RError)
    vec.close()


# -- 7. fuzz: a valid result or one of our errors, never a raw one -------------------------------
SMALL = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(2**70), 2**70),
    st.floats(allow_nan=True, allow_infinity=True),
    st.complex_numbers(max_magnitude=10),
    st.text(max_size=3),
    st.sampled_from([np.int64(-3), np.uint64(2**64 - 1), np.int32(4), np.float32(2.0)]),
    st.sampled_from([np.array(3), np.array([1, 2]), [1], (), {}, object()]),
)


def _valid_int(value, low, high=None):
    ok = isinstance(value, int | np.integer) and not isinstance(value, bool | np.bool_)
    return ok and value >= low and (high is None or value < high)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(value=SMALL)
def test_fuzz_small_arguments(value):
    for check, low, high in ((check_seed, 0, 2**64), (check_threads, 1, None)):
        try:
            got = check(value)
        except Impedance2RError:
            assert not _valid_int(value, low, high) and value is not None
        else:
            assert value is None or (_valid_int(value, low, high) and got == int(value))
    try:
        check_frame_skip(value, SHORT)
    except Impedance2RError:
        pass
    else:
        assert _valid_int(value, 1)
    try:  # the real entry point too (0.8 s of physics)
        f = evaluate([(25, 3, 0)], SHORT, threads=value, seed=value)
    except Impedance2RError:
        assert not (value is None or (_valid_int(value, 1, 2**64)))
    else:
        assert value is None or _valid_int(value, 1, 2**64)
        assert f.shape == (1,)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    gains=st.one_of(
        st.lists(st.one_of(st.floats(0, 30), st.integers(0, 30), st.booleans()), max_size=4),
        st.lists(st.lists(st.floats(-1, 30), min_size=3, max_size=3), max_size=2),
        st.sampled_from([np.zeros((2, 2)), np.array([1 + 1j, 2, 3]), "25,3,0", None]),
    ),
    seed=SMALL,
)
def test_fuzz_simulate_and_env_reset(gains, seed):
    scenario = SHORT.replace(torque_noise=0.1)  # the seed is required and matters
    try:
        tr = simulate(gains, scenario, seed=seed)
    except Impedance2RError:
        pass
    else:
        assert np.ndim(gains) == 1 and len(gains) == 3 and _valid_int(seed, 0, 2**64)
        assert not any(isinstance(g, bool) for g in gains) and min(gains) >= 0
        assert np.isfinite(tr.f_obj) or tr.f_obj == np.inf
    env = _FUZZ_ENV
    try:
        env.reset(seed=seed)
    except Impedance2RError:
        assert seed is not None and not _valid_int(seed, 0, 2**64)
    try:
        env.step(np.asarray(gains, dtype=object) if isinstance(gains, list) else gains)
    except Impedance2RError:
        pass
    else:
        assert np.shape(gains) == (3,) and not any(isinstance(g, bool) for g in gains)


_FUZZ_ENV = Impedance2REnv(scenario=SHORT)
