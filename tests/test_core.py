"""envs.core: the env's one implementation, against the previous one and MuJoCo's own functions.

``tests/test_vector_env.py`` shows that N = 64 gives the bits of 64 envs of N = 1; this file
shows that N = 1 is the env as it was (episodes recorded by the single env's own code before
issue 30, ``tests/data/env_reference.json``), that the compiled Jacobian is ``mj_jacSite``'s,
that the fast rollout call gives ``Batch.rollout``'s numbers, and that the plugin's kinematics
after a frame are a position pass's.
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
from controllers import native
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


def _fields(data: mujoco.MjData) -> dict[str, np.ndarray]:
    return {
        f: np.array(getattr(data, f))
        for f in dir(data)
        if not f.startswith("_")
        and isinstance(getattr(data, f, None), np.ndarray)
        and getattr(data, f).dtype.kind in "fiub"
    }


def test_the_plugin_s_kinematics_are_a_position_pass_s():
    """After a step the tip and Jacobian come from the plugin's mj_kinematics and mj_comPos at
    the frame's last state (laws.c's laws_advance): mj_jacSite's bits there, and the single
    env's ``data`` is what the batch's position pass would have left, field for field."""
    env = gym.make("Impedance2R-v0", task="realistic").unwrapped
    env.reset(seed=3)
    rng = np.random.default_rng(2)
    model, site = env.model, env.model.site("tip").id
    jac = np.zeros((3, model.nv))
    for step in range(700):  # into the contact phase
        env.step(rng.uniform(-1, 1, env.action_space.shape))
        core = env._core
        if step % 50:
            continue
        assert core.pos_pending[0]  # the batch skipped the pass: the plugin stamped the frame
        assert core.law_rows[0, native.S_KIN] == core.physics_step[0]
        data = mujoco.MjData(model)
        data.qpos[:] = env.data.qpos
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        mujoco.mj_jacSite(model, data, jac, None, site)
        np.testing.assert_array_equal(core.jac[0], jac[:2, :2])
        np.testing.assert_array_equal(core.tip[0], data.site_xpos[site, :2])
        shown = _fields(env.data)
        core.batch.forward(None, stage=mujoco.mjtStage.mjSTAGE_POS)  # the pass it skipped
        passed = mujoco.MjData(model)
        core.batch.get_data(0, passed)
        for name, value in _fields(passed).items():
            np.testing.assert_array_equal(shown[name], value, err_msg=name)
    assert np.any(env._core.contact_step >= 0)


def test_without_the_plugin_s_stamp_a_step_runs_the_position_pass():
    """A frame the plugin did not stamp (as after MuJoCo's own reset) takes the position pass:
    the same observations as the stamped frames."""
    stamped, unstamped = _core(4, task="wide"), _core(4, task="wide")
    ids = np.arange(4)
    for core in (stamped, unstamped):
        core.reset(ids, [0, 1, 2, 3], [None] * 4)
    unstamped.law_rows[:, native.U_FRAME] = 0  # the plugin computes nothing
    rng = np.random.default_rng(5)
    for _ in range(120):
        a = rng.uniform(-1, 1, (4, stamped.config.action_dim))
        stamped.step(ids, a)
        unstamped.step(ids, a)
        assert not unstamped.pos_pending.any() and stamped.pos_pending.all()
        np.testing.assert_array_equal(stamped.observations(), unstamped.observations())
    assert np.all(unstamped.law_rows[:, native.S_KIN] == 0)
