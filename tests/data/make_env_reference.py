"""Writes ``env_reference.json``: episodes of ``Impedance2R-v0`` from the env's own implementation
before issue 30 (commit f28df15, where the single env had its own code), which
``tests/test_core.py`` replays through ``envs.core``.

    git worktree add /tmp/base f28df15  # plus its compiled laws (controllers/native/lib*)
    cd /tmp/base && PYTHONPATH=/tmp/base python /path/to/tests/data/make_env_reference.py OUT

Only ideal arms: their figures reproduce to ~1e-12 on any CPU (docs/reproducibility.md).
"""

from __future__ import annotations

import json
import sys

import gymnasium as gym
import numpy as np

import envs  # noqa: F401

CASES = {
    "paper": {},
    "wide": {"task": "wide"},
    "wide-noise-limit": {
        "task": "wide",
        "reset_noise_scale": 0.01,
        "force_limit": 40.0,
        "force_limit_penalty": 1.0,
    },
    "paper-torque": {"action_mode": "torque"},
    "paper-offset": {"action_mode": "offset"},
    "wide-episode-window": {"task": "wide", "objective_window": "episode"},
    "randomized": {"task": "randomized"},
}
STEPS = 1300  # one episode of 1200 env steps and the start of the next


def episodes(kwargs: dict) -> dict:
    env = gym.make("Impedance2R-v0", **kwargs)
    rng = np.random.default_rng(5)
    obs, _ = env.reset(seed=11)
    returns, ret, lengths, length, metrics = [], 0.0, [], 0, None
    for _ in range(STEPS):
        action = (rng.uniform(-1, 1, env.action_space.shape) * 0.3).astype(np.float32)
        obs, reward, terminated, truncated, info = env.step(action)
        ret += reward
        length += 1
        if terminated or truncated:
            returns.append(ret)
            lengths.append(length)
            metrics = metrics or info.get("metrics")
            ret, length = 0.0, 0
            obs, _ = env.reset()
    return {
        "kwargs": kwargs,
        "returns": returns,
        "lengths": lengths,
        "partial_return": ret,
        "final_obs": obs.tolist(),
        "metrics": metrics,
    }


if __name__ == "__main__":
    record = {
        "made_by": "tests/data/make_env_reference.py at commit f28df15",
        "steps": STEPS,
        "cases": {name: episodes(kw) for name, kw in CASES.items()},
    }
    with open(sys.argv[1], "w") as f:
        json.dump(record, f, indent=1)
        f.write("\n")
