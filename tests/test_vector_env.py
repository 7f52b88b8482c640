"""The native vector env (envs.vector_env) gives the numbers of N separate Impedance2R-v0.

Both are ``envs.core.EnvCore``: the vector env at N = 64, each single env at N = 1. The
reference is ``gym.make_vec(..., vectorization_mode="sync")``: a SyncVectorEnv of 64
``gym.make("Impedance2R-v0", **kwargs)`` (64 cores of one env, with Gymnasium's wrappers,
TimeLimit included), stepped with the same seeds and the same random float32 actions through
several autoresets. Observations, rewards, terminations, truncations and the info arrays (with
their ``_key`` masks, ``metrics`` at episode ends) must be bit-identical: env i of 64 gives the
bits of an env alone, whatever its position in the batch and whatever the others do.
"""

from __future__ import annotations

import dataclasses
import sys

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import data_equivalence
from gymnasium.vector import AutoresetMode

import envs
from controllers.exceptions import InvalidParameterError
from controllers.laws import Law, get_law, register
from envs import Scenario, get_task
from envs.actions import action_to_gains
from envs.registration import ENV_ID, task_env_id
from envs.vector_env import Impedance2RVectorEnv

gym.register_envs(envs)

#: 0.8 s episodes (80 env steps): the approach, the push and the slide all happen.
SHORT = Scenario(t_contact=0.3, t_push=0.2, t_slide=0.3, approach=0.05)
REALISTIC_SHORT = get_task("realistic").scenario.replace(
    t_contact=0.3, t_push=0.2, t_slide=0.3, approach=0.05
)
#: Python's sum is compensated from CPython 3.12 on; the vector env sums left to right.
EXACT = sys.version_info < (3, 12)


def _py_pd(ctx):
    """A Python law (impedance without the integral), exercising Law.python_force."""
    k, b = ctx.params[:, 0:1], ctx.params[:, 1:2]
    ctx.state[:, 0] += 1.0
    push = ctx.f_d[:, None] * np.asarray(ctx.normal)
    return k * (ctx.x_d - ctx.x) + b * (ctx.xdot_d - ctx.xdot) + push


_BASE = get_law("impedance")
PY_LAW = register(
    Law(
        "test_py_pd",
        ("k", "b"),
        ("N/m", "N s/m"),
        {family: box[:2] for family, box in _BASE.boxes.items()},
        ("test", "test"),
        (10.0, 1.0),
        "a test law",
        python_force=_py_pd,
    )
)


#: An impedance far stiffer than any box (k up to 1e7 N/m at a 1 kHz loop): the sampled loop
#: diverges within a few periods, so the divergence path gets compared (the admittance that did
#: this before issue 27 only diverged through its semi-implicit Euler step).
STIFF = register(
    dataclasses.replace(
        get_law("impedance"),
        name="test_stiff_impedance",
        boxes={"wide": ((1e6, 1e7), (0.0, 1.0), (0.0, 1.0))},
        x0=(1e6, 0.0, 0.0),
    )
)


def differences(a, b, path: str = "") -> list[str]:
    """Where two results differ (empty: identical, dtypes and masks included)."""
    if type(a) is not type(b):
        return [f"{path}: {type(a).__name__} vs {type(b).__name__}"]
    if isinstance(a, dict):
        out = [f"{path}: keys {sorted(set(a) ^ set(b))}"] if a.keys() != b.keys() else []
        for key in sorted(a.keys() & b.keys()):
            out += differences(a[key], b[key], f"{path}/{key}")
        return out
    if isinstance(a, tuple | list):
        if len(a) != len(b):
            return [f"{path}: length {len(a)} vs {len(b)}"]
        return [
            d
            for j, (x, y) in enumerate(zip(a, b, strict=True))
            for d in differences(x, y, f"{path}.{j}")
        ]
    if isinstance(a, np.ndarray):
        if a.shape != b.shape or a.dtype != b.dtype:
            return [f"{path}: {a.shape} {a.dtype} vs {b.shape} {b.dtype}"]
        if a.dtype == object:
            return [
                d
                for i, (x, y) in enumerate(zip(a, b, strict=True))
                for d in differences(x, y, f"{path}[{i}]")
            ]
        if EXACT or a.dtype.kind != "f":  # NaN (a metric never reached) equals NaN
            same = np.array_equal(a, b, equal_nan=a.dtype.kind == "f")
        else:
            same = np.allclose(a, b, rtol=1e-12, atol=1e-12, equal_nan=True)
        return [] if same else [f"{path}: max |diff| {np.max(np.abs(a - b.astype(a.dtype)))}"]
    return [] if a == b else [f"{path}: {a!r} vs {b!r}"]


def run_both(num_envs: int, steps: int, seed: int = 3, **kwargs) -> dict:
    """Steps the native and the sync vector env side by side; fails at the first difference."""
    native = gym.make_vec(
        ENV_ID, num_envs=num_envs, vectorization_mode="vector_entry_point", **kwargs
    )
    sync = gym.make_vec(ENV_ID, num_envs=num_envs, vectorization_mode="sync", **kwargs)
    assert isinstance(native.unwrapped, Impedance2RVectorEnv)
    rng = np.random.default_rng(seed)
    obs, info = native.reset(seed=seed)
    ref_obs, ref_info = sync.reset(seed=seed)
    assert not differences((obs, info), (ref_obs, ref_info), "reset")
    stats = {"ends": np.zeros(num_envs, int), "diverged": 0, "metrics": 0}
    for k in range(steps):
        action = rng.uniform(-1, 1, native.action_space.shape).astype(np.float32)
        got, want = native.step(action), sync.step(action)
        names = ("obs", "reward", "terminated", "truncated", "info")
        bad = [d for n, x, y in zip(names, got, want, strict=True) for d in differences(x, y, n)]
        assert not bad, f"step {k}: {bad[:6]}"
        assert data_equivalence(got[:4], want[:4], exact=EXACT)
        stats["ends"] += got[2] | got[3]
        stats["diverged"] += int(np.sum(got[4]["diverged"] & got[4]["_diverged"]))
        stats["metrics"] += int(got[4].get("_metrics", np.zeros(1, bool)).sum())
    native.close()
    sync.close()
    return stats


CASES = {
    # action modes on the paper's task (TimeLimit cuts before t_end, then episodes to t_end)
    "paper-gains": dict(scenario=SHORT, max_episode_steps=25),
    "paper-offset": dict(scenario=SHORT, max_episode_steps=25, action_mode="offset"),
    "paper-torque": dict(scenario=SHORT, max_episode_steps=25, action_mode="torque"),
    "paper-to-t_end": dict(scenario=SHORT, max_episode_steps=85),
    # every task, with the single env's other arguments
    "wide-wall_impedance": dict(
        task="wide",
        scenario=SHORT,
        max_episode_steps=40,
        controller="wall_impedance",
        reset_noise_scale=0.01,
        force_limit=40.0,
        force_limit_penalty=2.0,
    ),
    "realistic-gains": dict(task="realistic", scenario=REALISTIC_SHORT, max_episode_steps=20),
    "randomized-gains": dict(task="randomized", max_episode_steps=8),
    "randomized-torque-test": dict(
        task="randomized", max_episode_steps=8, action_mode="torque", split="test"
    ),
    # phased law, episode window, frame_skip 20, termination on the force limit, and MuJoCo's
    # own resets of unstable simulations (the too-stiff impedance diverges); the admittance's
    # precomputed filter matrices, phase by phase, in "admittance-phased-stable"
    "stiff-phased-diverges": dict(
        task="wide",
        scenario=SHORT,
        max_episode_steps=40,
        controller="test_stiff_impedance.phased",
        objective_window="episode",
        frame_skip=20,
        force_limit=45.0,
        terminate_on_force_limit=True,
        divergence_penalty=3.0,
    ),
    "admittance-phased-stable": dict(
        task="wide", scenario=SHORT, max_episode_steps=40, controller="admittance.phased"
    ),
    "python-law": dict(scenario=SHORT, max_episode_steps=30, controller="test_py_pd"),
    "python-law-offset": dict(
        scenario=SHORT, max_episode_steps=30, controller="test_py_pd", action_mode="offset"
    ),
    # the feedforward ablation runs natively too (the plugin's feedforward modes)
    "feedforward-bias": dict(scenario=SHORT, max_episode_steps=25, feedforward="bias"),
    "feedforward-desired": dict(scenario=SHORT, max_episode_steps=25, feedforward="desired"),
}


SLOW_CASES = (
    "python-law",
    "python-law-offset",
    "randomized-gains",
    "randomized-torque-test",
    "admittance-phased-stable",
)


@pytest.mark.filterwarnings("ignore::controllers.exceptions.MuJoCoWarning")  # diverges on purpose
@pytest.mark.parametrize("name", list(CASES))
def test_same_numbers_as_separate_single_envs(name):
    kwargs = dict(CASES[name])
    episode = kwargs["max_episode_steps"]
    # N = 64 against 64 envs of N = 1; the slowest cases (a Python law, a wall compiled per
    # reset, the admittance's matrix exponentials per action) at N = 16
    stats = run_both(16 if name in SLOW_CASES else 64, 2 * episode + 5, **kwargs)
    assert np.all(stats["ends"] >= 2), stats  # several autoresets in every env
    if name == "paper-to-t_end":
        assert stats["metrics"] >= 4  # info["metrics"] at t_end, per env
    if name == "stiff-phased-diverges":
        assert stats["diverged"] >= 1  # the divergence path was compared too


def test_randomized_envs_get_their_own_walls():
    vec = gym.make_vec(
        ENV_ID, num_envs=3, vectorization_mode="vector_entry_point", task="randomized"
    )
    vec.reset(seed=10)
    walls = vec.unwrapped.get_attr("scenario")
    assert walls == tuple(get_task("randomized").scenario_for(10 + i) for i in range(3))
    assert len({w.wall_angle_deg for w in walls}) == 3
    vec.close()


def test_task_ids_and_conventions():
    vec = gym.make_vec(task_env_id("wide"), num_envs=5, vectorization_mode="vector_entry_point")
    env = vec.unwrapped
    assert env.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP
    assert env.task.name == "wide" and env.max_episode_steps == 1200
    assert env.single_action_space == gym.spaces.Box(-1, 1, (3,), np.float32)
    assert env.action_space.shape == (5, 3) and env.action_space.dtype == np.float32
    assert env.observation_space.shape == (5, 20)
    assert env.metadata["render_fps"] == 100
    vec.close()


@pytest.mark.parametrize(
    "kwargs",
    [
        dict(scenario=SHORT, max_episode_steps=30, reset_noise_scale=0.02),
        dict(task="randomized", max_episode_steps=30),  # then env 1 alone gets a new wall
    ],
    ids=["paper", "randomized"],
)
def test_seed_lists_and_reset_mask_match_sync(kwargs):
    native = gym.make_vec(ENV_ID, num_envs=3, vectorization_mode="vector_entry_point", **kwargs)
    sync = gym.make_vec(ENV_ID, num_envs=3, vectorization_mode="sync", **kwargs)
    a = np.full((3, 3), 0.3, np.float32)
    assert not differences(
        native.reset(seed=[5, None, 7])[0][[0, 2]], sync.reset(seed=[5, None, 7])[0][[0, 2]]
    )
    native.reset(seed=[1, 2, 3])
    sync.reset(seed=[1, 2, 3])
    for _ in range(4):
        assert not differences(native.step(a), sync.step(a))
    mask = np.array([False, True, False])
    assert not differences(
        native.reset(options={"reset_mask": mask}), sync.reset(options={"reset_mask": mask})
    )
    assert not differences(native.step(a), sync.step(a))
    with pytest.raises(InvalidParameterError, match="reset_mask"):
        native.reset(options={"reset_mask": np.zeros(3, bool)})
    with pytest.raises(InvalidParameterError, match="seed"):
        native.reset(seed=[1, 2])


def test_nan_action_names_the_env_and_leaves_the_others_untouched():
    kwargs = dict(scenario=SHORT, max_episode_steps=30)
    vec = gym.make_vec(ENV_ID, num_envs=64, vectorization_mode="vector_entry_point", **kwargs)
    twin = gym.make_vec(ENV_ID, num_envs=64, vectorization_mode="vector_entry_point", **kwargs)
    vec.reset(seed=0)
    twin.reset(seed=0)
    rng = np.random.default_rng(1)
    actions = rng.uniform(-1, 1, (3, 64, 3)).astype(np.float32)
    vec.step(actions[0])
    twin.step(actions[0])
    state = vec.unwrapped._core.batch.state.copy()
    bad = actions[1].copy()
    bad[7, 1] = np.nan
    with pytest.raises(InvalidParameterError, match=r"actions\[7\].*env 7 of 64") as err:
        vec.step(bad)
    assert err.value.field == "actions[7]"
    np.testing.assert_array_equal(vec.unwrapped._core.batch.state, state)  # nobody stepped
    with pytest.raises(InvalidParameterError, match="shape"):
        vec.step(actions[1][:, :2])
    # the others go on exactly as if the bad call never happened
    for a in actions[1:]:
        assert not differences(vec.step(a), twin.step(a))
    vec.close()
    twin.close()


def test_threads_do_not_change_the_numbers():
    kwargs = dict(task="realistic", scenario=REALISTIC_SHORT, max_episode_steps=30)
    one = Impedance2RVectorEnv(6, threads=1, **kwargs)
    two = Impedance2RVectorEnv(6, threads=2, **kwargs)
    assert not differences(one.reset(seed=4), two.reset(seed=4))
    a = np.random.default_rng(0).uniform(-1, 1, (10, 6, 3)).astype(np.float32)
    for action in a:
        assert not differences(one.step(action), two.step(action))


@pytest.mark.parametrize("task", ["realistic", "randomized"])
def test_a_saved_state_continues_exactly_in_a_new_vector_env(task):
    import pickle

    # 40-step episodes: the envs reset (new walls, generators) after the state is set
    kwargs = dict(task=task, max_episode_steps=40, action_mode="offset")
    a = np.random.default_rng(1).uniform(-1, 1, (130, 4, 2)).astype(np.float32)
    first = Impedance2RVectorEnv(4, **kwargs)
    first.reset(seed=[5, None, 7, None])
    for action in a[:55]:  # mid-episode, after an autoreset
        first.step(action)
    state = pickle.loads(pickle.dumps(first.get_state()))
    second = Impedance2RVectorEnv(4, **kwargs)
    second.set_state(state)
    for action in a[55:]:
        assert not differences(first.step(action), second.step(action))
    assert second.get_attr("scenario") == first.get_attr("scenario")
    with pytest.raises(InvalidParameterError, match="state"):
        Impedance2RVectorEnv(3, **kwargs).set_state(state)


def test_float32_actions_give_float64_gains_exactly():
    vec = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="vector_entry_point", scenario=SHORT)
    vec.reset(seed=0)
    a = np.array([[0.1, -0.3, 0.77], [1.0, -1.0, 0.0]], np.float32)
    info = vec.step(a)[4]
    assert info["gains"].dtype == np.float64
    for i in range(2):
        np.testing.assert_array_equal(info["gains"][i], action_to_gains(a[i].astype(np.float64)))
    vec.close()


def test_render_draws_the_envs_asked_for_as_single_envs_do():
    kwargs = dict(
        scenario=SHORT, max_episode_steps=30, render_mode="rgb_array", width=64, height=48
    )
    native = gym.make_vec(
        ENV_ID, num_envs=3, vectorization_mode="vector_entry_point", render_envs=[0, 2], **kwargs
    )
    sync = gym.make_vec(ENV_ID, num_envs=3, vectorization_mode="sync", **kwargs)
    native.reset(seed=1)
    sync.reset(seed=1)
    a = np.full((3, 3), 0.5, np.float32)
    for _ in range(5):
        native.step(a)
        sync.step(a)
    frames, ref = native.render(), sync.render()
    assert len(frames) == 2 and frames[0].shape == (48, 64, 3)
    np.testing.assert_array_equal(frames[0], ref[0])
    np.testing.assert_array_equal(frames[1], ref[2])
    assert frames[0].std() > 0
    native.close()
    sync.close()


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"num_envs": 0}, "num_envs"),
        ({"max_episode_steps": 0}, "max_episode_steps"),
        ({"render_mode": "human"}, "render_mode"),
        ({"render_envs": [5]}, "render_envs"),
        ({"frame_skip": 0}, "frame_skip"),
    ],
)
def test_bad_arguments_are_named(kwargs, field):
    kwargs = {"num_envs": 2, **kwargs}
    with pytest.raises(InvalidParameterError, match=field):
        Impedance2RVectorEnv(**kwargs)


def test_a_key_every_env_has_shares_one_read_only_mask_and_values_stay_the_callers():
    env = Impedance2RVectorEnv(3)
    env.reset(seed=0)
    env.action_space.seed(0)
    *_, first = env.step(env.action_space.sample())
    *_, second = env.step(env.action_space.sample())
    for info in (first, second):
        assert info["_fn"].all() and info["_fn"] is info["_time"]
        with pytest.raises(ValueError, match="read-only"):
            info["_fn"][0] = False
    # the values are each step's own arrays: the next step does not overwrite the kept ones
    assert first["time"] is not second["time"]
    assert np.all(first["time"] < second["time"])
    env.close()
