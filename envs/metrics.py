"""Summary numbers of a rollout: the paper's force band and path error, and contact quality.

Eq. 12 (``envs.objective``) folds a whole rollout into one number. A force-control engineer
also reads how the contact behaved; ``contact_metrics`` computes those figures, with one
implementation for ``simulate`` (``Trajectory.metrics``), ``evaluate``'s records
(``CandidateRecord.metrics``) and the env (``info["metrics"]`` at the end of an episode). Every
function takes one rollout, arrays (N,) / (N, 2), or a batch, (nsim, N) / (nsim, N, 2).

Sample j is the state at t_j = j dt and the contact force of the step t_j -> t_j + dt (the
record of ``simulate``); a record may stop before the end of the scenario (an episode that
ended early) and is then measured on the samples it has. The force is the one Eq. 12 scores
(``Trajectory.fn``, after the force-sensor model if the scenario has one). B -> C is the slide,
t in [t_contact + t_push, t_end); the touch-down window is [t1, t1 + ``TOUCHDOWN_WINDOW``).

Definitions:

- **No contact**: the contact flag is false or Fn < ``CONTACT_FORCE_MIN`` (0.5 N, 1 % of the
  paper's F_d), so a sample that MuJoCo still reports touching but that carries no force is a
  loss too. A **contact loss** is a transition from contact to no contact on B -> C (the sample
  before B -> C counts as the previous one): ``loss_count`` events; ``loss_time_s`` is the time
  without contact on B -> C and ``loss_fraction`` the fraction of its samples without contact.
  A bouncing or chattering contact is one that separates and re-touches: impact studies
  describe it by its separations (Volpe & Khosla, "A theoretical and experimental
  investigation of impact control for manipulators", IJRR 12(4), 1993), which is what
  ``loss_count`` counts.
- **Peak force and overshoot at touch-down** (Ogata, *Modern Control Engineering*, 5th ed.,
  Sec. 5-3: peak time t_p and maximum overshoot M_p = c(t_p) - c(inf), percent overshoot
  100 M_p / c(inf)): ``peak_force_N`` = max Fn on the touch-down window, at ``peak_time_s``.
  The target is a quintic ramp, not a step, so the overshoot is taken against the target at
  the time of the peak of the response above it: ``overshoot_N`` = max over the window of
  Fn(t) - F_d(t), at ``overshoot_time_s``, clipped at 0 (no overshoot, as Ogata's M_p of an
  overdamped response), and ``overshoot_pct`` = 100 overshoot_N / F_d with F_d the held push
  (``Scenario.force``). For a step target this is M_p; with the ramp, measuring Fn(t_p) -
  F_d(t_p) at the peak of Fn itself would miss an overshoot that the ramp climbs past later in
  the window.
- **Settling into the force band** (Ogata Sec. 5-3: the settling time t_s after which the
  response stays within a tolerance of its target): ``settling_time_s`` = t_e - t1, t_e the
  first sample at or after first contact from which |Fn - F_d(t)| <= ``FORCE_TOLERANCE`` (1 N,
  the half-width the paper's Fig. 7 band 49.5 - 50.8 N suggests) holds to the end of the
  record; inf when the last sample is outside the band or the tip never touched.
- **RMS force error and RMS path error on B -> C**: sqrt(mean((Fn - F_d)^2)) [N] and
  sqrt(mean(|x_d - x|^2)) [m]: the force error f_d - f and the position error x_d - x of force
  and impedance control (Siciliano & Villani, *Robot Force Control*, Kluwer, 1999), each as the
  root of its mean square on B -> C: the RMS force error squared times the slide time is
  Eq. 12's force term restricted to B -> C (its integral-square-error index).
- **Max path error**: max |x_d - x| on the objective window [t1, t2) (``max_position_error``,
  the path figure of the paper report); inf when the tip never touched (empty window).

Non-finite values: a metric that has no value is NaN (peak and overshoot of a rollout that
never touched; ``overshoot_pct`` when F_d = 0) and one that is never reached is inf
(``settling_time_s``, ``max_path_error_m``). ``ContactMetrics.to_dict`` writes both as None
(strict JSON) and ``ContactMetrics.from_dict`` reads them back as the field's own NaN or inf.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from controllers.exceptions import InvalidParameterError
from envs.scenario import Scenario

#: Time after the end of the force ramp before the force band is measured [s].
SETTLE = 0.5
#: Below this normal force [N] a sample counts as "no contact" even if the flag is set.
CONTACT_FORCE_MIN = 0.5
#: Half-width of the force band around the target F_d(t) [N] (paper Fig. 7: 49.5 - 50.8 N).
FORCE_TOLERANCE = 1.0
#: Length of the touch-down window after first contact in which the peak force is sought [s].
TOUCHDOWN_WINDOW = 0.25
#: Fields whose value, when not finite, is inf (never reached); the others are NaN (no value).
_INF_FIELDS = ("settling_time_s", "max_path_error_m")


def metric_settings() -> dict[str, float]:
    """The constants the metrics are defined with, JSON-ready (for a record of a run)."""
    return {
        "contact_force_min_N": CONTACT_FORCE_MIN,
        "force_tolerance_N": FORCE_TOLERANCE,
        "touchdown_window_s": TOUCHDOWN_WINDOW,
    }


def force_band(fn: np.ndarray, scenario: Scenario, settle: float = SETTLE) -> tuple[float, float]:
    """(min, max) of Fn on B -> C from ``settle`` s after the force ramp ends (paper Fig. 7)."""
    t = scenario.times()
    mask = t >= scenario.t_slide_start + settle
    return float(fn[mask].min()), float(fn[mask].max())


def window_mask(scenario: Scenario, t1: float | None) -> np.ndarray:
    """Boolean mask of the objective window [t1, t2) on the control grid (empty if t1 is None)."""
    t = scenario.times()
    if t1 is None:
        return np.zeros(t.shape, bool)
    return t >= t1 - 0.5 * scenario.timestep


def max_position_error(x: np.ndarray, scenario: Scenario, t1: float | None) -> float:
    """Largest |x_d - x| on the objective window [t1, t2) [m]; inf when the window is empty."""
    x = np.asarray(x, float)
    ref = scenario.reference()
    e_x2 = _squared_path_error(x[None], ref.x[: x.shape[0]])
    return float(_max_path_error(np.sqrt(e_x2), _start_index(scenario, [t1]))[0])


@dataclass(frozen=True)
class ContactMetrics:
    """Contact-quality figures of one rollout (definitions: the module docstring).

    Attributes:
        t1: first contact [s]; None if the tip never touched the wall.
        loss_count: contact losses on B -> C (contact -> no-contact transitions).
        loss_time_s: time without contact on B -> C [s].
        loss_fraction: fraction of the B -> C samples without contact (NaN if none recorded).
        peak_force_N: largest Fn on the touch-down window [N] (NaN if never touched).
        peak_time_s: when it occurs [s] (NaN if never touched).
        overshoot_N: largest Fn - F_d on the touch-down window, clipped at 0 [N] (NaN if
            never touched).
        overshoot_time_s: when it occurs [s] (NaN if never touched).
        overshoot_pct: overshoot_N in % of the held push F_d (NaN if never touched or F_d = 0).
        rms_force_error_N: RMS of Fn - F_d on B -> C [N] (NaN if none recorded).
        rms_path_error_m: RMS of |x_d - x| on B -> C [m] (NaN if none recorded).
        settling_time_s: from t1 until Fn stays within F_d +/- ``FORCE_TOLERANCE`` [s]; inf if
            it never does (or never touched).
        max_path_error_m: largest |x_d - x| on [t1, t2) [m]; inf if never touched.
    """

    t1: float | None
    loss_count: int
    loss_time_s: float
    loss_fraction: float
    peak_force_N: float
    peak_time_s: float
    overshoot_N: float
    overshoot_time_s: float
    overshoot_pct: float
    rms_force_error_N: float
    rms_path_error_m: float
    settling_time_s: float
    max_path_error_m: float

    def to_dict(self) -> dict[str, Any]:
        """Every field, JSON-ready (strict JSON): a non-finite value (NaN or inf) is None.

        Which one a None stands for is fixed per field: inf for ``settling_time_s`` and
        ``max_path_error_m`` (never reached), NaN for the others (no value); ``from_dict``
        restores it.
        """
        out: dict[str, Any] = {}
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if isinstance(v, float) and not math.isfinite(v):
                v = None
            out[f.name] = v
        return out

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> ContactMetrics:
        """The metrics of a ``to_dict`` (None back to the field's inf or NaN)."""
        values: dict[str, Any] = {}
        for f in dataclasses.fields(cls):
            v = d[f.name]
            if f.name == "t1":
                values[f.name] = None if v is None else float(v)
            elif f.name == "loss_count":
                values[f.name] = int(v)
            elif v is None:
                values[f.name] = math.inf if f.name in _INF_FIELDS else math.nan
            else:
                values[f.name] = float(v)
        return cls(**values)


def contact_metrics(
    fn: np.ndarray,
    in_contact: np.ndarray,
    x: np.ndarray,
    x_d: np.ndarray,
    f_d: np.ndarray,
    scenario: Scenario,
    t1: float | None,
) -> ContactMetrics:
    """The contact-quality metrics of one rollout.

    Args:
        fn: (N,) normal force [N], N <= ``scenario.n_steps`` (sample j at t_j = j dt).
        in_contact: (N,) the contact flag of each sample.
        x, x_d: (N, 2) tip position and desired position [m].
        f_d: (N,) target normal force [N].
        scenario: the task (timing, F_d, timestep).
        t1: first contact time [s], None if never.
    """
    return batch_contact_metrics(
        np.asarray(fn)[None],
        np.asarray(in_contact)[None],
        np.asarray(x)[None],
        x_d,
        f_d,
        scenario,
        [t1],
    )[0]


def batch_contact_metrics(
    fn: np.ndarray,
    in_contact: np.ndarray,
    x: np.ndarray,
    x_d: np.ndarray,
    f_d: np.ndarray,
    scenario: Scenario,
    t1: Sequence[float | None],
) -> list[ContactMetrics]:
    """``contact_metrics`` of a batch, vectorised over its leading axis.

    Args:
        fn, in_contact: (nsim, N).
        x: (nsim, N, 2).
        x_d: (N, 2) or (nsim, N, 2); f_d: (N,) or (nsim, N).
        scenario: the task, shared by the batch.
        t1: nsim first contact times (None: never touched).
    """
    fn = np.asarray(fn, float)
    flag = np.asarray(in_contact, bool)
    x = np.asarray(x, float)
    if fn.ndim != 2 or flag.shape != fn.shape or x.shape != (*fn.shape, 2):
        raise InvalidParameterError(
            "fn, in_contact, x",
            (fn.shape, flag.shape, x.shape),
            "shapes (nsim, N), (nsim, N), (nsim, N, 2)",
        )
    nsim, n = fn.shape
    if not 0 < n <= scenario.n_steps:
        raise InvalidParameterError("fn", fn.shape, f"1 to {scenario.n_steps} samples")
    x_d = np.broadcast_to(np.asarray(x_d, float), x.shape)
    f_d = np.broadcast_to(np.asarray(f_d, float), fn.shape)
    if len(t1) != nsim:
        raise InvalidParameterError("t1", len(t1), f"{nsim} values (one per rollout)")
    dt = scenario.timestep
    t = scenario.times()[:n]
    j = np.arange(n)
    start = _start_index(scenario, t1)  # (nsim,), -1: never touched
    touched = start >= 0
    if np.any(start >= n) or np.any(start < -1):
        raise InvalidParameterError("t1", list(t1), f"None or a time in [0, {t[-1]:g}] s")

    # Contact losses on B -> C.
    slide = t >= scenario.t_slide_start - 0.5 * dt
    n_slide = int(slide.sum())
    lost = ~flag | (fn < CONTACT_FORCE_MIN)
    prev = np.concatenate([np.ones((nsim, 1), bool), lost[:, :-1]], axis=1)
    loss_count = np.sum(lost & ~prev & slide, axis=1)
    loss_samples = np.sum(lost & slide, axis=1)

    # Peak and overshoot at touch-down.
    w = (
        touched[:, None]
        & (j >= start[:, None])
        & (j < start[:, None] + _steps(TOUCHDOWN_WINDOW, dt))
    )
    peak_idx = np.argmax(np.where(w, fn, -np.inf), axis=1)
    rows = np.arange(nsim)
    peak = np.where(touched, fn[rows, peak_idx], np.nan)
    peak_time = np.where(touched, t[peak_idx], np.nan)
    over_idx = np.argmax(np.where(w, fn - f_d, -np.inf), axis=1)
    overshoot = np.where(touched, np.maximum(fn - f_d, 0.0)[rows, over_idx], np.nan)
    over_time = np.where(touched, t[over_idx], np.nan)
    pct = overshoot / scenario.force * 100.0 if scenario.force > 0 else np.full(nsim, np.nan)

    # Tracking on B -> C.
    e_f = fn - f_d
    e_x2 = _squared_path_error(x, x_d)
    with np.errstate(invalid="ignore", divide="ignore"):
        rms_f = np.sqrt(np.sum(np.where(slide, e_f**2, 0.0), axis=1) / n_slide)
        rms_x = np.sqrt(np.sum(np.where(slide, e_x2, 0.0), axis=1) / n_slide)

    # Settling into the force band: the sample after the last one outside it.
    outside = (np.abs(e_f) > FORCE_TOLERANCE) & (j >= start[:, None])
    last_out = np.where(outside.any(axis=1), n - 1 - np.argmax(outside[:, ::-1], axis=1), -1)
    enter = np.maximum(last_out + 1, start)
    settle = np.where(touched & (enter < n), (enter - start) * dt, np.inf)

    max_err = _max_path_error(np.sqrt(e_x2), start)
    return [
        ContactMetrics(
            t1=float(t[start[k]]) if touched[k] else None,
            loss_count=int(loss_count[k]),
            loss_time_s=float(loss_samples[k] * dt),
            loss_fraction=float(loss_samples[k] / n_slide) if n_slide else math.nan,
            peak_force_N=float(peak[k]),
            peak_time_s=float(peak_time[k]),
            overshoot_N=float(overshoot[k]),
            overshoot_time_s=float(over_time[k]),
            overshoot_pct=float(pct[k]),
            rms_force_error_N=float(rms_f[k]),
            rms_path_error_m=float(rms_x[k]),
            settling_time_s=float(settle[k]),
            max_path_error_m=float(max_err[k]),
        )
        for k in range(nsim)
    ]


def _steps(duration: float, dt: float) -> int:
    return max(1, round(duration / dt))


def _start_index(scenario: Scenario, t1: Sequence[float | None]) -> np.ndarray:
    """Sample index of each first contact time (-1 for None)."""
    return np.array([-1 if v is None else round(v / scenario.timestep) for v in t1], dtype=np.int64)


def _squared_path_error(x: np.ndarray, x_d: np.ndarray) -> np.ndarray:
    """|x_d - x|^2 over the last axis (of 2) as d0 d0 + d1 d1: the bits of np.sum(d ** 2, -1),
    whose square root is np.linalg.norm(d, axis=-1)'s, without their slow reduction over an
    axis of 2 (half of a rollout's metrics)."""
    d = x_d - x
    return d[..., 0] * d[..., 0] + d[..., 1] * d[..., 1]


def _max_path_error(err: np.ndarray, start: np.ndarray) -> np.ndarray:
    """(nsim,) largest of the path errors ``err`` (nsim, N) from sample ``start`` on (inf where
    start is -1)."""
    j = np.arange(err.shape[1])
    inside = (start[:, None] >= 0) & (j >= start[:, None])
    return np.where(inside.any(axis=1), np.max(np.where(inside, err, -np.inf), axis=1), np.inf)
