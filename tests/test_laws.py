"""controllers.laws: the registry, boxes, schedules, and a new law as one module + one entry."""

import gymnasium as gym
import numpy as np
import pytest

from controllers import InvalidParameterError, UnknownNameError
from controllers.laws import LAWS, Law, get_law, register
from envs import Scenario, evaluate, get_task, simulate
from envs.impedance2r_env import gains_to_action
from envs.tasks import task_objective

SHORT = {"t_contact": 1.0, "t_push": 0.5, "t_slide": 1.5, "approach": 0.1, "c_above": 0.0}


def _toy_force(ctx):
    """The paper's law written in Python: F = k e + b de + i int e + F_d n."""
    k, b, i = ctx.params.T
    e = ctx.x_d - ctx.x
    integral = ctx.state[:, 0:2]
    force = k[:, None] * e + b[:, None] * (ctx.xdot_d - ctx.xdot) + i[:, None] * integral
    ctx.state[:, 0:2] = integral + e * ctx.tc
    return force + ctx.f_d[:, None] * ctx.normal


@pytest.fixture
def toy():
    law = Law(
        name="toy",
        param_names=("k", "b", "i"),
        param_units=("N/m", "N s/m", "N/(m s)"),
        boxes={"wide": ((10.0, 3000.0), (0.0, 200.0), (0.0, 500.0))},
        box_sources=("test", "test", "test"),
        x0=(25.0, 3.0, 0.0),
        citation="the paper's law, in Python",
        python_force=_toy_force,
    )
    register(law)
    yield law
    del LAWS["toy"]


def test_a_python_law_runs_everywhere_as_the_native_one(toy):
    """simulate, evaluate, the task objective (the league's) and the env, without touching
    any of them: the toy is the paper's law, so every path gives the native law's numbers."""
    s = Scenario(**SHORT, position_weight=1e4)
    gains = np.array([[683.0, 52.16, 10.0], [300.0, 20.0, 0.0]])
    native = evaluate(gains, s)
    np.testing.assert_allclose(evaluate(gains, s, controller="toy"), native, rtol=1e-12)
    assert simulate(gains[0], s, controller="toy").f_obj == pytest.approx(native[0], rel=1e-12)
    task = get_task("wide", controller="toy")
    assert task.law is toy and task.name == "wide@toy"
    short_task = get_task("wide@toy")
    assert short_task.controller == "toy"
    full = task_objective(task, gains[:1])
    assert full[0] == pytest.approx(task_objective(get_task("wide"), gains[:1])[0], rel=1e-12)
    env = gym.make(
        "Impedance2R-v0",
        task="wide",
        controller="toy",
        scenario=s,
        max_episode_steps=s.n_steps // 10,
    )
    env.reset(seed=0)
    action = gains_to_action(gains[0], task.bounds)
    total, done = 0.0, False
    while not done:
        _, r, term, trunc, info = env.step(action)
        total, done = total + r, term or trunc
    np.testing.assert_allclose(info["gains"], gains[0], rtol=1e-12)
    assert total == pytest.approx(-evaluate(info["gains"], s)[0], rel=1e-9)


def test_registry_names_and_boxes():
    assert set(LAWS) >= {"impedance", "wall_impedance", "force_impedance", "admittance"}
    phased = get_law("admittance.phased")
    assert phased.dim == 15 and phased.full_name == "admittance.phased"
    assert phased.param_names[5] == "m_a_push" and phased.box("wide")[5] == (0.1, 20.0)
    with pytest.raises(UnknownNameError, match="controller"):
        get_law("pid")
    with pytest.raises(InvalidParameterError, match="paper"):
        get_task("paper", controller="admittance")  # no paper box for the new laws
    for law in LAWS.values():
        for family, box in law.boxes.items():
            assert len(box) == law.dim, family
            assert all(lo < hi for lo, hi in box), law.name
            lo, hi = np.array(box).T
            assert np.all((lo <= law.x0) & (law.x0 <= hi)), law.name  # x0 inside its box
        assert len(law.box_sources) == law.dim


def test_a_law_needs_exactly_one_implementation():
    kw = {
        "name": "bad",
        "param_names": ("k",),
        "param_units": ("N/m",),
        "boxes": {},
        "box_sources": ("",),
        "x0": (1.0,),
        "citation": "",
    }
    with pytest.raises(ValueError, match="exactly one"):
        Law(**kw)
    with pytest.raises(ValueError, match="exactly one"):
        Law(**kw, native_id=0, python_force=_toy_force)


@pytest.mark.slow
def test_a_python_law_trains_through_train_rl(toy, tmp_path):
    """train_rl takes the law through the env's arguments: the agent's action is its vector."""
    from experiments.rl import train as train_rl

    hp = tmp_path / "ppo.yml"
    hp.write_text(
        "default:\n  policy: MlpPolicy\n  normalize: false\n"
        "  env_kwargs: {controller: toy, objective_window: episode, max_episode_steps: 20}\n"
        "  n_steps: 20\n  batch_size: 20\n  n_epochs: 1\n  policy_kwargs: {net_arch: [8]}\n"
    )
    argv = [
        "--task", "wide", "--action-mode", "gains", "--algo", "ppo", "--timesteps", "40",
        "--seed", "0", "--out", str(tmp_path / "run"), "--eval-freq", "100000",
        "--eval-episodes", "1", "--hyperparams", str(hp), "--no-progress",
    ]  # fmt: skip
    run = train_rl.Run(train_rl.build_parser().parse_args(argv))
    run.setup()
    env = run.venv.envs[0].unwrapped
    assert env.law is toy and env.action_space.shape == (toy.dim,)
    assert run.train()["timesteps"] == 40
