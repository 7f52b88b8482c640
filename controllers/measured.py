"""The impedance law of a real arm's controller: it sees its joints only through encoders.

    q_hat  = round(q / delta) delta                  (encoder of ``encoder_counts`` per turn)
    v_hat  = low-pass((q_hat - q_hat_prev) / dt)     (finite difference, optional first order)
    x_hat  = FK(q_hat),  J = J(q_hat)                (Eq. 8, 9 of the controller's arm model)
    F      = k (x_d - x_hat) + b (xdot_d - J v_hat) + i integral + F_d n
    tau    = J^T F + g_model(q_hat)                  (the model's gravity: no payload)

Vectorised over a leading axis of arms so that ``envs.simulate`` (one arm) and the lockstep path
of ``envs.evaluate`` (a population) run the same floating-point operations and agree exactly.
What the real arm adds around this law (actuation delay, torque limits, torque noise, the
payload, wall friction) is physics and lives in the model (``envs.model``).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from controllers.gains import ImpedanceGains
from controllers.kinematics import forward_kinematics, gravity_torque, jacobian
from controllers.reference import Reference


class MeasuredImpedanceLaw:
    """The impedance law on encoder readings for ``len(gains)`` arms at once.

    Args:
        reference: the desired trajectory.
        gains: (nsim, 3) k, b, i per arm.
        link_lengths, link_masses, gravity: the controller's model of the arm.
        encoder_counts: counts per joint revolution; None reads the joint angle exactly.
        velocity_filter_hz: bandwidth of a first-order filter on the finite-difference velocity;
            None uses the raw difference.
        noise: (N, 2) torque noise added to the command at each step [N m] (None: none).
    """

    def __init__(
        self,
        reference: Reference,
        gains: np.ndarray,
        link_lengths: tuple[float, float],
        link_masses: tuple[float, float],
        gravity: float,
        encoder_counts: int | None = None,
        velocity_filter_hz: float | None = None,
        noise: np.ndarray | None = None,
    ) -> None:
        self.reference = reference
        self.set_gains(gains)
        self._lengths, self._masses, self._g = link_lengths, link_masses, gravity
        self._dt = reference.dt
        self._quantum = None if encoder_counts is None else 2.0 * math.pi / encoder_counts
        self._alpha = (
            None
            if velocity_filter_hz is None
            else 1.0 - math.exp(-2.0 * math.pi * velocity_filter_hz * self._dt)
        )
        self._push = reference.force_vector
        self.noise = noise
        self.nsim = len(gains)
        self.reset()

    def set_gains(self, gains: np.ndarray) -> None:
        """(k, b, i) per arm, (nsim, 3), for the following steps."""
        gains = np.asarray(gains, dtype=float).reshape(-1, 3)
        self._k, self._b, self._i = (gains[:, j : j + 1].copy() for j in range(3))

    def reset(self) -> None:
        """No integral, and the first reading taken as the previous one (the arm at rest)."""
        self._q_prev: np.ndarray | None = None
        self.velocity = np.zeros((self.nsim, 2))
        self.integral = np.zeros((self.nsim, 2))

    def measure(self, q: np.ndarray) -> np.ndarray:
        """The encoder reading of joint angles q."""
        if self._quantum is None:
            return q.copy()
        return np.round(q / self._quantum) * self._quantum

    def torque(self, q: np.ndarray, step: int, x_offset: np.ndarray | None = None) -> np.ndarray:
        """Joint torques (nsim, 2) at step ``step`` from the true joint angles q (nsim, 2).

        ``x_offset`` shifts the desired position (the env's offset mode).
        """
        q_hat = self.measure(q)
        if self._q_prev is None:
            self._q_prev = q_hat
        raw = (q_hat - self._q_prev) / self._dt
        self._q_prev = q_hat
        if self._alpha is None:
            self.velocity = raw
        else:
            self.velocity = self.velocity + self._alpha * (raw - self.velocity)
        jac = jacobian(q_hat, self._lengths)  # (nsim, 2, 2)
        v = self.velocity
        xdot = jac[:, :, 0] * v[:, 0:1] + jac[:, :, 1] * v[:, 1:2]
        ref = self.reference
        x_d = ref.x[step] if x_offset is None else ref.x[step] + x_offset
        e = x_d - forward_kinematics(q_hat, self._lengths)
        force = self._k * e + self._b * (ref.xdot[step] - xdot) + self._i * self.integral
        force = force + self._push[step]
        self.integral = self.integral + e * self._dt
        tau = jac[:, 0, :] * force[:, 0:1] + jac[:, 1, :] * force[:, 1:2] + self.gravity(q_hat)
        return tau if self.noise is None else tau + self.noise[step]

    def gravity(self, q_hat: np.ndarray) -> np.ndarray:
        """The controller's gravity feedforward at the reading q_hat."""
        return gravity_torque(q_hat, self._lengths, self._masses, self._g)


class MeasuredController:
    """``MeasuredImpedanceLaw`` for one ``MjData``, with ``ImpedanceController``'s interface.

    ``envs.simulate`` and the env step it; ``integral`` and ``gains`` read as the Python
    controller's do.
    """

    def __init__(self, law: MeasuredImpedanceLaw, gains: ImpedanceGains) -> None:
        self.law = law
        self.set_gains(gains)

    def set_gains(self, gains: ImpedanceGains) -> None:
        """Sets (k, b, i) for the following steps."""
        if not isinstance(gains, ImpedanceGains):
            gains = ImpedanceGains.from_array(gains)
        self.gains = gains
        self.law.set_gains(gains.as_array()[None])

    def reset(self) -> None:
        """Clears the integral and the velocity estimate."""
        self.law.reset()

    @property
    def integral(self) -> np.ndarray:
        """The integral of the tracking error (2,) [m s]."""
        return self.law.integral[0]

    def torque(
        self, data: mujoco.MjData, step: int, x_offset: np.ndarray | None = None
    ) -> np.ndarray:
        """Joint torques for step ``step`` at the state in ``data`` (read through encoders)."""
        offset = None if x_offset is None else np.asarray(x_offset, dtype=float)
        return self.law.torque(data.qpos[None], step, offset)[0]

    def feedforward_torque(self, data: mujoco.MjData, step: int) -> tuple[float, float]:
        """The gravity feedforward at the encoder reading (the env's torque mode)."""
        noise = (0.0, 0.0) if self.law.noise is None else self.law.noise[step]
        tau = self.law.gravity(self.law.measure(data.qpos[None]))[0] + noise
        return tuple(tau.tolist())
