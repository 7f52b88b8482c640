"""The native vector env of ``Impedance2R-v0``: N simulations stepped together on ``mujoco.batch``.

    import gymnasium as gym
    import envs

    vec = gym.make_vec("Impedance2R-v0", num_envs=64, vectorization_mode="vector_entry_point",
                       task="wide", action_mode="gains")
    obs, info = vec.reset(seed=0)            # env i gets seed 0 + i, as SyncVectorEnv
    obs, reward, terminated, truncated, info = vec.step(vec.action_space.sample())

The env's semantics are ``envs.core.EnvCore``'s, at N; the single env is the same core at
N = 1, so this returns the numbers of N separate ``gym.make("Impedance2R-v0", ...)`` in a
``SyncVectorEnv`` (tests/test_vector_env.py): the same observations, rewards, terminations,
truncations and info arrays with their ``_key`` masks. The difference is speed: one persistent
``mujoco.batch.Batch`` on all cores steps every env in one ``rollout(frame_skip)`` call, the
laws in the engine plugin, so Python runs once per env step for the whole batch.

Conventions (Gymnasium 1.x): ``metadata["autoreset_mode"]`` is ``AutoresetMode.NEXT_STEP``, as
``SyncVectorEnv``'s default: the step after an env terminates or truncates resets it (its reward
0, its info the reset info) and ignores its action. ``reset(options={"reset_mask": mask})``
resets only the masked envs. ``max_episode_steps`` truncates as ``gym.make``'s ``TimeLimit``
(``make_vec`` passes the registered one). A randomized task gives each env its own wall at each
of its resets (``Task.scenario_for(episode seed, split)``): every simulation runs on its own
model (``Batch.set_models``).
"""

from __future__ import annotations

import copy
import functools
import inspect
from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from controllers.exceptions import Impedance2RError, InvalidParameterError
from controllers.validation import (
    SEED_END,
    SEED_RANGE,
    check_int,
    check_seed,
    check_threads,
    is_integer,
)
from envs.actions import real_values
from envs.core import OBSERVATION_NAMES, EnvConfig, EnvCore, StepResult
from envs.impedance2r_env import EnvironmentClosedError, Impedance2REnv
from envs.rendering import Trail

__all__ = ["TASK_END", "Impedance2RVectorEnv", "make_vector_env"]

#: ``max_episode_steps`` of ``make_vector_env`` by default: truncate on the env step that
#: reaches t_end (``episode_steps(scenario, frame_skip)``), as ``gym.make``'s envs.
TASK_END = "task_end"
#: The vector env's own per-env arrays (beside the core's) that a checkpoint keeps.
_VECTOR_ARRAYS = ("_elapsed", "_autoreset")


def default_threads() -> int:
    """The cores this process may run on (the batch's thread count by default)."""
    return check_threads(None)


def make_vector_env(num_envs: int = 1, **kwargs: Any) -> VectorEnv:
    """The vector entry point of ``Impedance2R-v0`` (``gym.make_vec``'s ``vector_entry_point``):
    an ``Impedance2RVectorEnv`` truncating at the task's end unless told otherwise."""
    kwargs.setdefault("max_episode_steps", TASK_END)  # make_vec passes none: the task's end
    return Impedance2RVectorEnv(num_envs, **kwargs)


def _check_num_envs(num_envs: object) -> int:
    return check_int(num_envs, "num_envs", 1)


def _check_max_episode_steps(value: object, task_end: int) -> int | None:
    """The vector env's time limit: ``TASK_END`` (or any int beyond it) is the task's end.

    As ``gym.make``'s envs (``impedance2r_env.make_env``): an episode ends at t_end at the latest.
    """
    if value is None:
        return None
    if isinstance(value, str):
        if value == TASK_END:
            return task_end
        raise InvalidParameterError(
            "max_episode_steps", value, f"None, {TASK_END!r} or an int >= 1"
        )
    return min(check_int(value, "max_episode_steps", 1), task_end)


def _check_autoreset_mode(mode: object) -> None:
    """Raises unless ``mode`` is NEXT_STEP: the other modes change what a step returns."""
    try:
        ok = AutoresetMode(mode) is AutoresetMode.NEXT_STEP
    except ValueError:
        ok = False
    if not ok:
        raise InvalidParameterError(
            "autoreset_mode",
            mode,
            "AutoresetMode.NEXT_STEP ('NextStep'), this env's; for SAME_STEP or DISABLED use "
            "gym.make_vec(..., vectorization_mode='sync', vector_kwargs={'autoreset_mode': ...})",
        )


def env_arguments(env_kwargs: Mapping[str, Any]) -> tuple[object, dict[str, Any]]:
    """``Impedance2REnv``'s (scenario, keyword arguments) for ``env_kwargs``, defaults filled.

    Raises:
        TypeError: for an argument the single env does not take (as its constructor would).
    """
    bound = inspect.signature(Impedance2REnv.__init__).bind(None, **env_kwargs)
    bound.apply_defaults()
    arguments = dict(bound.arguments)
    arguments.pop("self")
    return arguments.pop("scenario"), arguments


class ResetNeededError(Impedance2RError, gym.error.ResetNeeded):
    """``step`` before the first ``reset`` (Gymnasium's ``ResetNeeded``, under our root)."""


class Impedance2RVectorEnv(VectorEnv):
    """``num_envs`` copies of ``Impedance2R-v0`` stepped together on one ``mujoco.batch``.

    Args:
        num_envs: the number of envs N.
        max_episode_steps: env steps after which an episode truncates (``TimeLimit``'s), at
            most the task's end; ``TASK_END`` (``make_vector_env``'s default, so
            ``gym.make_vec``'s): the env step that reaches t_end; None: never.
        threads: the batch's threads (default: the cores this process may use).
        render_envs: the envs ``render()`` draws (default: all, as ``SyncVectorEnv``).
        autoreset_mode: ``AutoresetMode.NEXT_STEP`` (or ``"NextStep"``), the one this env
            implements; taken so that ``make_vec``'s ``vector_kwargs`` of ``SyncVectorEnv``
            work, and any other mode is refused (``vectorization_mode="sync"`` has them all).
        **env_kwargs: the arguments of ``Impedance2REnv`` (``task``, ``action_mode``,
            ``scenario``, ``controller``, ``fixed_gains``, ``frame_skip``, ``feedforward``,
            ...), checked as it checks them.

    Raises:
        InvalidParameterError: for a bad argument (named), and in ``step`` for a bad action,
            naming the env (``actions[7]``); no env is stepped then.
    """

    metadata: dict[str, Any] = {  # noqa: RUF012  (as Gymnasium's; completed per instance)
        "render_modes": ["rgb_array", "depth_array", "rgbd_tuple"],
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }

    def __init__(
        self,
        num_envs: int = 1,
        *,
        max_episode_steps: int | str | None = None,
        threads: int | None = None,
        render_envs: Sequence[int] | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        **env_kwargs: Any,
    ) -> None:
        n_envs = _check_num_envs(num_envs)
        _check_autoreset_mode(autoreset_mode)
        if env_kwargs.get("render_mode") == "human":
            raise InvalidParameterError(
                "render_mode",
                "human",
                "None, 'rgb_array', 'depth_array' or 'rgbd_tuple' "
                "(a window per env: use vectorization_mode='sync')",
            )
        scenario, arguments = env_arguments(env_kwargs)
        self.config = c = EnvConfig.from_arguments(scenario, arguments)
        self._env_kwargs = dict(env_kwargs)
        self.num_envs = n_envs
        self.max_episode_steps = _check_max_episode_steps(max_episode_steps, c.episode_steps)
        self.threads = check_threads(threads)
        self.render_mode: str | None = env_kwargs.get("render_mode")
        allowed = f"None or a sequence of env indices (ints in [0, {n_envs}))"
        if render_envs is None:
            self.render_envs = tuple(range(n_envs))
        elif isinstance(render_envs, str | bytes) or not isinstance(
            render_envs, Sequence | np.ndarray
        ):
            raise InvalidParameterError("render_envs", render_envs, allowed)
        else:
            self.render_envs = tuple(
                check_int(i, f"render_envs[{j}]", 0, n_envs - 1) for j, i in enumerate(render_envs)
            )

        self.law, self.task, self.action_mode = c.law, c.task, c.action_mode
        self.frame_skip = c.frame_skip
        self.dt = c.scenario.timestep * c.frame_skip
        self.metadata = {
            "render_modes": list(type(self).metadata["render_modes"]),
            "render_fps": round(1.0 / self.dt),
            "autoreset_mode": AutoresetMode.NEXT_STEP,
        }
        self.single_action_space = spaces.Box(-1.0, 1.0, (c.action_dim,), np.float32)
        self.single_observation_space = spaces.Box(
            -np.inf, np.inf, (len(OBSERVATION_NAMES),), np.float64
        )
        self.action_space = batch_space(self.single_action_space, n_envs)
        self.observation_space = batch_space(self.single_observation_space, n_envs)
        self._core = EnvCore(c, n_envs, threads=self.threads)
        self._all = np.arange(n_envs)
        # every env's info mask when every env has the entry: one read-only array that every
        # such key of every step shares (no caller can change another's)
        self._all_set = np.ones(n_envs, bool)
        self._all_set.flags.writeable = False
        self._elapsed = np.zeros(n_envs, np.int64)
        self._autoreset = np.zeros(n_envs, bool)
        self._rngs: list[np.random.Generator | None] = [None] * n_envs
        self._rng_seeds: list[int | None] = [None] * n_envs
        self._trails = [Trail() for _ in range(n_envs)] if self.render_mode else None
        self._views: dict[int, Impedance2REnv] = {}
        self._started = False

    # -- Gymnasium API ---------------------------------------------------------------------------
    def reset(
        self,
        *,
        seed: int | Sequence[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Resets the envs (``seed``: None, an int (env i gets seed + i) or one per env).

        ``options`` may hold ``"reset_mask"``, a (num_envs,) bool array: only those envs reset.
        """
        self._check_open("reset")
        seeds = self._check_seeds(seed)
        n = self.num_envs
        mask = np.ones(n, bool)
        if options is not None and not isinstance(options, Mapping):
            raise InvalidParameterError("options", options, "None or a dict")
        options = dict(options or {})
        if "reset_mask" in options:
            mask = np.asarray(options.pop("reset_mask"))
            if mask.dtype != np.bool_ or mask.shape != (n,) or not mask.any():
                raise InvalidParameterError(
                    "options['reset_mask']", mask, f"a bool array of shape ({n},), not all False"
                )
        if options:
            raise InvalidParameterError("options", options, "None, {} or {'reset_mask': mask}")
        ids = np.flatnonzero(mask)
        self._reset_envs(ids, [seeds[i] for i in ids])
        self._started = True
        return self._core.observations(), self._infos(ids, None)

    def step(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Steps every env by ``frame_skip`` physics steps with its action held (NEXT_STEP
        autoreset: an env that ended on the previous step is reset instead)."""
        self._check_open("step")
        if not self._started:
            raise ResetNeededError("call reset() before step() (as OrderEnforcing)")
        a = self._check_actions(actions)
        n = self.num_envs
        if not self._autoreset.any():  # the common case: every env steps
            result = self._core.step(self._all, a)
            rewards, terminated = result.reward, result.terminated  # new arrays each step
            self._elapsed += 1
            infos = self._infos(self._all, result)
        else:
            rewards, terminated = np.zeros(n), np.zeros(n, bool)
            resetting = np.flatnonzero(self._autoreset)
            stepping = np.flatnonzero(~self._autoreset)
            infos = {}
            self._reset_envs(resetting, [None] * resetting.size)
            if stepping.size:
                result = self._core.step(stepping, a[stepping])
                rewards[stepping], terminated[stepping] = result.reward, result.terminated
                self._elapsed[stepping] += 1
                infos = self._infos(stepping, result)
            infos = _merge_infos(infos, self._infos(resetting, None), n)
        if self.max_episode_steps is not None:
            truncated = self._elapsed >= self.max_episode_steps  # a reset env's is 0
        else:
            truncated = np.zeros(n, bool)
        if self._trails is not None:  # the stepped envs with a finite state, as the single env
            core = self._core
            ok = np.isfinite(core.batch.qpos).all(axis=1) & np.isfinite(core.batch.qvel).all(axis=1)
            for i in np.flatnonzero(ok & ~self._autoreset).tolist():
                self._trails[i].add(self._core.tip[i])
        self._autoreset = terminated | truncated
        return self._core.observations(), rewards, terminated, truncated, infos

    def render(self) -> tuple[Any, ...] | None:
        """The frames of the envs in ``render_envs`` (None without a ``render_mode``)."""
        self._check_open("render")
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array'.")
            return None
        return tuple(self._view(i).render() for i in self.render_envs)

    def close_extras(self, **kwargs: Any) -> None:
        """Frees the renderers of ``render()``."""
        for view in self._views.values():
            view.close()
        self._views.clear()

    # -- introspection (SyncVectorEnv's names) ---------------------------------------------------
    def get_attr(self, name: str) -> tuple[Any, ...]:
        """Each env's ``name``: ``scenario``, ``episode_seed``, ``physics_step``, ``gains``,
        ``integral``, ``offset``; any other attribute of the single env is the same for all."""
        core = self._core
        per_env = {
            "scenario": lambda: tuple(core.scenarios),
            "episode_seed": lambda: tuple(int(s) for s in core.episode_seed),
            "physics_step": lambda: tuple(int(s) for s in core.physics_step),
            "gains": lambda: tuple(core.gains()),
            "integral": lambda: tuple(core.integral()),
            "offset": lambda: tuple(core.offset()),
            "np_random": lambda: tuple(self._rng(i) for i in range(self.num_envs)),
            "render_mode": lambda: (self.render_mode,) * self.num_envs,
        }
        if name in per_env:
            return per_env[name]()
        value = getattr(self._view(0, show=False), name)
        return tuple(value for _ in range(self.num_envs))

    # -- checkpoints -----------------------------------------------------------------------------
    def __deepcopy__(self, memo: dict[int, Any]) -> Impedance2RVectorEnv:
        """An independent vector env in exactly this state (``set_state(get_state())`` on a
        new one built with the same arguments, plus the render trails), so both continue
        identically."""
        new = type(self).__new__(type(self))
        memo[id(self)] = new
        new.__setstate__(copy.deepcopy(self.__getstate__(), memo))
        return new

    def __getstate__(self) -> dict[str, Any]:
        """What pickle keeps: the constructor's arguments and ``get_state()``, so an unpickled
        vector env continues as a deep copy does (MuJoCo's batch itself does not pickle)."""
        arguments = {"num_envs": self.num_envs, "max_episode_steps": self.max_episode_steps,
                     "threads": self.threads, "render_envs": self.render_envs}  # fmt: skip
        return {"arguments": arguments, "env_kwargs": self._env_kwargs, "state": self.get_state(),
                "trails": self._trails, "spec": getattr(self, "spec", None),
                "closed": self.closed}  # fmt: skip

    def __setstate__(self, state: dict[str, Any]) -> None:
        type(self).__init__(self, **state["arguments"], **state["env_kwargs"])
        self.set_state(state["state"])
        self._trails = state["trails"]
        self.spec = state["spec"]
        self.closed = state["closed"]

    def get_state(self) -> dict[str, Any]:
        """Everything the envs' next steps depend on, as plain arrays (picklable).

        ``set_state`` on an env built with the same arguments continues every episode exactly
        where this one stands (tests/test_vector_env.py): the core's state (``EnvCore.get_state``:
        MuJoCo's integration state of each simulation, the law's row in plugin_state included,
        each env's wall and episode record), each env's generator, step count and autoreset
        flag. Not kept: MuJoCo's warning counters and the render trails.
        """
        state = self._core.get_state()
        state["episode"].update({a: getattr(self, a).copy() for a in _VECTOR_ARRAYS})
        state["rngs"] = [None if g is None else g.bit_generator.state for g in self._rngs]
        state["rng_seeds"] = list(self._rng_seeds)
        state["started"] = self._started
        return state

    def set_state(self, state: Mapping[str, Any]) -> None:
        """Continues from ``get_state()`` of a vector env built with the same arguments.

        Raises:
            InvalidParameterError: for a state of another number of envs or model layout.
        """
        keys = {"num_envs", "layout", "physics", "episode", "scenarios", "rngs", "rng_seeds"}
        if not isinstance(state, Mapping) or not keys <= set(state):
            raise InvalidParameterError(
                "state", type(state).__name__, "a dict from get_state() of a vector env"
            )
        if state.get("num_envs") != self.num_envs or state.get("layout") != self._core.layout:
            raise InvalidParameterError(
                "state",
                f"num_envs {state.get('num_envs')}",
                f"the state of a vector env of {self.num_envs} envs on this env's model",
            )
        episode = dict(state["episode"])
        for a in _VECTOR_ARRAYS:
            getattr(self, a)[:] = episode.pop(a)
        self._core.set_state({**state, "episode": episode})
        for i, saved in enumerate(state["rngs"]):
            if saved is None:
                self._rngs[i] = None
            else:
                g = np.random.Generator(np.random.PCG64())
                g.bit_generator.state = saved
                self._rngs[i] = g
        self._rng_seeds = list(state["rng_seeds"])
        self._started = bool(state["started"])

    # -- internals -------------------------------------------------------------------------------
    def _check_seeds(self, seed: object) -> list[int | None]:
        """``reset``'s seed as one seed (or None) per env, every one in [0, 2**64).

        Raises:
            InvalidParameterError: naming ``seed`` (or the env whose seed is bad).
        """
        n = self.num_envs
        allowed = f"None, {SEED_RANGE} (env i gets seed + i) or a sequence of {n} such seeds"
        if seed is None:
            return [None] * n
        if is_integer(seed):
            if not 0 <= seed <= SEED_END - n:
                raise InvalidParameterError("seed", seed, allowed + f"; seed + {n - 1} < 2**64")
            return [int(seed) + i for i in range(n)]
        if (
            isinstance(seed, str | bytes | Mapping)
            or not isinstance(seed, Sequence | np.ndarray)
            or np.ndim(seed) != 1
        ):
            raise InvalidParameterError("seed", seed, allowed)
        seeds = list(seed)
        if len(seeds) != n:
            raise InvalidParameterError("seed", seed, allowed)
        return [
            None if s is None else check_seed(s, f"seed of env {i}") for i, s in enumerate(seeds)
        ]

    def _check_open(self, method: str) -> None:
        if self.closed:
            raise EnvironmentClosedError(method)

    def _rng(self, i: int) -> np.random.Generator:
        if self._rngs[i] is None:
            self._rngs[i], self._rng_seeds[i] = seeding.np_random()
        return self._rngs[i]

    def _check_actions(self, actions: object) -> np.ndarray:
        """(N, n) finite float64 actions (EnvCore.step clips them); a bad one names its env."""
        n, k = self.num_envs, self.config.action_dim
        a = real_values(actions, "actions", f"({n}, {k}) finite real numbers")
        if a.shape != (n, k):
            raise InvalidParameterError(
                "actions", f"shape {a.shape}", f"shape ({n}, {k}): one action per env"
            )
        if not np.isfinite(a).all():
            bad = ~np.isfinite(a).all(axis=1)
            i = int(np.flatnonzero(bad)[0])
            raise InvalidParameterError(
                f"actions[{i}]",
                a[i].tolist(),
                f"finite numbers (NaN and inf are rejected; env {i} of {n}, "
                f"{int(bad.sum())} bad in all; no env was stepped)",
            )
        return a  # EnvCore.step clips

    def _reset_envs(self, ids: np.ndarray, seeds: list[int | None]) -> None:
        """The single env's ``reset`` for the envs ``ids``: each env's generator (seeded by
        its seed, as ``gym.Env.reset``), its episode key (the seed, or a draw), the core's
        reset."""
        keys, rngs = [], []
        for i, s in zip(ids.tolist(), seeds, strict=True):
            if s is not None:  # checked by _check_seeds
                self._rngs[i], self._rng_seeds[i] = seeding.np_random(int(s))
            rng = self._rng(i)
            keys.append(int(s) if s is not None else int(rng.integers(2**31)))
            rngs.append(rng)
        self._core.reset(ids, keys, rngs)
        self._elapsed[ids] = 0
        self._autoreset[ids] = False
        if self._trails is not None:
            for i in ids.tolist():
                self._trails[i].clear()

    def _infos(self, ids: np.ndarray, result: StepResult | None) -> dict[str, Any]:
        """The info arrays SyncVectorEnv builds from the single envs' infos of ``ids``: per key
        float64, int64, bool or object arrays (None where an env has no entry), each with its
        ``_key`` mask (when every env has the key: one read-only all-True array, shared)."""
        n, k = self.num_envs, len(ids)
        entries = self._core.infos(ids, result)
        if k == n:  # every env: the core's arrays as they are, every mask set (read-only)
            m = self._all_set
            names = _info_names(tuple(entries))
            out = dict(zip(names, [x for v in entries.values() for x in (v, m)], strict=True))
        else:
            masks = np.zeros((len(entries), n), bool)
            masks[:, ids] = True
            out = {}
            for mask, (key, values) in zip(masks, entries.items(), strict=True):
                arr = np.full(n, None, object) if values.dtype == object else None
                if arr is None:
                    arr = np.zeros((n, *values.shape[1:]), values.dtype)
                arr[ids] = values
                out[key], out[f"_{key}"] = arr, mask
        for i, value in sorted((result.metrics if result is not None else {}).items()):
            out = self._add_info(out, {"metrics": value}, i)
        return out

    def _view(self, i: int, show: bool = True) -> Impedance2REnv:
        """A single env showing env ``i``'s state, for rendering (``show``: its state copied)."""
        view = self._views.get(i)
        if view is None:
            view = Impedance2REnv(**{**self._env_kwargs, "scenario": self._core.scenarios[i]})
            self._views[i] = view
        if show:
            if view.scenario is not self._core.scenarios[i]:
                view._load_scenario(self._core.scenarios[i])
            view._core.copy_env(self._core, i)
            view._sync_data()
            view._trail = copy.deepcopy(self._trails[i])  # the single env's trail, point for point
        return view


@functools.cache
def _info_names(keys: tuple[str, ...]) -> tuple[str, ...]:
    """key, _key, ... in SyncVectorEnv's order."""
    return tuple(name for key in keys for name in (key, f"_{key}"))


def _merge_infos(a: dict[str, Any], b: dict[str, Any], n: int) -> dict[str, Any]:
    """Two info dicts of disjoint envs as one (the union SyncVectorEnv would have built)."""
    out = dict(a)
    for key, value in b.items():
        if key.startswith("_") or key not in out:
            if key.startswith("_") and key in out:
                out[key] = out[key] | value
            else:
                out[key] = value
            continue
        if isinstance(value, dict):
            out[key] = _merge_infos(out[key], value, n)
            continue
        mask = b[f"_{key}"]
        merged = out[key].copy()
        merged[mask] = value[mask]
        out[key] = merged
    return out
