"""The Python controller: the paper's Jacobian-transpose impedance law (Eq. 7, 10, 11) through
mjData, one step at a time (``envs.batch`` compiles the same law into the model).

    e   = x_d - x
    F   = k e + b (xdot_d - xdot) + i * integral(e dt) + F_d(t) n        (Eq. 7 and 11)
    tau = J^T F + tau_ff                                                  (Eq. 10 and Fig. 2)

x is the tip site's position (``site_xpos``), J its translational Jacobian (``mj_jacSite``) and
xdot = J qdot, all at the current state: call ``torque`` after ``mj_step1`` (or ``mj_forward``)
and before ``mj_step2`` so that nothing is one step stale. The integral uses the same explicit
update as MuJoCo's ``<pid>`` activation (the force uses the integral before this step's error is
added), which is what makes the compiled twin in ``envs.batch`` match this law to rounding.
"""

from __future__ import annotations

import mujoco
import numpy as np

from controllers.feedforward import check_feedforward, desired_torques, mass_times
from controllers.gains import ImpedanceGains
from controllers.reference import Reference


class ImpedanceController:
    """The Python controller: the impedance law for one ``MjData``, step by step.

    Args:
        model: the model of the arm (``envs.make_model``), with the two joint motors.
        reference: the desired trajectory (motion and force) on the control grid.
        gains: the impedance gains; ``set_gains`` changes them between steps.
        feedforward: one of ``controllers.FEEDFORWARD_MODES``.
        site: the tip site whose position is controlled.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        reference: Reference,
        gains: ImpedanceGains,
        *,
        feedforward: str = "gravity",
        site: str = "tip",
    ) -> None:
        self.model = model
        self.reference = reference
        self.feedforward = check_feedforward(feedforward)
        self.set_gains(gains)
        self._site = model.site(site).id
        self._jac = np.zeros((3, model.nv))
        self._scratch = np.zeros((3, model.nv))
        self._dt = reference.dt
        # Python floats: for 2-vectors, scalar arithmetic is several times faster than numpy.
        self._x_d = reference.x.tolist()
        self._xdot_d = reference.xdot.tolist()
        self._push = reference.force_vector.tolist()
        self._tau_desired = (
            desired_torques(model, reference).tolist() if feedforward == "desired" else None
        )
        self._weight = (-float(model.body_subtreemass[1]) * np.asarray(model.opt.gravity)).tolist()
        self.integral = np.zeros(2)

    def set_gains(self, gains: ImpedanceGains) -> None:
        """Sets (k, b, i) for the following steps (variable impedance)."""
        if not isinstance(gains, ImpedanceGains):
            gains = ImpedanceGains.from_array(gains)
        self.gains = gains
        self._k, self._b, self._i = gains.k, gains.b, gains.i

    def reset(self) -> None:
        """Clears the integral state."""
        self.integral[:] = 0.0

    def torque(
        self, data: mujoco.MjData, step: int, x_offset: np.ndarray | None = None
    ) -> np.ndarray:
        """Joint torques for control step ``step`` at the state in ``data``.

        Args:
            data: positions and velocities computed (after ``mj_step1``).
            step: index into the desired trajectory's grid.
            x_offset: optional shift of the virtual trajectory x_d [m] (the env's offset mode).
        """
        mujoco.mj_jacSite(self.model, data, self._jac, None, self._site)
        (j00, j01), (j10, j11) = self._jac[:2].tolist()
        w0, w1 = data.qvel.tolist()
        x0, x1 = data.site_xpos[self._site, :2].tolist()
        xd0, xd1 = self._x_d[step]
        if x_offset is not None:
            xd0, xd1 = xd0 + float(x_offset[0]), xd1 + float(x_offset[1])
        vd0, vd1 = self._xdot_d[step]
        p0, p1 = self._push[step]
        e0, e1 = xd0 - x0, xd1 - x1
        i0, i1 = self.integral.tolist()
        kk, bb, ii = self._k, self._b, self._i
        f0 = kk * e0 + bb * (vd0 - (j00 * w0 + j01 * w1)) + ii * i0 + p0
        f1 = kk * e1 + bb * (vd1 - (j10 * w0 + j11 * w1)) + ii * i1 + p1
        dt = self._dt
        self.integral[0], self.integral[1] = i0 + e0 * dt, i1 + e1 * dt
        t0, t1 = self.feedforward_torque(data, step)
        return np.array([j00 * f0 + j10 * f1 + t0, j01 * f0 + j11 * f1 + t1])

    def feedforward_torque(self, data: mujoco.MjData, step: int) -> tuple[float, float]:
        """tau_ff of the feedforward mode at step ``step`` and the state in ``data``."""
        mode = self.feedforward
        if mode == "gravity":  # g(q) = -M_arm J_com^T g, in Python floats (runs every step)
            mujoco.mj_jacSubtreeCom(self.model, data, self._scratch, 1)
            (a0, a1), (b0, b1), (c0, c1) = self._scratch.tolist()
            g0, g1, g2 = self._weight
            return (g0 * a0 + g1 * b0 + g2 * c0, g0 * a1 + g1 * b1 + g2 * c1)
        if mode == "bias":
            return tuple(data.qfrc_bias.tolist())
        if mode == "computed_torque":
            mqdd = mass_times(self.model, data.M, self.reference.qddot[step])
            return tuple((mqdd + data.qfrc_bias).tolist())
        return self._tau_desired[step]
