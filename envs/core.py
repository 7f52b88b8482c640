"""The semantics of ``Impedance2R-v0``, once, with a batch dimension: N episodes on one batch.

``EnvCore`` is the one implementation of the env's reset, step, reward, observation, info and
episode metrics. It runs N simulations of the scenario's model on one persistent
``mujoco.batch.Batch``; every env's law is the engine plugin (``controllers.native``) inside each
``mj_step``, and one ``rollout(frame_skip)`` call steps every env, so Python runs once per env
step for the whole batch, never once per physics step per env. What a step computes outside
MuJoCo (the reward's force sensor, the first contact, the episode record, Eq. 12's sums over the
objective window, the force limit, the health tests, the tip's Jacobian and the observation) is
``controllers/native/env_step.c``, compiled with the laws, called once per step for the envs of
the call: each env's numbers in a fixed order, with + - * / only, so env i of N gives the bits
of an env alone, whatever N, its position or the CPU. The info entries and the episode metrics
(``envs.metrics``) are array code here.

Two front ends serve it:

- ``envs.impedance2r_env.Impedance2REnv``, the single env: N = 1, a ``MujocoEnv`` whose
  ``data`` is the batch's simulation, copied on read (rendering, ``env.data``);
- ``envs.vector_env.Impedance2RVectorEnv``, the native vector env: N envs, Gymnasium's
  autoreset, the info arrays with their masks, checkpoints.

``EnvConfig`` holds the checked constructor arguments both share (``EnvConfig.from_arguments``,
the arguments of ``Impedance2REnv``).

An unstable simulation behaves as in one ``MjData``: MuJoCo resets it and ``mj_step`` goes on;
``Batch.rollout`` stops a simulation whose warnings rise, so such an env is stepped on to the end
of its frame.
"""

from __future__ import annotations

import ctypes
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import mujoco
import mujoco.batch
import numpy as np

from assets import ARM_XML
from controllers import native
from controllers.exceptions import InvalidParameterError
from controllers.feedforward import check_feedforward
from controllers.gains import ImpedanceGains
from controllers.laws import Law
from controllers.paper import PAPER_OPTIMUM
from envs import engine
from envs.actions import FLOAT_ARGUMENTS, Bounds, as_scenario, check_arguments
from envs.health import (
    CHECK_EVERY,
    DIVERGENCE_WARNINGS,
    MAX_JOINT_SPEED,
    divergence,
    quiet_mujoco,
    report_warnings,
)
from envs.metrics import batch_contact_metrics
from envs.model import sensor_slice
from envs.objective import ForceSensor
from envs.registration import check_frame_skip, episode_steps
from envs.scenario import Scenario
from envs.tasks import Task, get_task

__all__ = [
    "ACTION_MODES",
    "OBJECTIVE_WINDOWS",
    "OBSERVATION_NAMES",
    "RENDER_MODES",
    "REWARD_TERMS",
    "EnvConfig",
    "EnvCore",
    "StepResult",
]

ACTION_MODES: tuple[str, ...] = ("gains", "offset", "torque")
OBJECTIVE_WINDOWS: tuple[str, ...] = ("contact", "episode")
RENDER_MODES: tuple[str, ...] = ("human", "rgb_array", "depth_array", "rgbd_tuple")
#: Names of the observation entries, in order (table in docs/env.md).
OBSERVATION_NAMES: tuple[str, ...] = (
    *("q1", "q2", "qdot1", "qdot2", "x", "y", "xdot", "ydot"),
    *("x_d", "y_d", "xdot_d", "ydot_d", "fn", "f_d", "time", "phase", "in_contact"),
    *("integral_x", "integral_y", "fn_sensor"),
)
#: The terms of the reward, in the order they are added (``info`` holds each).
REWARD_TERMS: tuple[str, ...] = (
    "reward_position",
    "reward_force",
    "reward_force_limit",
    "reward_divergence",
)
_R_POS, _R_FORCE, _R_LIMIT, _R_DIV = REWARD_TERMS

_STAGE_NONE = mujoco.mjtStage.mjSTAGE_NONE
_STAGE_POS = mujoco.mjtStage.mjSTAGE_POS
_TIME = mujoco.mjtState.mjSTATE_TIME
_RECORD = ("sensordata", _TIME)
#: Episodes per batch_contact_metrics call: its temporaries stay in cache (2x faster than 64).
_METRICS_CHUNK = 8
#: The rows of EnvCore._flags (env_step.c's G_* rows).
_FLAGS = ("diverging", "grid_end", "stale")
_CTRL = int(mujoco.mjtState.mjSTATE_CTRL)  # Batch.rollout's default control_spec
_MODES = {"gains": native.MODE_LAW, "offset": native.MODE_OFFSET, "torque": native.MODE_TORQUE}

#: MjData's part of mjSTATE_INTEGRATION (the state mj_step advances from; the rest is derived).
STATE_FIELDS: tuple[str, ...] = (
    "time", "qpos", "qvel", "act", "history", "qacc_warmstart", "ctrl", "qfrc_applied",
    "xfrc_applied", "eq_active", "mocap_pos", "mocap_quat", "userdata", "plugin_state",
)  # fmt: skip
#: The per-env episode arrays of ``EnvCore`` (with the physics, all a checkpoint needs).
EPISODE_ARRAYS: tuple[str, ...] = (
    "physics_step", "contact_step", "fs_value", "fn_last", "found_last", "fn_sensor_last",
    "episode_seed", "tip", "jac", "rec_fn", "rec_contact", "rec_x",
)  # fmt: skip


@dataclass(frozen=True, eq=False)
class EnvConfig:
    """The checked arguments of ``Impedance2R-v0`` that its semantics depend on.

    Built by ``from_arguments`` from ``Impedance2REnv``'s keyword arguments (the render ones are
    checked there too, and kept for the models' offscreen buffer).
    """

    task: Task
    law: Law
    split: str
    scenario: Scenario
    fixed_scenario: bool
    action_mode: str
    frame_skip: int
    feedforward: str
    fixed_gains: np.ndarray
    max_offset: float
    max_torque: float
    objective_window: str
    reset_noise_scale: float
    force_limit: float | None
    force_limit_penalty: float
    terminate_on_force_limit: bool
    divergence_penalty: float
    xml_path: str | None
    width: int
    height: int

    @classmethod
    def from_arguments(cls, scenario: object, kwargs: Mapping[str, Any]) -> EnvConfig:
        """The config of ``Impedance2REnv(scenario, **kwargs)`` (every argument given).

        Raises:
            InvalidParameterError, UnknownNameError: naming the bad argument.
        """
        task = kwargs["task"]
        task = task if isinstance(task, Task) else get_task(task)
        if kwargs["controller"] is not None:
            task = task.with_controller(kwargs["controller"])
        law = task.law
        split = kwargs["split"]
        first = as_scenario(scenario, task, split)
        check_arguments(
            dict(kwargs),
            {"action_mode": ACTION_MODES, "objective_window": OBJECTIVE_WINDOWS},
            (None, *RENDER_MODES),
        )
        fixed = kwargs["fixed_gains"]
        if fixed is not None and kwargs["action_mode"] != "offset":
            # the other modes have no fixed gains: the action sets them, or there is no law
            raise InvalidParameterError(
                "fixed_gains",
                fixed,
                f"None with action_mode={kwargs['action_mode']!r} (fixed gains are the "
                "offset mode's; 'gains' takes them from the action, 'torque' has no law)",
            )
        if fixed is None:  # the paper's optimum for its law, the law's x0 otherwise
            fixed = PAPER_OPTIMUM if law.full_name == "impedance" else law.x0
        if isinstance(fixed, ImpedanceGains):
            fixed = fixed.as_array()
        xml = kwargs["xml_file"]
        force_limit = kwargs["force_limit"]
        config = cls(
            task=task,
            law=law,
            split=split,
            scenario=first,
            fixed_scenario=scenario is not None or not task.randomized,
            action_mode=kwargs["action_mode"],
            frame_skip=int(kwargs["frame_skip"]),
            feedforward=check_feedforward(kwargs["feedforward"] or task.feedforward),
            fixed_gains=law.check(fixed, "fixed_gains")[0],
            **{name: float(kwargs[name]) for name in FLOAT_ARGUMENTS},
            objective_window=kwargs["objective_window"],
            force_limit=None if force_limit is None else float(force_limit),
            terminate_on_force_limit=bool(kwargs["terminate_on_force_limit"]),
            xml_path=None if xml is None else os.path.abspath(os.fspath(xml)),
            width=int(kwargs["width"]),
            height=int(kwargs["height"]),
        )
        check_frame_skip(config.frame_skip, first)
        return config

    @property
    def bounds(self) -> Bounds:
        """The task's box of the law's parameters (what a ``"gains"`` action spans)."""
        return self.task.bounds

    @property
    def action_dim(self) -> int:
        """The action's length: the law's dimension for ``"gains"``, 2 otherwise."""
        return self.law.dim if self.action_mode == "gains" else 2

    @property
    def episode_steps(self) -> int:
        """Env steps that cover the first scenario (the ``TimeLimit`` it needs)."""
        return episode_steps(self.scenario, self.frame_skip)

    def compile(self, scenario: Scenario) -> mujoco.MjModel:
        """The model of ``scenario``: ``envs.make_model``'s (or ``xml_path``'s) with the engine's
        plugin and reference, its offscreen buffer at least the image size (as MujocoEnv)."""
        desired = self.feedforward == "desired"
        spec = None if self.xml_path is None else mujoco.MjSpec.from_file(self.xml_path)
        model = engine.make_native_spec(scenario, spec, desired=desired).compile()
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, self.width)
        model.vis.global_.offheight = max(model.vis.global_.offheight, self.height)
        return model

    @property
    def model_path(self) -> str:
        """The MJCF the model starts from (``MujocoEnv``'s ``model_path``)."""
        return str(ARM_XML) if self.xml_path is None else self.xml_path


@dataclass
class StepResult:
    """What one ``EnvCore.step`` gives beside the new state, one entry per stepped env.

    Attributes:
        reward: (k,) the reward, the sum of ``terms``.
        terms: ``REWARD_TERMS`` -> (k,) each term.
        terminated: (k,) diverged, or over the force limit with ``terminate_on_force_limit``.
        touched: (k,) whether any physics step of the env step touched the wall.
        over: (k,) whether Fn exceeded the force limit on any physics step.
        diverged: (k,) whether the env diverged.
        reasons: (k,) object array of str, why an env diverged ('' if it did not).
        metrics: env index -> its episode's ``ContactMetrics.to_dict()`` (None if it
            diverged), for the envs whose episode ends on this step.
        info: the step's info entries (``EnvCore.infos``), each a new array.
    """

    reward: np.ndarray
    terms: dict[str, np.ndarray]
    terminated: np.ndarray
    touched: np.ndarray
    over: np.ndarray
    diverged: np.ndarray
    reasons: np.ndarray
    metrics: dict[int, dict[str, Any] | None]
    info: dict[str, np.ndarray]


def layout(model: mujoco.MjModel) -> tuple:
    """The sizes that fix MjData's layout (models with equal layouts can share a batch)."""
    return tuple(
        (name, getattr(model, name))
        for name in sorted(dir(model))
        if name.startswith("n") and isinstance(getattr(model, name, None), int)
    )


def _address(arr: np.ndarray) -> int:
    """The address of a C-contiguous array's data, for ``env_step.c``."""
    if not arr.flags.c_contiguous:
        raise AssertionError("a C-contiguous array is needed")
    return arr.ctypes.data


def _first_step(t: float, dt: float) -> int:
    """The first physics step s with s * dt >= t (as the clock reads it: exact comparisons)."""
    s = max(int(np.ceil(t / dt)), 0)
    while s > 0 and (s - 1) * dt >= t:
        s -= 1
    while s * dt < t:
        s += 1
    return s


def _dof_chain(model: mujoco.MjModel, body: int) -> np.ndarray:
    """The dofs that move ``body`` (``mj_jac``'s backward pass over the dof ancestors)."""
    while body and not model.body_dofnum[body]:  # skip fixed bodies
        body = int(model.body_parentid[body])
    chain = []
    i = int(model.body_dofadr[body] + model.body_dofnum[body] - 1) if body else -1
    while i >= 0:
        chain.append(i)
        i = int(model.dof_parentid[i])
    return np.array(sorted(chain), np.intp)


class EnvCore:
    """N episodes of ``Impedance2R-v0`` on one persistent ``mujoco.batch.Batch``.

    Args:
        config: the env's checked arguments.
        num_envs: N.
        threads: the batch's threads.
        model: the model of ``config.scenario`` (default: ``config.compile`` of it).
        caller: what MuJoCo's warnings name as the call that raised them.

    Each env has its own scenario (a randomized task's wall per episode), model (one batch
    steps them all: ``Batch.set_models``) and episode record; ``ids`` arguments are sorted
    unique env indices.
    """

    def __init__(
        self,
        config: EnvConfig,
        num_envs: int,
        threads: int = 1,
        model: mujoco.MjModel | None = None,
        caller: str = "Impedance2RVectorEnv.step",
    ) -> None:
        self.config = c = config
        self.caller = caller
        self.num_envs = n = int(num_envs)
        model = c.compile(c.scenario) if model is None else model
        self.model = model
        self.dt_phys = float(model.opt.timestep)
        self.layout = layout(model)
        self._python_law = c.law.python_force is not None
        self._mode = _MODES[c.action_mode]
        lo, hi = np.array(c.bounds, dtype=float).T
        self._lo, self._span = np.ascontiguousarray(lo), np.ascontiguousarray(hi - lo)
        # every mode but the gains of a law with precomputed extras maps actions in C
        self._native_actions = c.action_mode != "gains" or c.law.native_extra is None
        self._pos_col = sensor_slice(model, "tip_pos").start
        self._contact_col = sensor_slice(model, "wall_contact").start
        self._site = model.site("tip").id
        self._site_body = int(model.site_bodyid[self._site])
        self.batch = b = mujoco.batch.Batch(model, nsim=n, nthread=threads, persistent=True)
        self._qpos, self._qvel, self._time = b.bind("qpos"), b.bind("qvel"), b.bind("time")
        self.law_rows = b.bind("plugin_state")[:, native.state_slice(model)]  # a view
        self._site_xpos = b.bind("site_xpos")
        self._cdof, self._subtree_com = b.bind("cdof"), b.bind("subtree_com")
        self._root = int(model.body_rootid[self._site_body])
        self._chain = _dof_chain(model, self._site_body)
        fs = c.frame_skip
        self._sd_out = {
            "sensordata": np.empty((n, fs, model.nsensordata)),
            _TIME: np.empty((n, fs, 1)),
        }
        self._records = [
            ("sensordata", 0, self._sd_out["sensordata"]),
            (None, int(_TIME), self._sd_out[_TIME]),
        ]  # Batch.rollout's records of these buffers (its dtypes and shapes for frame_skip steps)

        # Per env: its scenario, model, law header and reference (row r of the tables).
        self.scenarios: list[Scenario] = [c.scenario] * n
        self.models: list[mujoco.MjModel] = [model] * n
        self.nmax = nmax = c.scenario.n_steps
        self._ref = np.zeros((1 if c.fixed_scenario else n, nmax, 5))
        self._ref_row = np.zeros(n, np.intp) if c.fixed_scenario else np.arange(n)
        self._headers = np.zeros((n, native.USERDATA_SIZE))
        self.n_steps = np.zeros(n, np.int64)
        self._weight = np.zeros(n)
        self._alpha = np.zeros(n)
        self._ideal = np.zeros(n, bool)
        self._init_qpos = np.zeros((n, model.nq))
        self._phase_steps = np.zeros((2, n), np.int64)  # the first steps of the push, the slide
        self._obs_ref = np.zeros_like(self._ref[:, :1]).repeat(nmax + 1, axis=1)
        for i in range(n):
            self.set_scenario(i, c.scenario, model)
        # The reasons of a step with no divergence (never written: infos copy it).
        self._no_reasons = np.full(n, "", dtype=object)

        # Per env: the episode's state. The records have one spare column: the samples of an
        # env step past the scenario's end land there and are never read.
        self.physics_step = np.zeros(n, np.int64)
        self.contact_step = np.full(n, -1, np.int64)  # -1: no contact yet
        self.fs_value = np.zeros(n)  # the reward's force sensor (envs.objective.ForceSensor)
        self.fn_last = np.zeros(n)
        self.found_last = np.zeros(n, bool)
        self.fn_sensor_last = np.zeros(n)
        self.episode_seed = np.zeros(n, np.uint64)  # seeds span [0, 2**64)
        self.tip = np.zeros((n, 2))
        self.jac = np.zeros((n, 2, 2))
        self.rec_fn = np.zeros((n, nmax + 1))
        self.rec_contact = np.zeros((n, nmax + 1), bool)
        self.rec_x = np.zeros((n, nmax + 1, 2))
        # Per env: its simulation's derived fields are the last mj_step's, the tip kinematics the
        # plugin's: the position pass at the current state is left to whoever reads them.
        self.pos_pending = np.zeros(n, bool)
        # The compiled per-step arithmetic reads and writes these arrays in place.
        self._lib = native.library()
        self._ids = np.zeros(n, np.int64)  # the envs of a call, then the frame's outputs
        self._fn = np.zeros((n, fs))  # scratch: the reward's force samples
        self._flags = np.zeros(len(_FLAGS) * n, bool)  # env_step.c's G rows, (3, k) a call
        self._counts = np.zeros(3, np.int64)  # envs to check, stale, ending
        self._ids_ptr, self._sd_ptr = _address(self._ids), _address(self._sd_out["sensordata"])
        self._fn_ptr, self._flags_ptr = _address(self._fn), _address(self._flags)
        self._counts_ptr = _address(self._counts)
        # MuJoCo's warning counters and the clocks before a rollout (impedance2r_env_warn_save)
        self._warn_before = np.zeros((n, int(mujoco.mjtWarning.mjNWARNING)), np.int32)
        self._t0 = np.zeros(n)
        self._warn_ptr, self._t0_ptr = _address(self._warn_before), _address(self._t0)
        self._layout = native.EnvLayout()
        self._layout_ref = ctypes.byref(self._layout)
        self._bind_layout()

    # -- scenarios -------------------------------------------------------------------------------
    def set_scenario(self, i: int, scenario: Scenario, model: mujoco.MjModel) -> None:
        """Env ``i`` runs ``scenario`` on ``model`` from its next reset on (the batch's models
        are set by ``reset``; ``use_models`` sets them now)."""
        check_frame_skip(self.config.frame_skip, scenario)
        if float(model.opt.timestep) != self.dt_phys or scenario.n_steps > self.nmax:
            raise InvalidParameterError(
                "scenario",
                scenario,
                "the timestep and duration of the env's first scenario "
                "(one batch steps every env on one clock)",
            )
        if model is not self.model and layout(model) != self.layout:
            raise InvalidParameterError(
                f"scenario of env {i}",
                scenario,
                "a model with the layout of the others "
                "(same bodies, sensors and actuators) to share the batch",
            )
        self.scenarios[i], self.models[i] = scenario, model
        self._headers[i] = engine.header(
            model, scenario, self.config.law, 0, self._mode, feedforward=self.config.feedforward
        )
        self._headers[i, native.U_FRAME] = self.config.frame_skip  # the plugin's kinematics
        ref = scenario.reference()
        r = self._ref_row[i]
        self._ref[r, : ref.n] = np.column_stack([ref.x, ref.xdot, ref.force])
        self._ref[r, ref.n :] = self._ref[r, ref.n - 1]
        self.n_steps[i] = ref.n
        self._weight[i] = scenario.position_weight
        # What the observation shows at step s: x_d, xdot_d, F_d of row min(s, n), the row
        # past the end at rest (xdot_d = 0) at the last point.
        obs_ref = self._obs_ref[r]
        obs_ref[: ref.n] = self._ref[r, : ref.n]
        obs_ref[ref.n :] = self._ref[r, ref.n - 1]
        obs_ref[ref.n :, 2:4] = 0.0
        self._phase_steps[:, i] = [
            _first_step(scenario.t_contact, self.dt_phys),
            _first_step(scenario.t_slide_start, self.dt_phys),
        ]
        sensor = ForceSensor(self.dt_phys, scenario.force_filter_hz)
        self._ideal[i] = sensor.alpha is None
        self._alpha[i] = 0.0 if sensor.alpha is None else sensor.alpha
        self._init_qpos[i] = scenario.initial_qpos()

    def use_models(self) -> None:
        """Steps every env on its own model from now on (``Batch.set_models``)."""
        if self.config.fixed_scenario:
            return
        self.batch.set_models(self.models)
        self._bind_layout()

    def _bind_layout(self) -> None:
        """``env_step.c``'s view of this core: its arrays' addresses, strides and constants."""
        c, m, L = self.config, self.model, self._layout
        cols = (
            ("nmax", self.nmax), ("fs", c.frame_skip), ("nsd", m.nsensordata),
            ("c_col", self._contact_col), ("p_col", self._pos_col), ("nq", m.nq), ("nv", m.nv),
            ("check_every", CHECK_EVERY), ("episode_window", c.objective_window == "episode"),
            ("has_limit", c.force_limit is not None),
            ("terminate_on_limit", c.force_limit is not None and c.terminate_on_force_limit),
            ("site", self._site), ("root", self._root),
            ("nchain", len(self._chain)), ("s_fmeas", native.S_FMEAS),
            ("s_int0", native.S_INT0), ("s_kin", native.S_KIN), ("nenv", self.num_envs),
            ("dt", self.dt_phys), ("max_speed", MAX_JOINT_SPEED),
            ("force_limit", c.force_limit or 0.0),
            ("limit_scale", -c.force_limit_penalty * self.dt_phys),
        )  # fmt: skip
        for name, value in cols:
            setattr(L, name, value)
        if len(self._chain) > len(L.chain):
            raise InvalidParameterError("xml_file", c.xml_path, "a tip moved by at most 8 dofs")
        L.chain[: len(self._chain)] = self._chain.tolist()
        own = (
            "physics_step:step", "n_steps", "contact_step:contact", "_ref_row:ref_row",
            "_phase_steps:phase_steps", "fs_value", "_alpha:alpha", "_weight:weight", "fn_last",
            "fn_sensor_last", "tip", "jac", "_ideal:ideal", "found_last", "pos_pending", "_ref:ref",
            "_obs_ref:obs_ref", "rec_fn", "rec_x", "rec_contact",
        )  # fmt: skip
        for entry in own:
            attr, _, field = entry.partition(":")
            arr = getattr(self, attr)
            if not arr.flags.c_contiguous or (arr.dtype.itemsize != 8 and arr.dtype != bool):
                raise AssertionError(f"EnvCore.{attr}: not a contiguous 8-byte or bool array")
            setattr(L, field or attr, arr.ctypes.data)
        bound = (
            ("time", self._time), ("qpos", self._qpos), ("qvel", self._qvel),
            ("law", self.law_rows), ("site_xpos", self._site_xpos),
            ("subtree_com", self._subtree_com), ("cdof", self._cdof),
        )  # fmt: skip
        warning = self.batch.warning  # a live view of MuJoCo's counters, (N, mjNWARNING, 2)
        if warning.dtype != np.int32 or not warning.flags.c_contiguous:
            raise AssertionError("the batch's warning: not a contiguous int32 array")
        self._warning_counts = warning[:, :, 1]
        mode = ("gains", "offset", "torque").index(c.action_mode)
        L.act_mode, L.act_dim = mode, c.action_dim
        L.act_col = (native.P_BASE, native.U_OFFX, native.U_EXTRA0)[mode]
        L.act_scale = (0.0, c.max_offset, c.max_torque)[mode]
        L.act_lo, L.act_span = self._lo.ctypes.data, self._span.ctypes.data
        L.warning, L.nwarn = warning.ctypes.data, warning.shape[1]
        L.warn_mask = sum(1 << int(w) for w in DIVERGENCE_WARNINGS)
        for name, arr in bound:  # rows of doubles, each row contiguous within
            if arr.dtype != np.float64 or (arr.ndim > 1 and arr.strides[-1] != 8):
                raise AssertionError(f"the batch's {name}: not rows of contiguous doubles")
            setattr(L, name, arr.ctypes.data)
            setattr(L, f"{name}_s", arr.strides[0] // 8)

    # -- reset -----------------------------------------------------------------------------------
    def reset(
        self, ids: np.ndarray, keys: Sequence[int], rngs: Sequence[np.random.Generator | None]
    ) -> None:
        """Starts a new episode of the envs ``ids``: at rest at A (see the env's Starting State).

        ``keys[j]`` is env ``ids[j]``'s episode key: it picks a randomized task's wall
        (``Task.scenario_for``) and seeds the torque and F/T noise; ``rngs[j]`` draws the
        ``reset_noise_scale`` noise (qpos, then qvel, as MujocoEnv's ``reset_model``; None: no
        noise, the single env's state before its first reset).
        """
        c = self.config
        noise = c.reset_noise_scale
        nq, nv = self.model.nq, self.model.nv
        qpos, qvel = [], []
        for i, key, rng in zip(ids.tolist(), keys, rngs, strict=True):
            self.episode_seed[i] = key
            if not c.fixed_scenario:
                scenario = c.task.scenario_for(int(key), c.split)
                self.set_scenario(i, scenario, c.compile(scenario))
            q0, v0 = self._init_qpos[i], np.zeros(nv)
            if noise > 0 and rng is not None:
                q0 = q0 + rng.uniform(-noise, noise, size=nq)
                v0 = v0 + rng.uniform(-noise, noise, size=nv)
            qpos.append(q0)
            qvel.append(v0)
        self.use_models()
        b = self.batch
        b.reset(ids, stage=_STAGE_NONE)  # mj_resetData
        self._qpos[ids] = np.array(qpos)
        self._qvel[ids] = np.array(qvel)
        b.forward(ids)  # MujocoEnv.set_state: mj_forward (the plugin inert: its row is 0)
        rows = self._headers[ids].copy()
        native.set_seed(rows, self.episode_seed[ids])
        engine.set_params(
            rows,
            c.law,
            np.broadcast_to(c.fixed_gains, (len(ids), c.law.dim)),
            c.scenario.control_period,
        )
        self.law_rows[ids] = rows
        self.physics_step[ids] = 0
        self.contact_step[ids] = -1
        self.fs_value[ids] = 0.0
        self.fn_last[ids] = 0.0
        self.found_last[ids] = False
        self.fn_sensor_last[ids] = 0.0
        self._kinematics(ids, forward=False)

    def set_qpos_qvel(self, i: int, qpos: np.ndarray, qvel: np.ndarray) -> None:
        """Env ``i``'s joints (``MujocoEnv.set_state``: the state, then ``mj_forward``)."""
        self._qpos[i] = qpos
        self._qvel[i] = qvel
        ids = np.array([i])
        self.batch.forward(ids)
        self._kinematics(ids, forward=False)

    # -- step ------------------------------------------------------------------------------------
    def step(self, ids: np.ndarray, actions: np.ndarray) -> StepResult:
        """One env step of the envs ``ids``: ``frame_skip`` physics steps with the action held.

        ``actions`` are (len(ids), action_dim) finite float64 (the caller checks them), clipped
        to [-1, 1] here.
        What follows the rollout is ``env_step.c``'s ``impedance2r_env_frame``, per env of the
        call: the reward's force sensor (``envs.objective.ForceSensor``) on each physics
        step's normal force, the first contact, the episode record (one sample per physics
        step, the state before it, as ``simulate``'s), Eq. 12's integrand summed left to right
        over the steps in the objective window (from the first contact, or t = 0), the force
        limit, the cheap health test (clock, joint speed, every ``CHECK_EVERY`` physics steps),
        ``envs.health.healthy``'s full one, the info entries and the tip's position and
        Jacobian. Those read the kinematics the law plugin computed after the frame's last
        physics step (``laws.c``'s laws_advance: mj_kinematics and mj_comPos, what the position
        pass would compute), so no position pass runs; an env the plugin did not stamp (MuJoCo
        reset it meanwhile) gets the pass. ``pos_pending`` marks the envs whose other derived
        fields are the last mj_step's (the single env's ``data`` runs the pass on its copy).
        """
        c = self.config
        ud, fs = self.law_rows, c.frame_skip
        k = len(ids)
        every = k == self.num_envs
        sel = None if every else ids
        ix = slice(None) if every else ids  # every env: views, not copies
        self._ids[:k] = ids
        if self._native_actions:  # clipped and mapped into the rows by env_step.c
            a = np.ascontiguousarray(actions, dtype=np.float64)
            self._lib.impedance2r_env_act(self._layout_ref, k, self._ids_ptr, a.ctypes.data)
        else:  # a law with per-phase precomputed quantities (Law.native_block)
            a = np.minimum(np.maximum(actions, -1.0), 1.0)  # np.clip's values, a third the cost
            gains = self._lo + (a + 1.0) * 0.5 * self._span
            block = c.law.native_block(gains, c.scenario.control_period)
            ud[ix, native.P_BASE : native.P_BASE + block.shape[1]] = block
        with quiet_mujoco():  # MuJoCo's warnings: one MuJoCoWarning per step call, counted
            if self._python_law:
                sd, warned = self._rollout_python(ids, sel, self.physics_step[ix].copy())
            else:
                sd, warned = self._rollout(ids, sel, fs, self._sd_out if every else None)
        if warned is not None:
            report_warnings(warned, self.caller, stacklevel=4)  # the user's call of step
        sd_ptr = self._sd_ptr if sd is self._sd_out["sensordata"] else _address(sd)
        # The step's info blocks (new arrays each step: their rows are the infos callers keep).
        floats, flags = np.empty((10, k)), np.empty((5, k), bool)  # F_* and B_* rows
        self._lib.impedance2r_env_frame(
            self._layout_ref, k, self._ids_ptr, sd_ptr, self._fn_ptr, floats.ctypes.data,
            flags.ctypes.data, self._flags_ptr, self._counts_ptr,
        )  # fmt: skip
        reward, r_pos, r_force, r_limit, r_div = floats[:5]
        touched, _, over, diverged, terminated = flags
        n_diverged, n_stale, n_end = self._counts.tolist()
        if n_diverged or n_stale or n_end:
            diverging, grid_end, stale = self._flags[: len(_FLAGS) * k].reshape(-1, k)
        reasons = self._no_reasons[:k]
        if n_diverged:  # the full health test failed, or MuJoCo warned of a bad state
            diverged[:] = diverging
            reasons = reasons.copy()
            step = self.physics_step[ix]
            for r in np.flatnonzero(diverged).tolist():
                data = self.batch.get_data(int(ids[r]))
                expected = float(step[r] * self.dt_phys)
                reasons[r] = divergence(data, expected) or "simulation unstable"
            r_pos[diverged] = r_force[diverged] = 0.0
            r_div[:] = np.where(diverged, -c.divergence_penalty, 0.0)
            reward[:] = r_pos + r_force + r_limit + r_div
            terminated |= diverged
            n_end = 1  # some env ends
        if n_stale:  # MuJoCo reset it meanwhile: the plugin's kinematics are not this step's
            self._kinematics(ids[stale])
        metrics = {}
        if n_end:
            ends = terminated | grid_end
            ended = ids[ends].tolist()
            metrics = dict.fromkeys(ended)  # a diverged env's: None
            metrics.update(self.episodes_metrics(ids[ends & ~diverged]))
        terms = {_R_POS: r_pos, _R_FORCE: r_force, _R_LIMIT: r_limit, _R_DIV: r_div}
        info = self._info_entries(ids, ix, terms, floats, flags, reasons)
        return StepResult(
            reward=reward,
            terms=terms,
            terminated=terminated,
            touched=touched,
            over=over,
            diverged=diverged,
            reasons=reasons,
            metrics=metrics,
            info=info,
        )

    def _rollout_python(
        self, ids: np.ndarray, sel: np.ndarray | None, step0: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """A Python law: per control period a forward (the plugin senses), then python_force."""
        fs, b, law = self.config.frame_skip, self.batch, self.config.law
        dec = self.scenarios[int(ids[0])].decimation
        parts: list[np.ndarray] = []
        warned: np.ndarray | None = None
        j = 0
        while j < fs:
            chunk = min(dec - j % dec, fs - j)
            if j % dec == 0:
                b.forward(sel)
                # one call per (scenario, step): envs may differ in both
                groups: dict[tuple[int, int], list[int]] = {}
                for r, i in enumerate(ids.tolist()):
                    groups.setdefault((id(self.scenarios[i]), int(step0[r])), []).append(i)
                for (_, s), members in groups.items():
                    rows = np.array(members)
                    block = self.law_rows[rows]
                    engine.python_update(block, self.scenarios[members[0]], law, s + j)
                    self.law_rows[rows] = block
            sd, w = self._rollout(ids, sel, chunk)
            parts.append(sd)
            if w is not None:
                warned = w if warned is None else warned + w
            j += chunk
        return np.concatenate(parts, axis=1), warned

    def _rollout(
        self, ids: np.ndarray, sel: np.ndarray | None, nstep: int, out: dict | None = None
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """``nstep`` physics steps of the envs ``ids``: their sensordata (k, nstep, nsd) and
        the warnings MuJoCo counted meanwhile (k, mjNWARNING; None: none).

        On an unstable state MuJoCo resets the simulation and ``mj_step`` goes on from there,
        while ``Batch.rollout`` stops a simulation whose warnings rise: such an env (rare) is
        stepped on to the end of the frame, as one ``MjData`` would be.
        """
        b, k = self.batch, len(ids)
        lib, ids_ptr = self._lib, self._ids_ptr  # step() wrote ids into self._ids
        lib.impedance2r_env_warn_save(self._layout_ref, k, ids_ptr, self._warn_ptr, self._t0_ptr)
        if out is self._sd_out and sel is None and nstep == self.config.frame_skip:
            # Batch.rollout's own call on this core's buffers, without its per-call argument
            # checks (~20 us, half the physics at N = 1); mujoco is pinned (pyproject.toml),
            # tests/test_core.py checks the fast call against Batch.rollout, and a failure
            # raises as Batch.rollout would.
            nfail = b._b.rollout(None, nstep, None, _CTRL, self._records)
            if nfail:
                b._check(None, nfail)
            got = out
        else:
            got = b.rollout(nstep, record=_RECORD, ids=sel, out=out)
        sd = got["sensordata"]
        if not lib.impedance2r_env_warn_changed(self._layout_ref, k, ids_ptr, self._warn_ptr):
            return sd, None
        before, t_start = self._warn_before[:k].copy(), self._t0[:k].copy()
        clock = got[_TIME][..., 0]
        rose = (self._warning_counts[ids] - before > 0).any(axis=1)
        for r in np.flatnonzero(rose).tolist():
            i = np.array([ids[r]])
            for _ in range(nstep):
                moved = np.flatnonzero(np.diff(np.concatenate([[t_start[r]], clock[r]])))
                done = int(moved[-1]) + 1 if moved.size else 0
                if done >= nstep:
                    break
                more = b.rollout(nstep - done, record=_RECORD, ids=i)
                sd[r, done:] = more["sensordata"][0]
                clock[r, done:] = more[_TIME][0, :, 0]
        after = b.warning[ids, :, 1]
        # a reset (MuJoCo's own) may lower a counter: count from 0 then
        return sd, np.where(after >= before, after - before, after)

    def _kinematics(self, ids: np.ndarray, forward: bool = True) -> None:
        """Tip position and Jacobian at the current qpos (``forward``: compute the position
        stage first, which the next ``mj_step`` then continues from).

        The Jacobian is ``mj_jac``'s arithmetic on the bound ``cdof`` and ``subtree_com``
        (cdof_lin + cdof_ang x (point - com) per dof of the tip's chain,
        ``impedance2r_env_kinematics``): ``mj_jacSite``'s bits (tests/test_core.py).
        """
        self.pos_pending[ids] = False
        if forward:
            self.batch.forward(None if len(ids) == self.num_envs else ids, stage=_STAGE_POS)
        self._ids[: len(ids)] = ids
        self._lib.impedance2r_env_kinematics(self._layout_ref, len(ids), self._ids_ptr)

    # -- what the envs show ----------------------------------------------------------------------
    def episode_metrics(self, i: int) -> dict[str, Any]:
        """``envs.metrics.contact_metrics`` of env ``i``'s samples so far, as a dict."""
        return self.episodes_metrics(np.array([i]))[i]

    def episodes_metrics(self, ids: np.ndarray) -> dict[int, dict[str, Any]]:
        """``episode_metrics`` of the envs ``ids``: ``batch_contact_metrics`` over the envs on
        one scenario with as many samples (those an episode's end truncates together), in
        chunks of ``_METRICS_CHUNK``; it returns each env's ``contact_metrics`` bit for bit."""
        groups: dict[tuple[int, int], list[int]] = {}
        for i in ids.tolist():
            k = int(min(self.physics_step[i], self.n_steps[i]))
            groups.setdefault((id(self.scenarios[i]), k), []).append(i)
        out: dict[int, dict[str, Any]] = {}
        for (_, k), group in groups.items():
            s = self.scenarios[group[0]]
            ref = s.reference()
            for a in range(0, len(group), _METRICS_CHUNK):
                members = group[a : a + _METRICS_CHUNK]
                rows = np.array(members)
                t1 = [None if c < 0 else c * self.dt_phys for c in self.contact_step[rows].tolist()]
                found = batch_contact_metrics(
                    self.rec_fn[rows, :k],
                    self.rec_contact[rows, :k],
                    self.rec_x[rows, :k],
                    ref.x[:k],
                    ref.force[:k],
                    s,
                    t1,
                )
                out.update((i, m.to_dict()) for i, m in zip(members, found, strict=True))
        return out

    def gains(self, ids: np.ndarray | slice = slice(None)) -> np.ndarray:
        """The law's parameter vectors in force, (k, law.dim) float64 (a copy)."""
        p = native.P_BASE
        return self.law_rows[ids, p : p + self.config.law.dim].copy()

    def integral(self, ids: np.ndarray | slice = slice(None)) -> np.ndarray:
        """The law's integral of the tracking error [m s], (k, 2) (a copy)."""
        return self.law_rows[ids, native.S_INT0 : native.S_INT1 + 1].copy()

    def offset(self, ids: np.ndarray | slice = slice(None)) -> np.ndarray:
        """The x_d shift of the offset mode in force [m], (k, 2) (zero in the other modes)."""
        rows = self.law_rows[ids, native.U_OFFX : native.U_OFFY + 1]
        return rows.copy() if self.config.action_mode == "offset" else np.zeros_like(rows)

    def phase(self, step: np.ndarray, ids: np.ndarray | slice) -> np.ndarray:
        """The scenario phase (0 approach, 1 push, 2 slide) at physics step ``step``."""
        first = self._phase_steps[:, ids]
        return (step >= first[0]).astype(np.int64) + (step >= first[1])

    def observations(self) -> np.ndarray:
        """Every env's observation, (N, 20): ``OBSERVATION_NAMES`` (``impedance2r_env_observe``:
        x_d, xdot_d and F_d of the reference row min(step, n), at rest past the end; the phase
        of the step; a non-finite entry, a diverged env's, as 0)."""
        obs = np.empty((self.num_envs, 20))
        self._lib.impedance2r_env_observe(self._layout_ref, obs.ctypes.data)
        return obs

    def infos(self, ids: np.ndarray, result: StepResult | None) -> dict[str, np.ndarray]:
        """The info entries of the envs ``ids`` as (k, ...) arrays (``result`` None: a reset's),
        each a new array.

        ``reward_*`` (``REWARD_TERMS``), ``fn``, ``f_d``, ``gains``, ``fn_sensor``, ``phase``,
        ``time``, ``in_contact``, ``in_window``, ``force_limit_exceeded``, ``diverged``,
        ``reason`` (object array of str), and ``offset`` or ``torque`` in those modes; the
        episode's ``metrics`` are ``result.metrics``. ``fn``, ``f_d``, ``fn_sensor``, ``phase``,
        ``time`` and ``in_window`` are of the last physics step (``env_step.c``'s env_info).
        """
        if result is not None:
            return result.info
        k = len(ids)
        floats, flags = np.zeros((10, k)), np.zeros((5, k), bool)
        self._ids[:k] = ids
        self._lib.impedance2r_env_info(
            self._layout_ref, k, self._ids_ptr, floats.ctypes.data, flags.ctypes.data
        )
        terms = dict(zip(REWARD_TERMS, floats[1:5], strict=True))
        ix = slice(None) if k == self.num_envs else ids
        return self._info_entries(ids, ix, terms, floats, flags, self._no_reasons[:k])

    def _info_entries(
        self,
        ids: np.ndarray,
        ix: np.ndarray | slice,
        terms: dict[str, np.ndarray],
        floats: np.ndarray,
        flags: np.ndarray,
        reasons: np.ndarray,
    ) -> dict[str, np.ndarray]:
        """``infos``' dict from ``env_step.c``'s blocks (rows F_*, B_*) and the law's rows."""
        p, ud = native.P_BASE, self.law_rows
        gains = ud[ix, p : p + self.config.law.dim]  # fancy index or copy: a new array
        out: dict[str, np.ndarray] = {
            **terms,
            "fn": floats[5],
            "f_d": floats[6],
            "gains": gains.copy() if isinstance(ix, slice) else gains,
            "fn_sensor": floats[7],
            "time": floats[8],
            "phase": floats[9].view(np.int64),  # env_step.c writes int64 there
            "in_contact": flags[0],
            "in_window": flags[1],
            "force_limit_exceeded": flags[2],
            "diverged": flags[3],
            "reason": reasons.copy(),
        }
        if self.config.action_mode == "offset":
            out["offset"] = ud[ix, native.U_OFFX : native.U_OFFY + 1].copy()
        elif self.config.action_mode == "torque":
            out["torque"] = ud[ix, native.U_EXTRA0 : native.U_EXTRA1 + 1].copy()
        return out

    # -- checkpoints -----------------------------------------------------------------------------
    def get_state(self) -> dict[str, Any]:
        """Everything the envs' next steps depend on, as plain arrays (picklable): MuJoCo's
        integration state of each simulation (the law's row in plugin_state included), each
        env's wall and its episode record. Not kept: MuJoCo's warning counters (an env with a
        warning is ended at its next health check)."""
        return {
            "num_envs": self.num_envs,
            "layout": self.layout,
            "physics": {f: self.batch.bind(f).copy() for f in STATE_FIELDS},
            "episode": {a: getattr(self, a).copy() for a in EPISODE_ARRAYS},
            "scenarios": None if self.config.fixed_scenario else list(self.scenarios),
        }

    def set_state(self, state: Mapping[str, Any]) -> None:
        """Continues from ``get_state()`` of a core built with the same arguments.

        Raises:
            InvalidParameterError: for a state of another number of envs or model layout.
        """
        if state.get("num_envs") != self.num_envs or state.get("layout") != self.layout:
            raise InvalidParameterError(
                "state",
                f"num_envs {state.get('num_envs')}",
                f"the state of {self.num_envs} env(s) on this env's model",
            )
        if state["scenarios"] is not None:
            for i, scenario in enumerate(state["scenarios"]):
                self.set_scenario(i, scenario, self.config.compile(scenario))
            self.use_models()
        for f, value in state["physics"].items():
            self.batch.bind(f)[:] = value
        for a, value in state["episode"].items():
            getattr(self, a)[:] = value
        self.pos_pending[:] = True  # the derived fields are not this state's: a reader's pass
        self._bind_layout()

    def copy_env(self, source: EnvCore, i: int, j: int = 0) -> None:
        """Env ``j`` of this core becomes an exact copy of env ``i`` of ``source`` (same
        arguments and model layout): its scenario, physics and episode."""
        if not self.config.fixed_scenario and source.scenarios[i] is not self.scenarios[j]:
            self.set_scenario(j, source.scenarios[i], source.models[i])
            self.use_models()
        for f in STATE_FIELDS:
            self.batch.bind(f)[j] = source.batch.bind(f)[i]
        for a in EPISODE_ARRAYS:
            getattr(self, a)[j] = getattr(source, a)[i]
        self.batch.forward(np.array([j]), stage=_STAGE_POS)  # its kinematics, for a frame
        self.pos_pending[j] = False
