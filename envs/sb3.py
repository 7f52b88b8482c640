"""Stable-Baselines3's ``VecEnv`` API over a Gymnasium ``VectorEnv`` (the native vector env).

    import gymnasium as gym
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecMonitor
    from envs.sb3 import SB3VecEnv

    vec = gym.make_vec("Impedance2R-v0", num_envs=16, vectorization_mode="vector_entry_point")
    model = PPO("MlpPolicy", VecMonitor(SB3VecEnv(vec)))

SB3 wants, on the step where env i ends, the first observation of its next episode, with the
last one in ``infos[i]["terminal_observation"]`` and ``infos[i]["TimeLimit.truncated"]`` set as
``DummyVecEnv`` sets it. A Gymnasium vector env in ``NEXT_STEP`` autoreset mode (the native one,
``SyncVectorEnv``, ``AsyncVectorEnv``) returns the last observation and would reset on the next
step, so the adapter resets the envs that ended at once (``reset(options={"reset_mask": done})``,
each from its own generator, as its autoreset would) and hands SB3 ``DummyVecEnv``'s numbers
(tests/test_sb3_vec.py compares the two). ``SAME_STEP`` vector envs are read as they are.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices

__all__ = ["SB3VecEnv", "split_infos"]


def split_infos(infos: dict[str, Any], num_envs: int) -> list[dict[str, Any]]:
    """A Gymnasium vector info dict (arrays with ``_key`` masks) as one dict per env."""
    out: list[dict[str, Any]] = [{} for _ in range(num_envs)]
    for key, value in infos.items():
        if key.startswith("_"):
            continue
        mask = infos.get(f"_{key}")
        if isinstance(value, dict):
            nested = split_infos(value, num_envs)
            for i in range(num_envs):
                if mask is None or mask[i]:
                    out[i][key] = nested[i]
            continue
        for i in range(num_envs):
            if mask is None or mask[i]:
                item = value[i]
                out[i][key] = item.item() if isinstance(item, np.generic) else item
    return out


class SB3VecEnv(VecEnv):
    """An SB3 ``VecEnv`` that steps a Gymnasium ``VectorEnv`` (NEXT_STEP or SAME_STEP autoreset).

    Args:
        venv: the vector env (e.g. ``gym.make_vec(..., vectorization_mode="vector_entry_point")``).

    Raises:
        ValueError: for a vector env whose autoreset is disabled.
    """

    def __init__(self, venv: gym.vector.VectorEnv) -> None:
        self.venv = venv
        mode = venv.metadata.get("autoreset_mode", AutoresetMode.NEXT_STEP)
        self.autoreset_mode = mode if isinstance(mode, AutoresetMode) else AutoresetMode(mode)
        if self.autoreset_mode == AutoresetMode.DISABLED:
            raise ValueError(
                "SB3VecEnv needs a vector env that autoresets (NEXT_STEP or SAME_STEP)"
            )
        self._actions: np.ndarray | None = None
        super().__init__(venv.num_envs, venv.single_observation_space, venv.single_action_space)

    def reset(self) -> np.ndarray:
        """Resets every env (with the seeds of ``seed()``, once) and returns the observations."""
        seeds = None if all(s is None for s in self._seeds) else list(self._seeds)
        options = self._options[0] if self._options and self._options[0] else None
        obs, infos = self.venv.reset(seed=seeds, options=options)
        self.reset_infos = split_infos(infos, self.num_envs)
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        obs, rewards, terminated, truncated, infos = self.venv.step(self._actions)
        dones = terminated | truncated
        if self.autoreset_mode == AutoresetMode.SAME_STEP:
            final_obs = infos.get("final_obs")
            final_info = infos.get("final_info", {})
            per_env = split_infos(final_info, self.num_envs) if final_info else None
            reset_infos = split_infos(infos, self.num_envs)
            out = []
            for i in range(self.num_envs):
                if dones[i] and per_env is not None:
                    info = per_env[i]
                    info["terminal_observation"] = final_obs[i]
                    self.reset_infos[i] = reset_infos[i]
                else:
                    info = reset_infos[i]
                out.append(info)
        else:
            out = split_infos(infos, self.num_envs)
            if dones.any():
                for i in np.flatnonzero(dones).tolist():
                    out[i]["terminal_observation"] = obs[i].copy()
                first, reset_infos = self.venv.reset(options={"reset_mask": dones})
                obs = obs.copy()
                obs[dones] = first[dones]
                fresh = split_infos(reset_infos, self.num_envs)
                for i in np.flatnonzero(dones).tolist():
                    self.reset_infos[i] = fresh[i]
        for i, info in enumerate(out):
            info["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
        return obs, np.asarray(rewards, dtype=np.float32), dones, out

    def get_state(self) -> dict[str, Any]:
        """The adapter's and its vector env's state (the vector env's ``get_state``), for a
        checkpoint between two steps; ``set_state`` continues from it exactly."""
        if not hasattr(self.venv, "get_state"):
            raise TypeError(f"{type(self.venv).__name__} has no get_state() to checkpoint")
        return {
            "venv": self.venv.get_state(),
            "seeds": list(self._seeds),
            "options": copy.deepcopy(self._options),
            "reset_infos": copy.deepcopy(self.reset_infos),
        }

    def set_state(self, state: dict[str, Any]) -> None:
        """Continues from ``get_state()`` of an adapter over an equal vector env."""
        self.venv.set_state(state["venv"])
        self._seeds = list(state["seeds"])
        self._options = copy.deepcopy(state["options"])
        self.reset_infos = copy.deepcopy(state["reset_infos"])

    def close(self) -> None:
        self.venv.close()

    def get_images(self) -> Sequence[np.ndarray | None]:
        frames = self.venv.render()
        return [None] * self.num_envs if frames is None else list(frames)

    def _indices(self, indices: VecEnvIndices) -> list[int]:
        return list(self._get_indices(indices))

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """Each env's ``attr_name`` (the vector env's ``get_attr``, or its own attribute)."""
        if hasattr(self.venv, "get_attr"):
            values = self.venv.get_attr(attr_name)
        else:
            values = [getattr(self.venv, attr_name)] * self.num_envs
        return [values[i] for i in self._indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        """Sets an attribute of the sub-envs (only where the vector env has sub-envs)."""
        if not hasattr(self.venv, "set_attr"):
            raise AttributeError(
                f"{type(self.venv).__name__} has no sub-envs to set {attr_name!r} on"
            )
        targets = self._indices(indices)
        current = list(self.venv.get_attr(attr_name))
        for i in targets:
            current[i] = value
        self.venv.set_attr(attr_name, current)

    def env_method(
        self,
        method_name: str,
        *method_args: Any,
        indices: VecEnvIndices = None,
        **method_kwargs: Any,
    ) -> list[Any]:
        """Calls a method of the sub-envs (``SyncVectorEnv.call``) or of the vector env itself."""
        if hasattr(self.venv, "call"):
            values = self.venv.call(method_name, *method_args, **method_kwargs)
        else:
            result = getattr(self.venv, method_name)(*method_args, **method_kwargs)
            values = [result] * self.num_envs
        return [values[i] for i in self._indices(indices)]

    def env_is_wrapped(
        self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None
    ) -> list[bool]:
        """Whether each sub-env is wrapped with ``wrapper_class`` (a native vector env: none)."""
        envs = getattr(self.venv, "envs", None)
        if envs is None:
            return [False for _ in self._indices(indices)]
        from stable_baselines3.common.env_util import is_wrapped

        return [is_wrapped(envs[i], wrapper_class) for i in self._indices(indices)]
