"""envs.core: the env's one implementation, against the previous one and MuJoCo's own functions.

``tests/test_vector_env.py`` shows that N = 64 gives the bits of 64 envs of N = 1; this file
shows that N = 1 is the env as it was (episodes recorded by the single env's own code before
issue 30, ``tests/data/env_reference.json``), that the compiled Jacobian is ``mj_jacSite``'s and
that the fast rollout call gives ``Batch.rollout``'s numbers.
"""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import envs
from envs.core import EnvConfig, EnvCore
from envs.vector_env import env_arguments

gym.register_envs(envs)
REFERENCE = json.loads((Path(__file__).parent / "data" / "env_reference.json").read_text())


def _generator():
    """``tests/data/make_env_reference.py`` (not a package module): its ``episodes``."""
    path = Path(__file__).parent / "data" / "make_env_reference.py"
    spec = importlib.util.spec_from_file_location("make_env_reference", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("name", list(REFERENCE["cases"]))
def test_episodes_are_the_previous_implementation_s(name):
    """Ideal arms reproduce to ~1e-12 on any CPU: 1e-9 of the previous code's numbers."""
    want = REFERENCE["cases"][name]
    got = _generator().episodes(want["kwargs"])  # the recording's own episodes, run here
    assert REFERENCE["steps"] == _generator().STEPS
    assert got["lengths"] == want["lengths"]
    np.testing.assert_allclose(got["returns"], want["returns"], rtol=1e-9)
    np.testing.assert_allclose(got["partial_return"], want["partial_return"], rtol=1e-9)
    np.testing.assert_allclose(got["final_obs"], want["final_obs"], rtol=1e-9, atol=1e-12)


def _core(num_envs: int, **kwargs) -> EnvCore:
    scenario, arguments = env_arguments(kwargs)
    return EnvCore(EnvConfig.from_arguments(scenario, arguments), num_envs)


def test_the_compiled_jacobian_is_mj_jacsite():
    core = _core(16, task="wide")
    rng = np.random.default_rng(0)
    ids = np.arange(16)
    core.reset(ids, list(range(16)), [None] * 16)
    qpos = rng.uniform(-3, 3, (16, 2))
    for i in range(16):
        core.set_qpos_qvel(i, qpos[i], np.zeros(2))
    model = core.model
    data = mujoco.MjData(model)
    jac = np.zeros((3, model.nv))
    site = model.site("tip").id
    for i in range(16):
        data.qpos[:] = qpos[i]
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        mujoco.mj_jacSite(model, data, jac, None, site)
        np.testing.assert_array_equal(core.jac[i], jac[:2, :2])
        np.testing.assert_array_equal(core.tip[i], data.site_xpos[site, :2])


def test_the_fast_rollout_call_is_batch_rollout_s():
    """Every env stepping takes the direct call, a subset Batch.rollout: the same numbers."""
    short = envs.get_task("realistic").scenario.replace(
        t_contact=0.3, t_push=0.2, t_slide=0.3, approach=0.05
    )
    fast, public = (_core(2, task="realistic", scenario=short) for _ in range(2))
    ids = np.arange(2)
    for core in (fast, public):
        core.reset(ids, [3, 4], [None, None])
    rng = np.random.default_rng(1)
    for _ in range(80):
        a = rng.uniform(-1, 1, (2, fast.config.action_dim))
        got = fast.step(ids, a)
        want = [public.step(np.array([i]), a[i : i + 1]) for i in ids]
        np.testing.assert_array_equal(got.reward, [w.reward[0] for w in want])
        np.testing.assert_array_equal(fast.observations(), public.observations())
    np.testing.assert_array_equal(fast.rec_fn, public.rec_fn)
    assert np.any(fast.contact_step >= 0)  # the wall was reached: the force terms ran


def test_a_step_s_outputs_are_its_own():
    """The frame's outputs live in buffers the next step reuses: a result is a copy."""
    core = _core(1, task="wide")
    ids = np.arange(1)
    core.reset(ids, [0], [None])
    first = core.step(ids, np.zeros((1, core.config.action_dim)))
    kept = first.terms["reward_position"].copy(), first.touched.copy()
    core.step(ids, np.ones((1, core.config.action_dim)))
    np.testing.assert_array_equal(first.terms["reward_position"], kept[0])
    np.testing.assert_array_equal(first.touched, kept[1])
