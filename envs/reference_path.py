"""The desired path A -> B -> C and force ramp of a scenario, sampled into a ``Reference``.

Timing: A -> B on [0, t_contact] (quintic: zero velocity and acceleration at both ends), touching
at t_contact; the push force ramps smoothly (quintic) 0 -> ``force`` on [t_contact, t_contact +
t_push] holding at B; B -> C (quintic) on the next ``t_slide`` seconds holding the force.

The joint path comes from analytic inverse kinematics (``controllers.kinematics``). The
``Reference`` dataclass itself lives in ``controllers.reference``: it is what a controller
consumes, and the controllers package must not depend on envs.

This module sits below ``envs.scenario`` (whose methods call it): it reads a scenario through
``PathSpec``, the part of ``Scenario`` it needs, so it never imports ``envs.scenario``.
"""

from __future__ import annotations

import functools
from typing import Protocol

import numpy as np

from controllers.kinematics import (
    inverse_kinematics,
    jacobian,
    jacobian_dot_qdot,
    solve_jacobian,
)
from controllers.reference import Reference


class PathSpec(Protocol):
    """What the path reads of a scenario: ``envs.scenario.Scenario`` is one.

    Each member means what it does there. Hashable: ``build_reference`` caches per scenario.
    """

    @property
    def point_a(self) -> np.ndarray: ...
    @property
    def point_b(self) -> np.ndarray: ...
    @property
    def point_c(self) -> np.ndarray: ...
    @property
    def normal(self) -> np.ndarray: ...
    @property
    def t_contact(self) -> float: ...
    @property
    def t_push(self) -> float: ...
    @property
    def t_slide(self) -> float: ...
    @property
    def t_slide_start(self) -> float: ...
    @property
    def force(self) -> float: ...
    @property
    def link_lengths(self) -> tuple[float, ...]: ...
    @property
    def elbow(self) -> str: ...
    def times(self) -> np.ndarray: ...


def quintic(tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Minimum-jerk blend s(tau) on [0, 1] (clamped outside) and its first two derivatives."""
    tau = np.clip(tau, 0.0, 1.0)
    # Products, not **: numpy sends tau**3 to libm's pow, whose bits depend on the CPU.
    tau2, rest = tau * tau, 1.0 - tau
    s = tau2 * tau * (10.0 - 15.0 * tau + 6.0 * tau2)
    ds = 30.0 * tau2 * (rest * rest)
    dds = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau)
    return s, ds, dds


def desired_tip(
    scenario: PathSpec, t: float | np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Desired tip position, velocity and acceleration at t, each of shape t.shape + (2,)."""
    s = scenario
    t = np.asarray(t, dtype=float)
    a, b, c = s.point_a, s.point_b, s.point_c
    s1, ds1, dds1 = quintic(t / s.t_contact)
    s2, ds2, dds2 = quintic((t - s.t_slide_start) / s.t_slide)
    approaching = (t < s.t_contact)[..., None]
    x = np.where(approaching, a + np.multiply.outer(s1, b - a), b + np.multiply.outer(s2, c - b))
    v = np.where(
        approaching,
        np.multiply.outer(ds1 / s.t_contact, b - a),
        np.multiply.outer(ds2 / s.t_slide, c - b),
    )
    acc = np.where(
        approaching,
        np.multiply.outer(dds1 / (s.t_contact * s.t_contact), b - a),
        np.multiply.outer(dds2 / (s.t_slide * s.t_slide), c - b),
    )
    return x, v, acc


def desired_force(scenario: PathSpec, t: float | np.ndarray) -> np.ndarray:
    """Desired normal force F_d(t): 0 before contact, a quintic ramp, then ``force``."""
    s, _, _ = quintic((np.asarray(t, dtype=float) - scenario.t_contact) / scenario.t_push)
    return scenario.force * s


@functools.lru_cache(maxsize=16)
def build_reference(scenario: PathSpec) -> Reference:
    """Desired tip motion, force and joint motion on the control grid (cached per scenario)."""
    t = scenario.times()
    lengths = scenario.link_lengths
    x, xdot, xddot = desired_tip(scenario, t)
    q = inverse_kinematics(x, lengths, scenario.elbow)
    jac = jacobian(q, lengths)
    qdot = solve_jacobian(jac, xdot)
    qddot = solve_jacobian(jac, xddot - jacobian_dot_qdot(q, qdot, lengths))
    return Reference(
        t=t,
        x=x,
        xdot=xdot,
        xddot=xddot,
        force=desired_force(scenario, t),
        normal=scenario.normal,
        q=q,
        qdot=qdot,
        qddot=qddot,
    )
