"""One rollout of the scenario through the Python controller, and its trajectory record."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from controllers import native
from controllers.exceptions import InvalidParameterError, SimulationDivergedError
from controllers.feedforward import check_feedforward
from controllers.gains import ImpedanceGains
from controllers.impedance import ImpedanceController
from controllers.laws import DEFAULT_LAW, Law, get_law
from controllers.validation import check_seed
from envs import engine
from envs.engine import NOISE_SEED_WHY, needs_seed
from envs.health import (
    CHECK_EVERY,
    divergence,
    healthy,
    quiet_mujoco,
    report_warnings,
    warning_counts,
)
from envs.metrics import (
    SETTLE,
    ContactMetrics,
    contact_metrics,
    force_band,
    max_position_error,
    window_mask,
)
from envs.model import initial_state, make_model, motor_ctrl_indices, sensor_slice
from envs.objective import integrand, score_rollout
from envs.scenario import Scenario, scenario_or_default

#: ``Trajectory.message`` of a rollout whose tip never reached the wall.
NEVER_TOUCHED = "the tip never touched the wall"


@dataclass(frozen=True, eq=False)
class Trajectory:
    """Everything one rollout recorded, sample j at t[j] (state before the step t_j -> t_j + dt).

    Attributes:
        t: (N,) times [s].
        q, qdot: (N, 2) joint angles [rad] and velocities [rad/s].
        x, xdot: (N, 2) tip position [m] and velocity [m/s].
        x_d, xdot_d: (N, 2) desired tip position and velocity.
        fn: (N,) normal force of the wall on the tip [N] (after the force-sensor model, if any).
        fn_raw: (N,) the contact solver's normal force [N].
        f_d: (N,) target normal force [N].
        tau: (N, 2) joint torques applied [N m].
        in_contact: (N,) whether the tip touched the wall during the step.
        t1: first contact time [s] (None if never).
        f_obj: Eq. 12 on [t1, t2); +inf if diverged or never in contact.
        diverged: whether the simulation became unstable; ``message`` says how.
        gains, feedforward, scenario: what produced it (``gains``: the law's parameter vector,
            ``ImpedanceGains`` for the paper's law).
        f_sensor: (N,) the force channel the law read [N] (the F/T sensor's reading).
        controller: the law's name.
    """

    t: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    x: np.ndarray
    xdot: np.ndarray
    x_d: np.ndarray
    xdot_d: np.ndarray
    fn: np.ndarray
    fn_raw: np.ndarray
    f_d: np.ndarray
    tau: np.ndarray
    in_contact: np.ndarray
    t1: float | None
    f_obj: float
    diverged: bool
    message: str
    gains: ImpedanceGains | np.ndarray
    feedforward: str
    scenario: Scenario
    f_sensor: np.ndarray | None = None
    controller: str = "impedance"

    @property
    def touched(self) -> bool:
        """Whether the tip ever touched the wall."""
        return self.t1 is not None

    def raise_if_diverged(self) -> Trajectory:
        """Returns self, or raises ``SimulationDivergedError`` (with ``message``) if it diverged.

        ``simulate`` never raises on divergence (an optimizer needs f_obj = inf, not an
        exception); callers that need a trustworthy trajectory chain this:
        ``simulate(g, s).raise_if_diverged()``.
        """
        if self.diverged:
            raise SimulationDivergedError(f"gains {self.gains}: {self.message}")
        return self

    def window(self) -> np.ndarray:
        """Boolean mask of the objective window [t1, t2)."""
        return window_mask(self.scenario, self.t1)

    def force_band(self, settle: float = SETTLE) -> tuple[float, float]:
        """(min, max) of Fn on B -> C from ``settle`` s after the force ramp ends."""
        return force_band(self.fn, self.scenario, settle)

    def max_position_error(self) -> float:
        """Largest |x_d - x| on the objective window [m] (inf if it is empty)."""
        return max_position_error(self.x, self.scenario, self.t1)

    def metrics(self) -> ContactMetrics:
        """The contact-quality metrics of ``envs.metrics`` (losses, overshoot, RMS errors, ...).

        Raises:
            SimulationDivergedError: if the rollout diverged (its record is not a contact).
        """
        self.raise_if_diverged()
        return contact_metrics(
            self.fn, self.in_contact, self.x, self.x_d, self.f_d, self.scenario, self.t1
        )

    def objective_terms(self) -> tuple[float, float]:
        """The two parts of f_obj: integral of |x_d - x|^2 [m^2 s] and of (Fn - F_d)^2 [N^2 s]."""
        w = self.window()
        pos, force = integrand(self.x_d[w], self.x[w], self.fn[w], self.f_d[w])
        dt = self.scenario.timestep
        return float(dt * np.sum(pos)), float(dt * np.sum(force))


def simulate(
    gains: ImpedanceGains | tuple[float, ...] | np.ndarray,
    scenario: Scenario | None = None,
    *,
    controller: str | Law = DEFAULT_LAW,
    feedforward: str = "gravity",
    model: mujoco.MjModel | None = None,
    seed: int | None = None,
    python_controller: bool = False,
) -> Trajectory:
    """Runs the whole scenario with one parameter vector of ``controller``.

    Args:
        gains: the law's parameter vector ((k, b, i) or ``ImpedanceGains`` for the paper's).
        scenario: the task; the paper's defaults when None.
        controller: a law of ``controllers.laws`` (name or ``Law``).
        feedforward: one of ``controllers.FEEDFORWARD_MODES``; modes other than ``"gravity"``
            (the controller's gravity model) need an ideal arm (no encoders, no payload).
        model: for the Python controller, a prebuilt ``make_model(scenario)``.
        seed: the noise of a scenario with torque or F/T noise (required there, ignored
            elsewhere): an int in [0, 2**64), each its own noise.
        python_controller: run the paper's law through ``controllers.ImpedanceController``
            step by step instead of the engine (the independent implementation the tests pin
            the engine to; an ideal arm, control period = timestep).

    Returns:
        The trajectory record with ``f_obj`` (+inf when it diverged or never touched the wall).

    Raises:
        InvalidParameterError: naming the argument that is bad (a batch of gains, which
            ``envs.evaluate`` scores, a seed outside [0, 2**64), ...).
    """
    scenario = scenario_or_default(scenario)
    law = get_law(controller)
    if isinstance(gains, ImpedanceGains):
        gains = gains.as_array()
    # one vector, checked before its values: a batch would be scored by its first row only
    if np.ndim(gains) != 1 or np.shape(gains) != (law.dim,):
        raise InvalidParameterError(
            "gains",
            f"array of shape {np.shape(gains)}",
            f"one parameter vector of shape ({law.dim},) {law.param_names}; "
            f"for a batch (N, {law.dim}) use envs.evaluate",
        )
    params = law.check(gains, "gains")[0]
    check_feedforward(feedforward)
    noise_seed = check_seed(seed, required=needs_seed(scenario), why=NOISE_SEED_WHY)
    if not isinstance(python_controller, bool | np.bool_):
        raise InvalidParameterError("python_controller", python_controller, "True or False")
    if model is not None and not isinstance(model, mujoco.MjModel):
        raise InvalidParameterError("model", type(model).__name__, "None or a mujoco.MjModel")
    if python_controller:
        _check_python_controller(scenario, law)
        return _simulate_python(ImpedanceGains.from_array(params), scenario, feedforward, model)
    return _simulate_engine(params, scenario, law, noise_seed, feedforward)


def _check_python_controller(scenario: Scenario, law: Law) -> None:
    """``ImpedanceController`` is the paper's law on an ideal arm at the physics rate."""
    ideal = not scenario.measured_arm and scenario.decimation == 1 and not needs_seed(scenario)
    if law.native_id != 0 or law.phases != 1 or not ideal:
        raise InvalidParameterError(
            "python_controller",
            True,
            "False, or the paper's law on an ideal arm with control_period = timestep",
        )


def _simulate_engine(
    params: np.ndarray, scenario: Scenario, law: Law, seed: int, feedforward: str
) -> Trajectory:
    model = engine.native_model(scenario, desired=feedforward == "desired")
    runs = engine.run(
        scenario, law, params[None], seed=seed, record_state=True, feedforward=feedforward
    )
    report_warnings(runs.warnings, "simulate", stacklevel=4)
    reference = scenario.reference()
    sd = runs.sensordata[0]
    pos_s, vel_s = sensor_slice(model, "tip_pos"), sensor_slice(model, "tip_vel")
    contact = sensor_slice(model, "wall_contact").start
    expected = (np.arange(scenario.n_steps) + 1) * scenario.timestep
    ok = healthy(runs.time[0], expected, runs.qvel_after[0], runs.qpos_after[0])
    message = ""
    if not ok.all():
        bad = int(np.argmin(ok))
        message = (
            f"simulation unstable at t = {(bad + 1) * scenario.timestep:.3f} s (non-finite or "
            f"runaway state, or MuJoCo reset it)"
        )
    found, fn = sd[:, contact], sd[:, contact + 1]
    x = sd[:, pos_s][:, :2]
    diverged = bool(message)
    steps = int(np.argmin(ok)) + 1 if diverged else len(found)
    fn_measured, f_obj, contact_step, message = _score(scenario, x, fn, found, message, steps)
    motors = motor_ctrl_indices(model)
    return Trajectory(
        t=reference.t,
        q=runs.qpos[0],
        qdot=runs.qvel[0],
        x=x,
        xdot=sd[:, vel_s][:, :2],
        x_d=reference.x,
        xdot_d=reference.xdot,
        fn=fn_measured,
        fn_raw=fn,
        f_d=reference.force,
        tau=runs.ctrl[0][:, motors],
        in_contact=found > 0,
        t1=None if contact_step is None else float(reference.t[contact_step]),
        f_obj=f_obj,
        diverged=diverged,
        message=message,
        gains=ImpedanceGains.from_array(params) if law.native_id == 0 and law.dim == 3 else params,
        feedforward=feedforward,
        scenario=scenario,
        f_sensor=runs.state[0][:, native.S_FMEAS],
        controller=law.full_name,
    )


def _simulate_python(
    gains: ImpedanceGains, scenario: Scenario, feedforward: str, model: mujoco.MjModel | None
) -> Trajectory:
    """The paper's law through ``ImpedanceController``, one ``mj_step1``/``mj_step2`` at a time."""
    model = model or make_model(scenario)
    reference = scenario.reference()
    controller = ImpedanceController(model, reference, gains, feedforward=feedforward)
    data = mujoco.MjData(model)
    initial_state(model, scenario, data)

    n = reference.n
    q, qdot, x, xdot, tau = (np.full((n, 2), np.nan) for _ in range(5))
    fn, found = np.zeros(n), np.zeros(n)
    motors = motor_ctrl_indices(model)
    pos_s, vel_s = sensor_slice(model, "tip_pos"), sensor_slice(model, "tip_vel")
    contact = sensor_slice(model, "wall_contact").start  # [found, fx, fy, fz] in the contact frame
    message, steps = "", n
    with quiet_mujoco():  # counted in data.warning, reported below
        for step in range(n):
            mujoco.mj_step1(model, data)
            q[step], qdot[step] = data.qpos, data.qvel
            u = controller.torque(data, step)
            data.ctrl[motors] = u
            mujoco.mj_step2(model, data)
            sd = data.sensordata
            x[step], xdot[step], tau[step] = sd[pos_s][:2], sd[vel_s][:2], u
            found[step], fn[step] = sd[contact], sd[contact + 1]
            if step % CHECK_EVERY == CHECK_EVERY - 1 or step == n - 1:
                reason = divergence(data, (step + 1) * scenario.timestep)
                if reason:
                    message, steps = reason, step + 1
                    break
    report_warnings(warning_counts(data), "simulate", stacklevel=4)

    diverged = bool(message)
    fn_measured, f_obj, contact_step, message = _score(scenario, x, fn, found, message, steps)
    return Trajectory(
        t=reference.t,
        q=q,
        qdot=qdot,
        x=x,
        xdot=xdot,
        x_d=reference.x,
        xdot_d=reference.xdot,
        fn=fn_measured,
        fn_raw=fn,
        f_d=reference.force,
        tau=tau,
        in_contact=found > 0,
        t1=None if contact_step is None else float(reference.t[contact_step]),
        f_obj=f_obj,
        diverged=diverged,
        message=message,
        gains=gains,
        feedforward=feedforward,
        scenario=scenario,
        f_sensor=fn,
        controller="impedance",
    )


def _score(
    scenario: Scenario,
    x: np.ndarray,
    fn: np.ndarray,
    found: np.ndarray,
    message: str,
    steps: int,
) -> tuple[np.ndarray, float, int | None, str]:
    """The force-sensor model and Eq. 12 of one recorded rollout (both paths of ``simulate``).

    ``message`` is the divergence reason ("" if none) and ``steps`` the samples simulated before
    it. Returns (Fn after the sensor model, f_obj, index of t1, message).
    """
    fn_measured, f_obj, contact_step = score_rollout(
        scenario, x, fn, found, steps if message else None
    )
    if not message and contact_step is None:
        message = NEVER_TOUCHED
    return fn_measured, f_obj, contact_step, message
