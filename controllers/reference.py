"""The desired motion and force, sampled on the control grid: what a controller tracks."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)
class Reference:
    """Desired tip motion, push force and joint motion at the times t[k] = k * dt.

    Attributes:
        t: (N,) sample times [s].
        x, xdot, xddot: (N, 2) desired tip position [m], velocity, acceleration.
        force: (N,) desired normal force magnitude F_d(t) [N].
        normal: (2,) unit wall normal the force is pushed along (Eq. 11).
        q, qdot, qddot: (N, 2) desired joint path from inverse kinematics [rad, rad/s, rad/s^2].
    """

    t: np.ndarray
    x: np.ndarray
    xdot: np.ndarray
    xddot: np.ndarray
    force: np.ndarray
    normal: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    qddot: np.ndarray

    def __post_init__(self) -> None:
        for name in ("t", "x", "xdot", "xddot", "force", "normal", "q", "qdot", "qddot"):
            getattr(self, name).setflags(write=False)  # shared by cached scenarios: keep immutable

    @property
    def n(self) -> int:
        """Number of control steps."""
        return int(self.t.shape[0])

    @property
    def dt(self) -> float:
        """Control period [s]."""
        return float(self.t[1] - self.t[0])

    @property
    def force_vector(self) -> np.ndarray:
        """(N, 2) the push F_d(t) n of Eq. 11."""
        return self.force[:, None] * self.normal[None, :]
