"""The frozen benchmark suites (``SUITE_V1``), their tasks, their jobs and their reference f*.

A suite fixes everything a ranking depends on: the tasks (each a league task, or a
``randomized`` task scored on a fixed list of test walls), the optimizers ranked, the budget in
evaluations, the seeds, the targets f* x (1 + 10^k) of the runtime ECDFs, the baseline of the
probability of improvement, the bootstrap, and how each task's reference value f* is found. A
suite is immutable: ``tests/test_suite.py`` pins the SHA-256 of its canonical JSON, so a changed
field fails until it is published as a new version (``SUITE_V2``, ...).

The reference values come from runs independent of the ranked ones: every optimizer of
``reference_optimizers`` at ``reference_factor`` x the budget, with seeds
(``reference_seeds``) disjoint from the suite's 0..seeds-1; f* of a task is the best f_obj any
of them found. ``python -m experiments.league.suite reference`` runs them (resumable: the
league's results file) and writes the tracked record ``docs/suite_v1/reference.json``::

    python -m experiments.league.suite reference --suite v1 --workers 2 \\
        --runs docs/suite_v1/reference --record docs/suite_v1/reference.json

The ranked runs and the scorecard are ``python -m experiments.league --suite v1 --out DIR``
(``experiments.league.suite_cli``); a new method is ``--optimizer MODULE:NAME``
(``experiments.league.external``). The runs themselves are ``experiments.league.jobs``'.
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import sys
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from controllers.exceptions import Impedance2RError, InvalidParameterError, UnknownNameError
from envs import evaluate, get_task
from experiments.io import write_json
from experiments.league.jobs import (
    Job,
    LeagueBusyError,
    reproduction_rtol,
    run_league,
    task_objective,
)
from experiments.league.results import RESULTS_NAME, ResultsFile

__all__ = [
    "SUITES",
    "SUITE_V1",
    "ReferenceMissingError",
    "Suite",
    "SuiteTask",
    "WallsTask",
    "get_suite",
    "load_reference",
    "reference_jobs",
    "reference_record",
    "suite_hash",
    "suite_jobs",
    "suite_tasks",
    "targets",
]


@dataclass(frozen=True)
class SuiteTask:
    """One task of a suite.

    Attributes:
        name: the name its records carry.
        task: the ``envs.get_task`` name (``TASK@LAW``).
        walls: for a randomized task: the wall seeds of ``split`` whose mean f_obj is the
            objective (one evaluation = one rollout per wall); empty for a fixed task.
        split: the split of ``walls`` (``envs.tasks.SPLITS``).
    """

    name: str
    task: str
    walls: tuple[int, ...] = ()
    split: str = "test"

    @property
    def rollouts_per_evaluation(self) -> int:
        """Rollouts (12 s episodes) one evaluation costs."""
        return max(len(self.walls), 1)


@dataclass(frozen=True)
class Suite:
    """A frozen benchmark suite: what is ranked, at which budget, against which reference.

    Attributes:
        version: its name (``"v1"``).
        tasks: the tasks.
        optimizers: the ranked optimizers (``experiments.league.optimizers.OPTIMIZERS``).
        baseline: the optimizer the probability of improvement is measured against.
        budget: evaluations per run.
        seeds: seeds 0..seeds-1 per (task, optimizer).
        target_exponents: k of the targets f* x (1 + 10^k), spaced 10^0.2 as COCO's.
        confidence: the level of every interval.
        bootstrap_resamples: resamples of every stratified bootstrap (scipy.stats.bootstrap,
            percentile intervals, resampling the seeds within each task).
        bootstrap_seed: the bootstrap's random seed (the intervals are reproducible).
        reference_optimizers: the methods whose long runs give f*.
        reference_factor: their budget, in multiples of ``budget``.
        reference_seeds: their seeds, disjoint from the ranked runs' 0..seeds-1.
    """

    version: str
    tasks: tuple[SuiteTask, ...]
    optimizers: tuple[str, ...]
    baseline: str
    budget: int
    seeds: int
    target_exponents: tuple[float, ...]
    confidence: float
    bootstrap_resamples: int
    bootstrap_seed: int
    reference_optimizers: tuple[str, ...]
    reference_factor: int
    reference_seeds: tuple[int, ...]

    def task(self, name: str) -> SuiteTask:
        """The suite task called ``name``.

        Raises:
            UnknownNameError: naming the suite's tasks.
        """
        for t in self.tasks:
            if t.name == name:
                return t
        raise UnknownNameError(f"task of suite {self.version}", name, self.task_names)

    @property
    def task_names(self) -> tuple[str, ...]:
        return tuple(t.name for t in self.tasks)

    @property
    def reference_budget(self) -> int:
        """Evaluations of each reference run."""
        return self.budget * self.reference_factor

    def canonical_json(self) -> str:
        """The suite as canonical JSON (sorted keys, no spaces): what its hash covers."""
        return json.dumps(asdict(self), sort_keys=True, separators=(",", ":"))


SUITE_V1 = Suite(
    version="v1",
    tasks=(
        SuiteTask("realistic@force_impedance", "realistic@force_impedance"),
        SuiteTask("wide@wall_impedance.phased", "wide@wall_impedance.phased"),
        # The randomized task's own law, scored on five fixed walls of its test split.
        SuiteTask("randomized:test5", "randomized", walls=(0, 1, 2, 3, 4), split="test"),
        SuiteTask("paper", "paper"),
    ),
    optimizers=("bees", "bees-pypi", "cmaes", "de", "tpe", "random"),
    baseline="bees",
    budget=1000,
    seeds=15,
    target_exponents=tuple(round(1.0 - 0.2 * i, 1) for i in range(21)),  # 1, 0.8, ..., -3
    confidence=0.95,
    bootstrap_resamples=10_000,
    bootstrap_seed=0,
    # TPE is left out of the reference runs: optuna's sampler slows with every trial, and 10 000
    # trials of it would cost more than all the others together.
    reference_optimizers=("bees", "bees-pypi", "cmaes", "de"),
    reference_factor=10,
    reference_seeds=(1000, 1001),
)

SUITES: dict[str, Suite] = {"v1": SUITE_V1}


def get_suite(version: str) -> Suite:
    """The suite ``version`` (``"v1"``).

    Raises:
        UnknownNameError: naming the versions.
    """
    try:
        return SUITES[version]
    except KeyError:
        raise UnknownNameError("suite", str(version), tuple(SUITES)) from None


def suite_hash(suite: Suite) -> str:
    """SHA-256 of the suite's canonical JSON: a record names the suite it was made for."""
    return hashlib.sha256(suite.canonical_json().encode()).hexdigest()


def targets(f_star: float, suite: Suite) -> np.ndarray:
    """The targets f* x (1 + 10^k) of the suite's exponents, easiest first."""
    return f_star * (1.0 + 10.0 ** np.asarray(suite.target_exponents, dtype=float))


# -- tasks ---------------------------------------------------------------------------------------
@dataclass(frozen=True)
class DerivedTask:
    """An ``envs.Task``'s box and law with another objective: what the league's runner reads
    of a task (bounds, the law, a scenario), the base task's unless a subclass says otherwise."""

    name: str
    base: Any  # envs.Task

    @property
    def bounds(self) -> tuple[tuple[float, float], ...]:
        return self.base.bounds

    @property
    def controller(self) -> str:
        return self.base.controller

    @property
    def feedforward(self) -> str:
        return self.base.feedforward

    @property
    def scenario(self) -> Any:
        return self.base.scenario

    @property
    def noise_seeds(self) -> tuple[int, ...]:
        return self.base.noise_seeds

    randomized = False  # its objective is a fixed function of the parameters


@dataclass(frozen=True)
class WallsTask(DerivedTask):
    """A randomized task scored on fixed walls: the mean f_obj over ``walls`` of ``split``.

    It offers what the league's runner reads of an ``envs.Task`` (bounds, a scenario, the law)
    and its own ``objective``; the best point's contact metrics are those on the first wall.
    """

    walls: tuple[int, ...]
    split: str

    @property
    def scenario(self) -> Any:
        return self.base.scenario_for(self.walls[0], self.split)

    @property
    def noise_seeds(self) -> tuple[int, ...]:
        return (self.walls[0],)

    def objective(self, x: np.ndarray, threads: int | None = None) -> np.ndarray:
        """Mean f_obj of a batch (N, d) over the walls (+inf where any wall's is)."""
        runs = [
            evaluate(
                x,
                self.base.scenario_for(s, self.split),
                controller=self.base.controller,
                feedforward=self.base.feedforward,
                threads=threads,
                seed=s,  # the wall's seed is also its noise seed (common random numbers)
            )
            for s in self.walls
        ]
        return np.mean(runs, axis=0)


def suite_tasks(suite: Suite, names: Sequence[str] | None = None) -> dict[str, Any]:
    """The task objects the league runs, by suite task name (all, or ``names``)."""
    out: dict[str, Any] = {}
    for st in suite.tasks if names is None else [suite.task(n) for n in names]:
        base = get_task(st.task)
        if st.walls:
            out[st.name] = WallsTask(st.name, base, st.walls, st.split)
        else:
            out[st.name] = dataclasses.replace(base, name=st.name)
    return out


def suite_jobs(
    suite: Suite,
    *,
    optimizers: Sequence[str] | None = None,
    tasks: Sequence[str] | None = None,
    seeds: int | None = None,
    evals: int | None = None,
) -> list[Job]:
    """The suite's ranked runs (league ``Job``s), or a quick look with fewer of them.

    Args:
        suite: the suite.
        optimizers: names (default: the suite's), or ``MODULE:NAME`` of an external method.
        tasks: suite task names (default: all).
        seeds: seeds 0..seeds-1 (default: the suite's).
        evals: evaluations per run (default: the suite's budget).

    Raises:
        UnknownNameError: a task not in the suite.
        InvalidParameterError: seeds or evals below 1.
    """
    names = list(tasks) if tasks is not None else list(suite.task_names)
    for n in names:
        suite.task(n)
    n_seeds = suite.seeds if seeds is None else seeds
    budget = suite.budget if evals is None else evals
    for field, value in (("seeds", n_seeds), ("evals", budget)):
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise InvalidParameterError(field, value, "an int >= 1")
    opts = list(optimizers) if optimizers is not None else list(suite.optimizers)
    return [Job(t, o, s, budget) for t in names for o in opts for s in range(n_seeds)]


# -- the reference f* ----------------------------------------------------------------------------
class ReferenceMissingError(Impedance2RError, FileNotFoundError):
    """A suite's reference record (f* per task) does not exist yet, or is another suite's."""


def reference_jobs(suite: Suite, tasks: Sequence[str] | None = None) -> list[Job]:
    """The long runs whose best f_obj is each task's f*: disjoint seeds, 10x the budget."""
    clash = set(suite.reference_seeds) & set(range(suite.seeds))
    if clash:  # a frozen suite cannot get here; a new version might
        raise InvalidParameterError(
            "reference_seeds", sorted(clash), f"seeds outside the ranked 0..{suite.seeds - 1}"
        )
    names = list(tasks) if tasks is not None else list(suite.task_names)
    return [
        Job(t, o, s, suite.reference_budget)
        for t in names
        for o in suite.reference_optimizers
        for s in suite.reference_seeds
    ]


def reference_record(
    suite: Suite, records: Sequence[Mapping[str, Any]], *, partial: bool = False
) -> dict[str, Any]:
    """The reference record from the reference runs' results: f* per task and its provenance.

    Args:
        suite: the suite.
        records: the reference runs' result lines.
        partial: keep the tasks whose runs are all in, and list the others under ``pending``
            (their number of missing runs); a scorecard of a pending task then says it has no
            f* (the scorecards of the others can be written meanwhile).

    Raises:
        ReferenceMissingError: a reference run missing (names one), unless ``partial``; with
            it, no task complete yet.
    """
    wanted = {j.key for j in reference_jobs(suite)}
    got = {(r["task"], r["optimizer"], int(r["seed"]), int(r["evals"])): r for r in records}
    missing = sorted(wanted - set(got))
    if missing and not partial:
        raise ReferenceMissingError(
            f"{len(missing)} reference run(s) of suite {suite.version} missing, e.g. {missing[0]}"
        )
    pending = {n: sum(k[0] == n for k in missing) for n in suite.task_names}
    pending = {n: c for n, c in pending.items() if c}
    if len(pending) == len(suite.task_names):
        raise ReferenceMissingError(
            f"no task of suite {suite.version} has all its reference runs yet, e.g. {missing[0]}"
        )
    tasks = {}
    for name in suite.task_names:
        if name in pending:
            continue
        runs = [got[k] for k in sorted(wanted) if k[0] == name]
        best = min(runs, key=lambda r: float(r["best_f"]))
        if not np.isfinite(best["best_f"]):
            raise ReferenceMissingError(f"no reference run of {name} found a finite f_obj")
        tasks[name] = {
            "f_star": float(best["best_f"]),
            "x_star": best["best_x"],
            "found_by": {k: best[k] for k in ("optimizer", "seed", "evals")},
            "commit": best.get("versions", {}).get("impedance2r_commit"),
            "runs": [
                {k: r[k] for k in ("optimizer", "seed", "evals", "evaluations", "best_f", "wall_s")}
                for r in runs
            ],
        }
    return {
        "suite": suite.version,
        "suite_hash": suite_hash(suite),
        "procedure": (
            f"f* of a task is the best f_obj of {len(suite.reference_optimizers)} optimizers "
            f"({', '.join(suite.reference_optimizers)}) x {len(suite.reference_seeds)} seeds "
            f"({', '.join(map(str, suite.reference_seeds))}, disjoint from the ranked "
            f"0..{suite.seeds - 1}) at {suite.reference_budget} evaluations each "
            f"({suite.reference_factor}x the suite's budget; an optimizer that stops on its own "
            "convergence test, DE, uses fewer: each run's `evaluations`)"
        ),
        "tasks": tasks,
        "pending": pending,
    }


def load_reference(
    suite: Suite, path: str | Path, *, verify: Sequence[str] = ()
) -> dict[str, float]:
    """f* per task from the reference record at ``path``.

    Args:
        suite: the suite.
        path: the record.
        verify: tasks whose ``x_star`` is rolled out again (one evaluation each): an f* that
            no longer comes out (to 1e-9, or to the task's measured cross-CPU tolerance of
            f_obj, docs/reproducibility.md, where that is larger: a realistic arm's rollout
            is chaotic in libm's last bits) belongs to a task that has changed since.

    Raises:
        ReferenceMissingError: no record there yet (the message gives the command that makes
            it), one made for another suite or another version of it, or a verified f* that
            no longer reproduces on this code.
    """
    path = Path(path)
    if not path.exists():
        raise ReferenceMissingError(
            f"no reference record {path}: f* of suite {suite.version} is unset until "
            f"`python -m experiments.league.suite reference --suite {suite.version} "
            f"--runs {path.parent / 'reference'} --record {path}` has run"
        )
    rec = json.loads(path.read_text())
    if rec.get("suite_hash") != suite_hash(suite):
        raise ReferenceMissingError(
            f"{path} was made for suite {rec.get('suite')!r} with hash "
            f"{str(rec.get('suite_hash'))[:12]}, not suite {suite.version} "
            f"({suite_hash(suite)[:12]}): rerun the reference command"
        )
    f_star = {name: float(t["f_star"]) for name, t in rec["tasks"].items()}
    if verify:
        for name, task in suite_tasks(suite, list(verify)).items():
            entry = rec["tasks"].get(name)
            if entry is None:
                continue  # build_record names a task without f*
            now = float(task_objective(task)(np.array([entry["x_star"]], dtype=float))[0])
            rtol = reproduction_rtol(task)
            if not np.isclose(now, f_star[name], rtol=rtol, atol=0.0):
                raise ReferenceMissingError(
                    f"f* of {name} in {path} no longer reproduces on this code (recorded "
                    f"{f_star[name]!r}, its x_star now scores {now!r}): the task changed since; "
                    "rerun the reference command"
                )
    return f_star


# -- command line --------------------------------------------------------------------------------
def build_parser() -> argparse.ArgumentParser:
    """The parser of ``python -m experiments.league.suite``."""
    p = argparse.ArgumentParser(
        prog="python -m experiments.league.suite",
        description="A frozen suite's reference values f*: long runs of several optimizers "
        "at 10x the budget with seeds disjoint from the ranked ones (resumable), then the "
        "tracked record of f* per task. `show` prints the suite and its hash.",
    )
    sub = p.add_subparsers(dest="command", required=True)
    show = sub.add_parser("show", help="print the suite's canonical JSON and its hash")
    show.add_argument("--suite", default="v1", choices=sorted(SUITES))
    ref = sub.add_parser("reference", help="run the reference runs and write the record")
    ref.add_argument("--suite", default="v1", choices=sorted(SUITES))
    ref.add_argument("--tasks", default=None, help="comma list of suite tasks (default: all)")
    ref.add_argument("--runs", type=Path, required=True, help="the reference runs' results folder")
    ref.add_argument("--record", type=Path, required=True, help="the reference record (JSON)")
    where = ref.add_mutually_exclusive_group()
    where.add_argument("--address", help="Ray cluster address to join")
    where.add_argument("--no-ray", action="store_true", help="run in this process, no Ray")
    ref.add_argument("--workers", type=int, default=None, help="local Ray CPUs")
    ref.add_argument("--record-only", action="store_true",
                     help="only write the record from the runs there, running nothing")  # fmt: skip
    return p


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    suite = get_suite(args.suite)
    if args.command == "show":
        print(json.dumps(asdict(suite), indent=1))
        print(f"sha256 {suite_hash(suite)}")
        return 0
    names = [n.strip() for n in args.tasks.split(",") if n.strip()] if args.tasks else None
    try:
        jobs = reference_jobs(suite, names)
    except UnknownNameError as err:
        parser.error(f"--tasks: {err}")
    try:
        if not args.record_only:
            run_league(
                jobs,
                args.runs,
                tasks=suite_tasks(suite, sorted({j.task for j in jobs})),
                use_ray=not args.no_ray,
                address=args.address,
                workers=args.workers,
            )
    except LeagueBusyError as err:
        print(f"suite reference: {err}", file=sys.stderr)
        return 1
    if not (args.runs / RESULTS_NAME).is_file():
        parser.error(f"--runs: no {RESULTS_NAME} in {args.runs}")
    records = list(ResultsFile(args.runs / RESULTS_NAME).records())
    try:  # a --tasks subset: f* of the tasks done, the others pending
        record = reference_record(suite, records, partial=True)
    except ReferenceMissingError as err:
        print(f"suite reference: {err}; the record is written once a task has all its runs")
        return 0
    args.record.parent.mkdir(parents=True, exist_ok=True)
    write_json(args.record, record)
    print(args.record)
    if record["pending"]:
        print(f"suite reference: f* pending for {', '.join(record['pending'])} (runs missing: "
              f"{sum(record['pending'].values())}); the same command resumes them")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
