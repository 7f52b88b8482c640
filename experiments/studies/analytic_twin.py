"""An analytic twin of the paper's own model: Eq. 6, a wall, the impedance law, ``solve_ivp``.

A reference model, independent of MuJoCo, used two ways: to check that MuJoCo integrates the
paper's arm (same trajectory and f_obj when the wall matches MuJoCo's contact), and as one more
reading of the paper (a Kelvin-Voigt wall of any stiffness K and damping C), and as the
judge of MuJoCo's sliding contact (Coulomb friction at the tip, ``docs/friction_study.md``). It is
not a replacement for ``envs.simulate``: it is slower and has no sensors or rendering.

Model (Eq. 1-6 as corrected in ``tests/test_model.py``; link i a uniform rod):

    M(q) qdd + h(q, qd) + g(q) = tau + J^T (-fn n)

with tau = J^T F + tau_ff, F = k e + b (xd_d - J qd) + i z + F_d(t) n and z' = e = x_d - x (Eq. 7,
10, 11), tau_ff one of the four feedforward modes of ``controllers.feedforward`` written from
Eq. 6. The control law is evaluated continuously (the paper's block diagram, Fig. 2, is a
continuous-time loop); MuJoCo holds it for one step (zero-order hold at dt, semi-implicit
Euler), which differs by O(dt): the timestep rows of the reading study measure that size.

Walls (``fn`` is the wall's normal push on the tip, n the wall normal, p = n.x - (D - r) the
penetration of the tip sphere, positive inside the wall):

- ``KelvinVoigtWall(K, C)``: fn = max(0, K p + C p') while p > 0, else 0 (frictionless; the clip
  keeps the wall from pulling);
- ``MujocoSoftWall``: MuJoCo's soft constraint for one frictionless contact, written out:
  fn = max(0, (a_ref - a0) / (A + R)) while p > 0, with a_ref = b p' + k d(p) p,
  k = 1 / (dmax^2 tc^2 zeta^2), b = 2 / (dmax tc) (solref = (tc, zeta)), d(p) solimp's
  sigmoid, a0 = -n.J qdd_free the unconstrained outward acceleration (no Jdot qd term, as in
  MuJoCo), A = n.J M^-1 J^T n the exact inverse effective mass and R = (1 - d) / d * A0 with A0
  MuJoCo's ``body_invweight0`` of the tip's body (its diagonal approximation, taken at q = 0).

In one dimension the soft constraint is exactly a Kelvin-Voigt wall K = k d / R, C = b / R plus
an added normal mass 1/R (``mujoco_equivalent_kc`` gives these numbers).

Friction (``Scenario.friction`` = mu > 0): Coulomb's law at the tip, the wall's force on the tip
F_w = -fn n + ft t with ft = -mu fn sigma(v_t), v_t = t.xdot the slip velocity up the wall and
sigma(v) = v / sqrt(v^2 + v_s^2) the sign, regularised over ``slip_velocity`` v_s (a viscous
stick below v_s; the slide runs at up to 0.3 m/s, so v_s = 1e-4 m/s is exact Coulomb there).
The friction force enters the normal dynamics through the arm's coupled Cartesian inertia:
the tip's inward acceleration gets -fn (A_nn + mu sigma A_nt), A = J M^-1 J^T in the (n, t)
frame (``normal_coupling``), so MuJoCo's soft normal law becomes
fn = (a_ref - a0) / (A_nn + mu sigma A_nt + R): exact complementarity on the normal, no convex
relaxation. The tip would be pulled off the wall only if A_nn + mu sigma A_nt <= 0.

Integration: ``solve_ivp`` on each phase (approach, push, slide) with a hybrid contact mode:
the event min(p, unclipped force) crossing zero switches between free flight and pressing, so
no step straddles a kink of the force law. The state is sampled on the control grid t_k = k dt
and scored with ``envs.objective.objective``, exactly as MuJoCo's samples are.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from controllers.exceptions import InvalidParameterError
from controllers.feedforward import check_feedforward
from controllers.gains import ImpedanceGains
from envs.objective import objective
from envs.scenario import Scenario


@dataclass(frozen=True)
class KelvinVoigtWall:
    """A spring-damper wall: fn = max(0, K p + C p') while the tip penetrates (p > 0).

    Attributes:
        stiffness: K [N/m], > 0.
        damping: C [N s/m], >= 0.
    """

    stiffness: float
    damping: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.stiffness) and self.stiffness > 0):
            raise InvalidParameterError("stiffness", self.stiffness, "a finite K > 0 [N/m]")
        if not (math.isfinite(self.damping) and self.damping >= 0):
            raise InvalidParameterError("damping", self.damping, "a finite C >= 0 [N s/m]")


@dataclass(frozen=True)
class MujocoSoftWall:
    """MuJoCo's soft contact for one frictionless sphere-plane contact (see the module doc).

    Attributes:
        solref: (timeconst, dampratio), as in ``Scenario.solref``.
        solimp: (dmin, dmax, width, midpoint, power), as in ``Scenario.solimp``.
        diag_approx: MuJoCo's approximate inverse mass of the contact, ``body_invweight0`` of
            the tip's body (translation) [1/kg].
    """

    solref: tuple[float, float]
    solimp: tuple[float, float, float, float, float]
    diag_approx: float

    @classmethod
    def from_scenario(cls, scenario: Scenario) -> MujocoSoftWall:
        """The soft wall MuJoCo builds for ``scenario`` (reads ``body_invweight0`` of link2)."""
        from envs.model import make_model  # MuJoCo only for its one approximation constant

        model = make_model(scenario)
        return cls(scenario.solref, scenario.solimp, float(model.body("link2").invweight0[0]))

    @property
    def k(self) -> float:
        """MuJoCo's reference stiffness k = 1 / (dmax^2 tc^2 zeta^2) [1/s^2]."""
        tc, zeta = self.solref
        return 1.0 / (self.solimp[1] ** 2 * tc**2 * zeta**2)

    @property
    def b(self) -> float:
        """MuJoCo's reference damping b = 2 / (dmax tc) [1/s]."""
        return 2.0 / (self.solimp[1] * self.solref[0])

    def impedance(self, p: float) -> float:
        """solimp's d(p): dmin at p = 0 rising to dmax at p = width (polynomial sigmoid)."""
        dmin, dmax, width, mid, power = self.solimp
        x = min(max(abs(p) / width, 0.0), 1.0)
        if x <= 0.0 or x >= 1.0 or power == 1.0:
            y = x
        elif x <= mid:
            y = x**power / mid ** (power - 1.0)
        else:
            y = 1.0 - (1.0 - x) ** power / (1.0 - mid) ** (power - 1.0)
        return dmin + y * (dmax - dmin)


Wall = KelvinVoigtWall | MujocoSoftWall
#: Offset of the mode-switch event [m or N]: far below anything the objective can see.
HYSTERESIS = 1e-12
#: How far outside the wall a pressing tip may go before MuJoCo's soft wall lets go [m].
EXIT_MARGIN = 1e-7


@dataclass(frozen=True, eq=False)
class TwinTrajectory:
    """The twin's record on the control grid (sample k is the state at t_k = k dt).

    Attributes:
        t: (N,) times; x, x_d: (N, 2) actual and desired tip; fn, f_d: (N,) normal force and
        target; in_contact: (N,) p > 0; q, qdot: (N, 2) joints; t1: first contact [s] or None;
        ft: (N,) friction force along the wall's upward tangent t [N] (zeros when mu = 0);
        f_obj: Eq. 12 on [t1, t2) sampled on the grid as ``envs.objective`` does;
        f_obj_continuous: the same integral from the first contact event, integrated exactly
        along the solution; events: times at which the contact mode switched;
        nfev: right-hand-side evaluations.
    """

    t: np.ndarray
    x: np.ndarray
    x_d: np.ndarray
    fn: np.ndarray
    f_d: np.ndarray
    in_contact: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    t1: float | None
    f_obj: float
    f_obj_continuous: float
    events: list[float]
    nfev: int
    ft: np.ndarray | None = None


# -- Eq. 6 ------------------------------------------------------------------------------------


def eq6_terms(
    q: tuple[float, float], qd: tuple[float, float], scenario: Scenario
) -> tuple[tuple[float, float, float], tuple[float, float], tuple[float, float]]:
    """Mass matrix (M11, M12, M22), velocity terms h and gravity g of the corrected Eq. 6.

    Two typos of the printed Eq. 6 are fixed: tau2's last term multiplies theta2_ddot (printed:
    theta2_dot^2), and tau1's theta2_ddot coefficient is 1/2 m2 L2 (L1 cos q2 + 2/3 L2) (printed
    without the 1/2), the value that the energy of Eq. 2 gives and that makes the mass matrix
    symmetric. tests/test_model.py checks it against MuJoCo's inverse dynamics to 1e-9.
    """
    (l1, l2), (m1, m2), grav = scenario.link_lengths, scenario.link_masses, scenario.gravity
    c2, s2 = math.cos(q[1]), math.sin(q[1])
    m11 = m1 * l1**2 / 3.0 + m2 * (l1**2 + l2**2 / 3.0 + l1 * l2 * c2)
    m12 = 0.5 * m2 * l2 * (l1 * c2 + 2.0 / 3.0 * l2)
    m22 = m2 * l2**2 / 3.0
    h1 = -m2 * l1 * l2 * s2 * (qd[0] * qd[1] + 0.5 * qd[1] ** 2)
    h2 = 0.5 * m2 * l1 * l2 * s2 * qd[0] ** 2
    c12 = math.cos(q[0] + q[1])
    g1 = 0.5 * (m1 + 2.0 * m2) * grav * l1 * math.cos(q[0]) + 0.5 * m2 * grav * l2 * c12
    g2 = 0.5 * m2 * grav * l2 * c12
    return (m11, m12, m22), (h1, h2), (g1, g2)


def eq6_torques(q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, scenario: Scenario) -> np.ndarray:
    """Joint torques of the corrected Eq. 6 (inverse dynamics, no contact)."""
    (m11, m12, m22), (h1, h2), (g1, g2) = eq6_terms(tuple(q), tuple(qd), scenario)
    return np.array([m11 * qdd[0] + m12 * qdd[1] + h1 + g1, m12 * qdd[0] + m22 * qdd[1] + h2 + g2])


# -- the desired motion at any time -----------------------------------------------------------


def _quintic(tau: float) -> tuple[float, float, float]:
    tau = min(max(tau, 0.0), 1.0)
    return (
        tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2),
        30.0 * tau**2 * (1.0 - tau) ** 2,
        60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau),
    )


class _Desired:
    """Scenario.desired_tip / desired_force and the joint path, in floats at any time."""

    def __init__(self, s: Scenario) -> None:
        self.s = s
        self.a, self.b, self.c = (p.tolist() for p in (s.point_a, s.point_b, s.point_c))
        self.n = s.normal.tolist()

    def tip(self, t: float) -> tuple[float, ...]:
        s = self.s
        if t < s.t_contact:
            u, du, ddu = _quintic(t / s.t_contact)
            start, end, dur = self.a, self.b, s.t_contact
        else:
            u, du, ddu = _quintic((t - s.t_slide_start) / s.t_slide)
            start, end, dur = self.b, self.c, s.t_slide
        dx, dy = end[0] - start[0], end[1] - start[1]
        return (
            start[0] + u * dx,
            start[1] + u * dy,
            du / dur * dx,
            du / dur * dy,
            ddu / dur**2 * dx,
            ddu / dur**2 * dy,
        )

    def force(self, t: float) -> float:
        return self.s.force * _quintic((t - self.s.t_contact) / self.s.t_push)[0]

    def joints(self, t: float) -> tuple[tuple[float, float], ...]:
        """Desired q, qd, qdd by inverse kinematics of the desired tip (the elbow branch)."""
        x, y, vx, vy, ax, ay = self.tip(t)
        q = self.s.inverse_kinematics(np.array([x, y]))
        (l1, l2), (q1, q2) = self.s.link_lengths, q.tolist()
        s1, c1, s12, c12 = math.sin(q1), math.cos(q1), math.sin(q1 + q2), math.cos(q1 + q2)
        j = ((-l1 * s1 - l2 * s12, -l2 * s12), (l1 * c1 + l2 * c12, l2 * c12))
        w = _solve2(j, (vx, vy))
        w1, w12 = w[0], w[0] + w[1]
        jdqd = (-l1 * c1 * w1**2 - l2 * c12 * w12**2, -l1 * s1 * w1**2 - l2 * s12 * w12**2)
        acc = _solve2(j, (ax - jdqd[0], ay - jdqd[1]))
        return (q1, q2), w, acc


def _solve2(a: tuple[tuple[float, float], ...], rhs: tuple[float, float]) -> tuple[float, float]:
    det = a[0][0] * a[1][1] - a[0][1] * a[1][0]
    return (
        (a[1][1] * rhs[0] - a[0][1] * rhs[1]) / det,
        (a[0][0] * rhs[1] - a[1][0] * rhs[0]) / det,
    )


# -- the closed loop ----------------------------------------------------------------------------


class _ClosedLoop:
    """Right-hand side of arm + wall + impedance law; state (q1, q2, w1, w2, z1, z2, cost).

    ``cost`` integrates Eq. 12's integrand from t = 0 exactly (not sampled), so that the
    objective can also be read off the continuous solution.
    """

    def __init__(
        self,
        gains: ImpedanceGains,
        s: Scenario,
        feedforward: str,
        wall: Wall,
        slip_velocity: float = 1e-4,
    ) -> None:
        self.s, self.wall, self.ff = s, wall, feedforward
        self.mu, self.v_slip = s.friction, slip_velocity
        self.tangent = s.tangent.tolist()
        self.k, self.b, self.i = gains.k, gains.b, gains.i
        self.des = _Desired(s)
        self.n = s.normal.tolist()
        self.face = s.wall_distance - s.tip_radius
        self.pressing = False
        self.nfev = 0
        # MuJoCo's law pushes with a finite force at p = 0+ (its -a0 term) and none at 0-, so a
        # tip resting on the surface would switch modes without end (a Filippov sliding mode);
        # leaving only at p < -EXIT_MARGIN settles it on a continuous law (the wall pulls never:
        # the clip at 0 stays). The Kelvin-Voigt law is continuous at rest, so it needs none.
        self.exit_margin = EXIT_MARGIN if isinstance(wall, MujocoSoftWall) else 0.0

    def _terms(self, t: float, y: np.ndarray) -> dict:
        """Everything at (t, y) but the contact force, in floats."""
        q1, q2, w1, w2, z1, z2 = y.tolist()[:6]
        s = self.s
        l1, l2 = s.link_lengths
        s1, c1, s12, c12 = math.sin(q1), math.cos(q1), math.sin(q1 + q2), math.cos(q1 + q2)
        x, yy = l1 * c1 + l2 * c12, l1 * s1 + l2 * s12
        j = ((-l1 * s1 - l2 * s12, -l2 * s12), (l1 * c1 + l2 * c12, l2 * c12))
        vx, vy = j[0][0] * w1 + j[0][1] * w2, j[1][0] * w1 + j[1][1] * w2
        xd, yd, vxd, vyd, _, _ = self.des.tip(t)
        fd = self.des.force(t)
        n0, n1 = self.n
        e0, e1 = xd - x, yd - yy
        f0 = self.k * e0 + self.b * (vxd - vx) + self.i * z1 + fd * n0
        f1 = self.k * e1 + self.b * (vyd - vy) + self.i * z2 + fd * n1
        (m11, m12, m22), (h1, h2), (g1, g2) = eq6_terms((q1, q2), (w1, w2), s)
        ff = self._feedforward(t, (m11, m12, m22), (h1 + g1, h2 + g2), (g1, g2))
        tau0 = j[0][0] * f0 + j[1][0] * f1 + ff[0]
        tau1 = j[0][1] * f0 + j[1][1] * f1 + ff[1]
        mass = ((m11, m12), (m12, m22))
        qdd_free = _solve2(mass, (tau0 - h1 - g1, tau1 - h2 - g2))
        jn = (n0 * j[0][0] + n1 * j[1][0], n0 * j[0][1] + n1 * j[1][1])  # n.J (inward)
        t0, t1 = self.tangent
        jt = (t0 * j[0][0] + t1 * j[1][0], t0 * j[0][1] + t1 * j[1][1])  # t.J (up the wall)
        vt = jt[0] * w1 + jt[1] * w2
        # friction direction: F_w = -fn (n + mu sigma t), in joint space -fn (jn + mu sigma jt)
        ms = self.mu * vt / math.sqrt(vt * vt + self.v_slip * self.v_slip) if self.mu else 0.0
        return {
            "x": (x, yy),
            "e": (e0, e1),
            "p": n0 * x + n1 * yy - self.face,
            "pdot": jn[0] * w1 + jn[1] * w2,
            "jn": jn,
            "jw": (jn[0] + ms * jt[0], jn[1] + ms * jt[1]),
            "mu_sigma": ms,
            "mass": mass,
            "qdd_free": qdd_free,
        }

    def _feedforward(self, t: float, m: tuple, bias: tuple, grav: tuple) -> tuple[float, float]:
        if self.ff == "gravity":
            return grav
        if self.ff == "bias":
            return bias
        if self.ff == "computed_torque":
            _, _, qdd = self.des.joints(t)
            return (
                m[0] * qdd[0] + m[1] * qdd[1] + bias[0],
                m[1] * qdd[0] + m[2] * qdd[1] + bias[1],
            )
        qd_, wd, qdd = self.des.joints(t)  # "desired": Eq. 6 along the desired path, open loop
        return tuple(eq6_torques(np.array(qd_), np.array(wd), np.array(qdd), self.s).tolist())

    def law(self, tr: dict) -> float:
        """The unclipped wall force at a state (only meaningful while p > 0)."""
        p, pdot = tr["p"], tr["pdot"]
        wall = self.wall
        if isinstance(wall, KelvinVoigtWall):
            return wall.stiffness * p + wall.damping * pdot
        jn, jw, qdd = tr["jn"], tr["jw"], tr["qdd_free"]
        a0 = -(jn[0] * qdd[0] + jn[1] * qdd[1])  # outward unconstrained acceleration
        minv_jw = _solve2(tr["mass"], jw)  # the wall's push with its friction, per newton of fn
        a_inv = jn[0] * minv_jw[0] + jn[1] * minv_jw[1]  # A_nn + mu sigma A_nt
        d = wall.impedance(p)
        r_reg = max((1.0 - d) / d * wall.diag_approx, 1e-15)
        a_ref = wall.b * pdot + wall.k * d * p
        return (a_ref - a0) / (a_inv + r_reg)

    def force(self, tr: dict, pressing: bool) -> float:
        return max(self.law(tr), 0.0) if pressing else 0.0

    def rhs(self, t: float, y: np.ndarray) -> np.ndarray:
        self.nfev += 1
        tr = self._terms(t, y)
        fn = self.force(tr, self.pressing)
        qdd = tr["qdd_free"]
        if fn:
            jw = tr["jw"]
            corr = _solve2(tr["mass"], (-jw[0] * fn, -jw[1] * fn))  # M^-1 J^T F_w
            qdd = (qdd[0] + corr[0], qdd[1] + corr[1])
        e0, e1 = tr["e"]
        cost = self.s.position_weight * (e0 * e0 + e1 * e1) + (fn - self.des.force(t)) ** 2
        return np.array([y[2], y[3], qdd[0], qdd[1], e0, e1, cost])

    def switch(self, t: float, y: np.ndarray) -> float:
        """Zero where the contact mode changes: min(p, unclipped force), p shifted by the exit
        margin while pressing."""
        tr = self._terms(t, y)
        p = tr["p"] + (self.exit_margin if self.pressing else 0.0)
        return min(p, self.law(tr)) if p > 0 else p


def twin_simulate(
    gains: ImpedanceGains | tuple[float, float, float] | np.ndarray,
    scenario: Scenario | None = None,
    *,
    wall: Wall | None = None,
    feedforward: str = "gravity",
    rtol: float = 1e-8,
    atol: float = 1e-10,
    method: str = "LSODA",
    max_switches: int = 2000,
    slip_velocity: float = 1e-4,
) -> TwinTrajectory:
    """Runs the scenario on the analytic twin and scores it with Eq. 12.

    Args:
        gains: (k, b, i).
        scenario: the task (defaults: the paper's); its timestep is the sampling period.
        wall: the contact law; default ``MujocoSoftWall.from_scenario(scenario)``.
        feedforward: one of ``controllers.FEEDFORWARD_MODES``.
        rtol, atol: ``solve_ivp`` tolerances.
        method: ``solve_ivp`` method (LSODA copes with stiff walls).
        max_switches: contact-mode changes allowed before the run is called chattering.
        slip_velocity: v_s of the regularised Coulomb sign [m/s] (used when friction > 0).

    Raises:
        InvalidParameterError: bad gains, feedforward mode or tolerances.
        SimulationDivergedError: the integrator failed or the contact chattered.
    """
    from controllers.exceptions import SimulationDivergedError

    s = scenario or Scenario()
    gains = gains if isinstance(gains, ImpedanceGains) else ImpedanceGains.from_array(gains)
    check_feedforward(feedforward)
    for name, value in (("rtol", rtol), ("atol", atol), ("slip_velocity", slip_velocity)):
        if not (math.isfinite(value) and 0 < value < 1):
            raise InvalidParameterError(name, value, "in (0, 1)")
    wall = wall or MujocoSoftWall.from_scenario(s)
    loop = _ClosedLoop(gains, s, feedforward, wall, slip_velocity)
    t_grid = s.times()
    y = np.concatenate([s.initial_qpos(), np.zeros(5)])
    samples = np.full((len(t_grid), 7), np.nan)
    cost_at_t1 = math.nan
    modes = np.zeros(len(t_grid), bool)
    events: list[float] = []
    bounds = [0.0, s.t_contact, s.t_slide_start, s.t_end]

    def switch(t: float, yy: np.ndarray) -> float:
        # A hair of hysteresis: a run restarted on the switching surface (g = 0 exactly) must
        # not find its own starting point as the next crossing.
        return loop.switch(t, yy) + (HYSTERESIS if loop.pressing else -HYSTERESIS)

    switch.terminal = True
    for lo, hi in itertools.pairwise(bounds):
        t = lo
        while t < hi:
            switch.direction = -1.0 if loop.pressing else 1.0
            # grid samples of this stretch (t itself is one only at a phase start), then hi
            idx = np.flatnonzero((t_grid >= t if t == lo else t_grid > t) & (t_grid < hi))
            try:
                sol = solve_ivp(
                    loop.rhs,
                    (t, hi),
                    y,
                    method=method,
                    t_eval=np.append(t_grid[idx], hi),
                    events=switch,
                    rtol=rtol,
                    atol=atol,
                )
            except ValueError:
                # The switch function starts at exactly 0 and turns back at once (a graze:
                # the force law is 0 there, so changing mode is continuous): switch again.
                loop.pressing = not loop.pressing
                events.append(t)
                _check_switches(events, t, max_switches)
                continue
            if sol.status == -1:
                raise SimulationDivergedError(
                    f"twin integrator failed at t = {t:.4f} s: {sol.message}"
                )
            sol_t, sol_y = np.asarray(sol.t), np.asarray(sol.y).reshape(7, -1)
            got = min(sol_t.size, idx.size)
            samples[idx[:got]] = sol_y.T[:got]
            modes[idx[:got]] = loop.pressing
            if sol.status == 1:  # the contact mode switches here
                t, y = float(sol.t_events[0][0]), sol.y_events[0][0].copy()
                loop.pressing = not loop.pressing
                events.append(t)
                if len(events) == 1:
                    cost_at_t1 = float(y[6])
                _check_switches(events, t, max_switches)
            else:
                t, y = hi, sol_y[:, -1].copy()
    if not np.all(np.isfinite(samples)):
        raise SimulationDivergedError("twin produced non-finite samples")
    x, fn, contact = np.empty((len(t_grid), 2)), np.empty(len(t_grid)), np.empty(len(t_grid), bool)
    ft = np.zeros(len(t_grid))
    for k, (tk, yk) in enumerate(zip(t_grid, samples, strict=True)):
        tr = loop._terms(float(tk), yk)
        x[k] = tr["x"]
        fn[k] = loop.force(tr, bool(modes[k]))
        ft[k] = -tr["mu_sigma"] * fn[k]
        contact[k] = tr["p"] > 0
    ref = s.reference()
    f_obj, k1 = objective(ref.x, x, fn, ref.force, contact, s.timestep, s.position_weight)
    return TwinTrajectory(
        t=t_grid,
        x=x,
        x_d=ref.x,
        fn=fn,
        f_d=ref.force,
        in_contact=contact,
        q=samples[:, :2],
        qdot=samples[:, 2:4],
        t1=None if k1 is None else float(t_grid[k1]),
        f_obj=f_obj,
        f_obj_continuous=float(y[6] - cost_at_t1) if events else math.inf,
        events=events,
        nfev=loop.nfev,
        ft=ft,
    )


def _check_switches(events: list[float], t: float, max_switches: int) -> None:
    from controllers.exceptions import SimulationDivergedError

    if len(events) > max_switches:
        raise SimulationDivergedError(
            f"twin contact chattered: {len(events)} mode switches by t = {t:.4f} s"
        )


# -- the solref -> (K, C) mapping ---------------------------------------------------------------


def effective_mass(scenario: Scenario, q: np.ndarray | None = None) -> float:
    """The tip's effective mass along the wall normal, 1 / (n.J M^-1 J^T n) [kg], at q (or B)."""
    q = scenario.inverse_kinematics(scenario.point_b) if q is None else np.asarray(q)
    (m11, m12, m22), _, _ = eq6_terms(tuple(q), (0.0, 0.0), scenario)
    jn = scenario.normal @ scenario.jacobian(q)
    minv = np.linalg.inv(np.array([[m11, m12], [m12, m22]]))
    return float(1.0 / (jn @ minv @ jn))


def normal_coupling(scenario: Scenario, q: np.ndarray) -> dict[str, np.ndarray]:
    """The arm's Cartesian inverse inertia A = J M^-1 J^T in the wall's (n, t) frame at q (..., 2).

    A newton of friction along -t (Coulomb, opposing a slide up the wall) gives the tip an
    inward (towards the wall) acceleration of -A_nt per newton: with A_nt < 0 friction presses
    the tip into the wall, with A_nt > 0 it pulls the tip off. The wall's reaction
    -fn (n + mu t) accelerates the tip inwards by -fn (A_nn + mu A_nt), so the normal contact
    stays a restoring one (no Painlevé-type lift-off) while mu < mu_crit = A_nn / A_nt for
    A_nt > 0 (infinite otherwise).

    Returns:
        A_nn, A_nt, A_tt [1/kg] and mu_crit, each of shape q.shape[:-1].
    """
    q = np.asarray(q, float)
    out: dict[str, list[float]] = {"A_nn": [], "A_nt": [], "A_tt": [], "mu_crit": []}
    n, t = scenario.normal, scenario.tangent
    for qk in q.reshape(-1, 2):
        (a, b, c), _, _ = eq6_terms(tuple(qk), (0.0, 0.0), scenario)
        jac = scenario.jacobian(qk)
        lam_inv = jac @ np.linalg.solve(np.array([[a, b], [b, c]]), jac.T)
        ann, ant, att = n @ lam_inv @ n, n @ lam_inv @ t, t @ lam_inv @ t
        out["A_nn"].append(ann)
        out["A_nt"].append(ant)
        out["A_tt"].append(att)
        out["mu_crit"].append(ann / ant if ant > 0 else math.inf)
    return {k: np.array(v).reshape(q.shape[:-1]) for k, v in out.items()}


def mujoco_equivalent_kc(scenario: Scenario, force: float | None = None) -> dict[str, float]:
    """The Kelvin-Voigt wall equivalent to MuJoCo's contact of ``scenario`` at a steady push.

    In one dimension MuJoCo's soft contact is exactly K = k d / R, C = b / R with an added
    normal mass 1 / R, R = (1 - d) / d A0 (see the module doc). d depends on the penetration p,
    so the static point p (fn = K(p) p = ``force``, default the scenario's push) is solved for.
    Also returned: the "mass-normalised" reading K = m k d, C = m b with m the true effective
    mass (MuJoCo's reference response on a wall of the arm's own inertia).
    """
    wall = MujocoSoftWall.from_scenario(scenario)
    force = scenario.force if force is None else force

    def stiffness(p: float) -> float:
        d = wall.impedance(p)
        return wall.k * d / ((1.0 - d) / d * wall.diag_approx)

    p = brentq(lambda pp: stiffness(pp) * pp - force, 1e-12, 1.0)
    d = wall.impedance(p)
    r_reg = (1.0 - d) / d * wall.diag_approx
    m_eff = effective_mass(scenario)
    return {
        "penetration": p,
        "impedance": d,
        "k_ref": wall.k,
        "b_ref": wall.b,
        "regulariser": r_reg,
        "diag_approx": wall.diag_approx,
        "added_mass": 1.0 / r_reg,
        "effective_mass": m_eff,
        "K": wall.k * d / r_reg,
        "C": wall.b / r_reg,
        "K_mass_normalised": m_eff * wall.k * d,
        "C_mass_normalised": m_eff * wall.b,
    }


def compare_with_mujoco(
    gains: ImpedanceGains | tuple[float, float, float] | np.ndarray,
    scenario: Scenario | None = None,
    *,
    feedforward: str = "gravity",
) -> dict[str, float | None]:
    """The twin with MuJoCo's soft wall against ``envs.simulate``: f_obj, t1 and the gaps.

    Returns f_obj of both, their relative gap, both t1, the largest tip-position gap [m] and the
    largest normal-force gap [N] over the episode, and the largest force gap on the slide
    (from the end of the ramp + 0.5 s, where both should press steadily).
    """
    from envs.rollout import simulate

    s = scenario or Scenario()
    twin = twin_simulate(gains, s, feedforward=feedforward)
    ref = simulate(gains, s, feedforward=feedforward)
    slide = twin.t >= s.t_slide_start + 0.5
    return {
        "f_twin": twin.f_obj,
        "f_mujoco": ref.f_obj,
        "f_rel_gap": abs(twin.f_obj - ref.f_obj) / ref.f_obj,
        "t1_twin": twin.t1,
        "t1_mujoco": ref.t1,
        "max_dx": float(np.max(np.linalg.norm(twin.x - ref.x, axis=1))),
        "max_dfn": float(np.max(np.abs(twin.fn - ref.fn))),
        "max_dfn_slide": float(np.max(np.abs(twin.fn[slide] - ref.fn[slide]))),
    }
