"""Batched f_obj: a population of parameter vectors evaluated at the speed of MuJoCo itself.

Every law of ``controllers.laws`` and every feedforward mode runs on the engine
(``envs.engine``): the laws' engine plugin steps the law inside each ``mj_step`` of a
persistent ``mujoco.batch``, threaded across candidates, with the law's parameters and state in
each simulation's ``plugin_state`` and no Python per step. Real-arm imperfections (encoders,
velocity filter, F/T sensor, torque noise) are the plugin's; delay, torque limits and the
payload are the model's (native actuator ``delay``, ``forcerange``, a body).

Every candidate runs on its own ``MjData`` from the same initial state, so its result does not
depend on its position in the batch, the batch size or the thread count.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass

import mujoco
import numpy as np

from controllers.exceptions import SimulationDivergedError
from controllers.feedforward import check_feedforward
from controllers.laws import DEFAULT_LAW, Law, get_law
from controllers.validation import check_int, check_seed, check_threads
from envs import engine
from envs.engine import NOISE_SEED_WHY, needs_seed
from envs.health import healthy, report_warnings
from envs.metrics import SETTLE, ContactMetrics, contact_metrics, force_band, max_position_error
from envs.model import (
    sensor_slice,
)
from envs.objective import score_rollout
from envs.scenario import Scenario, scenario_or_default

#: Candidates per batch call: bounds memory (the records are chunk x steps x ~10 doubles).
CHUNK = 32


@dataclass(frozen=True, eq=False)
class CandidateRecord:
    """What a batch keeps of one candidate: enough to plot and check it, no full state.

    Attributes:
        gains: (3,) k, b, i.
        f_obj: its objective.
        fn: (N,) normal force [N] (after the force-sensor model, if any).
        x: (N, 2) tip position [m].
        t1: first contact time [s], None if never.
        diverged: whether it went unstable.
        scenario: the task it ran.
        in_contact: (N,) the contact flag of each sample (None: taken as fn > 0).
    """

    gains: np.ndarray
    f_obj: float
    fn: np.ndarray
    x: np.ndarray
    t1: float | None
    diverged: bool
    scenario: Scenario
    in_contact: np.ndarray | None = None

    def force_band(self, settle: float = SETTLE) -> tuple[float, float]:
        """(min, max) of Fn on B -> C from ``settle`` s after the force ramp ends."""
        return force_band(self.fn, self.scenario, settle)

    def max_position_error(self) -> float:
        """Largest |x_d - x| on the objective window [m]."""
        return max_position_error(self.x, self.scenario, self.t1)

    def metrics(self) -> ContactMetrics:
        """The contact-quality metrics of ``envs.metrics``, as ``Trajectory.metrics``.

        Raises:
            SimulationDivergedError: if the candidate diverged.
        """
        if self.diverged:
            raise SimulationDivergedError(f"gains {self.gains.tolist()} diverged")
        ref = self.scenario.reference()
        flag = self.fn > 0 if self.in_contact is None else self.in_contact
        return contact_metrics(self.fn, flag, self.x, ref.x, ref.force, self.scenario, self.t1)


def evaluate(
    gains: np.ndarray,
    scenario: Scenario | None = None,
    *,
    controller: str | Law = DEFAULT_LAW,
    feedforward: str = "gravity",
    threads: int | None = None,
    records: int = 0,
    seed: int | None = None,
) -> np.ndarray | tuple[np.ndarray, list[CandidateRecord]]:
    """f_obj of Eq. 12 for each row of ``gains``: one parameter vector of ``controller`` each.

    Args:
        gains: (N, dim) parameter vectors of the law ((k, b, i) for the paper's), finite and
            >= 0 (checked before anything runs).
        scenario: the task; the paper's defaults when None.
        controller: a law of ``controllers.laws`` (name or ``Law``).
        feedforward: one of ``controllers.FEEDFORWARD_MODES``; modes other than ``"gravity"``
            (the controller's gravity model) need an ideal arm (no encoders, no payload).
        threads: worker threads, an int >= 1 (default None: all cores).
        records: also return the ``CandidateRecord`` of the best ``records`` candidates.
        seed: the noise of a scenario with torque or F/T noise (required there, ignored
            elsewhere), an int in [0, 2**64), each its own noise; every candidate of the batch
            sees the same noise, so its f_obj does not depend on its batch position or the
            thread count.

    Returns:
        (N,) f_obj, +inf for a candidate that diverged or never touched the wall; and, when
        ``records`` > 0, the list of records, best first.

    Raises:
        InvalidParameterError: naming the bad argument (before anything runs).

    Warns:
        MuJoCoWarning: once, with the counts, when MuJoCo reported instabilities (its own
            stderr and ``MUJOCO_LOG.TXT`` output is suppressed).
    """
    law = get_law(controller)
    batch = law.check(gains, "gains")
    check_feedforward(feedforward)
    scenario = scenario_or_default(scenario)
    threads = check_threads(threads)
    records = check_int(records, "records", 0)
    noise_seed = check_seed(seed, required=needs_seed(scenario), why=NOISE_SEED_WHY)
    f, kept = _evaluate_engine(batch, scenario, law, threads, records, noise_seed, feedforward)
    if records == 0:
        return f
    return f, kept


def _evaluate_engine(
    batch: np.ndarray,
    scenario: Scenario,
    law: Law,
    threads: int,
    records: int,
    seed: int,
    feedforward: str,
    qpos0: np.ndarray | None = None,
) -> tuple[np.ndarray, list[CandidateRecord]]:
    """Every law on the engine: chunks of ``CHUNK`` arms in one persistent ``mujoco.batch``.

    ``qpos0``: the arms' initial joint angles instead of A's (``engine.run``).
    """
    model = engine.native_model(scenario, lean=True, desired=feedforward == "desired")
    pos, contact = sensor_slice(model, "tip_pos"), sensor_slice(model, "wall_contact").start
    expected = (np.arange(scenario.n_steps) + 1) * scenario.timestep
    f = np.empty(len(batch))
    warned = np.zeros((len(batch), int(mujoco.mjtWarning.mjNWARNING)), np.int64)
    best = _Best(records)
    for start in range(0, len(batch), CHUNK):
        chunk = batch[start : start + CHUNK]
        runs = engine.run(
            scenario,
            law,
            chunk,
            seed=seed,
            threads=min(threads, len(chunk)),
            lean=True,
            feedforward=feedforward,
            qpos0=qpos0,
        )
        warned[start : start + len(chunk)] = runs.warnings
        alive = np.all(healthy(runs.time, expected, runs.qvel_after), axis=1)
        for j, params in enumerate(chunk):
            sd = runs.sensordata[j]
            f[start + j] = _score(
                scenario,
                params,
                sd[:, pos][:, :2],
                sd[:, contact],
                sd[:, contact + 1],
                bool(alive[j]),
                best,
            )
        del runs
    report_warnings(warned, "evaluate", stacklevel=4)  # once per call, with the counts
    return f, best.records()


def _score(
    scenario: Scenario,
    gains: np.ndarray,
    x: np.ndarray,
    found: np.ndarray,
    fn_raw: np.ndarray,
    alive: bool,
    best: _Best,
) -> float:
    """f_obj of one candidate from its recorded tip path and contact force; offers its record.

    The one scoring of both paths: the force-sensor model, Eq. 12 on the contact window, +inf
    for a diverged candidate.
    """
    fn, value, start = score_rollout(scenario, x, fn_raw, found, None if alive else 0)
    if best.wants(value):
        t1 = None if start is None else float(scenario.reference().t[start])
        best.add(
            CandidateRecord(
                gains.copy(), value, fn.copy(), x.copy(), t1, not alive, scenario, found > 0
            )
        )
    return value


class _Best:
    """The ``size`` best candidate records seen so far: a bounded max-heap on f_obj."""

    def __init__(self, size: int) -> None:
        self.size = size
        self._heap: list[tuple[float, int, CandidateRecord]] = []  # (-f_obj, -order, record)
        self._count = 0

    def wants(self, value: float) -> bool:
        """Whether a candidate of f_obj ``value`` would enter the best ``size``."""
        if self.size == 0:
            return False
        return len(self._heap) < self.size or value < -self._heap[0][0]

    def add(self, record: CandidateRecord) -> None:
        """Keeps ``record``, dropping the worst kept one if the heap is full (ties: the later)."""
        item = (-record.f_obj, -self._count, record)
        self._count += 1
        if len(self._heap) < self.size:
            heapq.heappush(self._heap, item)
        else:
            heapq.heapreplace(self._heap, item)

    def records(self) -> list[CandidateRecord]:
        """The kept records, best first (ties in the order they came)."""
        return [r for _, _, r in sorted(self._heap, key=lambda item: (-item[0], -item[1]))]
