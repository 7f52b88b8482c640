"""The Gymnasium environment ``Impedance2R-v0``: the paper's push-and-slide task, step by step."""

from __future__ import annotations

import math
import os
import warnings
from collections import deque
from collections.abc import Mapping
from typing import Any, ClassVar

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces, utils
from gymnasium.envs.mujoco import MujocoEnv
from gymnasium.envs.mujoco.mujoco_rendering import MujocoRenderer

from assets import ARM_XML
from controllers.exceptions import InvalidParameterError, UnknownNameError
from controllers.feedforward import check_feedforward
from controllers.gains import ImpedanceGains
from controllers.impedance import ImpedanceController
from controllers.paper import GAIN_BOUNDS, PAPER_OPTIMUM
from envs.health import CHECK_EVERY, MAX_JOINT_SPEED, divergence
from envs.model import initial_state, make_model, motor_ctrl_indices, sensor_slice
from envs.objective import integrand
from envs.registration import DEFAULT_FRAME_SKIP
from envs.rendering import overlay_markers
from envs.scenario import PHASES, Scenario

ACTION_MODES: tuple[str, ...] = ("gains", "offset", "torque")
OBJECTIVE_WINDOWS: tuple[str, ...] = ("contact", "episode")
RENDER_MODES: tuple[str, ...] = ("human", "rgb_array", "depth_array", "rgbd_tuple")
DEFAULT_SIZE = 480
#: Free-camera settings used when neither ``camera_name`` nor ``camera_id`` is given.
DEFAULT_CAMERA_CONFIG: dict[str, Any] = {
    "distance": 2.6,
    "azimuth": 90.0,
    "elevation": -90.0,
    "lookat": np.array([0.6, 0.75, 0.0]),
}
#: Names of the observation entries, in order (see the class docstring).
OBSERVATION_NAMES: tuple[str, ...] = (
    "q1",
    "q2",
    "qdot1",
    "qdot2",
    "x",
    "y",
    "xdot",
    "ydot",
    "x_d",
    "y_d",
    "xdot_d",
    "ydot_d",
    "fn",
    "f_d",
    "time",
    "phase",
    "in_contact",
    "integral_x",
    "integral_y",
)

_LO = np.array([lo for lo, _ in GAIN_BOUNDS])
_HI = np.array([hi for _, hi in GAIN_BOUNDS])


def action_to_gains(action: np.ndarray | list[float] | tuple[float, ...]) -> ImpedanceGains:
    """Maps a ``"gains"`` action in [-1, 1]^3 affinely onto ``GAIN_BOUNDS`` (clipped first).

    g = lo + (a + 1) / 2 * (hi - lo), so -1 -> lower bound, +1 -> upper bound.

    Raises:
        InvalidParameterError: if the action is not three finite numbers.
    """
    a = _finite_vector(action, 3, "action")
    a = np.clip(a, -1.0, 1.0)
    return ImpedanceGains.from_array(_LO + (a + 1.0) * 0.5 * (_HI - _LO))


def gains_to_action(
    gains: ImpedanceGains | np.ndarray | list[float] | tuple[float, ...],
) -> np.ndarray:
    """The ``"gains"`` action (float64, in [-1, 1]^3) that selects ``gains``.

    Raises:
        InvalidParameterError: if a gain is outside ``GAIN_BOUNDS`` (not reachable by an action).
    """
    g = gains.as_array() if isinstance(gains, ImpedanceGains) else _finite_vector(gains, 3, "gains")
    for name, value, lo, hi in zip("kbi", g.tolist(), _LO.tolist(), _HI.tolist(), strict=True):
        if not lo <= value <= hi:
            raise InvalidParameterError(name, value, f"in [{lo}, {hi}] (controllers.GAIN_BOUNDS)")
    return 2.0 * (g - _LO) / (_HI - _LO) - 1.0


def _finite_vector(value: object, n: int, name: str) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise InvalidParameterError(name, value, f"{n} finite numbers") from None
    if arr.shape != (n,) or not np.all(np.isfinite(arr)):
        raise InvalidParameterError(name, value, f"{n} finite numbers")
    return arr


class Impedance2REnv(MujocoEnv, utils.EzPickle):
    r"""A 2R planar arm that pushes 50 N on a wall inclined at 65 deg while sliding along it.

    ## Description
    The task of *Jacobian-transpose impedance control of a 2R arm tuned by the Bees Algorithm*:
    the tip starts at rest at A in free space, follows a minimum-jerk path to B on the wall
    (t in [0, 5) s), ramps the push force from 0 to F_d = 50 N at B ([5, 7) s) and slides from B
    to C up the wall holding the force ([7, 12) s). The physics runs at 1 kHz (``timestep``
    0.001 s, Euler) in the model of ``envs.make_model``; the impedance law of
    ``controllers.ImpedanceController`` (F = k e + b e_dot + i int(e) + F_d n,
    tau = J^T F + tau_ff) runs at **every physics step**, between ``mj_step1`` and ``mj_step2``,
    exactly as in ``envs.simulate``. One env step is ``frame_skip`` physics steps (default 10,
    so ``dt`` = 0.01 s and an episode is 1200 env steps) with the action held.

    The env is a ``gymnasium.envs.mujoco.MujocoEnv``: it has its ``model``, ``data``,
    ``frame_skip``, ``dt``, ``init_qpos``/``init_qvel``, ``set_state``, ``state_vector``,
    ``get_body_com``, ``reset`` (through ``reset_model``), ``mujoco_renderer``, ``render`` and
    ``close``. The model is built by ``envs.make_model(scenario)`` (or read from ``xml_file``);
    ``step`` is the env's own, since the impedance law must run inside every physics step
    (``MujocoEnv.do_simulation`` holds ``ctrl`` over plain ``mj_step`` calls).

    ## Action Space
    ``Box(-1, 1, (n,), float64)`` in every mode (float64 so that a gain set maps onto an action
    and back without float32 rounding). Actions outside [-1, 1] are **clipped** to the space;
    a NaN or infinite entry, or a wrong shape, raises ``ValueError``
    (``controllers.InvalidParameterError``).

    ``action_mode="gains"`` (default, variable impedance), n = 3, mapped affinely onto the
    paper's search box ``controllers.GAIN_BOUNDS`` (``action_to_gains``/``gains_to_action``):

    | Num | Action                     | Min | Max | Maps onto          | Unit      |
    |-----|----------------------------|-----|-----|--------------------|-----------|
    | 0   | spring gain k              | -1  | 1   | k in [0, 30]       | N/m       |
    | 1   | damping gain b             | -1  | 1   | b in [0, 5]        | N s/m     |
    | 2   | integral gain i            | -1  | 1   | i in [0, 5]        | N/(m s)   |

    ``action_mode="offset"``, n = 2: the gains are fixed (``fixed_gains``, default the paper's
    optimum ``controllers.PAPER_OPTIMUM``) and the action shifts the virtual trajectory x_d seen
    by the impedance law by ``max_offset * action`` metres (world x, y); the reward still scores
    the nominal x_d.

    | Num | Action                     | Min | Max | Maps onto                       | Unit |
    |-----|----------------------------|-----|-----|---------------------------------|------|
    | 0   | x offset of x_d            | -1  | 1   | [-max_offset, max_offset]       | m    |
    | 1   | y offset of x_d            | -1  | 1   | [-max_offset, max_offset]       | m    |

    ``action_mode="torque"``, n = 2: raw joint torques ``max_torque * action`` added to the
    feedforward tau_ff (no impedance law), for agents that learn from scratch.

    | Num | Action                     | Min | Max | Maps onto                       | Unit |
    |-----|----------------------------|-----|-----|---------------------------------|------|
    | 0   | shoulder torque            | -1  | 1   | [-max_torque, max_torque]       | N m  |
    | 1   | elbow torque               | -1  | 1   | [-max_torque, max_torque]       | N m  |

    ## Observation Space
    ``Box(-inf, inf, (19,), float64)``, the state after the env step (names in
    ``OBSERVATION_NAMES``). The targets are those of the next physics step.

    | Num | Observation                                             | Min  | Max | Unit        |
    |-----|---------------------------------------------------------|------|-----|-------------|
    | 0   | shoulder angle q1 (from the ground axis)                | -Inf | Inf | rad         |
    | 1   | elbow angle q2 (relative to link 1)                     | -Inf | Inf | rad         |
    | 2   | shoulder angular velocity                               | -Inf | Inf | rad/s       |
    | 3   | elbow angular velocity                                  | -Inf | Inf | rad/s       |
    | 4   | tip x (site ``tip``)                                    | -Inf | Inf | m           |
    | 5   | tip y                                                   | -Inf | Inf | m           |
    | 6   | tip x velocity                                          | -Inf | Inf | m/s         |
    | 7   | tip y velocity                                          | -Inf | Inf | m/s         |
    | 8   | desired tip x, x_d (nominal, without offset)            | -Inf | Inf | m           |
    | 9   | desired tip y                                           | -Inf | Inf | m           |
    | 10  | desired tip x velocity                                  | -Inf | Inf | m/s         |
    | 11  | desired tip y velocity                                  | -Inf | Inf | m/s         |
    | 12  | normal force Fn on the tip in the last physics step     | -Inf | Inf | N           |
    | 13  | target normal force F_d                                 | -Inf | Inf | N           |
    | 14  | simulation time t                                       | -Inf | Inf | s           |
    | 15  | scenario phase: 0 approach, 1 push (ramp), 2 slide      | -Inf | Inf | -           |
    | 16  | 1 if the tip touched the wall during the last physics step, else 0 | -Inf | Inf | - |
    | 17  | x of the impedance integral state int(x_d - x) dt      | -Inf | Inf | m s         |
    | 18  | y of the impedance integral state                       | -Inf | Inf | m s         |

    Fn is filtered when the scenario sets ``force_filter_hz`` (as in ``f_obj``). In ``"torque"``
    mode entries 17-18 are the same integral of the tracking error, computed
    by the env (no impedance law uses it).

    ## Rewards
    reward = reward_position + reward_force + reward_force_limit + reward_divergence, where,
    summed over the ``frame_skip`` physics steps k of the env step that lie in the objective
    window, with the integrand of ``envs.objective.integrand`` (Eq. 12):

    - *reward_position* = -dt_phys * w * sum |x_d[k] - x[k]|^2 (nominal x_d, tip before the
      step; w = ``scenario.position_weight``, 1 as in the paper),
    - *reward_force* = -dt_phys * sum (Fn[k] - F_d[k])^2,
    - *reward_force_limit* = -``force_limit_penalty`` * dt_phys * (number of physics steps with
      Fn > ``force_limit``); 0 by default (no limit),
    - *reward_divergence* = -``divergence_penalty`` on the step that diverges (0 by default); on
      that step the position and force terms are 0 (the state is not trustworthy).

    The objective window (``objective_window="contact"``, default) runs from the first physics
    step in contact with the wall to the end of the scenario (t_end = 12 s), as in ``f_obj``, so
    a ``"gains"`` episode with a constant action equal to gains g returns sum(reward) =
    -``envs.simulate(g).f_obj``. Outside the window the reward is 0. Caveat for RL: an agent that
    never touches the wall collects 0, the best possible return (``simulate`` scores it +inf);
    ``objective_window="episode"`` scores every step from t = 0 instead. ``info`` holds every
    term, and they add up to the reward exactly in the order above.

    ## Starting State
    At rest at A (``Scenario.initial_qpos``), integral state 0, time 0, no contact seen yet:
    exactly the start of ``envs.simulate``. With ``reset_noise_scale`` = s > 0, qpos and qvel get
    independent U[-s, s] perturbations drawn from ``self.np_random``.

    ## Episode End
    ### Termination
    - the simulation diverges (``envs.health.divergence``: a MuJoCo instability warning, a
      non-finite state or a joint speed above 100 rad/s); ``info["diverged"]`` is True and
      ``info["reason"]`` says why;
    - optionally, with ``force_limit`` set and ``terminate_on_force_limit=True``, Fn above it.

    ### Truncation
    The env itself never truncates. ``gym.make`` adds a ``TimeLimit`` of 1200 steps = the whole
    12 s scenario at the default ``frame_skip``; with another ``frame_skip`` or scenario pass
    ``max_episode_steps=envs.registration.episode_steps(scenario, frame_skip)``. Stepped past the
    end, the reference holds its last sample and the reward is 0.

    ## Arguments
    ```python
    import gymnasium as gym
    import envs

    gym.register_envs(envs)
    env = gym.make("Impedance2R-v0", action_mode="offset", render_mode="rgb_array")
    ```

    | Parameter                  | Type          | Default         | Description                  |
    |----------------------------|---------------|-----------------|------------------------------|
    | `scenario`                 | Scenario/dict | `Scenario()`    | the task (dict: its fields)  |
    | `action_mode`              | str           | `"gains"`       | `gains`, `offset`, `torque`  |
    | `frame_skip`               | int           | `10`            | physics steps per env step   |
    | `feedforward`              | str           | `"gravity"`     | tau_ff, `FEEDFORWARD_MODES`  |
    | `fixed_gains`              | (k, b, i)     | `PAPER_OPTIMUM` | gains of `offset` mode       |
    | `max_offset`               | float         | `0.05`          | largest x_d shift [m]        |
    | `max_torque`               | float         | `100.0`         | largest action torque [N m]  |
    | `objective_window`         | str           | `"contact"`     | `contact` (paper), `episode` |
    | `reset_noise_scale`        | float         | `0.0`           | U[-s, s] on qpos, qvel       |
    | `force_limit`              | float/None    | `None`          | Fn threshold [N]             |
    | `force_limit_penalty`      | float         | `0.0`           | penalty weight [1/s]         |
    | `terminate_on_force_limit` | bool          | `False`         | terminate on Fn > limit      |
    | `divergence_penalty`       | float         | `0.0`           | subtracted on divergence     |
    | `xml_file`                 | str/None      | `None`          | MJCF instead of `make_model` |
    | `render_mode`              | str/None      | `None`          | see `metadata`               |
    | `width`, `height`          | int           | `480`, `480`    | image size [px]              |
    | `camera_name`              | str/None      | `"side"`        | a camera of the model        |
    | `camera_id`                | int/None      | `None`          | a camera by id               |
    | `default_camera_config`    | dict/None     | top-down view   | free camera (`MjvCamera`)    |
    | `overlays`                 | bool          | `True`          | path, x_d, trail, forces     |
    | `max_geom`                 | int           | `10000`         | render scene capacity        |

    ``fixed_gains`` are also the gains in force before the first ``"gains"`` action. With
    ``camera_name=None`` and ``camera_id=None`` the free camera of ``default_camera_config`` is
    used. ``xml_file`` must keep the names of ``assets/impedance2r.xml`` and match the scenario.

    Rendering is Gymnasium's ``MujocoRenderer`` (``self.mujoco_renderer``); its viewer, and with
    it the OpenGL context, is created on the first ``render()`` call. ``"rgb_array"``,
    ``"depth_array"`` (metres, without overlays) and ``"rgbd_tuple"`` (one frame: its depth
    shows the overlays too) render offscreen (``import envs`` selects ``MUJOCO_GL=egl`` when no
    display is present); ``"human"`` opens Gymnasium's MuJoCo window viewer (glfw, needs a
    display). The overlays are markers of the viewer (``envs.rendering.overlay_markers``);
    shadows and reflections are off.

    ## Version History
    * v0: initial version.
    """

    metadata: ClassVar[dict[str, Any]] = {  # per instance: render_fps = 1 / dt
        "render_modes": list(RENDER_MODES),
        "render_fps": round(1.0 / (Scenario().timestep * DEFAULT_FRAME_SKIP)),
    }

    def __init__(
        self,
        scenario: Scenario | Mapping[str, Any] | None = None,
        *,
        action_mode: str = "gains",
        frame_skip: int = DEFAULT_FRAME_SKIP,
        feedforward: str = "gravity",
        fixed_gains: ImpedanceGains | tuple[float, float, float] | np.ndarray = PAPER_OPTIMUM,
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
        utils.EzPickle.__init__(
            self,
            scenario,
            action_mode=action_mode,
            frame_skip=frame_skip,
            feedforward=feedforward,
            fixed_gains=fixed_gains,
            max_offset=max_offset,
            max_torque=max_torque,
            objective_window=objective_window,
            reset_noise_scale=reset_noise_scale,
            force_limit=force_limit,
            force_limit_penalty=force_limit_penalty,
            terminate_on_force_limit=terminate_on_force_limit,
            divergence_penalty=divergence_penalty,
            xml_file=xml_file,
            render_mode=render_mode,
            width=width,
            height=height,
            camera_name=camera_name,
            camera_id=camera_id,
            default_camera_config=default_camera_config,
            overlays=overlays,
            max_geom=max_geom,
        )
        if scenario is None:
            scenario = Scenario()
        elif isinstance(scenario, Mapping):
            scenario = Scenario(**scenario)
        elif not isinstance(scenario, Scenario):
            raise InvalidParameterError(
                "scenario", scenario, "a Scenario, a dict of its fields or None"
            )
        self.scenario: Scenario = scenario
        if action_mode not in ACTION_MODES:
            raise UnknownNameError("action mode", str(action_mode), ACTION_MODES)
        if objective_window not in OBJECTIVE_WINDOWS:
            raise UnknownNameError("objective window", str(objective_window), OBJECTIVE_WINDOWS)
        if render_mode is not None and render_mode not in RENDER_MODES:
            raise UnknownNameError("render mode", str(render_mode), RENDER_MODES)
        _check_int(frame_skip, "frame_skip", 1)
        _check_int(width, "width", 1)
        _check_int(height, "height", 1)
        _check_int(max_geom, "max_geom", 100)
        _check_number(max_offset, "max_offset", positive=True)
        _check_number(max_torque, "max_torque", positive=True)
        _check_number(reset_noise_scale, "reset_noise_scale")
        _check_number(force_limit_penalty, "force_limit_penalty")
        _check_number(divergence_penalty, "divergence_penalty")
        if force_limit is not None:
            _check_number(force_limit, "force_limit", positive=True)
        if camera_name is not None and camera_id is not None:
            raise InvalidParameterError("camera_id", camera_id, "None when camera_name is given")
        self.action_mode = action_mode
        self.feedforward = check_feedforward(feedforward)
        self.fixed_gains = (
            fixed_gains
            if isinstance(fixed_gains, ImpedanceGains)
            else ImpedanceGains.from_array(fixed_gains)
        )
        self.max_offset = float(max_offset)
        self.max_torque = float(max_torque)
        self.objective_window = objective_window
        self.reset_noise_scale = float(reset_noise_scale)
        self.force_limit = None if force_limit is None else float(force_limit)
        self.force_limit_penalty = float(force_limit_penalty)
        self.terminate_on_force_limit = bool(terminate_on_force_limit)
        self.divergence_penalty = float(divergence_penalty)
        self.xml_file = xml_file
        self.default_camera_config = (
            DEFAULT_CAMERA_CONFIG if default_camera_config is None else default_camera_config
        )
        self.overlays = bool(overlays)
        self.max_geom = int(max_geom)
        self._trail: deque[tuple[float, float]] = deque(maxlen=2000)

        # -- MujocoEnv: model and data (_initialize_simulation), init_qpos/qvel, action space
        # (_set_action_space), frame_skip, dt and the renderer. render_fps is set afterwards, from
        # dt (MujocoEnv checks a render_fps in metadata against dt, and frame_skip varies).
        self.metadata = {"render_modes": list(RENDER_MODES)}
        observation_space = spaces.Box(
            -np.inf, np.inf, shape=(len(OBSERVATION_NAMES),), dtype=np.float64
        )
        model_path = (
            str(ARM_XML)
            if xml_file is None
            else os.path.abspath(os.path.expanduser(os.fspath(xml_file)))
        )
        MujocoEnv.__init__(
            self,
            model_path,
            int(frame_skip),
            observation_space=observation_space,
            render_mode=render_mode,
            width=int(width),
            height=int(height),
            camera_id=camera_id,
            camera_name=camera_name,
            default_camera_config=self.default_camera_config,
            max_geom=self.max_geom,
        )
        self.metadata = {"render_modes": list(RENDER_MODES), "render_fps": round(1.0 / self.dt)}

        # -- the task --------------------------------------------------------------------------
        self.reference = scenario.reference()
        self._n = self.reference.n
        self._dt_phys = float(self.model.opt.timestep)
        self.controller = ImpedanceController(
            self.model, self.reference, self.fixed_gains, feedforward=self.feedforward
        )
        motors = motor_ctrl_indices(self.model)
        self._ctrl_slice = (
            slice(int(motors[0]), int(motors[0]) + 2) if motors[1] == motors[0] + 1 else motors
        )
        pos, vel = sensor_slice(self.model, "tip_pos"), sensor_slice(self.model, "tip_vel")
        self._pos_col = pos.start
        self._vel_col = vel.start
        self._contact_col = sensor_slice(self.model, "wall_contact").start
        self._site = self.model.site("tip").id
        self._sensor_buf = np.zeros((self.frame_skip, self.model.nsensordata))
        self._jac = np.zeros((3, self.model.nv))
        hz = scenario.force_filter_hz
        self._alpha = None if hz is None else 1.0 - math.exp(-2.0 * math.pi * hz * self._dt_phys)
        self._x_d_list = self.reference.x.tolist()
        self._xdot_d_list = self.reference.xdot.tolist()
        self._f_d_list = self.reference.force.tolist()

        self._reset_episode_state()
        self._kinematics()

    # -- MujocoEnv hooks ---------------------------------------------------------------------------
    def _initialize_simulation(self) -> tuple[mujoco.MjModel, mujoco.MjData]:
        """The scenario's model (``envs.make_model``, or ``xml_file``) and data at rest at A."""
        if self.xml_file is None:
            model = make_model(self.scenario)
            # As MujocoEnv: grow (never shrink) the offscreen framebuffer to the image size.
            model.vis.global_.offwidth = max(model.vis.global_.offwidth, self.width)
            model.vis.global_.offheight = max(model.vis.global_.offheight, self.height)
            data = mujoco.MjData(model)
        else:
            model, data = super()._initialize_simulation()
        initial_state(model, self.scenario, data)  # so MujocoEnv's init_qpos is the start at A
        return model, data

    def _set_action_space(self) -> spaces.Box:
        n_act = 3 if self.action_mode == "gains" else 2
        self.action_space = spaces.Box(-1.0, 1.0, shape=(n_act,), dtype=np.float64)
        return self.action_space

    def reset_model(self) -> np.ndarray:
        """The start of the scenario (see Starting State), after MujocoEnv's ``mj_resetData``."""
        qpos, qvel = self.init_qpos, self.init_qvel
        s = self.reset_noise_scale
        if s > 0:
            rng = self.np_random
            qpos = qpos + rng.uniform(-s, s, size=self.model.nq)
            qvel = qvel + rng.uniform(-s, s, size=self.model.nv)
        self.set_state(qpos, qvel)
        self._reset_episode_state()
        self._kinematics()
        return self._observation()

    def _get_reset_info(self) -> dict[str, Any]:
        return self._info(0.0, 0.0, 0.0, 0.0, False, False, "")

    # -- properties ------------------------------------------------------------------------------
    @property
    def episode_steps(self) -> int:
        """Env steps that cover the whole scenario (the ``TimeLimit`` it needs)."""
        return math.ceil(self._n / self.frame_skip)

    @property
    def physics_step(self) -> int:
        """Physics steps taken since the last reset (the index k of the next sample)."""
        return self._k

    @property
    def gains(self) -> ImpedanceGains:
        """The impedance gains in force."""
        return self.controller.gains

    # -- Gymnasium API -----------------------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Restores the start of the scenario (see Starting State); ``options`` takes no keys."""
        if options:
            raise InvalidParameterError("options", options, "None or {} (no reset options)")
        # MujocoEnv.reset: seeds, mj_resetData (qpos, qvel, act, warnings, time, warm start),
        # reset_model(), _get_reset_info() and, in "human" mode, a frame.
        return super().reset(seed=seed, options=options)

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Runs ``frame_skip`` physics steps with the action held (see the class docstring)."""
        a = self._check_action(action)
        mode = self.action_mode
        if mode == "gains":
            if a != self._last_action:
                self.controller.set_gains(
                    ImpedanceGains(
                        *(
                            lo + (v + 1.0) * 0.5 * (hi - lo)
                            for v, (lo, hi) in zip(a, GAIN_BOUNDS, strict=True)
                        )
                    )
                )
            self._last_action = a
        elif mode == "offset":
            self._offset = (a[0] * self.max_offset, a[1] * self.max_offset)
        else:
            self._extra_torque = (a[0] * self.max_torque, a[1] * self.max_torque)

        m, d = self.model, self.data
        step1, step2 = mujoco.mj_step1, mujoco.mj_step2
        ctrl, sd, buf = self._ctrl, self._sd, self._sensor_buf
        cs = self._ctrl_slice
        n, k0, fs = self._n, self._k, self.frame_skip
        last = n - 1
        if mode == "torque":
            for j in range(fs):
                k = k0 + j
                step1(m, d)
                ctrl[cs] = self._torque_mode(k if k < n else last)
                step2(m, d)
                buf[j] = sd
        else:
            torque = self.controller.torque
            offset = self._offset if mode == "offset" else None
            for j in range(fs):
                k = k0 + j
                step1(m, d)
                ctrl[cs] = torque(d, k if k < n else last, offset)
                step2(m, d)
                buf[j] = sd
        self._k = k0 + fs

        # -- measurements of the fs samples ------------------------------------------------------
        c = self._contact_col
        found = buf[:, c].tolist()
        fn = buf[:, c + 1]
        if self._alpha is not None:  # the first-order sensor of objective.filter_force, stepwise
            y, alpha = self._fn_filtered, self._alpha
            fn = fn.copy()
            for j in range(fs):
                y += alpha * (fn[j] - y)
                fn[j] = y
            self._fn_filtered = y
        touched = any(f > 0 for f in found)
        if self._k1 is None and touched:
            self._k1 = k0 + next(j for j, f in enumerate(found) if f > 0)
        self._fn_last = float(fn[-1])
        self._found_last = found[-1] > 0

        # -- health -------------------------------------------------------------------------------
        reason = ""
        w0, w1 = d.qvel.tolist()
        # Cheap test every env step (MuJoCo resets the state, clock included, on a bad qpos, qvel
        # or qacc); the full check of envs.health every CHECK_EVERY physics steps, as simulate.
        expected = self._k * self._dt_phys
        if (
            abs(d.time - expected) > 0.5 * self._dt_phys
            or not (abs(w0) <= MAX_JOINT_SPEED and abs(w1) <= MAX_JOINT_SPEED)
            or self._k // CHECK_EVERY != k0 // CHECK_EVERY
        ):
            reason = divergence(d, expected) or ""
        diverged = bool(reason)

        # -- reward --------------------------------------------------------------------------------
        r_pos = r_force = r_limit = r_div = 0.0
        start = 0 if self.objective_window == "episode" else self._k1
        if diverged:
            r_div = -self.divergence_penalty
        elif start is not None:
            lo, hi = max(start - k0, 0), min(n - k0, fs)
            if hi > lo:
                ref = self.reference
                p = self._pos_col
                pos, force = integrand(
                    ref.x[k0 + lo : k0 + hi],
                    buf[lo:hi, p : p + 2],
                    fn[lo:hi],
                    ref.force[k0 + lo : k0 + hi],
                )
                dt = self._dt_phys
                w = self.scenario.position_weight  # 1 = Eq. 12 as printed
                r_pos, r_force = -dt * w * sum(pos.tolist()), -dt * sum(force.tolist())
        over = False
        if self.force_limit is not None:
            n_over = int(np.count_nonzero(fn > self.force_limit))
            over = n_over > 0
            r_limit = -self.force_limit_penalty * self._dt_phys * n_over
        reward = r_pos + r_force + r_limit + r_div
        terminated = diverged or (over and self.terminate_on_force_limit)

        if diverged and not (np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))):
            observation = np.nan_to_num(self._observation(), nan=0.0, posinf=0.0, neginf=0.0)
        else:
            self._kinematics()
            observation = self._observation()
        if self.render_mode is not None:
            self._record_trail()
        info = self._info(r_pos, r_force, r_limit, r_div, touched, over, reason)
        if self.render_mode == "human":
            self.render()
        return observation, reward, terminated, False, info

    def render(self) -> np.ndarray | tuple[np.ndarray, np.ndarray] | None:
        """An image of the current state in ``render_mode`` (None when it is None, or "human")."""
        if self.render_mode is None:
            gym.logger.warn(
                "render() called without a render_mode; pass render_mode='rgb_array' to gym.make."
            )
            return None
        if self.mujoco_renderer is None:  # closed: a new renderer, as MujocoEnv.__init__ makes
            self.mujoco_renderer = MujocoRenderer(
                self.model,
                self.data,
                self.default_camera_config,
                self.width,
                self.height,
                self.max_geom,
                self.camera_id,
                self.camera_name,
            )
        self._check_camera()
        if self.render_mode == "human" and self.mujoco_renderer.viewer is None:
            _check_display()  # glfw would abort the process (a C assertion) without a display
        viewer = self.mujoco_renderer._get_viewer(self.render_mode)  # created on the first frame
        # Gymnasium makes a viewer's context current only when one env holds several; several
        # envs of one process each hold their own, so select it before every frame.
        viewer.make_context_current()
        flags = viewer.scn.flags
        flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0  # ~5x faster on a CPU renderer (llvmpipe)
        flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
        if self.overlays and self.render_mode != "depth_array":
            room = viewer.scn.maxgeom - self.model.ngeom - self.model.nsite - 16
            for marker in overlay_markers(self.scenario, self.overlay_state(), room):
                viewer.add_marker(**marker)
        frame = super().render()
        if self.render_mode == "depth_array":
            return self._depth_in_metres(frame)
        if self.render_mode == "rgbd_tuple":
            return frame[0], self._depth_in_metres(frame[1])
        return frame

    def close(self) -> None:
        """Frees the renderer's OpenGL contexts (a later ``render()`` creates new ones)."""
        super().close()
        self.mujoco_renderer = None

    # -- what viewers and recorders read ----------------------------------------------------------
    def overlay_state(self) -> dict[str, Any]:
        """What the overlays draw: tip, x_d (with offset), Fn, F_d, the trail and the gains."""
        kk = min(self._k, self._n - 1)
        x_d = self._x_d_list[kk]
        if self.action_mode == "offset":
            x_d = [x_d[0] + self._offset[0], x_d[1] + self._offset[1]]
        tip = self.data.site_xpos[self._site, :2].tolist()
        return {
            "tip": tip,
            "x_d": x_d,
            "fn": self._fn_last,
            "f_d": self._f_d_list[kk],
            "trail": list(self._trail),
            "time": float(self.data.time),
            "gains": self.controller.gains,
            "phase": PHASES[self._phase(self._k)],
        }

    # -- internals ------------------------------------------------------------------------------
    def _reset_episode_state(self) -> None:
        self._k = 0
        self._k1: int | None = None
        self._fn_filtered = 0.0
        self._fn_last = 0.0
        self._found_last = False
        self._last_action: list[float] | None = None
        self._offset = (0.0, 0.0)
        self._extra_torque = (0.0, 0.0)
        self._integral = [0.0, 0.0]
        self.controller.reset()
        self.controller.set_gains(self.fixed_gains)
        self._trail.clear()
        # Views on MjData's buffers: cached once, valid for the life of self.data.
        self._ctrl = self.data.ctrl
        self._sd = self.data.sensordata

    def _check_action(self, action: np.ndarray) -> list[float]:
        try:
            values = np.asarray(action, dtype=np.float64).reshape(-1).tolist()
        except (TypeError, ValueError):
            raise InvalidParameterError("action", action, "an array of finite numbers") from None
        n = self.action_space.shape[0]
        if len(values) != n or np.ndim(action) > 1:
            raise InvalidParameterError("action", action, f"shape ({n},)")
        out = []
        for v in values:
            if not math.isfinite(v):
                raise InvalidParameterError(
                    "action", action, "finite numbers (NaN and inf are rejected; others clipped)"
                )
            out.append(-1.0 if v < -1.0 else (1.0 if v > 1.0 else v))
        return out

    def _torque_mode(self, k: int) -> tuple[float, float]:
        """tau = tau_ff + action torque, and the tracking-error integral (no impedance law)."""
        d = self.data
        x0, x1 = d.site_xpos[self._site, :2].tolist()
        xd0, xd1 = self._x_d_list[k]
        i0, i1 = self._integral
        dt = self._dt_phys
        self._integral = [i0 + (xd0 - x0) * dt, i1 + (xd1 - x1) * dt]
        f0, f1 = self.controller.feedforward_torque(d, k)
        e0, e1 = self._extra_torque
        return f0 + e0, f1 + e1

    def _kinematics(self) -> None:
        """Recomputes positions and the tip Jacobian at the current qpos (no dynamics)."""
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_comPos(self.model, self.data)
        mujoco.mj_jacSite(self.model, self.data, self._jac, None, self._site)

    def _phase(self, k: int) -> int:
        t = k * self._dt_phys  # the reference grid t_k = k dt, extended past its end
        s = self.scenario
        return int(t >= s.t_contact) + int(t >= s.t_slide_start)

    def _observation(self) -> np.ndarray:
        d = self.data
        q0, q1 = d.qpos.tolist()
        w0, w1 = d.qvel.tolist()
        x0, x1 = d.site_xpos[self._site, :2].tolist()
        (j00, j01), (j10, j11) = self._jac[:2].tolist()
        kk = self._k if self._k < self._n else self._n - 1
        xd0, xd1 = self._x_d_list[kk]
        vd0, vd1 = self._xdot_d_list[kk] if self._k < self._n else (0.0, 0.0)
        integral = (
            self._integral if self.action_mode == "torque" else self.controller.integral.tolist()
        )
        return np.array(
            [
                q0,
                q1,
                w0,
                w1,
                x0,
                x1,
                j00 * w0 + j01 * w1,
                j10 * w0 + j11 * w1,
                xd0,
                xd1,
                vd0,
                vd1,
                self._fn_last,
                self._f_d_list[kk],
                d.time,
                float(self._phase(self._k)),
                float(self._found_last),
                integral[0],
                integral[1],
            ]
        )

    def _info(
        self,
        r_pos: float,
        r_force: float,
        r_limit: float,
        r_div: float,
        touched: bool,
        over: bool,
        reason: str,
    ) -> dict[str, Any]:
        k_last = max(self._k - 1, 0)
        kk = min(k_last, self._n - 1)
        g = self.controller.gains
        info = {
            "reward_position": r_pos,
            "reward_force": r_force,
            "reward_force_limit": r_limit,
            "reward_divergence": r_div,
            "fn": self._fn_last,
            "f_d": self._f_d_list[kk],
            "gains": np.array([g.k, g.b, g.i]),
            "phase": self._phase(k_last),
            "time": float(self.data.time),
            "in_contact": touched,
            "in_window": self._k1 is not None and self._k1 < self._k,
            "force_limit_exceeded": over,
            "diverged": bool(reason),
            "reason": reason,
        }
        if self.action_mode == "offset":
            info["offset"] = np.array(self._offset)
        elif self.action_mode == "torque":
            info["torque"] = np.array(self._extra_torque)
        return info

    def _check_camera(self) -> None:
        """Raises ValueError for a camera the model lacks (MujocoRenderer falls back silently)."""
        m = self.model
        if self.camera_name is not None and self.mujoco_renderer.camera_id < 0:
            names = tuple(m.camera(i).name for i in range(m.ncam))
            raise ValueError(f"unknown camera {self.camera_name!r}; the model has {names}")
        if self.camera_id is not None and not -1 <= self.camera_id < m.ncam:
            raise ValueError(f"camera_id={self.camera_id} is out of range [-1, {m.ncam})")

    def _depth_in_metres(self, depth: np.ndarray) -> np.ndarray:
        """The viewer's depth buffer as distances [m], as ``mujoco.Renderer`` returns them."""
        extent = self.model.stat.extent
        near, far = self.model.vis.map.znear * extent, self.model.vis.map.zfar * extent
        viewer = self.mujoco_renderer.viewer
        z = depth.astype(np.float64)  # in [0, 1]
        if viewer.con.readDepthMap == mujoco.mjtDepthMap.mjDEPTH_ZERONEAR:
            z = 1.0 - z  # as mjDEPTH_ZEROFAR: 1 at the near plane, 0 at the far plane
        if viewer.scn.camera[0].orthographic:
            return (far - z * (far - near)).astype(np.float32)
        return (far * near / (z * (far - near) + near)).astype(np.float32)

    def _record_trail(self) -> None:
        x0, x1 = self.data.site_xpos[self._site, :2].tolist()
        trail = self._trail
        if not trail or (x0 - trail[-1][0]) ** 2 + (x1 - trail[-1][1]) ** 2 > 1e-5:
            trail.append((x0, x1))


def _check_display() -> None:
    """Raises RuntimeError when glfw cannot start (no display), before a window is attempted."""
    import glfw

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # glfw warns with its error message; ours says more
        try:
            ok = glfw.init()
        except glfw.GLFWError:
            ok = False
    if not ok:
        raise RuntimeError(
            "render_mode='human' needs a display: glfw could not initialise (no DISPLAY or "
            "WAYLAND_DISPLAY?); render offscreen with render_mode='rgb_array' instead."
        )


def _check_int(value: object, name: str, minimum: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < minimum:
        raise InvalidParameterError(name, value, f"an integer >= {minimum}")


def _check_number(value: object, name: str, *, positive: bool = False) -> None:
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise InvalidParameterError(name, value, "a finite number") from None
    if not math.isfinite(v) or v < 0 or (positive and v == 0):
        allowed = "a finite number " + ("> 0" if positive else ">= 0")
        raise InvalidParameterError(name, value, allowed)
