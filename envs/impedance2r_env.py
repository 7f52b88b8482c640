"""The Gymnasium environment ``Impedance2R-v0``: the paper's push-and-slide task, step by step."""

from __future__ import annotations

import copy
from collections.abc import Mapping
from typing import Any, ClassVar

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces, utils
from gymnasium.envs.mujoco import MujocoEnv

from controllers.exceptions import Impedance2RError, InvalidParameterError
from controllers.gains import ImpedanceGains
from controllers.laws import Law
from controllers.validation import check_seed
from envs import rendering
from envs.actions import Bounds, action_to_gains, finite_vector, gains_to_action
from envs.core import (
    ACTION_MODES,
    OBJECTIVE_WINDOWS,
    OBSERVATION_NAMES,
    RENDER_MODES,
    REWARD_TERMS,
    EnvConfig,
    EnvCore,
    StepResult,
)
from envs.model import initial_state
from envs.registration import DEFAULT_FRAME_SKIP, episode_steps
from envs.scenario import Scenario
from envs.tasks import Task

DEFAULT_SIZE = 480
#: Free-camera settings used when neither ``camera_name`` nor ``camera_id`` is given.
DEFAULT_CAMERA_CONFIG: dict[str, Any] = {
    "distance": 2.6,
    "azimuth": 90.0,
    "elevation": -90.0,
    "lookat": np.array([0.6, 0.75, 0.0]),
}
__all__ = [
    "ACTION_MODES",
    "OBJECTIVE_WINDOWS",
    "OBSERVATION_NAMES",
    "REWARD_TERMS",
    "EnvironmentClosedError",
    "Impedance2REnv",
    "action_to_gains",
    "gains_to_action",
    "make_env",
]
_ENV = np.zeros(1, np.intp)  # the core's one env


class EnvironmentClosedError(Impedance2RError, gym.error.ClosedEnvironmentError):
    """``step``, ``reset`` or ``render`` of an env after its ``close()`` (make a new env)."""

    def __init__(self, method: str) -> None:
        super().__init__(
            f"{method}() called after close(): a closed env is finished (as Gymnasium's "
            "ClosedEnvironmentError); make a new one, or copy.deepcopy it before closing"
        )


# what a copy or an unpickled env takes over beside the core's state (__getstate__)
_COPIED = ("_np_random", "_np_random_seed", "_episode_seed", "_trail", "_closed")


class Impedance2REnv(MujocoEnv, utils.EzPickle):
    r"""A 2R planar arm that pushes 50 N on a wall inclined at 65 deg while sliding along it.

    The full reference (action, observation and argument tables) is ``docs/env.md``.

    ## Description
    The tip starts at rest at A, follows a minimum-jerk path to B on the wall ([0, 5) s), ramps
    the push to F_d = 50 N at B ([5, 7) s) and slides from B to C holding it ([7, 12) s). The
    impedance law of ``controllers.ImpedanceController`` (F = k e + b e_dot + i int(e) + F_d n,
    tau = J^T F + tau_ff), or any law of ``controllers.laws`` (``controller``), runs on the
    engine of ``envs.simulate`` (the laws' engine plugin inside every ``mj_step``, at the
    scenario's control rate); one env step is ``frame_skip`` physics steps (default 10:
    dt = 0.01 s, 1200 env steps) with the action held. The semantics are ``envs.core.EnvCore``'s
    at N = 1, the native vector env's at any N: ``self.data`` mirrors the core's simulation
    after every call (write the joints through ``set_state``, not into ``self.data``).

    ``task`` (a name of ``envs.TASKS``) selects the scenario and the gain box; ``scenario``
    overrides the scenario of the task. ``self.scenario`` is the episode's scenario: a
    randomized task draws a new one at every reset (``split`` picks the train or test stream).

    ## Action Space
    ``Box(-1, 1, (n,), float32)``; actions outside are clipped, NaN, inf or a wrong shape raise
    ``controllers.InvalidParameterError`` (a float64 action is used at full precision).
    ``"gains"`` (n = the law's dimension, 3 for the paper's (k, b, i)): the law's parameter
    vector mapped affinely onto the task's box (``action_to_gains``, ``info["gains"]`` holds it
    in float64); ``"offset"`` (n = 2): fixed gains, the action shifts
    x_d by ``max_offset * action`` [m]; ``"torque"`` (n = 2): ``max_torque * action`` [N m]
    added to tau_ff, no impedance law.

    ## Observation Space
    ``Box(-inf, inf, (20,), float64)``: ``OBSERVATION_NAMES`` after the env step (``fn`` the
    true normal force, ``fn_sensor`` the F/T reading the law used).

    ## Rewards
    Over the physics steps of the env step that lie in the objective window, with Eq. 12's
    integrand: reward = -dt (w |x_d - x|^2 + (Fn - F_d)^2) summed (w = the scenario's
    ``position_weight``), minus ``force_limit_penalty * dt`` per step with Fn > ``force_limit``,
    minus ``divergence_penalty`` on the step that diverges. The window (``"contact"``) starts at
    the first contact, as f_obj's, so a constant-gains episode returns exactly -f_obj; with
    ``"episode"`` it starts at t = 0. ``info`` holds each term; they add up to the reward.

    ## Starting State and Episode End
    At rest at A (``reset_noise_scale`` = s > 0 adds U[-s, s] to qpos and qvel). Terminates on
    divergence (``info["reason"]``) or, with ``terminate_on_force_limit``, on Fn >
    ``force_limit``; ``gym.make``'s ``TimeLimit`` truncates on the env step that reaches t_end
    (``make_env``, the entry point: ``episode_steps(scenario, frame_skip)``, any ``frame_skip``).
    The step that ends the episode (it terminates, or it reaches t_end, where ``TimeLimit``
    truncates) adds ``info["metrics"]``: ``envs.metrics.ContactMetrics.to_dict()`` of the
    episode's samples, the same function as ``Trajectory.metrics``; None if it diverged.

    ## Misuse
    Seeds are ints in [0, 2**64) (each its own noise), integer arguments Python or NumPy ints
    (never bools, floats or strings), actions real numbers; anything else raises
    ``InvalidParameterError`` naming the field. ``copy.deepcopy`` copies the exact state;
    ``step``/``reset``/``render`` after ``close()`` raise ``EnvironmentClosedError``; MuJoCo's
    warnings become one ``MuJoCoWarning`` per step (docs/env.md).

    ## Version History
    * v0: initial version; the laws of ``controllers.laws`` (``controller``), float32 actions,
      ``fn_sensor`` in the observation, the law at the scenario's control rate; the time limit
      following ``frame_skip`` and the misuse errors above (issue 29; valid default episodes
      unchanged); one implementation with the vector env (``envs.core``, issue 30: the same
      observations, rewards and infos bit for bit; MuJoCo's warnings reported on the step that
      raised them).
    """

    metadata: ClassVar[dict[str, Any]] = {  # per instance: render_fps = 1 / dt
        "render_modes": list(RENDER_MODES),
        "render_fps": round(1.0 / (Scenario().timestep * DEFAULT_FRAME_SKIP)),
    }

    def __init__(
        self,
        scenario: Scenario | Mapping[str, Any] | None = None,
        *,
        task: str | Task = "paper",
        split: str = "train",
        action_mode: str = "gains",
        frame_skip: int = DEFAULT_FRAME_SKIP,
        feedforward: str | None = None,
        controller: str | Law | None = None,
        fixed_gains: ImpedanceGains | tuple[float, ...] | np.ndarray | None = None,
        max_offset: float = 0.05,
        max_torque: float = 100.0,
        objective_window: str = "contact",
        reset_noise_scale: float = 0.0,
        force_limit: float | None = None,
        force_limit_penalty: float = 0.0,
        terminate_on_force_limit: bool = False,
        divergence_penalty: float = 0.0,
        xml_file: str | None = None,
        render_mode: str | None = None,
        width: int = DEFAULT_SIZE,
        height: int = DEFAULT_SIZE,
        camera_name: str | None = "side",
        camera_id: int | None = None,
        default_camera_config: dict[str, Any] | None = None,
        overlays: bool = True,
        max_geom: int = 10000,
    ) -> None:
        kwargs = dict(locals())
        for name in ("self", "scenario", "__class__"):
            kwargs.pop(name, None)
        self._closed = False
        utils.EzPickle.__init__(self, scenario, **kwargs)
        self.config = c = EnvConfig.from_arguments(scenario, kwargs)
        self.task: Task = c.task
        self.law: Law = c.law
        self.split = c.split
        self.scenario: Scenario = c.scenario
        self.bounds: Bounds = c.bounds
        self.action_mode = c.action_mode
        self.feedforward = c.feedforward
        self.fixed_gains: np.ndarray = c.fixed_gains
        self.objective_window = c.objective_window
        self.force_limit = c.force_limit
        self.terminate_on_force_limit = c.terminate_on_force_limit
        self.max_offset, self.max_torque = c.max_offset, c.max_torque
        self.reset_noise_scale = c.reset_noise_scale
        self.force_limit_penalty = c.force_limit_penalty
        self.divergence_penalty = c.divergence_penalty
        self.xml_file = xml_file
        self.default_camera_config = default_camera_config or DEFAULT_CAMERA_CONFIG
        self.overlays = bool(overlays)
        self.max_geom = int(max_geom)
        self._trail = rendering.Trail()

        # MujocoEnv: model and data (_initialize_simulation), init_qpos/qvel, the action space,
        # frame_skip, dt and the renderer. render_fps follows dt (MujocoEnv checks it).
        self.metadata = {"render_modes": list(RENDER_MODES)}
        MujocoEnv.__init__(
            self,
            c.model_path,
            c.frame_skip,
            observation_space=spaces.Box(-np.inf, np.inf, (len(OBSERVATION_NAMES),), np.float64),
            render_mode=render_mode,
            width=c.width,
            height=c.height,
            camera_id=camera_id,
            camera_name=camera_name,
            default_camera_config=self.default_camera_config,
            max_geom=self.max_geom,
        )
        self.metadata = {"render_modes": list(RENDER_MODES), "render_fps": round(1.0 / self.dt)}
        # The semantics: the core at N = 1, on this env's model.
        self._core = EnvCore(c, 1, threads=1, model=self.model, caller="Impedance2REnv.step")
        self._episode_seed: int | None = None
        self._core.reset(_ENV, [0], [None])  # at rest at A until the first reset
        self._result: StepResult | None = None
        self._sync_data()

    def _initialize_simulation(self) -> tuple[mujoco.MjModel, mujoco.MjData]:
        """The scenario's model (``EnvConfig.compile``) and data at rest at A."""
        model = self.config.compile(self.scenario)
        data = mujoco.MjData(model)
        initial_state(model, self.scenario, data)  # so MujocoEnv's init_qpos is the start at A
        return model, data

    def _load_scenario(self, scenario: Scenario) -> None:
        """A new scenario's model and data (a randomized task's reset), in the core too."""
        self.scenario = scenario
        self.model, self.data = self._initialize_simulation()
        self.init_qpos, self.init_qvel = self.data.qpos.copy(), self.data.qvel.copy()
        if self.mujoco_renderer is not None:  # it holds the old model: a new one on demand
            self.mujoco_renderer.close()
            self.mujoco_renderer = None
        self._core.set_scenario(0, scenario, self.model)
        self._core.use_models()

    def _sync_data(self) -> None:
        """``self.data`` is the core's simulation again (copied on its next read)."""
        self._data_stale = True

    @property
    def data(self) -> mujoco.MjData:
        """The env's ``MjData``: the core's simulation (state and derived fields), copied on
        the first read after a ``reset`` or ``step``; write the joints through ``set_state``."""
        if self.__dict__.get("_data_stale"):
            self._data_stale = False
            self._core.batch.get_data(0, self._data)
            if self._core.pos_pending[0]:  # the position pass a step leaves to the reader
                mujoco.mj_fwdPosition(self.model, self._data)  # with mj_sensorPos: the batch's
                mujoco.mj_sensorPos(self.model, self._data)  # forward(stage=mjSTAGE_POS)
        return self._data

    @data.setter
    def data(self, value: mujoco.MjData) -> None:
        self._data = value
        self._data_stale = False

    def _set_action_space(self) -> spaces.Box:
        n_act = self.law.dim if self.action_mode == "gains" else 2
        self.action_space = spaces.Box(-1.0, 1.0, shape=(n_act,), dtype=np.float32)
        return self.action_space

    def set_state(self, qpos: np.ndarray, qvel: np.ndarray) -> None:
        """Sets the joints (as ``MujocoEnv.set_state``: then ``mj_forward``), in the core."""
        qpos, qvel = np.asarray(qpos, dtype=float), np.asarray(qvel, dtype=float)
        if qpos.shape != (self.model.nq,) or qvel.shape != (self.model.nv,):
            raise InvalidParameterError(
                "qpos, qvel",
                (qpos.shape, qvel.shape),
                f"shapes ({self.model.nq},) and ({self.model.nv},)",
            )
        self._core.set_qpos_qvel(0, qpos, qvel)
        self._sync_data()

    @property
    def episode_steps(self) -> int:
        """Env steps that cover the whole scenario (the ``TimeLimit`` it needs)."""
        return episode_steps(self.scenario, self.frame_skip)

    @property
    def physics_step(self) -> int:
        """Physics steps taken since the last reset (the index of the next sample)."""
        return int(self._core.physics_step[0])

    @property
    def integral(self) -> np.ndarray:
        """The law's integral of the tracking error [m s] (the observation's last entries)."""
        return self._core.integral(_ENV)[0]

    @property
    def offset(self) -> np.ndarray:
        """The x_d shift of the offset mode in force [m] (zero in the other modes)."""
        return self._core.offset(_ENV)[0]

    @property
    def gains(self) -> np.ndarray:
        """The law's parameter vector in force (float64)."""
        return self._core.gains(_ENV)[0]

    @property
    def reference(self) -> Any:
        """The episode's desired trajectory (``Scenario.reference()``)."""
        return self.scenario.reference()

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Restores the start of the scenario (see Starting State); ``options`` takes no keys.

        The episode's key is ``seed``, or a draw from ``self.np_random`` when None: it picks a
        randomized task's wall (``Task.scenario_for``) and a noisy arm's torque noise, the
        same as ``evaluate(..., seed=key)`` uses.
        """
        self._check_open("reset")
        if seed is not None:  # before anything changes: the one seed rule of every entry point
            seed = check_seed(seed, required=True)
        if options:
            raise InvalidParameterError("options", options, "None or {} (no reset options)")
        gym.Env.reset(self, seed=seed)  # seeds self.np_random
        key = seed if seed is not None else int(self.np_random.integers(2**31))
        self._episode_seed = int(key)
        if not self.config.fixed_scenario:
            self._load_scenario(self.task.scenario_for(self._episode_seed, self.split))
        self._core.reset(_ENV, [self._episode_seed], [self.np_random])
        self._sync_data()
        self._trail.clear()
        if self.render_mode == "human":
            self.render()
        return self._get_obs(), self._info(None)

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Runs ``frame_skip`` physics steps with the action held (see the class docstring).

        Raises:
            InvalidParameterError: for an action that is not n finite real numbers.
            EnvironmentClosedError: after ``close()``.
        """
        self._check_open("step")
        a = finite_vector(action, self.action_space.shape[0], "action")
        result = self._core.step(_ENV, a[None])  # clipped to [-1, 1] there
        self._sync_data()
        if self.render_mode is not None:
            self._trail.add(self._core.tip[0])
        info = self._info(result)
        if 0 in result.metrics:  # the episode ends here (or TimeLimit cuts)
            info["metrics"] = result.metrics[0]
        if self.render_mode == "human":
            self.render()
        return self._get_obs(), float(result.reward[0]), bool(result.terminated[0]), False, info

    def _get_obs(self) -> np.ndarray:
        return self._core.observations()[0]

    def _info(self, result: StepResult | None) -> dict[str, Any]:
        """The core's info entries of this env, as Python scalars (arrays stay arrays)."""
        return {
            key: value[0] if value.ndim > 1 or value.dtype == object else value.item()
            for key, value in self._core.infos(_ENV, result).items()
        }

    def render(self) -> np.ndarray | tuple[np.ndarray, np.ndarray] | None:
        """An image of the current state in ``render_mode`` (None when it is None, or "human").

        Raises:
            EnvironmentClosedError: after ``close()``.
        """
        self._check_open("render")
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array'.")
            return None
        self.data.time  # noqa: B018  (a read copies the core's state into the renderer's data)
        return rendering.render_frame(self, super().render)

    def close(self) -> None:
        """Frees the renderer's OpenGL contexts and ends the env (a second call does nothing).

        After it, ``step``, ``reset`` and ``render`` raise ``EnvironmentClosedError``.
        """
        if self.mujoco_renderer is not None:
            super().close()
        self.mujoco_renderer = None
        self._closed = True

    def _check_open(self, method: str) -> None:
        if self._closed:
            raise EnvironmentClosedError(method)

    def __deepcopy__(self, memo: dict[int, Any]) -> Impedance2REnv:
        """An independent env in exactly this state, so both continue identically.

        Copied: the core's simulation and episode (time, qpos, qvel, warm start, the law's
        plugin_state row with its state and seed, the record), the generator, the scenario and
        the render trail. Not copied: the renderer's OpenGL contexts (the copy makes its own on
        its first frame).
        """
        new = type(self).__new__(type(self))
        memo[id(self)] = new
        new.__setstate__(copy.deepcopy(self.__getstate__(), memo))
        return new

    def __getstate__(self) -> dict[str, Any]:
        """What pickle keeps: the constructor's arguments (EzPickle's) and the state that
        ``__deepcopy__`` copies, so an unpickled env continues where this one stood (EzPickle
        alone rebuilds a fresh env, which the wrappers of ``gym.make`` would step unreset)."""
        state = {"_ezpickle_args": self._ezpickle_args, "_ezpickle_kwargs": self._ezpickle_kwargs}
        state["scenario"] = self.scenario
        state["core"] = self._core.get_state()
        state["attrs"] = {k: self.__dict__[k] for k in _COPIED if k in self.__dict__}
        state["spec"] = getattr(self, "spec", None)
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        type(self).__init__(self, *state["_ezpickle_args"], **state["_ezpickle_kwargs"])
        if "core" not in state:  # EzPickle's state: a fresh env, as before
            return
        if state["scenario"] != self.scenario:
            self._load_scenario(state["scenario"])
        self._core.set_state(state["core"])
        self._sync_data()
        self.__dict__.update(state["attrs"])
        self.spec = state["spec"]
        self.mujoco_renderer = None  # made on the first frame (a context does not travel)

    def overlay_state(self) -> dict[str, Any]:
        """What the overlays draw (``envs.rendering.overlay_state`` of this env's state)."""
        core = self._core
        return rendering.overlay_state(
            self.scenario,
            self.physics_step,
            self.data.site_xpos[core._site, :2],
            self.offset,
            float(core.fn_last[0]),
            self._trail,
            float(self.data.time),
            self.gains,
        )


def make_env(**kwargs: Any) -> gym.Env:
    """``gym.make``'s entry point: ``Impedance2REnv(**kwargs)`` in a ``TimeLimit`` of its episode.

    The limit is ``episode_steps(env.scenario, env.frame_skip)``: the env step that reaches
    t_end truncates, whatever ``frame_skip`` or scenario was given (``gym.make``'s own
    ``max_episode_steps=`` adds an outer limit, which can only end an episode earlier).
    """
    env = Impedance2REnv(**kwargs)
    return gym.wrappers.TimeLimit(env, env.episode_steps)
