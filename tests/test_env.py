"""Impedance2R-v0: registration, Gymnasium conformance, the return = -f_obj identity, modes."""

from __future__ import annotations

import inspect
import math
import os
import pickle
import re
import subprocess
import sys
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.envs.mujoco import MujocoEnv
from gymnasium.utils.env_checker import check_env
from gymnasium.utils.passive_env_checker import env_render_passive_checker

import envs
from controllers import PAPER_INITIAL, PAPER_OPTIMUM, ImpedanceGains
from controllers.exceptions import InvalidParameterError, UnknownNameError
from envs import Scenario, simulate
from envs.impedance2r_env import (
    OBSERVATION_NAMES,
    Impedance2REnv,
    action_to_gains,
    gains_to_action,
)
from envs.registration import ENV_ID, episode_steps

gym.register_envs(envs)

#: check_env warnings we accept, and why: the observation table is unbounded by design (as in
#: every Gymnasium MuJoCo env: velocities and forces have no hard limit).
ALLOWED_WARNINGS = (
    "A Box observation space minimum value is -infinity",
    "A Box observation space maximum value is infinity",
)


def run_episode(env: gym.Env, action: np.ndarray, seed: int = 0) -> tuple[float, list[dict]]:
    """Steps a constant action to the end of the scenario; returns the return and the infos."""
    env.reset(seed=seed)
    total, infos = 0.0, []
    for _ in range(env.unwrapped.episode_steps):  # the raw env never truncates by itself
        _, reward, terminated, truncated, info = env.step(action)
        total += reward
        infos.append(info)
        if terminated or truncated:
            break
    return total, infos


@pytest.fixture(scope="module")
def f_obj_optimum() -> float:
    return simulate(PAPER_OPTIMUM).f_obj


# -- registration ---------------------------------------------------------------------------------
def test_registered_with_whole_episode_time_limit():
    env = gym.make(ENV_ID)
    assert env.spec.max_episode_steps == episode_steps() == 1200
    assert env.unwrapped.episode_steps == 1200
    assert env.unwrapped.metadata["render_fps"] == round(1.0 / env.unwrapped.dt) == 100
    env.close()


def test_module_prefixed_id_needs_no_prior_import():
    code = (
        "import sys, gymnasium as gym\n"
        "assert 'envs' not in sys.modules\n"
        "env = gym.make('envs:Impedance2R-v0')\n"
        "obs, _ = env.reset(seed=0)\n"
        "print(obs.shape, env.spec.max_episode_steps)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["(20,)", "1200"]


def test_async_vector_env_steps_and_resets():
    vec = gym.make_vec("envs:Impedance2R-v0", num_envs=2, vectorization_mode="async")
    try:
        obs, _ = vec.reset(seed=[1, 2])
        assert obs.shape == (2, len(OBSERVATION_NAMES))
        for _ in range(3):
            obs, reward, terminated, truncated, _info = vec.step(vec.action_space.sample())
        assert obs.shape == (2, len(OBSERVATION_NAMES)) and reward.shape == (2,)
        assert not terminated.any() and not truncated.any()
        obs2, _ = vec.reset(seed=[1, 2])
        assert np.all(obs2[:, 14] == 0.0)  # time back to 0
    finally:
        vec.close()


def test_is_a_gymnasium_mujoco_env():
    env = gym.make(ENV_ID)
    assert isinstance(env.unwrapped, MujocoEnv)
    u = env.unwrapped
    assert u.dt == u.model.opt.timestep * u.frame_skip == 0.01
    np.testing.assert_array_equal(u.init_qpos, Scenario().initial_qpos())
    env.close()


def test_human_mode_is_native_and_lazy():
    env = gym.make(ENV_ID, render_mode="human")  # no HumanRendering wrapper around it
    assert env.unwrapped.render_mode == "human" and env.render_mode == "human"
    assert env.unwrapped.mujoco_renderer.viewer is None  # no window before the first frame
    env.close()


def test_human_mode_without_a_display_raises_a_clear_error_and_the_process_lives():
    # Gymnasium's own MuJoCo envs abort the interpreter in glfw here; a checker or a script
    # that tries every render mode must get an exception it can catch.
    code = (
        "import gymnasium as gym, envs\n"
        "gym.register_envs(envs)\n"
        "env = gym.make('Impedance2R-v0', render_mode='human')\n"
        "try:\n"
        "    env.reset(seed=0)\n"
        "except RuntimeError as e:\n"
        "    print('caught:', e)\n"
        "print('alive')\n"
    )
    clean = {k: v for k, v in os.environ.items() if "DISPLAY" not in k}
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=clean, timeout=120
    )
    assert out.returncode == 0, out.stderr
    assert "caught: render_mode='human' needs a display" in out.stdout
    assert out.stdout.rstrip().endswith("alive")


def test_pickles_its_arguments_and_state():
    env = Impedance2REnv(action_mode="offset", max_offset=0.02, frame_skip=5)
    clone = pickle.loads(pickle.dumps(env))
    assert clone.action_mode == "offset" and clone.max_offset == 0.02 and clone.frame_skip == 5
    a = np.array([0.3, -0.2])
    env.reset(seed=3)
    clone.reset(seed=3)
    np.testing.assert_array_equal(env.step(a)[0], clone.step(a)[0])


# -- Gymnasium conformance -----------------------------------------------------------------------
@pytest.mark.parametrize(
    "kwargs",
    [{}, {"action_mode": "offset"}, {"action_mode": "torque", "reset_noise_scale": 0.01}],
)
def test_check_env_passes_with_only_allowed_warnings(kwargs):
    env = gym.make(ENV_ID, **kwargs).unwrapped  # with a spec, so render modes are checked too
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        # check_env's render check makes an env in every declared mode and resets it, and a
        # "human" reset opens a window (no display here): the offscreen modes are checked below,
        # exactly as check_env does.
        check_env(env, skip_render_check=True)
        for mode in env.metadata["render_modes"]:
            if mode == "human":
                continue
            new_env = env.spec.make(render_mode=mode)
            new_env.reset()
            env_render_passive_checker(new_env)
            new_env.close()
    unexpected = [
        str(w.message) for w in caught if not any(a in str(w.message) for a in ALLOWED_WARNINGS)
    ]
    assert not unexpected


@pytest.mark.parametrize("noise", [0.0, 0.01])
def test_check_mujoco_reset_state(noise):
    from gymnasium.envs.mujoco.utils import check_mujoco_reset_state

    env = Impedance2REnv(reset_noise_scale=noise)
    check_mujoco_reset_state(env)


# -- reward = -f_obj -----------------------------------------------------------------------------
def test_constant_gains_episode_returns_minus_f_obj(f_obj_optimum):
    env = gym.make(ENV_ID)
    total, infos = run_episode(env, gains_to_action(PAPER_OPTIMUM))
    assert len(infos) == 1200 and not infos[-1]["diverged"]
    assert math.isclose(total, -f_obj_optimum, rel_tol=1e-9)
    np.testing.assert_allclose(infos[-1]["gains"], PAPER_OPTIMUM.as_array(), rtol=1e-12)
    env.close()


def test_reward_terms_sum_exactly_to_reward():
    env = Impedance2REnv()
    env.reset(seed=0)
    a = gains_to_action(PAPER_INITIAL)
    for _ in range(700):
        _, reward, *_, info = env.step(a)
        assert reward == (
            info["reward_position"]
            + info["reward_force"]
            + info["reward_force_limit"]
            + info["reward_divergence"]
        )
    assert info["in_window"] and reward < 0
    assert set(info) >= {"fn", "f_d", "gains", "phase", "time", "diverged", "reason"}


@pytest.mark.parametrize(
    ("scenario", "gains", "frame_skip", "feedforward"),
    [
        (Scenario(), PAPER_INITIAL, 7, "gravity"),  # 12000 / 7: a partial last env step
        (Scenario(force_filter_hz=20.0), PAPER_OPTIMUM, 10, "bias"),
        (Scenario(position_weight=1e4), PAPER_INITIAL, 10, "gravity"),
    ],
)
def test_return_matches_f_obj_for_other_settings(scenario, gains, frame_skip, feedforward):
    env = gym.make(
        ENV_ID,
        scenario=scenario,
        frame_skip=frame_skip,
        feedforward=feedforward,
        max_episode_steps=episode_steps(scenario, frame_skip),
    )
    total, infos = run_episode(env, gains_to_action(gains))
    assert len(infos) == math.ceil(12000 / frame_skip)
    f_obj = simulate(gains, scenario, feedforward=feedforward).f_obj
    assert math.isclose(total, -f_obj, rel_tol=1e-9)


def test_offset_mode_with_zero_offset_is_the_fixed_gain_episode(f_obj_optimum):
    env = Impedance2REnv(action_mode="offset")
    total, _ = run_episode(env, np.zeros(2))
    assert math.isclose(total, -f_obj_optimum, rel_tol=1e-9)


def test_offset_and_torque_modes_act():
    for mode, n in (("offset", 2), ("torque", 2)):
        env = Impedance2REnv(action_mode=mode)
        assert env.action_space.shape == (n,)
        env.reset(seed=0)
        base = env.step(np.zeros(n))[0]
        env.reset(seed=0)
        moved = env.step(np.full(n, 0.5))[0]
        assert np.all(np.isfinite(moved)) and not np.array_equal(base, moved)


def test_gain_mapping_helpers():
    np.testing.assert_allclose(action_to_gains([-1, -1, -1]), [0, 0, 0])
    np.testing.assert_allclose(action_to_gains([1, 1, 1]), [30, 5, 5])
    np.testing.assert_allclose(action_to_gains([0, 0, 0]), [15, 2.5, 2.5])
    g = ImpedanceGains(12.0, 1.0, 4.0)
    np.testing.assert_allclose(action_to_gains(gains_to_action(g)), g.as_array(), rtol=1e-15)
    assert gains_to_action(g).dtype == np.float64
    with pytest.raises(InvalidParameterError):
        gains_to_action((31.0, 1.0, 1.0))
    with pytest.raises(InvalidParameterError):
        action_to_gains([0.0, np.nan, 0.0])


# -- determinism and resets -----------------------------------------------------------------------
def test_same_seed_and_actions_give_identical_rollouts():
    def rollout(seed: int) -> tuple[np.ndarray, np.ndarray]:
        env = Impedance2REnv(reset_noise_scale=0.01)
        env.action_space.seed(seed)
        obs, _ = env.reset(seed=seed)
        observations, rewards = [obs], []
        for _ in range(150):
            obs, reward, *_ = env.step(env.action_space.sample())
            observations.append(obs)
            rewards.append(reward)
        return np.array(observations), np.array(rewards)

    o1, r1 = rollout(5)
    o2, r2 = rollout(5)
    o3, _ = rollout(6)
    np.testing.assert_array_equal(o1, o2)
    np.testing.assert_array_equal(r1, r2)
    assert not np.array_equal(o1[0], o3[0])


def test_no_constant_observation_and_reset_really_resets():
    env = Impedance2REnv()
    first, _ = env.reset(seed=0)
    a = gains_to_action(PAPER_OPTIMUM)
    history = [first]
    for _ in range(env.episode_steps):
        history.append(env.step(a)[0])
    spread = np.ptp(np.array(history), axis=0)
    constant = [name for name, s in zip(OBSERVATION_NAMES, spread, strict=True) if s == 0]
    assert not constant
    assert env.physics_step == 12000 and np.any(env.integral != 0)

    again, info = env.reset(seed=0)
    np.testing.assert_array_equal(again, first)
    assert env.physics_step == 0 and env.data.time == 0.0 and not info["in_window"]
    assert np.all(env.integral == 0.0) and np.all(env.data.act == 0.0)
    assert all(w.number == 0 for w in env.data.warning)
    # The first step after a reset repeats the first step of the first episode exactly.
    env2 = Impedance2REnv()
    env2.reset(seed=0)
    np.testing.assert_array_equal(env.step(a)[0], env2.step(a)[0])


def test_env_never_truncates_itself():
    env = Impedance2REnv(frame_skip=100)
    env.reset(seed=0)
    for _ in range(env.episode_steps):
        *_, truncated, _ = env.step(np.zeros(3))
        assert not truncated
    obs, reward, _terminated, truncated, _ = env.step(np.zeros(3))  # past t_end: held reference
    assert reward == 0.0 and not truncated and np.all(np.isfinite(obs))


# -- bad actions, termination, options ---------------------------------------------------------
@pytest.mark.parametrize("bad", [[np.nan, 0, 0], [0, np.inf, 0], [0, 0, -np.inf]])
def test_non_finite_actions_raise(bad):
    env = Impedance2REnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array(bad))


def test_wrong_shape_raises_and_out_of_range_is_clipped():
    env = Impedance2REnv()
    env.reset(seed=0)
    with pytest.raises(ValueError):
        env.step(np.zeros(2))
    clipped = env.step(np.array([5.0, 2.0, 1.5]))[0]
    np.testing.assert_array_equal(env.gains, [30.0, 5.0, 5.0])
    env.reset(seed=0)
    np.testing.assert_array_equal(clipped, env.step(np.ones(3))[0])


def test_divergence_terminates_with_reason():
    env = Impedance2REnv(divergence_penalty=10.0)
    env.reset(seed=0)
    env.set_state(env.data.qpos.copy(), np.array([500.0, 0.0]))
    _, reward, terminated, _, info = env.step(np.zeros(3))
    assert terminated and info["diverged"] and "joint speed" in info["reason"]
    assert reward == -10.0 == info["reward_divergence"]


def test_force_limit_penalty_and_termination():
    env = Impedance2REnv(force_limit=30.0, force_limit_penalty=2.0, terminate_on_force_limit=True)
    _total, infos = run_episode(env, gains_to_action(PAPER_OPTIMUM))
    last = infos[-1]
    assert last["force_limit_exceeded"] and last["reward_force_limit"] < 0
    assert 5.0 < last["time"] < 7.0  # on the ramp to 50 N
    assert not any(i["force_limit_exceeded"] for i in infos[:-1])


def test_episode_window_scores_the_approach():
    env = Impedance2REnv(objective_window="episode")
    env.reset(seed=0)
    _, reward, *_, info = env.step(gains_to_action(PAPER_OPTIMUM))
    assert reward < 0 and info["reward_force"] == 0.0  # F_d = Fn = 0 before contact
    paper = Impedance2REnv()
    paper.reset(seed=0)
    assert paper.step(gains_to_action(PAPER_OPTIMUM))[1] == 0.0


@pytest.mark.parametrize(
    ("kwargs", "error"),
    [
        ({"action_mode": "velocity"}, UnknownNameError),
        ({"feedforward": "none"}, UnknownNameError),
        ({"frame_skip": 0}, InvalidParameterError),
        ({"max_offset": -0.1}, InvalidParameterError),
        ({"reset_noise_scale": math.nan}, InvalidParameterError),
        ({"render_mode": "ansi"}, UnknownNameError),
        ({"scenario": {"force": -1.0}}, InvalidParameterError),
    ],
)
def test_bad_arguments_raise(kwargs, error):
    with pytest.raises(error):
        Impedance2REnv(**kwargs)


@pytest.mark.parametrize("mode", ["gains", "torque"])
def test_fixed_gains_outside_offset_mode_are_refused_not_ignored(mode):
    """They were silently unused: the gains mode takes its gains from the action."""
    with pytest.raises(InvalidParameterError, match=r"fixed_gains.*offset mode"):
        Impedance2REnv(action_mode=mode, fixed_gains=(20.0, 2.0, 0.5))
    with pytest.raises(InvalidParameterError, match="fixed_gains"):
        gym.make_vec(ENV_ID, 2, vectorization_mode="vector_entry_point", action_mode=mode,
                     fixed_gains=(20.0, 2.0, 0.5))  # fmt: skip
    Impedance2REnv(action_mode="offset", fixed_gains=(20.0, 2.0, 0.5)).close()


def test_reset_options_and_scenario_dict():
    env = Impedance2REnv(scenario={"force": 30.0})
    assert env.scenario.force == 30.0
    env.reset(options={})
    with pytest.raises(ValueError):
        env.reset(options={"qpos": [0, 0]})


def test_the_arguments_table_lists_every_constructor_argument():
    wanted = set(inspect.signature(Impedance2REnv.__init__).parameters) - {"self"}
    page = (Path(__file__).parents[1] / "docs" / "env.md").read_text()
    table = page.split("### Arguments", 1)[1].split("####", 1)[0]
    listed = {n for row in re.findall(r"^\| `([^`]+)`(?:, `([^`]+)`)?", table, re.M) for n in row}
    assert wanted == listed - {""}
