"""League throughput on Ray against direct ``envs.evaluate`` on the same cores, in one run.

Workload: ``--jobs-per-worker`` league runs per worker of the ``random`` optimizer (its own cost
is a uniform draw per batch, so the time is rollouts plus the league's machinery: Ray
scheduling, the task's objective, the counter, the record) with ``--evals`` rollouts each, on
the task ``--task``. The same rollouts (the same gains, in the same batches as the runs' calls)
are also timed through direct ``evaluate(batch, threads=W)`` calls, one after another: the
project's own threaded path on W cores.

For W = 1 and W = 2 workers (a local Ray instance with ``num_cpus=W``, started before timing; a
warm-up round of one short job per worker spawns the worker processes and compiles the model,
since a real league amortises both), it prints rollouts/s of direct evaluate and of the
league, the league's overhead (1 - league / direct) and the scaling from 1 to 2 workers. The
W = 1 and W = 2 measurements alternate ``--repeat`` times and the best of each is kept, so a
busy shared machine penalises both alike.

    python benchmarks/league_speed.py --task paper --evals 100 --jobs-per-worker 2 --repeat 2
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from envs import TASKS, evaluate, get_task
from experiments.league.jobs import Job, ray_job


def gains_of(job: Job, bounds: np.ndarray) -> np.ndarray:
    """The gains the ``random`` optimizer draws for ``job`` (the same stream, batches of 100)."""
    rng = np.random.default_rng(job.seed)
    draws = [rng.random((100, 3)) for _ in range(-(-job.evals // 100))]
    unit = np.concatenate(draws)[: job.evals]
    return bounds[:, 0] + unit * (bounds[:, 1] - bounds[:, 0])


def time_direct(task_name: str, jobs: list[Job], workers: int) -> tuple[float, list[float]]:
    """Rollouts/s of direct evaluate calls, one per job's batch (the batch sizes the league's
    runs use), on ``workers`` threads; and each job's best f_obj."""
    task = get_task(task_name)
    batches = [gains_of(j, np.array(task.bounds)) for j in jobs]
    t = time.perf_counter()
    f = [evaluate(x, task.scenario, feedforward=task.feedforward, threads=workers) for x in batches]
    rate = sum(x.shape[0] for x in batches) / (time.perf_counter() - t)
    return rate, [float(part.min()) for part in f]


def time_league(task_name: str, jobs: list[Job], remote) -> tuple[float, list[float]]:
    import ray

    task = get_task(task_name)
    t = time.perf_counter()
    records = ray.get([remote.remote(j, task) for j in jobs])
    rate = sum(r["evaluations"] for r in records) / (time.perf_counter() - t)
    return rate, [r["best_f"] for r in records]


def main(argv: list[str] | None = None) -> None:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--task", default="paper", choices=TASKS)
    parser.add_argument("--evals", type=int, default=100, help="rollouts per league run")
    parser.add_argument("--jobs-per-worker", type=int, default=2)
    parser.add_argument("--repeat", type=int, default=2)
    args = parser.parse_args(argv)
    for flag in ("evals", "jobs_per_worker", "repeat"):
        if getattr(args, flag) < 1:
            parser.error(f"--{flag.replace('_', '-')} must be >= 1")

    import ray

    best: dict[tuple[str, int], float] = {}
    startup: dict[int, float] = {}
    for rep in range(args.repeat):
        for workers in (1, 2):
            jobs = [
                Job(args.task, "random", 1000 * rep + s, args.evals)
                for s in range(workers * args.jobs_per_worker)
            ]
            direct, f_direct = time_direct(args.task, jobs, workers)
            t = time.perf_counter()
            ray.init(
                num_cpus=workers,
                include_dashboard=False,
                log_to_driver=False,
                object_store_memory=100 * 2**20,
                _system_config={"worker_niceness": 0},  # as the league (Ray's default: 15)
            )
            remote = ray.remote(num_cpus=1)(ray_job)
            warm = [Job(args.task, "random", 10**6 + w, 2) for w in range(workers)]
            ray.get([remote.remote(j, get_task(args.task)) for j in warm])
            startup[workers] = time.perf_counter() - t
            try:
                rate, f_ray = time_league(args.task, jobs, remote)
            finally:
                ray.shutdown()
            # Same gains, same rollouts: the league's best values are the direct ones.
            assert f_ray == f_direct, (f_ray, f_direct)
            for key, value in ((("direct", workers), direct), (("league", workers), rate)):
                best[key] = max(best.get(key, 0.0), value)
            print(
                f"repeat {rep}, {workers} worker(s): direct {direct:.2f} rollouts/s, "
                f"league {rate:.2f} rollouts/s",
                flush=True,
            )

    print(
        f"\nray {ray.__version__}, task {args.task}, {args.evals} rollouts per run, "
        f"{args.jobs_per_worker} runs per worker, best of {args.repeat}, "
        f"{os.cpu_count()} cores"
    )
    print("| workers | direct evaluate (rollouts/s) | league on Ray (rollouts/s) | overhead |")
    print("|---|---|---|---|")
    for w in (1, 2):
        d, lg = best[("direct", w)], best[("league", w)]
        print(f"| {w} | {d:.2f} | {lg:.2f} | {100 * (1 - lg / d):+.1f} % |")
    print(
        f"\nscaling 1 -> 2 workers: league {best[('league', 2)] / best[('league', 1)]:.2f}x, "
        f"direct {best[('direct', 2)] / best[('direct', 1)]:.2f}x"
    )
    print(
        "Ray start + worker warm-up (not in the rates): "
        + ", ".join(f"{w} worker(s) {s:.1f} s" for w, s in startup.items())
    )


if __name__ == "__main__":
    main()
