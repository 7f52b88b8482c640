"""The league's runs: a job, one run of it, and a league of them, streamed to disk.

A job (``Job``) is one (task, optimizer, seed, budget); ``make_jobs`` validates a league's
names and budgets before anything runs. Each run minimises the task's f_obj over its gain box
with ``experiments.league.optimizers`` (every optimizer cold-started in the box: the peer Bees
packages take no start point, so none gets the task's ``x0``), rollouts through
``envs.evaluate`` with ``threads=1`` (``run_job``). With Ray, each run is a task with
``num_cpus=1`` (one run per core, ``ray_job``); ``address`` joins a running cluster, otherwise a
local Ray instance starts on this machine's cores (``workers``). ``use_ray=False`` runs the same
function in this process, one run after another: a run depends only on (task, optimizer, seed,
budget), so both give the same numbers (tests/test_league.py checks it).

Results: ``OUT/results.jsonl``, one line per finished run (``experiments.league.results``:
one atomic write per line). A rerun with the same OUT skips the runs already there (after
checking that each one's best point still scores its best f_obj on this code, ``stale_keys``: a
run whose task changed since is repeated, and its new line supersedes the old), so a
killed driver loses only the runs in flight. A league holds a lock on ``OUT/league.lock``
while it runs (``league_lock``): a second league started on the same OUT refuses at once with a
message naming the first one's process (``LeagueBusyError``; the lock dies with its process,
even on kill -9).

The suites (``experiments.league.suite``), the suite's command (``experiments.league.suite_cli``)
and the command line (``experiments.league.runner``, ``python -m experiments.league``) import this
module; it imports none of them.
"""

from __future__ import annotations

import contextlib
import fcntl
import functools
import os
import platform
import socket
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

from controllers.exceptions import Impedance2RError, InvalidParameterError, UnknownNameError
from envs import TASKS, Task, evaluate, get_task
from envs.tasks import task_objective as tasks_objective
from experiments.league.external import is_external, run_external
from experiments.league.optimizers import OPTIMIZERS, SETTINGS, run_optimizer
from experiments.league.replay import ReplayLog
from experiments.league.results import RESULTS_NAME, ResultsFile

__all__ = [
    "DEFAULT_OPTIMIZERS",
    "LEAGUE_TASKS",
    "LOCK_NAME",
    "Job",
    "LeagueBusyError",
    "league_lock",
    "make_jobs",
    "ray_job",
    "run_job",
    "run_league",
    "stale_keys",
    "task_objective",
]

#: The tasks the league can run: every task whose f_obj is a fixed function of the gains. A
#: ``randomized`` task draws its wall per env reset (it is for learning), so it is left out.
LEAGUE_TASKS: tuple[str, ...] = tuple(n for n in TASKS if not get_task(n).randomized)

DEFAULT_OPTIMIZERS: tuple[str, ...] = ("bees", "bees-pypi", "cmaes", "de", "tpe", "random")

#: The package behind each optimizer, whose version each record carries.
_PACKAGE = {
    "bees": "impedance2r",
    "bees-pypi": "bees-algorithm",
    "niapy-bees": "niapy",
    "mealpy-bees": "mealpy",
    "cmaes": "cma",
    "de": "scipy",
    "tpe": "optuna",
    "random": "numpy",
}


@dataclass(frozen=True)
class Job:
    """One run of the league: an optimizer on a task with a seed and a budget."""

    task: str
    optimizer: str
    seed: int
    evals: int

    @property
    def key(self) -> tuple[str, str, int, int]:
        return (self.task, self.optimizer, self.seed, self.evals)


def make_jobs(
    tasks: Sequence[str],
    optimizers: Sequence[str],
    seeds: int,
    evals: int,
    evals_for: Mapping[str, int] | None = None,
) -> list[Job]:
    """Every (task, optimizer, seed) with its budget, validated before anything runs.

    Args:
        tasks, optimizers: names (``LEAGUE_TASKS``, ``OPTIMIZERS``).
        seeds: seeds 0..seeds-1.
        evals: evaluations per run.
        evals_for: per-task budgets that replace ``evals`` (a slower task may get fewer).

    Raises:
        UnknownNameError: a task or optimizer name that does not exist (lists the names).
        InvalidParameterError: no task or no optimizer, seeds or a budget below 1, or
            evals_for naming a task not run.
    """
    if not tasks:
        raise InvalidParameterError("tasks", list(tasks), f"at least one of {LEAGUE_TASKS}")
    if not optimizers:
        raise InvalidParameterError("optimizers", list(optimizers), f"at least one of {OPTIMIZERS}")
    for name in optimizers:
        if name not in OPTIMIZERS:
            raise UnknownNameError("optimizer", name, OPTIMIZERS)
    for name in tasks:
        base = name.split("@")[0]
        if base not in LEAGUE_TASKS:
            raise UnknownNameError("league task", name, LEAGUE_TASKS)
        get_task(name)  # a law suffix (TASK@LAW) must name a law with a box for the task
    if isinstance(seeds, bool) or not isinstance(seeds, int) or seeds < 1:
        raise InvalidParameterError("seeds", seeds, "an int >= 1")
    budgets = {t: evals for t in tasks}
    for name, value in (evals_for or {}).items():
        if name not in tasks:
            raise InvalidParameterError("evals_for", name, f"one of the tasks run: {tasks}")
        budgets[name] = value
    for name, value in budgets.items():
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise InvalidParameterError("evals", value, f"an int >= 1 (task {name})")
    return [Job(t, o, s, budgets[t]) for t in tasks for o in optimizers for s in range(seeds)]


def task_objective(task: Task, threads: int = 1) -> Callable[[np.ndarray], np.ndarray]:
    """f_obj of a batch of parameter vectors on ``task``: ``envs.tasks.task_objective``, or the
    task's own ``objective`` (a suite's randomized task scored on fixed walls,
    ``experiments.league.suite.WallsTask``)."""
    own = getattr(task, "objective", None)
    if own is not None:
        return lambda x: own(x, threads=threads)
    return lambda x: tasks_objective(task, x, threads=threads)


@functools.cache  # looked up once per worker process, not once per run
def _version(package: str) -> str | None:
    try:
        return metadata.version(package)
    except metadata.PackageNotFoundError:
        return None


#: The folder above the packages: the top of the project's checkout when run from one.
_PROJECT_ROOT = Path(__file__).resolve().parents[2]


def _is_own_checkout(root: Path) -> bool:
    """Whether ``root`` holds this project's pyproject.toml (name ``impedance2r``)."""
    import tomllib

    try:
        with open(root / "pyproject.toml", "rb") as fh:
            return tomllib.load(fh).get("project", {}).get("name") == "impedance2r"
    except (OSError, tomllib.TOMLDecodeError):
        return False


@functools.cache
def _git_commit(root: Path = _PROJECT_ROOT) -> str | None:
    """HEAD of the project's own checkout, or None when the code does not run from one.

    Git is asked only when ``root`` is the top of a git work tree and holds this project's
    pyproject.toml: an install from a wheel into a venv that sits inside another repository
    must not record that repository's HEAD (the record carries the installed version then).
    """
    import subprocess

    if not _is_own_checkout(root):
        return None

    def git(*cmd: str) -> str | None:
        try:
            done = subprocess.run(
                ["git", *cmd], cwd=root, capture_output=True, text=True, timeout=10, check=True
            )
        except (OSError, subprocess.SubprocessError):
            return None
        return done.stdout.strip() or None

    top = git("rev-parse", "--show-toplevel")
    if top is None or Path(top).resolve() != root.resolve():
        return None
    return git("rev-parse", "HEAD")


def in_progress_log(out: str | Path, job: Job) -> Path:
    """Where a running job logs its evaluations (``replay.ReplayLog``) until its record is in."""
    name = f"{job.task}-{job.optimizer}-{job.seed}-{job.evals}.jsonl".replace("/", "_")
    return Path(out) / IN_PROGRESS / name


def run_job(
    job: Job, task: Task, node_id: str = "local", log: Path | None = None
) -> dict[str, Any]:
    """Runs one job in this process and returns its record (one line of results.jsonl).

    With ``log``, its evaluations are logged there and a log left by a stopped run of the same
    job is replayed first (``replay.ReplayLog``): the run ends as the uninterrupted one would,
    and its ``wall_s`` counts the seconds before the stop.
    """
    start = time.perf_counter()
    fun: Callable[[np.ndarray], np.ndarray] = task_objective(task, threads=1)
    replay = None if log is None else ReplayLog(fun, log, reproduction_rtol(task))
    fun = fun if replay is None else replay
    external = is_external(job.optimizer)  # MODULE:NAME, a method scored on a suite
    if external:
        out = run_external(job.optimizer, fun, task.bounds, max_evals=job.evals, seed=job.seed)
    else:
        out = run_optimizer(
            job.optimizer, fun, task.bounds, max_evals=job.evals, seed=job.seed, vectorized=True
        )
    searched = time.perf_counter()
    searching = searched - start if replay is None else replay.seconds()  # before a stop too
    package = job.optimizer.partition(":")[0].split(".")[0] if external else _PACKAGE[job.optimizer]
    versions = {
        "python": platform.python_version(),
        "numpy": _version("numpy"),
        "mujoco": _version("mujoco-core") or _version("mujoco"),
        job.optimizer: _version(package),
        "impedance2r": _version("impedance2r"),  # the installed distribution's version
        "impedance2r_commit": _git_commit(),  # None unless run from the project's checkout
    }
    if job.optimizer == "bees":
        import bees

        # The defaults bees.minimize ran with beyond Table 1 (they are the package's to choose).
        versions["bees_defaults"] = {
            "shrink": getattr(bees, "DEFAULT_SHRINK", None),
            "stlim": getattr(bees, "DEFAULT_STLIM", None),
            "grow": getattr(bees, "DEFAULT_GROW", 1.0),  # 1.0: before patches could widen
        }
    if node_id != "local":
        versions["ray"] = _version("ray")
    # Contact quality of the best point (envs.metrics; a noisy task's at its first noise seed).
    metrics = None
    if np.isfinite(out.best_f):
        seed = task.noise_seeds[0] if task.noise_seeds else None
        _, (rec,) = evaluate(
            out.best_x[None],
            task.scenario,
            controller=task.controller,
            feedforward=task.feedforward,
            threads=1,
            records=1,
            seed=seed,
        )
        metrics = None if rec.diverged else rec.metrics().to_dict()
    return {
        **asdict(job),
        "best_f": out.best_f,
        "best_x": out.best_x.tolist(),
        "best_metrics": metrics,
        "evaluations": out.evaluations,
        "history": [list(h) for h in out.history],
        "wall_s": round(searching + time.perf_counter() - searched, 3),
        "node_id": node_id,
        "host": socket.gethostname(),
        "pid": os.getpid(),
        "settings": "external method (its own settings)" if external else SETTINGS[job.optimizer],
        "versions": versions,
    }


def ray_job(job: Job, task: Task, log: Path | None = None) -> dict[str, Any]:
    import ray

    return run_job(job, task, node_id=ray.get_runtime_context().get_node_id(), log=log)


def _init_ray(address: str | None, workers: int | None) -> None:
    import ray

    if address:
        ray.init(address=address, log_to_driver=False)
    else:
        ray.init(
            num_cpus=workers or os.cpu_count() or 1,
            include_dashboard=False,
            log_to_driver=False,
            # Runs return a few kB: a small object store keeps a shared machine's memory free.
            object_store_memory=200 * 2**20,
            # Ray starts workers at nice 15 (below its driver); here the workers do all the
            # work, so they run at the priority an in-process run (--no-ray) would have.
            _system_config={"worker_niceness": 0},
        )


#: The lock a running league holds in its OUT folder.
LOCK_NAME = "league.lock"
#: The folder of OUT where running jobs log their evaluations (``in_progress_log``).
IN_PROGRESS = "in_progress"


class LeagueBusyError(Impedance2RError, RuntimeError):
    """Another league is running on the same results folder."""


@contextlib.contextmanager
def league_lock(out: str | Path):
    """Holds ``out/league.lock`` (``flock``, released by the kernel when the process dies).

    Raises:
        LeagueBusyError: another process holds it (its pid and host are in the message).
    """
    path = Path(out) / LOCK_NAME
    path.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 200, 0).decode(errors="replace").strip() or "another process"
            raise LeagueBusyError(
                f"another league ({holder}) is running on {out}; wait for it to finish, or use "
                "another --out"
            ) from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"pid {os.getpid()} on {socket.gethostname()}\n".encode(), 0)
        yield
    finally:
        os.close(fd)  # closing the descriptor releases the lock


def run_league(
    jobs: Sequence[Job],
    out: str | Path,
    *,
    tasks: Mapping[str, Task] | None = None,
    use_ray: bool = True,
    address: str | None = None,
    workers: int | None = None,
    progress: bool = True,
) -> list[dict[str, Any]]:
    """Runs the jobs not yet in ``out/results.jsonl``, appending each record as it finishes.

    Args:
        jobs: from :func:`make_jobs`.
        out: results folder.
        tasks: task objects by name (default: ``envs.get_task``); tests pass short scenarios.
        use_ray: one Ray task per job; False runs them here, one after another.
        address: a Ray cluster to join (``ray start --head`` prints it); None starts a local one.
        workers: CPUs of the local Ray instance (default: all cores); ignored with ``address``.
        progress: show a tqdm bar.

    Returns:
        The records of ``jobs`` (earlier and new), in job order.

    Raises:
        LeagueBusyError: another league is running on ``out`` (before anything runs).
    """
    with league_lock(out):
        return _run_league(jobs, out, tasks, use_ray, address, workers, progress)


def _run_league(
    jobs: Sequence[Job],
    out: str | Path,
    tasks: Mapping[str, Task] | None,
    use_ray: bool,
    address: str | None,
    workers: int | None,
    progress: bool,
) -> list[dict[str, Any]]:
    from tqdm import tqdm

    lookup = dict(tasks) if tasks is not None else {j.task: get_task(j.task) for j in jobs}
    results = ResultsFile(Path(out) / RESULTS_NAME)
    results.repair()
    done = {_key(r): r for r in results.records()}  # a later line of a key replaces an earlier
    wanted = {j.key for j in jobs}
    stale = stale_keys([r for k, r in done.items() if k in wanted], lookup, threads=workers)
    if stale:
        tasks_hit = ", ".join(sorted({k[0] for k in stale}))
        print(
            f"league: {len(stale)} finished run(s) of {tasks_hit} no longer reproduce their "
            "best_f on this code (the task changed since); rerunning them",
            file=sys.stderr,
        )
    pending = [j for j in jobs if j.key not in done or j.key in stale]
    bar = tqdm(total=len(jobs), initial=len(jobs) - len(pending), disable=not progress)
    try:
        if not use_ray:
            for job in pending:
                log = in_progress_log(out, job)
                record = run_job(job, lookup[job.task], log=log)
                results.append(record)
                log.unlink(missing_ok=True)
                done[job.key] = record
                bar.update()
        elif pending:
            import ray

            _init_ray(address, workers)
            try:
                remote = ray.remote(num_cpus=1)(ray_job)
                refs = {
                    remote.remote(j, lookup[j.task], in_progress_log(out, j).resolve()): j
                    for j in pending
                }
                waiting = list(refs)
                while waiting:
                    ready, waiting = ray.wait(waiting, num_returns=1)
                    record = ray.get(ready[0])
                    results.append(record)
                    in_progress_log(out, refs[ready[0]]).unlink(missing_ok=True)
                    done[refs[ready[0]].key] = record
                    bar.update()
            finally:
                ray.shutdown()
    finally:
        bar.close()
    return [done[j.key] for j in jobs]


def stale_keys(
    records: Sequence[Mapping[str, Any]], tasks: Mapping[str, Task], threads: int | None = None
) -> set[tuple[str, str, int, int]]:
    """Keys of finished runs whose ``best_x`` no longer scores their ``best_f`` (to
    ``reproduction_rtol`` of the task).

    A record is a claim about the code it ran at: once the physics or the objective of its task
    changed, its numbers belong to another task and the run must be repeated. Every record's
    best point is rolled out again, one batch per task, so a resume costs one rollout per
    finished run.
    """
    stale: set[tuple[str, str, int, int]] = set()
    for name in sorted({r["task"] for r in records}):
        rows = [r for r in records if r["task"] == name and np.isfinite(r["best_f"])]
        if not rows or name not in tasks:
            continue
        dim = len(tasks[name].bounds)  # a law that changed its parameters: another task
        stale.update(_key(r) for r in rows if len(r["best_x"]) != dim)
        rows = [r for r in rows if len(r["best_x"]) == dim]
        if not rows:
            continue
        x = np.array([r["best_x"] for r in rows], dtype=float)
        now = task_objective(tasks[name], threads=threads or os.cpu_count() or 1)(x)
        rtol = reproduction_rtol(tasks[name])
        same = np.isclose(now, [r["best_f"] for r in rows], rtol=rtol, atol=0.0)
        stale.update(_key(r) for r, ok in zip(rows, same, strict=True) if not ok)
    return stale


def reproduction_rtol(task: Task) -> float:
    """How closely a recorded f_obj of ``task`` must come out again: 1e-9, or the task's
    measured cross-CPU tolerance of f_obj (``experiments.studies.reproducibility``) where that
    is larger. A realistic arm's rollout is chaotic in libm's last bits, so on another CPU a
    published number holds only to that tolerance, and a check at 1e-9 would call every run
    there stale."""
    from experiments.studies.reproducibility import arm_of, tolerance

    return max(1e-9, tolerance("f_obj", arm_of(task.scenario)))


def _key(record: Mapping[str, Any]) -> tuple[str, str, int, int]:
    return (record["task"], record["optimizer"], int(record["seed"]), int(record["evals"]))
