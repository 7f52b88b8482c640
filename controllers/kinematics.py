"""Planar 2R kinematics of Eq. 8 and 9: inverse (elbow up or down), forward and the Jacobian.

Pure numpy on arrays of any leading shape. MuJoCo computes the same quantities for the model
(``site_xpos``, ``mj_jacSite``), and the tests check that both agree to rounding.
"""

from __future__ import annotations

import numpy as np


def inverse_kinematics(
    p: np.ndarray, link_lengths: tuple[float, float], elbow: str = "up"
) -> np.ndarray:
    """Joint angles (theta1, theta2) that put the tip centre at p (..., 2).

    Args:
        p: tip positions [m].
        link_lengths: L1, L2 [m].
        elbow: ``"up"`` (elbow above the line from joint 1 to the tip) or ``"down"``.
    """
    p = np.asarray(p, dtype=float)
    l1, l2 = link_lengths
    r2 = np.sum(p**2, axis=-1)
    c2 = np.clip((r2 - l1**2 - l2**2) / (2 * l1 * l2), -1.0, 1.0)
    q2 = np.arccos(c2) * (-1.0 if elbow == "up" else 1.0)
    q1 = np.arctan2(p[..., 1], p[..., 0]) - np.arctan2(l2 * np.sin(q2), l1 + l2 * np.cos(q2))
    return np.stack([q1, q2], axis=-1)


def forward_kinematics(q: np.ndarray, link_lengths: tuple[float, float]) -> np.ndarray:
    """Tip centre position of Eq. 8 for joint angles q (..., 2)."""
    q = np.asarray(q, dtype=float)
    l1, l2 = link_lengths
    q12 = q[..., 0] + q[..., 1]
    return np.stack(
        [l1 * np.cos(q[..., 0]) + l2 * np.cos(q12), l1 * np.sin(q[..., 0]) + l2 * np.sin(q12)],
        axis=-1,
    )


def jacobian(q: np.ndarray, link_lengths: tuple[float, float]) -> np.ndarray:
    """Tip Jacobian of Eq. 9 for q (..., 2), shape (..., 2, 2)."""
    q = np.asarray(q, dtype=float)
    l1, l2 = link_lengths
    s1, c1 = np.sin(q[..., 0]), np.cos(q[..., 0])
    s12, c12 = np.sin(q[..., 0] + q[..., 1]), np.cos(q[..., 0] + q[..., 1])
    row_x = np.stack([-l1 * s1 - l2 * s12, -l2 * s12], axis=-1)
    row_y = np.stack([l1 * c1 + l2 * c12, l2 * c12], axis=-1)
    return np.stack([row_x, row_y], axis=-2)


def jacobian_dot_qdot(
    q: np.ndarray, qdot: np.ndarray, link_lengths: tuple[float, float]
) -> np.ndarray:
    """The velocity-product term Jdot(q, qdot) qdot of the tip acceleration, shape (..., 2)."""
    l1, l2 = link_lengths
    w1, w12 = qdot[..., 0], qdot[..., 0] + qdot[..., 1]
    q12 = q[..., 0] + q[..., 1]
    return np.stack(
        [
            -l1 * np.cos(q[..., 0]) * w1**2 - l2 * np.cos(q12) * w12**2,
            -l1 * np.sin(q[..., 0]) * w1**2 - l2 * np.sin(q12) * w12**2,
        ],
        axis=-1,
    )


def gravity_torque(
    q: np.ndarray,
    link_lengths: tuple[float, float],
    link_masses: tuple[float, float],
    gravity: float,
) -> np.ndarray:
    """g(q) = dV/dq of Eq. 3 for two uniform rods, shape (..., 2) [N m].

    The gravity model a controller holds of its arm (it cannot read the simulator): exact for the
    links, blind to anything else the arm carries (a payload).
    """
    q = np.asarray(q, dtype=float)
    (l1, l2), (m1, m2) = link_lengths, link_masses
    c1, c12 = np.cos(q[..., 0]), np.cos(q[..., 0] + q[..., 1])
    elbow = gravity * m2 * 0.5 * l2 * c12
    return np.stack([gravity * (0.5 * m1 + m2) * l1 * c1 + elbow, elbow], axis=-1)
