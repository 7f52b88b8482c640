"""The task of the paper's Figure 3, as we read it (the figure itself is missing from the paper).

Geometry (all in the arm's x-y plane, joint 1 at the origin, y up):

- the wall is the line n . p = ``wall_distance``, unit normal n = (cos(90 - a), sin(90 - a))
  pointing away from the robot (a = 65 deg to the ground, so n = (cos 25, sin 25), the direction
  Eq. 11 pushes); it leans over the robot: going up the wall moves towards joint 1;
- the contact line is where the tip sphere's centre touches the wall, n . p = wall_distance - r;
- B and C lie on the contact line, ``b_below`` below and ``c_above`` above the foot of the
  perpendicular from joint 1, measured along the wall's upward tangent t = (-sin 25, cos 25);
- A lies ``approach`` metres from B back along -n.

Timing and the desired path: ``envs.reference_path``; the objective window ends on arrival at
C, t_end = t_contact + t_push + t_slide. Joint path: ``controllers.kinematics``, elbow up (the
elbow above the line from joint 1 to the tip, so no link goes below the ground) or down.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from controllers import detmath as dm
from controllers import kinematics
from controllers.exceptions import InvalidParameterError
from controllers.reference import Reference
from controllers.validation import is_real
from envs.contact import CONES, FRICTION_CONTACT
from envs.reference_path import build_reference, desired_force, desired_tip

INTEGRATORS: tuple[str, ...] = ("Euler", "implicitfast", "implicit")
PHASES: tuple[str, ...] = ("approach", "push", "slide")


@dataclass(frozen=True)
class Scenario:
    """Every number that defines the benchmark task; defaults are our reading of the paper.

    Attributes:
        link_lengths: L1, L2 [m].
        link_masses: m1, m2 [kg]; each link is a uniform rod (I = m L^2 / 12 about its centre).
        gravity: magnitude of gravity along -y [m/s^2].
        wall_angle_deg: wall inclination to the ground, in (0, 90) deg.
        wall_distance: perpendicular distance of the wall's face from joint 1 [m].
        tip_radius: radius of the tip's contact sphere [m].
        b_below, c_above: B below and C above the foot of the perpendicular, along the wall [m].
        approach: distance of A from B along -n [m].
        t_contact, t_push, t_slide: durations of A->B, the force ramp at B and B->C [s].
        force: the push F_d held on B->C (Eq. 11) [N].
        timestep: physics and control period [s].
        integrator: MuJoCo integrator, one of ``INTEGRATORS``.
        solref, solimp: MuJoCo contact parameters of the tip-wall contact (defaults: MuJoCo's).
        friction: tip-wall sliding friction coefficient; 0 means frictionless (condim 1).
        cone: MuJoCo's friction cone, one of ``envs.contact.CONES`` (``option/cone``).
        impratio: frictional-to-normal impedance ratio of elliptic cones, > 0
            (``option/impratio``).
        noslip_iterations: iterations of MuJoCo's noslip post-processing of the friction
            dimensions, an int >= 0 (0: off; ``option/noslip_iterations``).
        solreffriction: solref of the friction rows of the contact (elliptic cones only;
            ``pair/solreffriction``): (0, 0) uses ``solref`` (MuJoCo's default), (timeconst,
            dampratio) > 0 the standard format, (-stiffness, -damping) <= 0 the direct one;
            a pyramidal cone ignores it, as MuJoCo does.
            The four friction settings act only when ``friction`` > 0; their defaults are
            ``envs.contact.FRICTION_CONTACT`` (measured in docs/friction_study.md).
        elbow: "up" or "down" inverse-kinematics branch.
        force_filter_hz: bandwidth of a first-order force sensor that filters Fn before it enters
            the objective; None uses the raw contact force.
        position_weight: weight of the position term of Eq. 12 [N^2/m^2]; 1 is the paper's sum
            of m^2 and N^2 as printed, 1e6 reads positions in millimetres.

    A real arm's imperfections (each off at its default; ``measured_arm`` says whether any is
    on). Encoders and the velocity filter are the law's sensing (``controllers/native/laws.c``,
    ``estimates_velocity``); delay, torque limits and the payload are the model's physics:

    Attributes:
        encoder_counts: joint encoder counts per revolution (None: exact joint angles).
        velocity_filter_hz: first-order filter on the finite-difference joint velocity [Hz]
            (None: the raw difference of encoder readings).
        actuation_delay: delay from the torque command to the joint [s], a multiple of
            ``timestep`` (MuJoCo's actuator ``delay``).
        torque_limit: |tau| limit of each joint motor [N m] (MuJoCo's ``forcerange``).
        payload: point mass at the tip [kg] that the controller's gravity model does not know.
        torque_noise: standard deviation of white torque noise added to each motor command
            every control period [N m], drawn from the ``seed`` of ``simulate``/``evaluate``.

    The controller and its sensors (``envs.engine``, ``controllers/native/laws.c``):

    Attributes:
        control_period: the law's period [s] (1 kHz default), a multiple of ``timestep``; the
            torque is held between updates (zero-order hold), so a smaller ``timestep`` changes
            only the numerics of the physics.
        ft_noise: standard deviation of the F/T sensor's normal-force noise per sample [N].
        ft_bias: constant offset of the F/T reading [N].
        ft_bandwidth_hz: first-order bandwidth of the F/T channel [Hz] (None: unfiltered).
        ft_latency: delay of the F/T reading [s], a multiple of ``control_period`` (on top of
            the one physics step any sampled force has).
        ft_range: saturation of the F/T reading, |F| <= ft_range [N] (None: none).
    """

    link_lengths: tuple[float, float] = (1.0, 1.0)
    link_masses: tuple[float, float] = (5.0, 5.0)
    gravity: float = 9.81
    wall_angle_deg: float = 65.0
    wall_distance: float = 1.0
    tip_radius: float = 0.02
    b_below: float = 0.2
    c_above: float = 0.6
    approach: float = 0.4
    t_contact: float = 5.0
    t_push: float = 2.0
    t_slide: float = 5.0
    force: float = 50.0
    timestep: float = 0.001
    integrator: str = "Euler"
    solref: tuple[float, float] = (0.02, 1.0)
    solimp: tuple[float, float, float, float, float] = (0.9, 0.95, 0.001, 0.5, 2.0)
    friction: float = 0.0
    cone: str = FRICTION_CONTACT["cone"]
    impratio: float = FRICTION_CONTACT["impratio"]
    noslip_iterations: int = FRICTION_CONTACT["noslip_iterations"]
    solreffriction: tuple[float, float] = FRICTION_CONTACT["solreffriction"]
    elbow: str = "up"
    force_filter_hz: float | None = None
    position_weight: float = 1.0
    encoder_counts: int | None = None
    velocity_filter_hz: float | None = None
    actuation_delay: float = 0.0
    torque_limit: float | None = None
    payload: float = 0.0
    torque_noise: float = 0.0
    control_period: float = 0.001
    ft_noise: float = 0.0
    ft_bias: float = 0.0
    ft_bandwidth_hz: float | None = None
    ft_latency: float = 0.0
    ft_range: float | None = None

    def __post_init__(self) -> None:
        for name in ("link_lengths", "link_masses", "solref", "solimp", "solreffriction"):
            value = getattr(self, name)
            ok = isinstance(value, tuple | list | np.ndarray) and all(map(is_real, value))
            _check(ok, name, value, "a tuple of real numbers")
            object.__setattr__(self, name, tuple(float(v) for v in value))
        _validate(self)

    # -- geometry ----------------------------------------------------------------------------
    @property
    def normal(self) -> np.ndarray:
        """Unit wall normal pointing away from the robot (the push direction of Eq. 11)."""
        a = math.radians(90.0 - self.wall_angle_deg)
        s, c = dm.sincos(a)
        return np.array([float(c), float(s)])  # CPU-independent bits

    @property
    def tangent(self) -> np.ndarray:
        """Unit direction up the wall (from B towards C)."""
        n = self.normal
        return np.array([-n[1], n[0]])

    @property
    def foot(self) -> np.ndarray:
        """Foot of the perpendicular from joint 1 on the contact line."""
        return (self.wall_distance - self.tip_radius) * self.normal

    @property
    def point_b(self) -> np.ndarray:
        """Where the tip first touches the wall."""
        return self.foot - self.b_below * self.tangent

    @property
    def point_c(self) -> np.ndarray:
        """Where the slide along the wall ends."""
        return self.foot + self.c_above * self.tangent

    @property
    def point_a(self) -> np.ndarray:
        """The start, in free space."""
        return self.point_b - self.approach * self.normal

    @property
    def measured_arm(self) -> bool:
        """Whether any real-arm imperfection is on (the controller then reads encoders)."""
        return (
            self.encoder_counts is not None
            or self.velocity_filter_hz is not None
            or self.actuation_delay > 0
            or self.torque_limit is not None
            or self.payload > 0
            or self.torque_noise > 0
        )

    @property
    def decimation(self) -> int:
        """Physics steps per control period."""
        return round(self.control_period / self.timestep)

    @property
    def ft_latency_periods(self) -> int:
        """``ft_latency`` in control periods."""
        return round(self.ft_latency / self.control_period)

    @property
    def estimates_velocity(self) -> bool:
        """Whether the controller reads encoders and differentiates them (else exact q, qdot)."""
        return self.encoder_counts is not None or self.velocity_filter_hz is not None

    @property
    def delay_steps(self) -> int:
        """``actuation_delay`` in physics steps."""
        return round(self.actuation_delay / self.timestep)

    # -- timing ------------------------------------------------------------------------------
    @property
    def t_slide_start(self) -> float:
        """End of the force ramp, start of B -> C [s]."""
        return self.t_contact + self.t_push

    @property
    def t_end(self) -> float:
        """Arrival at C: the end of the episode and of the objective window [s]."""
        return self.t_contact + self.t_push + self.t_slide

    @property
    def n_steps(self) -> int:
        """Number of control steps of one episode."""
        return round(self.t_end / self.timestep)

    def times(self) -> np.ndarray:
        """The control grid t_k = k dt, k = 0 .. n_steps - 1."""
        return np.arange(self.n_steps) * self.timestep

    def phase(self, t: float | np.ndarray) -> np.ndarray:
        """Phase index at t: 0 approach, 1 push (force ramp at B), 2 slide (B -> C)."""
        t = np.asarray(t, dtype=float)
        return (t >= self.t_contact).astype(int) + (t >= self.t_slide_start).astype(int)

    # -- desired motion and force (envs.reference_path), kinematics (controllers.kinematics) --
    def desired_tip(self, t: float | np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Desired tip position, velocity and acceleration at t, each of shape t.shape + (2,)."""
        return desired_tip(self, t)

    def desired_force(self, t: float | np.ndarray) -> np.ndarray:
        """Desired normal force F_d(t): 0 before contact, a quintic ramp, then ``force``."""
        return desired_force(self, t)

    def inverse_kinematics(self, p: np.ndarray) -> np.ndarray:
        """Joint angles (theta1, theta2) for the tip centre at p (..., 2) on the elbow branch."""
        return kinematics.inverse_kinematics(p, self.link_lengths, self.elbow)

    def forward_kinematics(self, q: np.ndarray) -> np.ndarray:
        """Tip centre position of Eq. 8 for joint angles q (..., 2)."""
        return kinematics.forward_kinematics(q, self.link_lengths)

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """Tip Jacobian of Eq. 9 for q (..., 2), shape (..., 2, 2)."""
        return kinematics.jacobian(q, self.link_lengths)

    def initial_qpos(self) -> np.ndarray:
        """Joint angles at A (the arm starts at rest there)."""
        return self.inverse_kinematics(self.point_a)

    def reference(self) -> Reference:
        """The desired trajectory on the control grid (cached per scenario)."""
        return build_reference(self)

    def replace(self, **changes: object) -> Scenario:
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict:
        """Every field plus the derived points and times, JSON-ready."""
        out = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        out = {k: list(v) if isinstance(v, tuple) else v for k, v in out.items()}
        for name in ("point_a", "point_b", "point_c", "normal"):
            out[name] = getattr(self, name).tolist()
        out["t_end"] = self.t_end
        return out


def _check(ok: bool, field: str, value: object, allowed: str) -> None:
    if not ok:
        raise InvalidParameterError(field, value, allowed)


def _finite(value: object) -> bool:
    """A finite real number (a str, bool or complex is not one, whatever ``float`` makes of it)."""
    return is_real(value) and math.isfinite(value)  # type: ignore[arg-type]


def _validate(s: Scenario) -> None:
    for name in (
        "gravity",
        "wall_angle_deg",
        "wall_distance",
        "tip_radius",
        "b_below",
        "c_above",
        "approach",
        "t_contact",
        "t_push",
        "t_slide",
        "force",
        "timestep",
        "friction",
        "impratio",
        "position_weight",
        "actuation_delay",
        "payload",
        "torque_noise",
        "control_period",
        "ft_noise",
        "ft_bias",
        "ft_latency",
    ):
        _check(_finite(getattr(s, name)), name, getattr(s, name), "a finite number")
    _check(
        len(s.link_lengths) == 2 and min(s.link_lengths) > 0 and all(map(_finite, s.link_lengths)),
        "link_lengths",
        s.link_lengths,
        "two finite lengths > 0 [m]",
    )
    _check(
        len(s.link_masses) == 2 and min(s.link_masses) > 0 and all(map(_finite, s.link_masses)),
        "link_masses",
        s.link_masses,
        "two finite masses > 0 [kg]",
    )
    _check(s.gravity >= 0, "gravity", s.gravity, ">= 0 [m/s^2]")
    _check(0.0 < s.wall_angle_deg < 90.0, "wall_angle_deg", s.wall_angle_deg, "in (0, 90) degrees")
    _check(s.tip_radius > 0, "tip_radius", s.tip_radius, "> 0 [m]")
    _check(
        s.wall_distance > s.tip_radius,
        "wall_distance",
        s.wall_distance,
        f"> tip_radius = {s.tip_radius} [m]",
    )
    for name in ("t_contact", "t_push", "t_slide"):
        _check(getattr(s, name) > 0, name, getattr(s, name), "a duration > 0 [s]")
    _check(0 < s.timestep <= 0.01, "timestep", s.timestep, "in (0, 0.01] s")
    _check(
        s.timestep <= min(s.t_contact, s.t_push, s.t_slide) / 10,
        "timestep",
        s.timestep,
        "at most a tenth of the shortest phase duration",
    )
    _check(s.force >= 0, "force", s.force, ">= 0 [N]")
    _check(s.friction >= 0, "friction", s.friction, ">= 0 (0 = frictionless)")
    _check(s.cone in CONES, "cone", s.cone, f"one of {CONES}")
    _check(s.impratio > 0, "impratio", s.impratio, "> 0 (1 = MuJoCo's default)")
    _check(
        isinstance(s.noslip_iterations, int | np.integer)
        and not isinstance(s.noslip_iterations, bool)
        and 0 <= s.noslip_iterations <= 1000,
        "noslip_iterations",
        s.noslip_iterations,
        "an int in [0, 1000] (0 = off)",
    )
    _check_solreffriction(s)
    _check(s.position_weight >= 0, "position_weight", s.position_weight, ">= 0 [N^2/m^2]")
    for name in ("actuation_delay", "payload", "torque_noise"):
        _check(getattr(s, name) >= 0, name, getattr(s, name), ">= 0 (0 = off)")
    _check(
        abs(s.actuation_delay / s.timestep - round(s.actuation_delay / s.timestep)) < 1e-9
        and s.actuation_delay <= 0.05,
        "actuation_delay",
        s.actuation_delay,
        f"a multiple of timestep = {s.timestep} s, at most 0.05 s",
    )
    _check(
        s.control_period >= s.timestep - 1e-15
        and abs(s.control_period / s.timestep - round(s.control_period / s.timestep)) < 1e-9
        and s.control_period <= 0.01,
        "control_period",
        s.control_period,
        f"a multiple of timestep = {s.timestep} s, at most 0.01 s",
    )
    for name in ("ft_noise", "ft_latency"):
        _check(getattr(s, name) >= 0, name, getattr(s, name), ">= 0 (0 = off)")
    _check(
        abs(s.ft_latency / s.control_period - round(s.ft_latency / s.control_period)) < 1e-9
        and s.ft_latency_periods < 64,
        "ft_latency",
        s.ft_latency,
        f"a multiple of control_period = {s.control_period} s, below 64 periods",
    )
    for name in ("ft_bandwidth_hz", "ft_range"):
        value = getattr(s, name)
        if value is not None:
            _check(_finite(value) and value > 0, name, value, "None (off) or a number > 0")
    if s.encoder_counts is not None:
        _check(
            isinstance(s.encoder_counts, int)
            and not isinstance(s.encoder_counts, bool)
            and 16 <= s.encoder_counts <= 2**32,
            "encoder_counts",
            s.encoder_counts,
            "None or an int in [16, 2**32] counts per revolution",
        )
    for name in ("velocity_filter_hz", "torque_limit"):
        value = getattr(s, name)
        if value is not None:
            _check(_finite(value) and value > 0, name, value, "None (off) or a number > 0")
    _check(s.integrator in INTEGRATORS, "integrator", s.integrator, f"one of {INTEGRATORS}")
    _check(s.elbow in ("up", "down"), "elbow", s.elbow, "'up' or 'down'")
    _check(
        len(s.solref) == 2 and all(map(_finite, s.solref)) and min(s.solref) > 0,
        "solref",
        s.solref,
        "(timeconst > 0, dampratio > 0)",
    )
    _check(
        len(s.solimp) == 5
        and all(map(_finite, s.solimp))
        and 0 < s.solimp[0] <= s.solimp[1] < 1
        and s.solimp[2] > 0,
        "solimp",
        s.solimp,
        "(dmin, dmax, width, midpoint, power) with 0 < dmin <= dmax < 1, width > 0",
    )
    _check(
        s.solref[0] >= 2 * s.timestep,
        "solref",
        s.solref,
        f"timeconst >= 2 * timestep = {2 * s.timestep} s (MuJoCo's stability limit)",
    )
    if s.force_filter_hz is not None:
        _check(
            _finite(s.force_filter_hz) and s.force_filter_hz > 0,
            "force_filter_hz",
            s.force_filter_hz,
            "None or a bandwidth > 0 [Hz]",
        )
    _check(s.b_below + s.c_above > 0, "c_above", s.c_above, "> -b_below (C must be above B)")
    _check(
        s.approach > 0,
        "approach",
        s.approach,
        "> 0 [m]: A must be on the robot's side of the wall, or the path crosses it before B",
    )
    # Reach: every path point strictly inside the annulus |L1 - L2| < |p| < L1 + L2, away from the
    # singular boundary (a straight segment is farthest from joint 1 at an end, nearest anywhere).
    l1, l2 = s.link_lengths
    r_min, r_max = abs(l1 - l2) + 0.05, l1 + l2 - 0.05
    points = {"A": s.point_a, "B": s.point_b, "C": s.point_c}
    for label, p in points.items():
        _check(
            float(np.linalg.norm(p)) < r_max,
            f"point {label}",
            p.round(4).tolist(),
            f"within reach: |p| < L1 + L2 - 0.05 = {r_max:.3f} m",
        )
    for (la, pa), (lb, pb) in (
        (("A", points["A"]), ("B", points["B"])),
        (("B", points["B"]), ("C", points["C"])),
    ):
        d = _segment_distance_to_origin(pa, pb)
        _check(
            d > r_min,
            f"path {la}->{lb}",
            round(d, 4),
            f"must keep |p| > |L1 - L2| + 0.05 = {r_min:.3f} m from joint 1 (singularity)",
        )


def _check_solreffriction(s: Scenario) -> None:
    ref = s.solreffriction
    allowed = (
        "(0, 0) (same as solref), (timeconst >= 2 * timestep, dampratio > 0) or the direct "
        "(-stiffness <= 0, -damping <= 0)"
    )
    ok = len(ref) == 2 and all(map(_finite, ref))
    if ok:
        zero, standard = ref == (0.0, 0.0), ref[0] > 0 and ref[1] > 0
        direct = ref[0] <= 0 and ref[1] <= 0
        ok = zero or direct or (standard and ref[0] >= 2 * s.timestep)
    _check(ok, "solreffriction", ref, allowed)


def _segment_distance_to_origin(a: np.ndarray, b: np.ndarray) -> float:
    ab = b - a
    u = float(np.clip(-a @ ab / max(ab @ ab, 1e-300), 0.0, 1.0))
    return float(np.linalg.norm(a + u * ab))


def scenario_or_default(scenario: object) -> Scenario:
    """``scenario``, or the paper's defaults for None; anything else is refused, naming it.

    Raises:
        InvalidParameterError: ``scenario`` is not a ``Scenario`` (a dict of its fields is
            ``Scenario(**d)`` first).
    """
    if scenario is None:
        return Scenario()
    if not isinstance(scenario, Scenario):
        shown = scenario if isinstance(scenario, Mapping) else type(scenario).__name__
        allowed = "an envs.Scenario or None (for a dict d of its fields: Scenario(**d))"
        raise InvalidParameterError("scenario", shown, allowed)
    return scenario
