"""The published learning baselines: trains every run, tunes and scores fixed gains, writes docs/rl.

    python -m experiments.rl.baselines --jobs 2     # the published set (defaults below)

Defaults: tasks paper, realistic and randomized; PPO (737 280 env steps = 614.4 episodes per
seed, 16 envs of the native vector env) and SAC (150 000 env steps = 125 episodes, 8 envs) in
the ``gains`` and ``offset`` modes of every task and the ``torque`` mode of ``paper``; seeds
0-4 (five per row); an evaluation of 10 held-out episodes every 36 864 (PPO) or 7 500 (SAC)
env steps, 20 per run (the test split, and for a randomized task the ood split at the end).
The evaluation period does not depend on the budget, so a longer ``--ppo-steps`` resumes the runs.

Fixed gains beside them, scored on the same evaluation episodes: the paper's initial gains, its
optimum, and Bees (Table 1's colony, ``bees.minimize`` from the task's ``x0``; ``--bees-seeds``
seeds, five by default, per budget) tuned with each agent's budget in episodes and with the
paper's 18 243. A randomized task's Bees runs minimise the mean f_obj over ``--bees-walls``
walls of the train split (the agents' distribution; one episode per wall and evaluation), and
never fewer evaluations than one cycle of the colony (``COLONY_CYCLE``; the budget column
states the episodes spent). Budgets whose runs resolve one colony schedule (``bees_schedule``:
on a fixed task every budget from 11 530 evaluations up) are one traced run per seed at the
largest the plan can reach, each budget that run's best among its first evaluations
(``bees_prefix``: the run of that budget itself). The ``offset`` agents are residual
policies on the task's own Bees gains (the ``--bees-paper-episodes`` row, seed 0):
``OUT/hyperparams/ALGO-TASK.yml`` is the algorithm's YAML with ``TASK-offset: env_kwargs:
fixed_gains`` set to them. Their budget is
the agent's episodes plus the base gains' (one Bees evaluation = one 12 s episode), and they
are compared with Bees at that sum.

A learning curve has flattened when it no longer moves over the last 20 % of its budget: each
seed's least-squares slope of f_obj against episodes there (``scipy.stats.linregress``), and
the 95 % t-interval of their mean over seeds (one seed: its own slope's interval) contains 0
(``flatness``). A curve still improving, or worsening, fails. A row that has not flattened
trains on to twice its budget (its runs resume from their checkpoints), at most ``--extend``
times (default once), and Bees runs at its new budget too; a row still not flat is marked.

Verdicts compare each row's seeds with the Bees seeds at its budget: the probability that an
agent's seed ends with a lower f_obj than a Bees seed, with a 95 % percentile interval of a
bootstrap over both sides' seeds (``scipy.stats.bootstrap``, ``experiments.league.scorecard``);
"beats" or "trails" only where that interval excludes 1/2, else "not separated".

Each job (a Bees run, a ``train_rl`` run) runs as its own process, ``--jobs`` at a time, and is
printed as a command before it starts. A finished job is read, not redone; a run with a
checkpoint resumes; so the command can be stopped and started again. Writes
``docs/rl/results.json``, ``docs/rl/curves_<task>.png`` and the tables between the markers of
``docs/rl.md``.
"""

from __future__ import annotations

import argparse
import functools
import json
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

import bees
import envs
from controllers.gains import ImpedanceGains
from controllers.paper import PAPER_INITIAL, PAPER_OPTIMUM, TABLE1
from envs.impedance2r_env import ACTION_MODES
from envs.tasks import task_objective
from experiments.io import write_atomic, write_json
from experiments.league.jobs import reproduction_rtol
from experiments.league.replay import ReplayLog
from experiments.paper.tuning import tune_gains
from experiments.rl import train as train_rl
from experiments.rl.evaluation import EpisodeScores, constant_policy, run_episodes, summary

EPISODE_STEPS = 1200
"""Env steps of one episode (12 s at 10 ms per env step): one full rollout of the scenario."""
PAPER_EPISODES = 18_243
"""The paper's tuning budget (Table 1's colony to convergence): 18 243 rollouts."""
FLAT_TAIL = 0.2
"""The share of the budget at the end of a run whose improvement the flatness test measures."""
FLAT_CONFIDENCE = 0.95
"""The level of the flatness test's interval on the slope."""
COLONY_CYCLE = (
    TABLE1["e"] * TABLE1["nep"]
    + (TABLE1["m"] - TABLE1["e"]) * TABLE1["nsp"]
    + TABLE1["n"]
    - TABLE1["m"]
)
"""Evaluations of one cycle of Table 1's colony (elite and other sites' foragers, new scouts):
the least a Bees run gets, so that it is a Bees run at all."""
VERDICT_RESAMPLES = 10_000
"""Bootstrap resamples of each verdict's interval."""


def _markers(section: str) -> tuple[str, str]:
    tag = "rl-table" if section == "main" else f"rl-table:{section}"
    return f"<!-- {tag}:begin -->", f"<!-- {tag}:end -->"


def _prefix(section: str) -> str:
    return "" if section == "main" else f"{section}_"


# -- fixed gains ---------------------------------------------------------------------------------
def bees_walls(task: str, walls: int) -> int:
    """Train walls a Bees run of ``task`` averages over (1: a fixed task's one scenario)."""
    return walls if envs.get_task(task).randomized else 1


def bees_evals(task: str, episodes: int, walls: int) -> int:
    """Evaluations of a Bees run with a budget of ``episodes``: one per episode on a fixed
    task; on a randomized one ``episodes // walls``, but never less than one colony cycle."""
    w = bees_walls(task, walls)
    return max(episodes // w, COLONY_CYCLE) if w > 1 else max(episodes, 1)


def bees_file(task: str, episodes: int, walls: int, out: Path, seed: int = 0) -> Path:
    w = bees_walls(task, walls)
    evals = bees_evals(task, episodes, walls)
    return out / f"bees-{task}-{evals}-{seed}{f'-walls{w}' if w > 1 else ''}.json"


def bees_schedule(task: str, evals: int) -> tuple[float, int | None, float]:
    """(shrink, stlim, grow) that a Bees run of ``evals`` evaluations on ``task`` resolves.

    The budget enters Table 1's colony only through this schedule (``bees.BeesAlgorithm``), so
    two runs with one seed and one schedule evaluate the same points in the same order, and
    the shorter is a prefix of the longer (``bees.minimize`` cuts the last cycle to fit).
    """
    return _schedule(envs.get_task(task).name, int(evals))


@functools.cache
def _schedule(task: str, evals: int) -> tuple[float, int | None, float]:
    spec = envs.get_task(task)
    alg = bees.BeesAlgorithm(spec.bounds, x0=spec.initial_params(), **TABLE1, budget=evals)
    return float(alg.shrink), alg.stlim, float(alg.grow)


def _bees_objective(spec: envs.Task, walls: int) -> Callable[[np.ndarray], np.ndarray]:
    """The f_obj a Bees run of ``spec`` minimises: its own, or the mean over train walls."""

    def fun(x: np.ndarray) -> np.ndarray:
        if walls == 1:
            return task_objective(spec, x, threads=1)
        runs = [
            envs.evaluate(x, spec.scenario_for(s, "train"), feedforward=spec.feedforward,
                          threads=1, seed=s)
            for s in range(walls)
        ]  # fmt: skip
        return np.mean(runs, axis=0)

    return fun


def trace_file(task: str, episodes: int, walls: int, out: Path, seed: int = 0) -> Path:
    """Where the traced run of ``episodes`` is kept (beside the budgets it gives)."""
    path = bees_file(task, episodes, walls, out, seed)
    return path.with_name(f"trace-{path.name}")


def bees_trace(task: str, episodes: int, out: Path, seed: int = 0, walls: int = 5) -> dict:
    """One Bees run of ``episodes`` with every improvement of its best, in evaluation order.

    Returns (and keeps in ``out``) its schedule, ``improvements`` ([evaluation, f, x] for each
    new best) and ``clock`` ([evaluations so far, seconds] after each batch): what
    ``bees_prefix`` needs to give the run of any smaller budget with the same schedule. The run
    logs its batches as it goes (``<file>.partial.jsonl``, the league's ``ReplayLog``), so a
    stopped one resumes to the same trace, its clock counting the seconds before the stop.
    """
    cache = trace_file(task, episodes, walls, out, seed)
    if cache.exists():
        return json.loads(cache.read_text())
    spec = envs.get_task(task)
    w = bees_walls(task, walls)
    evals = bees_evals(task, episodes, walls)
    log = ReplayLog(
        _bees_objective(spec, w), cache.with_name(f"{cache.stem}.partial.jsonl"),
        reproduction_rtol(spec),
    )  # fmt: skip
    res = tune_gains(spec, evals, seed=seed, objective=log)
    improvements: list[list[Any]] = []
    clock: list[list[float]] = []
    best, n = np.inf, 0
    for batch in log.entries:
        for x, value in zip(batch["x"], batch["f"], strict=True):
            n += 1
            if value < best:  # as the colony keeps its best: strictly lower, first found
                best = value
                improvements.append([n, value, x])
        clock.append([n, batch["s"]])
    if not improvements or improvements[-1][1:] != [float(res.fun), res.x.tolist()]:
        raise RuntimeError(f"the trace of {cache.name} lost the colony's best ({res.fun})")
    found = {
        "task": task,
        "evals": evals,
        "seed": seed,
        "train_walls": w if w > 1 else 0,
        "schedule": list(bees_schedule(task, evals)),
        "nfev": int(res.nfev),
        "wall_s": log.seconds(),
        "improvements": improvements,
        "clock": clock,
    }
    out.mkdir(parents=True, exist_ok=True)
    write_json(cache, found)
    log.path.unlink()
    return found


def bees_prefix(trace: dict, evals: int) -> tuple[list[float], float, float]:
    """(x, f, seconds) of the run of ``evals`` evaluations that ``trace``'s run contains: its
    best point among the first ``evals`` evaluations, and the time they took.

    Raises:
        ValueError: ``evals`` beyond the trace, or a finite value not found by then.
    """
    if not 1 <= evals <= trace["nfev"]:
        raise ValueError(f"evals={evals} is outside the trace's 1..{trace['nfev']}")
    found = [i for i in trace["improvements"] if i[0] <= evals]
    if not found:
        raise ValueError(f"no finite f_obj in the first {evals} evaluations")
    seconds = next(t for n, t in trace["clock"] if n >= evals)
    return found[-1][2], float(found[-1][1]), float(seconds)


def bees_optimum(
    task: str,
    episodes: int,
    out: Path,
    seed: int = 0,
    walls: int = 5,
    trace: int | None = None,
) -> dict[str, Any]:
    """A Bees run (Table 1's colony) over the task's f_obj within ``episodes`` rollouts.

    A fixed task: one rollout per evaluation, ``task_objective``. A randomized task: the mean
    f_obj over its first ``walls`` train walls, so ``episodes // walls`` evaluations. The run is
    a traced one (``bees_trace``, resumable), of ``episodes`` or, with ``trace``, of that
    longer budget with the same schedule (``bees_schedule``), whose prefix is the run itself.
    The result is kept in ``out`` and read back by later calls with the same arguments.

    Raises:
        ValueError: a ``trace`` shorter than ``episodes`` or with another schedule.
    """
    cache = bees_file(task, episodes, walls, out, seed)
    if cache.exists():
        return json.loads(cache.read_text())
    w = bees_walls(task, walls)
    evals = bees_evals(task, episodes, walls)
    trace = episodes if trace is None else trace
    long = bees_evals(task, trace, walls)
    if long < evals or bees_schedule(task, long) != bees_schedule(task, evals):
        raise ValueError(
            f"trace={trace} episodes ({long} evaluations) does not contain a run of {evals}: "
            f"schedules {bees_schedule(task, long)} and {bees_schedule(task, evals)}"
        )
    x, f, seconds = bees_prefix(bees_trace(task, trace, out, seed, walls), evals)
    found = {"gains": x, "f_obj_task": f, "evals": evals, "nfev": evals, "seed": seed,
             "train_walls": w if w > 1 else 0, "episodes": evals * w, "wall_s": seconds,
             "prefix_of": trace_file(task, trace, walls, out, seed).name}  # fmt: skip
    out.mkdir(parents=True, exist_ok=True)
    write_json(cache, found)
    return found


def fixed_gains_scores(
    task: str, gains: ImpedanceGains, n_episodes: int, split: str = "test"
) -> EpisodeScores:
    """Scores of fixed ``gains`` on the agents' evaluation episodes of ``task`` (``split``)."""
    kwargs = train_rl.env_kwargs_for(
        task, split, "offset", fixed_gains=gains.as_array(), objective_window="contact"
    )
    seeds = [train_rl.EVAL_SEED_BASE + i for i in range(n_episodes)]
    if train_rl.episodes_identical(task, kwargs):
        seeds = seeds[:1]  # the same episode from every seed (train_rl.Run.evaluate)
    sc = run_episodes(train_rl.env_factory(kwargs), constant_policy(np.zeros(2)), seeds)
    return EpisodeScores(*(np.resize(getattr(sc, f.name), n_episodes) for f in fields(sc)))


# -- jobs ----------------------------------------------------------------------------------------
@dataclass
class Job:
    """One process of the plan: its command, the file that says it is done, what it needs."""

    name: str
    argv: list[str]
    done: Path
    needs: tuple[str, ...] = ()
    steps: int = 0  # a training run: done when its final.json has this many steps
    prepare: Callable[[], Any] | None = None  # run just before the process starts
    proc: subprocess.Popen | None = field(default=None, repr=False)

    def finished(self) -> bool:
        if not self.done.exists():
            return False
        return not self.steps or json.loads(self.done.read_text())["timesteps"] >= self.steps


def run_jobs(jobs: Sequence[Job], n_parallel: int) -> None:
    """Runs ``jobs`` as processes, ``n_parallel`` at a time, each once its ``needs`` are done.

    Raises:
        SystemExit: with a job's status when one fails or is interrupted (the others are
            stopped with SIGINT, so training runs write their checkpoints).
    """
    todo = [j for j in jobs if not j.finished()]
    finished = {j.name for j in jobs if j.finished()}
    running: list[Job] = []
    total, t0 = len(todo), time.perf_counter()
    try:
        while todo or running:
            for job in list(todo):
                if len(running) >= n_parallel:
                    break
                if all(n in finished for n in job.needs):
                    if job.prepare is not None:
                        job.prepare()
                    print(" ".join(job.argv), flush=True)
                    job.proc = subprocess.Popen(job.argv)
                    running.append(job)
                    todo.remove(job)
            time.sleep(0.5)
            for job in list(running):
                status = job.proc.poll()
                if status is None:
                    continue
                running.remove(job)
                if status:
                    raise SystemExit(status)
                finished.add(job.name)
                done = total - len(todo) - len(running)
                print(f"[{done}/{total} jobs, {time.perf_counter() - t0:.0f} s] {job.name} done",
                      flush=True)  # fmt: skip
    finally:
        for job in running:
            if job.proc.poll() is None:
                job.proc.send_signal(signal.SIGINT)  # a train_rl run checkpoints, exits 130
        for job in running:
            try:
                job.proc.wait(timeout=120)
            except subprocess.TimeoutExpired:  # a job that ignores SIGINT
                job.proc.kill()
                job.proc.wait()


def _hyperparams_file(args: argparse.Namespace, algo: str, task: str) -> Path:
    return args.out / "hyperparams" / f"{algo}-{task}.yml"


def write_residual_hyperparams(args: argparse.Namespace, algo: str, task: str) -> Path:
    """The algorithm's YAML with ``TASK-offset`` training on the task's Bees gains."""
    import yaml

    gains = read_bees(args, task, args.bees_paper_episodes)["gains"]
    base = yaml.safe_load((train_rl.HYPERPARAMS_DIR / f"{algo}.yml").read_text())
    entry = dict(base.get(f"{task}-offset") or {})
    entry["env_kwargs"] = {**entry.get("env_kwargs", {}), "fixed_gains": gains}
    base[f"{task}-offset"] = entry
    path = _hyperparams_file(args, algo, task)
    path.parent.mkdir(parents=True, exist_ok=True)
    text = yaml.safe_dump(base, sort_keys=False)
    if not path.exists() or path.read_text() != text:
        write_atomic(path, text)
    return path


def read_bees(args: argparse.Namespace, task: str, episodes: int, seed: int = 0) -> dict[str, Any]:
    return json.loads(bees_file(task, episodes, args.bees_walls, args.out, seed).read_text())


def bees_seeds(args: argparse.Namespace) -> list[int]:
    """The Bees seeds of every budget: 0..--bees-seeds-1."""
    return list(range(args.bees_seeds))


def bees_job_name(task: str, episodes: int, seed: int) -> str:
    return f"bees {task} {episodes} seed {seed}"


def bees_trace_job_name(task: str, episodes: int, seed: int) -> str:
    return f"bees trace {task} {episodes} seed {seed}"


def run_dir(args: argparse.Namespace, task: str, mode: str, algo: str, seed: int) -> Path:
    return args.out / f"{task}-{mode}-{algo}-{seed}"


def planned_runs(args: argparse.Namespace) -> list[tuple[str, str, str]]:
    """(task, mode, algo) of every trained row."""
    return [
        (task, mode, algo)
        for task in args.tasks
        for mode in args.modes
        for algo in args.algos
        if mode != "torque" or task in args.torque_tasks
    ]


Row = tuple[str, str, str]
"""(task, mode, algo): one trained row of the table."""


def base_budgets(args: argparse.Namespace) -> dict[Row, int]:
    """Each row's first budget in env steps (``--ppo-steps``, ``--sac-steps``)."""
    return {row: getattr(args, f"{row[2]}_steps") for row in planned_runs(args)}


def row_episodes(args: argparse.Namespace, row: Row, steps: int) -> int:
    """A row's budget in episodes: the agent's, plus its base gains' for an offset agent (a
    residual on the ``--bees-paper-episodes`` Bees gains, one evaluation = one episode)."""
    base = args.bees_paper_episodes if row[1] == "offset" else 0
    return steps // EPISODE_STEPS + base


def bees_budgets(args: argparse.Namespace, budgets: dict[Row, int] | None = None) -> list[int]:
    """The Bees budgets in episodes: each row's budget (an offset row's with its base), and
    the paper's."""
    rows = (budgets or base_budgets(args)).items()
    return sorted({*(row_episodes(args, r, s) for r, s in rows), args.bees_paper_episodes})


def bees_trace_episodes(args: argparse.Namespace, task: str, episodes: int) -> int | None:
    """The budget (episodes) of the one run per seed whose prefix is the Bees run of
    ``episodes``, or None where that run is the only one of its schedule.

    The budgets the plan can ask for (every row at up to 2**--extend times its first budget)
    that resolve the same schedule (``bees_schedule``) are one run per seed, at the largest:
    on a fixed task every budget from 11 530 evaluations (360 cycles) up (shrink 0.95), so the
    paper's 18 243 and the offset rows' base + agent budgets cost one run, not three.
    """
    first = base_budgets(args)
    every = set()
    for k in range(args.extend + 1):
        every |= set(bees_budgets(args, {row: steps * 2**k for row, steps in first.items()}))
    evals = functools.partial(bees_evals, task, walls=args.bees_walls)
    mine = bees_schedule(task, evals(episodes))
    same = [e for e in every if bees_schedule(task, evals(e)) == mine]
    if len({evals(e) for e in same}) < 2:
        return None
    return max(same, key=lambda e: (evals(e), e))


def plan(args: argparse.Namespace, budgets: dict[Row, int] | None = None) -> list[Job]:
    """Every job of the page at the rows' ``budgets`` (env steps; default: the first ones):
    the Bees runs, then the training runs (offset after its Bees)."""
    budgets = budgets or base_budgets(args)
    py = sys.executable
    jobs = []
    for task in args.tasks:
        bees_jobs, traces = [], set()
        for episodes in bees_budgets(args, budgets):
            trace = bees_trace_episodes(args, task, episodes)
            for seed in bees_seeds(args):
                argv = [py, "-m", "experiments.rl.baselines", "--bees-only", "--tasks", task,
                        "--bees-episodes", str(episodes), "--bees-walls", str(args.bees_walls),
                        "--bees-seed", str(seed), "--out", str(args.out)]  # fmt: skip
                needs: tuple[str, ...] = ()
                if trace is not None:  # the prefix of one long run: read once it exists
                    argv += ["--bees-trace", str(trace)]
                    needs = (bees_trace_job_name(task, trace, seed),)
                    traces.add(trace)
                done = bees_file(task, episodes, args.bees_walls, args.out, seed)
                bees_jobs.append(Job(bees_job_name(task, episodes, seed), argv, done, needs))
        for trace in sorted(traces):
            for seed in bees_seeds(args):
                argv = [py, "-m", "experiments.rl.baselines", "--bees-only", "--tasks", task,
                        "--bees-trace", str(trace), "--bees-walls", str(args.bees_walls),
                        "--bees-seed", str(seed), "--out", str(args.out)]  # fmt: skip
                done = trace_file(task, trace, args.bees_walls, args.out, seed)
                jobs.append(Job(bees_trace_job_name(task, trace, seed), argv, done))
        jobs += bees_jobs
    for (task, mode, algo), steps in budgets.items():
        hp = train_rl.load_hyperparams(algo, task, mode, None)
        for seed in args.seeds:
            out = run_dir(args, task, mode, algo, seed)
            argv = [
                py, "-m", "experiments.train_rl", "--task", task, "--action-mode", mode,
                "--algo", algo, "--timesteps", str(steps), "--seed", str(seed),
                "--out", str(out), "--eval-freq", str(getattr(args, f"{algo}_eval_freq")),
                "--eval-episodes", str(args.eval_episodes), "--no-progress",
                "--num-envs", str(hp.get("n_envs", 1)), "--env-threads", "1",
            ]  # fmt: skip
            needs: tuple[str, ...] = ()
            prepare = None
            if mode == "offset":  # a residual policy on the task's own Bees gains
                argv += ["--hyperparams", str(_hyperparams_file(args, algo, task))]
                needs = (bees_job_name(task, args.bees_paper_episodes, 0),)
                prepare = functools.partial(write_residual_hyperparams, args, algo, task)
            if train_rl.has_checkpoint(out):
                argv.append("--resume")
            name = f"{task}/{mode}/{algo}/{seed}"
            jobs.append(Job(name, argv, out / "final.json", needs, steps, prepare))
    return jobs


def train_until_flat(args: argparse.Namespace) -> dict[Row, int]:
    """Runs the plan; a row whose curve has not flattened trains on to twice its budget (its
    runs resume from their checkpoints), at most ``--extend`` times. Returns the budgets."""
    budgets = base_budgets(args)
    for round_ in range(args.extend + 1):
        run_jobs(plan(args, budgets), args.jobs)
        if round_ == args.extend:
            break
        # flat None (no finite f_obj to measure) is not trained on: more steps cannot show it
        unflat = [row for row, n in budgets.items() if row_flatness(args, row, n)["flat"] is False]
        if not unflat:
            break
        for row in unflat:
            budgets[row] *= 2
        print(f"not flat, trained on to twice the budget: {sorted(unflat)}", flush=True)
    return budgets


# -- the record ----------------------------------------------------------------------------------
def _curves(runs: Sequence[Path]) -> tuple[np.ndarray, np.ndarray]:
    """(timesteps, per-seed mean f_obj at each evaluation) of the evaluations all runs have."""
    loaded = [np.load(r / "evaluations.npz") for r in runs]
    n = min(len(r["timesteps"]) for r in loaded)
    t = loaded[0]["timesteps"][:n]
    f = []
    for r in loaded:
        res = -np.asarray(r["results"][:n], dtype=float)  # f_obj, +inf without contact
        f.append(
            [np.mean(row[np.isfinite(row)]) if np.isfinite(row).any() else np.nan for row in res]
        )
    return t, np.array(f)


def flatness(t: np.ndarray, f: np.ndarray) -> dict[str, Any]:
    """The flatness test on per-seed curves ``f`` (seeds, evaluations) of f_obj at ``t``.

    Over the evaluations of the last ``FLAT_TAIL`` of the budget, each seed's least-squares
    slope of f_obj against episodes (``scipy.stats.linregress``, its non-finite points left
    out; a seed needs three). The row is flat when the ``FLAT_CONFIDENCE`` t-interval of the
    mean slope over seeds contains 0 (one seed: that seed's slope and standard error, n - 2
    degrees of freedom). A still-improving curve (slope < 0 throughout) or a worsening one
    fails; flat None: fewer than three finite points in every seed's tail.

    Returns:
        from_step, slope (f_obj per episode, mean over seeds), ci (its interval), slopes (per
        seed), gain (slope x the tail's episodes: how much f_obj fell there), flat.
    """
    from scipy import stats

    final = t[-1]
    tail = t >= (1 - FLAT_TAIL) * final
    episodes = t / EPISODE_STEPS
    slopes, errors, points = [], [], []
    for seed in f:
        ok = tail & np.isfinite(seed)
        if ok.sum() < 3:
            continue
        fit = stats.linregress(episodes[ok], seed[ok])
        slopes.append(float(fit.slope))
        errors.append(float(fit.stderr))
        points.append(int(ok.sum()))
    start = int(t[tail][0])
    if not slopes:
        # no seed finished enough evaluation episodes in contact there: nothing to measure
        return {"from_step": start, "slope": None, "ci": None, "slopes": [], "gain": None,
                "flat": None}  # fmt: skip
    q = 0.5 + FLAT_CONFIDENCE / 2
    mean = float(np.mean(slopes))
    if len(slopes) > 1:
        half = float(
            stats.t.ppf(q, len(slopes) - 1) * np.std(slopes, ddof=1) / np.sqrt(len(slopes))
        )
    else:
        half = float(stats.t.ppf(q, points[0] - 2) * errors[0]) if points[0] > 2 else np.inf
    ci = [mean - half, mean + half]
    span = float((final - start) / EPISODE_STEPS)
    return {
        "from_step": start,
        "slope": mean,
        "ci": ci,
        "slopes": slopes,
        "gain": -mean * span,
        "flat": bool(ci[0] <= 0.0 <= ci[1]),
    }


def row_flatness(args: argparse.Namespace, row: Row, steps: int) -> dict[str, Any]:
    """The flatness test of one row's runs at a budget of ``steps`` (the evaluations up to
    it: a run may have trained on since, in an earlier call)."""
    t, f = _curves([run_dir(args, *row, s) for s in args.seeds])
    keep = t <= steps
    return flatness(t[keep], f[:, keep])


def run_record(
    args: argparse.Namespace, task: str, mode: str, algo: str, steps: int
) -> dict[str, Any]:
    """One trained row from its runs' final.json and evaluations (trained ``steps``)."""
    dirs = [run_dir(args, task, mode, algo, s) for s in args.seeds]
    finals = [json.loads((d / "final.json").read_text()) for d in dirs]
    if any(f["timesteps"] != steps for f in finals):
        raise RuntimeError(
            f"{task}/{mode}/{algo}: its runs trained {[f['timesteps'] for f in finals]} steps, "
            f"not the row's {steps} (a run trained on by another call)"
        )
    every = np.array([np.inf if v is None else -v for f in finals for v in f["returns"]])
    mean, std, bad = summary(-every)
    t, f = _curves(dirs)
    row = {
        "timesteps": finals[0]["timesteps"],
        "num_envs": finals[0].get("num_envs"),
        "seeds": list(args.seeds),
        "mean": mean,
        "std": std,
        "seed_means": [f["mean_return"] for f in finals],
        "bad": bad,
        "n": int(every.size),
        "train_wall_s": float(np.mean([f["train_wall_s"] for f in finals])),
        "wall_s": float(np.mean([f["wall_s"] for f in finals])),
        "steps_per_s": float(np.mean([f["env_steps_per_s"] for f in finals])),
        "t1": _nanmean([np.nan if v is None else v for f in finals for v in f["t1"]]),
        "curve": {"timesteps": t.tolist(), "f_obj": f.tolist()},
        "flatness": flatness(t, f),
    }
    if mode == "offset":
        row["fixed_gains"] = finals[0]["hyperparams"]["env_kwargs"].get("fixed_gains")
        # the base gains' budget is part of the row's: one Bees evaluation = one episode
        row["base_episodes"] = int(read_bees(args, task, args.bees_paper_episodes)["episodes"])
    row["episodes"] = row["timesteps"] // EPISODE_STEPS + row.get("base_episodes", 0)
    if "ood_returns" in finals[0]:
        ood = np.array([-np.inf if v is None else v for f in finals for v in f["ood_returns"]])
        row["ood_mean"], row["ood_std"], row["ood_bad"] = summary(ood)
    return row


def fixed_record(
    args: argparse.Namespace, task: str, budgets: dict[Row, int] | None = None
) -> dict[str, Any]:
    """The fixed-gains rows of ``task``: the paper's two sets and every Bees budget."""
    candidates: list[tuple[str, ImpedanceGains, dict[str, Any]]] = [
        ("paper initial", PAPER_INITIAL, {}),
        ("paper optimum", PAPER_OPTIMUM, {}),
    ]
    by_seed: dict[str, list[dict[str, Any]]] = {}
    for episodes in bees_budgets(args, budgets):
        runs = [read_bees(args, task, episodes, seed) for seed in bees_seeds(args)]
        name = f"Bees, {runs[0]['episodes']} episodes"
        candidates.append((name, ImpedanceGains.from_array(runs[0]["gains"]), runs[0]))
        by_seed[name] = runs
    randomized = envs.get_task(task).randomized
    fixed: dict[str, Any] = {}
    for name, g, found in candidates:
        # every Bees seed's gains on the evaluation episodes; the row shows seed 0's gains
        seeds = by_seed.get(name, [{"gains": g.as_array().tolist()}])
        scores = [fixed_gains_scores(task, ImpedanceGains.from_array(r["gains"]),
                                     args.eval_episodes) for r in seeds]  # fmt: skip
        returns = np.concatenate([x.returns for x in scores])
        mean, std, bad = summary(returns)
        fixed[name] = {
            "gains": g.as_array().tolist(), "mean": mean, "std": std, "bad": bad,
            "n": int(returns.size), "t1": _nanmean(np.concatenate([x.t1 for x in scores])),
            **found,
            "seeds": [r.get("seed", 0) for r in seeds],
            "seed_means": [summary(x.returns)[0] for x in scores],
        }  # fmt: skip
        if name in by_seed:
            fixed[name]["gains_by_seed"] = [r["gains"] for r in seeds]
        if randomized:
            ood = [fixed_gains_scores(task, ImpedanceGains.from_array(r["gains"]),
                                      args.eval_episodes, split="ood") for r in seeds]  # fmt: skip
            fixed[name]["ood_mean"], fixed[name]["ood_std"], fixed[name]["ood_bad"] = summary(
                np.concatenate([x.returns for x in ood])
            )
    return fixed


# -- the page ------------------------------------------------------------------------------------
def _fmt(mean: float | None, std: float | None) -> str:
    return "no contact" if not _finite(mean) else f"{mean:.4g} ± {std:.2g}"


def _nanmean(values: Sequence[float]) -> float:
    """The mean of the finite values (nan when there is none, without numpy's warning)."""
    ok = [v for v in values if np.isfinite(v)]
    return float(np.mean(ok)) if ok else float("nan")


def _t1(row: dict[str, Any]) -> str:
    return f"{row['t1']:.2f}" if _finite(row["t1"]) else "never"


def _finite(value: float | None) -> bool:
    """Whether a recorded number is one (the record stores -inf and nan as null)."""
    return value is not None and bool(np.isfinite(value))


def _mean(row: dict[str, Any]) -> float:
    """A row's mean return, -inf where no episode had a finite one (null in the record)."""
    return row["mean"] if _finite(row["mean"]) else -np.inf


def json_record(value: Any) -> Any:
    """``value`` with every non-finite float as None: strict JSON (``write_json``)."""
    if isinstance(value, dict):
        return {k: json_record(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [json_record(v) for v in value]
    if isinstance(value, float | np.floating) and not np.isfinite(value):
        return None
    return value


def budget_episodes(entry: dict[str, Any]) -> str:
    """The learning or search budget of one row, in episodes (full rollouts) per seed."""
    if "timesteps" in entry:
        steps = entry["timesteps"]
        base = entry.get("base_episodes")
        if base:
            return (f"{steps // EPISODE_STEPS + base} ({steps // EPISODE_STEPS} agent: {steps} "
                    f"env steps; + {base} of its base Bees gains)")  # fmt: skip
        return f"{steps // EPISODE_STEPS} ({steps} env steps)"
    if "episodes" not in entry:
        return "0 (Table 2's gains)"
    walls = entry.get("train_walls") or 0
    if walls:
        return f"{entry['episodes']} ({entry['nfev']} evaluations x {walls} walls)"
    return f"{entry['episodes']} ({entry['nfev']} evaluations)"


def _flat(r: dict[str, Any]) -> str:
    fl = r["flatness"]
    if fl["flat"] is None:
        return "n/a: no finite f_obj"
    mark = "yes" if fl["flat"] else "**no**"
    lo, hi = fl["ci"]
    return f"{mark}: {fl['slope']:.3g} [{lo:.3g}, {hi:.3g}]"


def table(results: dict[str, Any]) -> str:
    """The markdown table of docs/rl.md."""
    ood = any("ood_mean" in e for f in results["fixed"].values() for e in f.values())
    flat_head = "| flat (last 20 %: f_obj slope per episode, mean over seeds [95 % CI]) "
    lines = [
        "| task | controller | action mode | budget per seed [episodes] "
        "| return (−f_obj), mean ± std "
        + ("| on ood walls " if ood else "")
        + "| without contact or diverged | first contact [s] "
        + flat_head
        + "| train wall per seed [s] | env steps/s |",
        "|---|---|---|---|---|" + ("---|" if ood else "") + "---|---|---|---|---|",
    ]

    def ood_cell(e: dict[str, Any]) -> str:
        if not ood:
            return ""
        return f" {_fmt(e['ood_mean'], e['ood_std'])} |" if "ood_mean" in e else " — |"

    for task, fixed in results["fixed"].items():
        for name, e in fixed.items():
            g = ", ".join(f"{v:.4g}" for v in e["gains"])
            lines.append(
                f"| {task} | fixed gains: {name} ({g}) | — | {budget_episodes(e)} "
                f"| {_fmt(e['mean'], e['std'])} |{ood_cell(e)} {e['bad']} of {e['n']} "
                f"| {_t1(e)} | — | — | — |"
            )
        for key, r in results["runs"].items():
            t, mode, algo = key.split("/")
            if t != task:
                continue
            lines.append(
                f"| {task} | {algo.upper()} | {mode} | {budget_episodes(r)} "
                f"| {_fmt(r['mean'], r['std'])} |{ood_cell(r)} {r['bad']} of {r['n']} "
                f"| {_t1(r)} | {_flat(r)} | {r['train_wall_s']:.0f} | {r['steps_per_s']:.0f} |"
            )
    return "\n".join(lines)


def seed_comparison(agent: Sequence[float | None], bees: Sequence[float | None]) -> list[float]:
    """P(a seed of the agent ends with a lower f_obj than a seed of Bees), ties half, and its
    95 % percentile interval (a bootstrap over both sides' seeds, ``scipy.stats.bootstrap``).

    ``agent`` and ``bees``: each seed's mean return (-f_obj) on the evaluation episodes (None:
    no finite return, an f_obj of +inf).
    """
    from experiments.league.scorecard import _poi, interval

    def f(v: Sequence[float | None]) -> np.ndarray:
        return np.array([np.inf if x is None or not np.isfinite(x) else -x for x in v])

    p = interval([f(agent), f(bees)], _poi(1), confidence=0.95, resamples=VERDICT_RESAMPLES,
                 seed=0)  # fmt: skip
    return list(p)


def _compared(poi: list[float], seeds: int) -> str:
    """The verdict's verb: only an interval that excludes 1/2 separates the two, and only with
    ``MIN_VERDICT_SEEDS`` seeds a side (``experiments.league.scorecard``)."""
    from experiments.league.scorecard import MIN_VERDICT_SEEDS

    if seeds < MIN_VERDICT_SEEDS:
        return f"is not judged (fewer than {MIN_VERDICT_SEEDS} seeds a side) against"
    _, lo, hi = poi
    if np.isfinite(lo) and lo > 0.5:
        return "beats"
    if np.isfinite(hi) and hi < 0.5:
        return "trails"
    return "is not separated from"


def verdicts(results: dict[str, Any]) -> str:
    """One verdict per task, from the equal-budget rows of the record: each with the
    probability of improvement over the Bees seeds at its budget and its interval."""
    out = []
    for task, fixed in results["fixed"].items():
        runs = {k: r for k, r in results["runs"].items() if k.startswith(f"{task}/")}
        if not runs:
            continue
        lines = [f"- **`{task}`.**"]
        for key, r in sorted(runs.items(), key=lambda kv: -_mean(kv[1])):
            _, mode, algo = key.split("/")
            # an offset row's budget includes its base gains' (row_episodes)
            ep = r.get("episodes", r["timesteps"] // EPISODE_STEPS)
            base = (
                f", {r['base_episodes']} of them its base gains'" if r.get("base_episodes") else ""
            )
            bees = [(n, e) for n, e in fixed.items() if e.get("episodes") is not None]
            equal = min(bees, key=lambda ne: abs(ne[1]["episodes"] - ep))
            flat = {True: "", False: " (its curve has not flattened)"}.get(
                r["flatness"]["flat"], " (flatness not measurable: too few finite scores)"
            )
            if not _finite(r["mean"]):
                lines.append(
                    f"  - {algo.upper()} `{mode}` ({ep} episodes{base}) finished no evaluation "
                    f"episode in contact (no finite f_obj; Bees at {equal[1]['episodes']} "
                    f"episodes: {-equal[1]['mean']:.4g})."
                )
                continue
            poi = seed_comparison(r["seed_means"], equal[1].get("seed_means", [equal[1]["mean"]]))
            n_a, n_b = len(r["seed_means"]), len(equal[1].get("seed_means", [0]))
            lo, hi = (
                ("n/a", "n/a") if not np.isfinite(poi[1]) else (f"{poi[1]:.2f}", f"{poi[2]:.2f}")
            )
            lines.append(
                f"  - {algo.upper()} `{mode}` ({ep} episodes{base}, f_obj {-r['mean']:.4g}) "
                f"{_compared(poi, min(n_a, n_b))} Bees at {equal[1]['episodes']} episodes (f_obj "
                f"{-equal[1]['mean']:.4g}): P(an agent seed ends lower) = {poi[0]:.2f} "
                f"[{lo}, {hi}], {n_a} vs {n_b} seeds{flat}."
            )
        best_name, best = max(fixed.items(), key=lambda kv: _mean(kv[1]))
        top_key, top = max(runs.items(), key=lambda kv: _mean(kv[1]))
        who = "an agent" if _mean(top) > _mean(best) else "fixed gains"
        lines.append(
            f"  - Best on the test episodes: {who} — "
            + (
                f"{top_key.split('/')[2].upper()} `{top_key.split('/')[1]}`, f_obj "
                f"{-top['mean']:.4g}, against {best_name} {-best['mean']:.4g}."
                if who == "an agent"
                else f"{best_name} ({', '.join(f'{v:.4g}' for v in best['gains'])}), f_obj "
                f"{-best['mean']:.4g}, against the best agent "
                f"({top_key.split('/')[2].upper()} `{top_key.split('/')[1]}`) {-top['mean']:.4g}."
            )
        )
        ood = {k: r for k, r in runs.items() if _finite(r.get("ood_mean"))}
        if ood:
            okey, orow = max(ood.items(), key=lambda kv: kv[1]["ood_mean"])
            fname, frow = max(
                ((n, e) for n, e in fixed.items() if _finite(e.get("ood_mean"))),
                key=lambda ne: ne[1]["ood_mean"],
            )
            who = "an agent" if orow["ood_mean"] > frow["ood_mean"] else "fixed gains"
            lines.append(
                f"  - Best on the ood walls: {who} — best agent {okey.split('/')[2].upper()} "
                f"`{okey.split('/')[1]}` f_obj {-orow['ood_mean']:.4g}, best fixed gains "
                f"{fname} {-frow['ood_mean']:.4g}."
            )
        out.append("\n".join(lines))
    return "\n".join(out)


def table_of_record(path: Path) -> str:
    """The table of docs/rl.md as ``table`` writes it from the record ``path``."""
    return table(json.loads(Path(path).read_text()))


def plot_task(task: str, results: dict[str, Any], path: Path) -> None:
    """One panel per action mode: f_obj (log) against env steps, mean and min..max over seeds."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    modes = [m for m in ACTION_MODES if any(k.startswith(f"{task}/{m}/") for k in results["runs"])]
    fig, axes = plt.subplots(1, len(modes), figsize=(4.2 * len(modes), 3.9), squeeze=False)
    for ax, mode in zip(axes[0], modes, strict=True):
        for algo, color in (("sac", "tab:blue"), ("ppo", "tab:orange")):
            r = results["runs"].get(f"{task}/{mode}/{algo}")
            if r is None:
                continue
            t, f = np.array(r["curve"]["timesteps"]), np.array(r["curve"]["f_obj"], dtype=float)
            ep = t / EPISODE_STEPS
            ax.plot(ep, np.nanmean(f, axis=0), color=color,
                    label=f"{algo.upper()}: mean of {f.shape[0]} seeds")  # fmt: skip
            ax.fill_between(ep, np.nanmin(f, axis=0), np.nanmax(f, axis=0), color=color, alpha=0.25)
            ax.axvline(r["flatness"]["from_step"] / EPISODE_STEPS, color=color, lw=0.6, ls=":")
        for i, (name, e) in enumerate(results["fixed"][task].items()):
            ax.axhline(-e["mean"], color=f"C{i + 2}", ls="--", lw=0.9, label=f"fixed: {name}")
        ax.set_yscale("log")
        ax.set_xlabel("episodes trained (1200 env steps each)")
        ax.set_title(f"{task}: {mode}")
        ax.grid(alpha=0.3, which="both")
    axes[0][0].set_ylabel("f_obj on held-out episodes (lower is better)")
    handles, labels = axes[0][0].get_legend_handles_labels()
    for ax in axes[0][1:]:
        for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
            if lab not in labels:
                handles.append(h)
                labels.append(lab)
    fig.legend(handles, labels, loc="lower center", ncol=3, fontsize=7, frameon=False)
    fig.suptitle(f"{task}: band = min..max over seeds; dotted: start of the last 20 %", fontsize=9)
    fig.tight_layout(rect=(0, 0.22, 1, 1))
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=80)
    plt.close(fig)


def publish(results: dict[str, Any], args: argparse.Namespace) -> None:
    """Writes docs/rl/results.json, the curves and the tables between the markers of docs/rl.md."""
    write_json(args.docs / "rl" / f"{_prefix(args.section)}results.json", results)
    for task in results["fixed"]:
        plot_task(task, results, args.docs / "rl" / f"{_prefix(args.section)}curves_{task}.png")
    doc = args.docs / "rl.md"
    text = doc.read_text() if doc.exists() else "# RL baselines\n"
    for section, body in ((args.section, table(results)), (f"{args.section}-verdicts",
                                                           verdicts(results))):  # fmt: skip
        begin, end = _markers(section)
        if begin not in text:
            text += f"\n{begin}\n{end}\n"
        head, rest = text.split(begin, 1)
        _, tail = rest.split(end, 1)
        text = f"{head}{begin}\n{body}\n{end}{tail}"
    write_atomic(doc, text)
    print(table(results))
    print(verdicts(results), flush=True)


def build_parser() -> argparse.ArgumentParser:
    """The argparse parser of ``python -m experiments.rl.baselines``."""
    p = argparse.ArgumentParser(
        prog="python -m experiments.rl.baselines",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    at_least = train_rl._int_at_least
    p.add_argument(
        "--tasks", nargs="+", type=train_rl._task_name, default=["paper", "realistic", "randomized"]
    )
    p.add_argument("--modes", nargs="+", choices=ACTION_MODES, default=list(ACTION_MODES))
    p.add_argument("--algos", nargs="+", choices=train_rl.ALGOS, default=["ppo", "sac"])
    p.add_argument("--torque-tasks", nargs="+", type=train_rl._task_name, default=["paper"])
    p.add_argument("--seeds", nargs="+", type=at_least(0), default=[0, 1, 2, 3, 4])
    p.add_argument("--bees-seeds", type=at_least(1), default=5, help="Bees seeds 0..N-1 per budget")
    p.add_argument("--ppo-steps", type=at_least(EPISODE_STEPS), default=737_280)
    p.add_argument("--sac-steps", type=at_least(EPISODE_STEPS), default=150_000)
    p.add_argument(
        "--ppo-eval-freq", type=at_least(1), default=36_864, help="env steps (18 PPO updates)"
    )
    p.add_argument("--sac-eval-freq", type=at_least(1), default=7_500, help="env steps")
    p.add_argument("--eval-episodes", type=at_least(1), default=10)
    p.add_argument(
        "--bees-walls",
        type=at_least(1),
        default=5,
        help="randomized tasks: Bees minimises the mean f_obj over this many train walls",
    )
    p.add_argument(
        "--bees-paper-episodes",
        type=at_least(1),
        default=PAPER_EPISODES,
        help="the long Bees budget (the paper's) whose gains the offset agents perturb",
    )
    p.add_argument(
        "--extend",
        type=at_least(0),
        default=1,
        help="times a row whose curve has not flattened trains on to twice its budget",
    )
    p.add_argument("--jobs", type=at_least(1), default=1, help="processes at a time")
    p.add_argument(
        "--out",
        type=Path,
        default=Path("docs/rl/runs"),
        help="the runs' folder (default %(default)s: tracked, so a run that spans sessions is "
        "committed as it goes; its checkpoint/ folders are ignored)",
    )
    p.add_argument("--docs", type=Path, default=Path("docs"))
    p.add_argument(
        "--section",
        default="main",
        help="names the tables' markers in docs/rl.md and the files in docs/rl/ (main: none)",
    )
    p.add_argument("--bees-only", action="store_true", help="only the Bees run(s), no page")
    p.add_argument(
        "--bees-episodes", type=at_least(1), default=None, help="with --bees-only: one budget"
    )
    p.add_argument("--bees-seed", type=at_least(0), default=None, help="with --bees-only: one seed")
    p.add_argument(
        "--bees-trace",
        type=at_least(1),
        default=None,
        metavar="EPISODES",
        help="with --bees-only: the budget's run is the prefix of one traced run of EPISODES "
        "(same schedule); without --bees-episodes, that run alone",
    )
    return p


def main(argv: list[str] | None = None) -> int:
    """Runs what is missing (``--jobs`` at a time), scores the fixed gains, writes docs/rl."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.bees_only:
        # Stop on the SIGINT that run_jobs sends (a shell's background job inherits it ignored);
        # the run resumes from its log of batches.
        signal.signal(signal.SIGINT, signal.default_int_handler)
        seeds = bees_seeds(args) if args.bees_seed is None else [args.bees_seed]
        for task in args.tasks:
            if args.bees_trace is not None and args.bees_episodes is None:
                for seed in seeds:
                    run = bees_trace(task, args.bees_trace, args.out, seed, args.bees_walls)
                    print(json.dumps({k: run[k] for k in ("task", "evals", "seed", "wall_s")}))
                continue
            for episodes in [args.bees_episodes] if args.bees_episodes else bees_budgets(args):
                for seed in seeds:
                    try:
                        found = bees_optimum(
                            task, episodes, args.out, seed, args.bees_walls, args.bees_trace
                        )
                    except ValueError as err:
                        parser.error(f"--bees-trace {args.bees_trace}: {err}")
                    print(json.dumps(found))
        return 0
    for flag in ("episodes", "seed", "trace"):
        if getattr(args, f"bees_{flag}") is not None:
            parser.error(f"--bees-{flag} goes with --bees-only")
    missing = train_rl.missing_extra()
    if missing:
        print(f"rl_baselines: {missing}", file=sys.stderr)
        return 1
    t0 = time.perf_counter()
    # SIGTERM (kill, a batch system) stops as Ctrl-C does: the running jobs checkpoint first
    signal.signal(signal.SIGTERM, lambda signum, frame: sys.exit(128 + signum))
    budgets = train_until_flat(args)
    cmd = sys.argv[1:] if argv is None else list(argv)
    results: dict[str, Any] = {"command": cmd, "runs": {}, "fixed": {}}
    for task in args.tasks:
        results["fixed"][task] = fixed_record(args, task, budgets)
        for (task_, mode, algo), steps in budgets.items():
            if task_ == task:
                key = f"{task}/{mode}/{algo}"
                results["runs"][key] = run_record(args, task, mode, algo, steps)
    results["wall_s"] = time.perf_counter() - t0
    publish(json_record(results), args)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
