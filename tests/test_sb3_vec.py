"""envs.sb3.SB3VecEnv: SB3's VecEnv API over the native vector env, checked against SB3's own
DummyVecEnv of single envs (SB3's reference implementation of the VecEnv contract)."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3 import PPO
from stable_baselines3.common.env_checker import check_env
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor

import envs
from envs import Scenario
from envs.registration import ENV_ID
from envs.sb3 import SB3VecEnv

gym.register_envs(envs)

SHORT = Scenario(t_contact=0.3, t_push=0.2, t_slide=0.3, approach=0.05)
KWARGS = dict(scenario=SHORT, max_episode_steps=12)


def native(n: int, **kwargs) -> SB3VecEnv:
    return SB3VecEnv(
        gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", **kwargs)
    )


def same(a, b) -> bool:
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return np.array_equal(a, b)
    return type(a) is type(b) and a == b


@pytest.mark.parametrize("action_mode", ["gains", "torque"])
def test_same_as_dummy_vec_env_of_single_envs(action_mode):
    kwargs = {**KWARGS, "action_mode": action_mode}
    ours = native(3, **kwargs)
    ref = DummyVecEnv([lambda: gym.make(ENV_ID, **kwargs) for _ in range(3)])
    ours.seed(11)
    ref.seed(11)
    np.testing.assert_array_equal(ours.reset(), ref.reset())
    assert all(same(a, b) for a, b in zip(ours.reset_infos, ref.reset_infos, strict=True))
    rng = np.random.default_rng(0)
    done_seen = 0
    for _ in range(30):
        action = rng.uniform(-1, 1, (3, ours.action_space.shape[0])).astype(np.float32)
        obs, rew, done, infos = ours.step(action)
        r_obs, r_rew, r_done, r_infos = ref.step(action)
        np.testing.assert_array_equal(obs, r_obs)  # the next episode's first obs on done
        np.testing.assert_array_equal(rew, r_rew)
        assert rew.dtype == r_rew.dtype and done.dtype == r_done.dtype
        np.testing.assert_array_equal(done, r_done)
        for a, b in zip(infos, r_infos, strict=True):
            assert same(a, b), (a.keys() ^ b.keys(), a, b)
        done_seen += int(done.sum())
        assert all(same(a, b) for a, b in zip(ours.reset_infos, ref.reset_infos, strict=True))
    assert done_seen >= 6  # terminal_observation and TimeLimit.truncated compared twice per env
    ours.close()
    ref.close()


def test_vec_monitor_logs_episodes():
    venv = VecMonitor(native(2, **KWARGS))
    venv.seed(0)
    venv.reset()
    total = np.zeros(2)
    episodes = []
    for _ in range(12):
        _, rew, done, infos = venv.step(np.zeros((2, 3), np.float32))
        total += rew
        episodes += [info["episode"] for info in infos if "episode" in info]
    assert done.all() and len(episodes) == 2
    assert [e["l"] for e in episodes] == [12, 12]
    np.testing.assert_allclose([e["r"] for e in episodes], total, rtol=1e-6)
    venv.close()


def test_attributes_and_wrappers():
    venv = native(3, task="randomized", max_episode_steps=5)
    venv.seed(4)
    venv.reset()
    walls = venv.get_attr("scenario")
    assert len(walls) == 3 and len({w.wall_angle_deg for w in walls}) == 3
    assert venv.get_attr("episode_seed", indices=[2]) == [6]
    assert venv.render_mode is None and venv.has_attr("task") and not venv.has_attr("nope")
    assert venv.env_is_wrapped(Monitor) == [False] * 3
    with pytest.raises(AttributeError):
        venv.set_attr("scenario", None)
    venv.close()


def test_ppo_trains_on_the_native_vector_env():
    venv = VecMonitor(native(4, **KWARGS))
    model = PPO("MlpPolicy", venv, n_steps=16, batch_size=32, n_epochs=1, seed=0, device="cpu")
    before = [p.detach().clone() for p in model.policy.parameters()]
    model.learn(128)
    assert model.num_timesteps == 128
    assert any(not (p == q).all() for p, q in zip(model.policy.parameters(), before, strict=True))
    venv.close()


def test_sb3_check_env_passes_on_the_single_env_with_float32_actions():
    env = gym.make(ENV_ID, scenario=SHORT).unwrapped
    assert env.action_space.dtype == np.float32
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env, warn=True)
    messages = [str(w.message) for w in caught]
    assert not [m for m in messages if "float32" in m or "dtype" in m or "precision" in m], messages
    env.close()


def test_train_rl_num_envs_trains_checkpoints_and_resumes_on_the_native_vector_env(tmp_path):
    from experiments.rl import train as train_rl

    hp = tmp_path / "ppo.yml"
    hp.write_text(
        "default:\n  policy: MlpPolicy\n  normalize: true\n"
        "  env_kwargs: {objective_window: episode}\n"
        "  n_steps: 32\n  batch_size: 64\n  n_epochs: 1\n  policy_kwargs: {net_arch: [16, 16]}\n"
    )

    def args(steps: int, resume: bool = False):
        argv = [
            "--task", "paper", "--action-mode", "gains", "--algo", "ppo",
            "--timesteps", str(steps), "--seed", "3", "--out", str(tmp_path / "run"),
            "--eval-freq", "100000", "--eval-episodes", "1", "--hyperparams", str(hp),
            "--no-progress", "--num-envs", "4",
        ]  # fmt: skip
        return train_rl.build_parser().parse_args(argv + (["--resume"] if resume else []))

    run = train_rl.Run(args(256))
    run.setup()
    assert isinstance(run.venv.venv.venv, SB3VecEnv) and run.venv.num_envs == 4
    final = run.train()
    latest = tmp_path / "run" / "checkpoint" / "LATEST"
    assert final["timesteps"] == 256 and latest.exists()
    assert (tmp_path / "run" / "checkpoint" / latest.read_text().strip() / "model.zip").exists()
    assert (tmp_path / "run" / "monitor" / "vector.monitor.csv").exists()
    again = train_rl.Run(args(512, resume=True))
    again.setup()
    assert again.model.num_timesteps == 256
    assert again.train()["timesteps"] == 512
