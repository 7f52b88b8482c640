"""The engine that runs any force-control law on MuJoCo: one model, one plugin state row per arm.

Every law of ``controllers.laws`` runs here, for one arm (``simulate``, the env) or a batch
(``evaluate``, the vector env), with the same arithmetic:

- the model of the scenario (``envs.model.make_spec``) gets an instance of the laws' engine
  plugin (``controllers.native``, compiled at install), whose ``plugin_state`` row holds the
  law's header, parameters and state, and the desired trajectory as the numeric
  ``impedance2r_reference`` ((n, 9): x_d, xdot_d, F_d, qddot_d, tau_d on the physics grid);
- a native law is stepped by the plugin inside every ``mj_step`` (so ``mujoco.batch`` runs it
  on its threads with no Python per step), writing the motors' ``ctrl`` where MuJoCo's control
  callback would (no ``mjcb_*`` is set: nothing global);
- a Python law (``Law.python_force``) is stepped by ``run_python``: the plugin still does the
  sensing and holds the torque, and Python computes the force once per control period.

A simulation's row (``native.state_slice(model)`` of ``plugin_state``) is everything its law
depends on, and ``mjSTATE_INTEGRATION`` holds ``plugin_state``, so copying the state copies the
controller too: checkpoints, batches and resets need nothing else.
"""

from __future__ import annotations

import functools
import math

import mujoco
import mujoco.batch
import numpy as np

from controllers import detmath as dm
from controllers import native
from controllers.exceptions import InvalidParameterError
from controllers.feedforward import check_feedforward, desired_torques
from controllers.laws import Law, LawContext
from envs.health import quiet_mujoco
from envs.model import VISUAL_GEOMS, make_model, make_spec, motor_ctrl_indices, sensor_slice
from envs.scenario import Scenario

REFERENCE = "impedance2r_reference"
#: Simulations per ``mujoco.batch`` call of ``run``: bounds the recorded arrays' memory.
CHUNK = 32
_INTEGRATION = mujoco.mjtState.mjSTATE_INTEGRATION


def needs_seed(scenario: Scenario) -> bool:
    """Whether a rollout of ``scenario`` draws noise (torque or F/T), so a seed matters."""
    return scenario.torque_noise > 0 or scenario.ft_noise > 0


#: What a noisy scenario's seed draws, for the error of a missing one.
NOISE_SEED_WHY = (
    "the scenario draws torque or F/T noise (torque_noise, ft_noise > 0), so the numbers "
    "depend on the seed (pass one, e.g. seed=0)"
)


def make_native_spec(
    scenario: Scenario,
    spec: mujoco.MjSpec | None = None,
    *,
    desired: bool = False,
    state: np.ndarray | None = None,
) -> mujoco.MjSpec:
    """``make_spec(scenario)`` (or ``spec``) with the laws' plugin and the reference table.

    ``desired`` fills the table's inverse-dynamics columns (the ``"desired"`` feedforward; a
    quarter second of ``mj_inverse``, so only on request). ``state`` is the row every reset
    writes (``native.add_plugin``; an exported model's); None: the law is inert until written.
    """
    spec = spec or make_spec(scenario)
    native.add_plugin(spec, state)
    ref = scenario.reference()
    tau = desired_torques(make_model(scenario), ref) if desired else np.zeros((ref.n, 2))
    table = np.column_stack([ref.x, ref.xdot, ref.force, ref.qddot, tau])
    spec.add_numeric(name=REFERENCE, data=table.reshape(-1).tolist(), size=table.size)
    return spec


#: Sensors ``evaluate`` does not read (its lean model drops them).
UNUSED_SENSORS = ("tip_vel", "shoulder_torque", "elbow_torque")


@functools.lru_cache(maxsize=16)
def native_model(scenario: Scenario, lean: bool = False, desired: bool = False) -> mujoco.MjModel:
    """The compiled model of ``scenario`` for the engine (cached; treat as read-only).

    ``lean`` drops what only draws or logs (visual geoms, the sensors f_obj does not read):
    the same physics, a cheaper step and smaller records, for ``evaluate``.
    """
    spec = make_native_spec(scenario, desired=desired)
    if lean:
        for name in VISUAL_GEOMS:
            spec.delete(spec.geom(name))
        for name in UNUSED_SENSORS:
            spec.delete(spec.sensor(name))
    return spec.compile()


def header(
    model: mujoco.MjModel,
    scenario: Scenario,
    law: Law,
    seed: int = 0,
    mode: int = native.MODE_LAW,
    feedforward: str = "gravity",
) -> np.ndarray:
    """The law's row of one arm before its parameters: law, rates, sensors, arm model.

    Raises:
        InvalidParameterError: for a feedforward other than the gravity model on an arm that
            reads encoders or carries a payload (its controller knows its own model only).
    """
    check_feedforward(feedforward)
    if feedforward != "gravity" and (scenario.estimates_velocity or scenario.payload > 0):
        raise InvalidParameterError(
            "feedforward", feedforward, "'gravity' for an arm with encoders or a payload"
        )
    if law.phases > native.NPHASE_MAX or law.base_dim > native.NPARAM_MAX:
        raise InvalidParameterError("controller", law.full_name, "at most 16 parameters a phase")
    u = np.zeros(native.USERDATA_SIZE)
    s = scenario
    tc = s.control_period
    u[native.U_MAGIC] = native.magic()
    u[native.U_LAW] = -1 if law.native_id is None else law.native_id
    u[native.U_NPARAM], u[native.U_NPHASE] = law.base_dim, law.phases
    u[native.U_DEC] = s.decimation
    u[native.U_LAST] = -1
    u[native.U_SEED], u[native.U_SEED_HI] = native.seed_words(seed)  # all 64 bits
    u[native.U_MEASURED] = 1.0 if s.estimates_velocity else 0.0
    u[native.U_QUANTUM] = 0.0 if s.encoder_counts is None else 2 * math.pi / s.encoder_counts
    u[native.U_VALPHA] = _alpha(s.velocity_filter_hz, tc)
    u[native.U_TNOISE] = s.torque_noise
    u[native.U_FT_NOISE], u[native.U_FT_BIAS] = s.ft_noise, s.ft_bias
    u[native.U_FT_ALPHA] = _alpha(s.ft_bandwidth_hz, tc)
    u[native.U_FT_LAT] = s.ft_latency_periods
    u[native.U_FT_RANGE] = 0.0 if s.ft_range is None else s.ft_range
    u[native.U_L1], u[native.U_L2] = s.link_lengths
    u[native.U_M1], u[native.U_M2] = s.link_masses
    u[native.U_G] = s.gravity
    u[native.U_NX], u[native.U_NY] = s.normal
    u[native.U_T1], u[native.U_T2] = s.t_contact, s.t_slide_start
    u[native.U_FADR] = sensor_slice(model, "wall_contact").start
    u[native.U_REFADR] = int(model.numeric_adr[model.numeric(REFERENCE).id])
    u[native.U_NREF] = s.n_steps
    u[native.U_CTRL0], u[native.U_CTRL1] = motor_ctrl_indices(model)
    u[native.U_MODE] = mode
    u[native.U_FF] = native.FEEDFORWARD_IDS[feedforward]
    return u


def _alpha(bandwidth_hz: float | None, period: float) -> float:
    """The first-order filter's gain per sample (1: no filter)."""
    if bandwidth_hz is None:
        return 1.0
    return 1.0 - float(dm.exp(-2.0 * math.pi * bandwidth_hz * period))  # CPU-independent bits


def set_params(rows: np.ndarray, law: Law, params: np.ndarray, control_period: float) -> None:
    """Writes the parameter vectors (nsim, law.dim) into law rows (nsim, size).

    A law with ``native_extra`` also gets its per-phase precomputed block after them
    (``Law.native_block``; ``control_period`` is the scenario's).
    """
    block = law.native_block(params, control_period)
    if block.shape[1] > native.NPARAM_MAX * native.NPHASE_MAX:
        raise InvalidParameterError("controller", law.full_name, "at most 48 parameter slots")
    rows[:, native.P_BASE : native.P_BASE + block.shape[1]] = block


def reset_state(rows: np.ndarray) -> None:
    """Clears the law's state (integrals, filters, held torque): the start of an episode."""
    rows[:, native.STATE] = 0.0
    rows[:, native.S_PY :] = 0.0
    rows[:, native.U_LAST] = -1


class Runs:
    """The recorded rollouts of a batch: sample j is the state before step j, as ``simulate``.

    Attributes:
        qpos, qvel: (nsim, n, 2); sensordata: (nsim, n, nsensordata) of each step's forward;
        ctrl: (nsim, n, nu) controls applied; time: (nsim, n) clock after each step;
        state: (nsim, n, size) the law's row after each step (only when recorded).
        warnings: (nsim, mjNWARNING) MuJoCo's warning counters at the end (``run`` sets it).
    """

    def __init__(self, out: dict, qpos0: np.ndarray, qvel0: np.ndarray) -> None:
        v_after = out["qvel"]
        nsim = v_after.shape[0]
        self.qvel_after, self.qpos_after = v_after, out.get("qpos")
        self.qvel = np.concatenate([np.broadcast_to(qvel0, (nsim, 1, 2)), v_after[:, :-1]], 1)
        self.qpos = None
        if self.qpos_after is not None:
            q0 = np.broadcast_to(qpos0, (nsim, 1, 2))
            self.qpos = np.concatenate([q0, self.qpos_after[:, :-1]], 1)
        self.sensordata = out["sensordata"]
        self.ctrl = out.get("ctrl")
        self.time = out[_TIME][..., 0]
        self.state = out.get("state")
        self.warnings = np.zeros((nsim, int(mujoco.mjtWarning.mjNWARNING)), np.int64)


_TIME = mujoco.mjtState.mjSTATE_TIME


def run(
    scenario: Scenario,
    law: Law,
    params: np.ndarray,
    *,
    seed: int = 0,
    threads: int = 1,
    record_state: bool = False,
    lean: bool = False,
    feedforward: str = "gravity",
    qpos0: np.ndarray | None = None,
) -> Runs:
    """Whole-episode rollouts of ``law`` with each row of ``params`` (nsim, dim).

    Every arm starts at rest at A with a fresh law state; its noise comes from ``seed`` alone,
    so a result does not depend on its position in the batch or the thread count. ``lean``
    runs ``native_model(scenario, lean=True)`` and records only what f_obj and the health
    check read (sensordata, qvel, the clock). ``qpos0`` replaces A's joint angles (the
    reproducibility study's one-ulp perturbations; docs/reproducibility.md).
    """
    model = native_model(scenario, lean, feedforward == "desired")
    with quiet_mujoco():  # MuJoCo's warnings are counted (Runs.warnings), not printed
        runs = _run(
            model, scenario, law, params, seed, threads, lean, record_state, feedforward, qpos0
        )
    return runs


def _run(
    model: mujoco.MjModel,
    scenario: Scenario,
    law: Law,
    params: np.ndarray,
    seed: int,
    threads: int,
    lean: bool,
    record_state: bool,
    feedforward: str,
    qpos0: np.ndarray | None = None,
) -> Runs:
    """``run``'s rollouts, inside its ``quiet_mujoco`` block."""
    nsim, n = len(params), scenario.n_steps
    sim = mujoco.batch.Batch(model, nsim=nsim, nthread=threads, persistent=True)
    sim.reset(stage=mujoco.mjtStage.mjSTAGE_NONE)
    q0 = scenario.initial_qpos() if qpos0 is None else np.asarray(qpos0, float)
    sim.bind("qpos")[:] = q0
    rows = np.tile(header(model, scenario, law, seed, feedforward=feedforward), (nsim, 1))
    set_params(rows, law, params, scenario.control_period)
    sim.forward()  # sensors at A; the plugin is inert until the rows carry its magic
    columns = native.state_slice(model)
    sim.bind("plugin_state")[:, columns] = rows
    record = (
        ["qvel", "sensordata", _TIME] if lean else ["qpos", "qvel", "sensordata", "ctrl", _TIME]
    )
    if record_state:
        record.append("plugin_state")
    if law.native_id is None:
        out = run_python(sim, model, scenario, law, n, record)
    else:
        out = sim.rollout(n, record=tuple(record))
    if record_state:
        out["state"] = out.pop("plugin_state")[:, :, columns]
    runs = Runs(out, q0, np.zeros(2))
    runs.warnings = np.array(sim.warning[:, :, 1], dtype=np.int64)  # (nsim, mjNWARNING)
    return runs


def run_python(
    sim: mujoco.batch.Batch,
    model: mujoco.MjModel,
    scenario: Scenario,
    law: Law,
    nstep: int,
    record: list,
    start: int = 0,
) -> dict:
    """Steps a Python law: per control period, the plugin senses, Python computes the force.

    At the first physics step of each period a forward pass makes the plugin read the
    sensors (and mark the period done); ``python_update`` then replaces the held torque.
    """
    dec = scenario.decimation
    ud = sim.bind("plugin_state")[:, native.state_slice(model)]
    parts: dict = {}
    step, end = start, start + nstep
    while step < end:
        chunk = min(dec - step % dec, end - step)
        if step % dec == 0:
            sim.forward()  # mj_forward runs the plugin: this period's sensing
            python_update(ud, scenario, law, step)
        out = sim.rollout(chunk, record=tuple(record))
        for key, value in out.items():
            parts.setdefault(key, []).append(value)
        step += chunk
    return {key: np.concatenate(value, axis=1) for key, value in parts.items()}


def python_update(ud: np.ndarray, scenario: Scenario, law: Law, step: int) -> None:
    """A Python law's torque for the period starting at physics step ``step``.

    ``ud`` is (nsim, size) law rows whose sensing the plugin has just updated (a view:
    the held torque and the law's scratch state are written back into it).
    """
    ref = scenario.reference()
    row = min(step, ref.n - 1)
    l1, l2 = scenario.link_lengths
    q = ud[:, native.S_QHAT0 : native.S_QHAT1 + 1].copy()
    v = ud[:, native.S_V0 : native.S_V1 + 1].copy()
    s1, c1 = dm.sincos(q[:, 0])  # the bits laws.c computes
    s12, c12 = dm.sincos(q[:, 0] + q[:, 1])
    jac = np.empty((len(q), 2, 2))
    jac[:, 0, 0], jac[:, 0, 1] = -l1 * s1 - l2 * s12, -l2 * s12
    jac[:, 1, 0], jac[:, 1, 1] = l1 * c1 + l2 * c12, l2 * c12
    x = np.column_stack([l1 * c1 + l2 * c12, l1 * s1 + l2 * s12])
    t = step * scenario.timestep
    phase = int(scenario.phase(t)) if law.phases > 1 else 0
    p0 = native.P_BASE + phase * law.base_dim
    mode = ud[:, native.U_MODE]
    shifted = mode == native.MODE_OFFSET
    x_d = np.broadcast_to(ref.x[row], x.shape).copy()
    x_d[shifted] += ud[shifted, native.U_OFFX : native.U_OFFY + 1]
    ctx = LawContext(
        t=t,
        phase=np.full(len(q), phase),
        tc=scenario.control_period,
        q=q,
        qdot=v,
        x=x,
        xdot=np.einsum("nij,nj->ni", jac, v),
        jac=jac,
        x_d=x_d,
        xdot_d=np.broadcast_to(ref.xdot[row], x.shape).copy(),
        f_d=np.full(len(q), ref.force[row]),
        f_meas=ud[:, native.S_FMEAS].copy(),
        normal=scenario.normal,
        params=ud[:, p0 : p0 + law.base_dim].copy(),
        state=ud[:, native.S_PY : native.S_PY + 8].copy(),
    )
    force = np.asarray(law.python_force(ctx), dtype=float).reshape(len(q), 2)
    ud[:, native.S_PY : native.S_PY + 8] = ctx.state
    tau = np.einsum("nji,nj->ni", jac, force)
    tau += ud[:, native.S_G0 : native.S_G1 + 1] + ud[:, native.S_TN0 : native.S_TN1 + 1]
    law_rows = mode != native.MODE_TORQUE
    ud[law_rows, native.S_TAU0 : native.S_TAU1 + 1] = tau[law_rows]


#: The keyframe of an exported model: at rest at A, where every rollout starts.
START_KEY = "start"


def export_spec(
    scenario: Scenario,
    law: Law,
    params: np.ndarray,
    *,
    seed: int = 0,
    feedforward: str = "gravity",
) -> mujoco.MjSpec:
    """The spec of one arm that runs ``law`` with ``params`` on its own, wherever it is loaded.

    Its plugin instance's config ``state`` is the whole initial row (header, ``params``, seed),
    which every reset writes, and its keyframe ``START_KEY`` is the start at A: after
    ``mujoco.mj_loadPluginLibrary(native.library_path())``, ``mj_resetDataKeyframe`` and
    ``mj_step`` give ``simulate(params, scenario, controller=law, seed=seed)``'s trajectory
    (tests/test_export.py), in MuJoCo's viewer too (``python -m envs.view``).
    """
    params = law.check(params, "params")
    desired = feedforward == "desired"
    model = native_model(scenario, desired=desired)  # the row's addresses are this model's
    row = header(model, scenario, law, seed, feedforward=feedforward)[None]
    set_params(row, law, params[:1], scenario.control_period)
    spec = make_native_spec(scenario, desired=desired, state=row[0])
    spec.add_key(name=START_KEY, qpos=scenario.initial_qpos().tolist())
    return spec
