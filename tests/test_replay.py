"""experiments.league.replay: a stopped league run resumes from its log to the same numbers."""

from __future__ import annotations

import json

import numpy as np
import pytest

import experiments.league.jobs as league
from envs import get_task
from experiments.league.optimizers import run_optimizer
from experiments.league.replay import ReplayLog
from experiments.league.suite import SUITE_V1

BOX = np.array([[-2.0, 3.0], [0.0, 4.0], [-1.0, 1.0]])


def _bowl(x):
    x = np.atleast_2d(x)
    return np.sum((x - np.array([1.0, 0.5, 0.2])) ** 2, axis=1) + 0.1 * np.sin(7 * x[:, 0])


class Stop(Exception):
    """The process is stopped: raised by the objective after some calls."""


def _stopping_after(calls, objective=_bowl):
    count = [0]

    def fun(x):
        count[0] += 1
        if count[0] > calls:
            raise Stop
        return objective(x)

    return fun


@pytest.mark.parametrize("name", SUITE_V1.optimizers)
def test_every_suite_optimizer_resumes_from_its_log_to_the_uninterrupted_run(name, tmp_path):
    path = tmp_path / "log.jsonl"
    run = dict(max_evals=250, seed=3, vectorized=True)
    whole = run_optimizer(name, _bowl, BOX, **run)
    with pytest.raises(Stop):  # stopped after its first two batches
        run_optimizer(name, ReplayLog(_stopping_after(2), path, 1e-9), BOX, **run)
    logged = sum(len(json.loads(line)["f"]) for line in path.read_text().splitlines())
    assert 0 < logged < 250
    replay = ReplayLog(_bowl, path, 1e-9)
    resumed = run_optimizer(name, replay, BOX, **run)
    assert replay.replayed == logged  # the logged batches were not evaluated again
    assert resumed.best_f == whole.best_f and np.array_equal(resumed.best_x, whole.best_x)
    assert resumed.history == whole.history and resumed.evaluations == whole.evaluations


def test_a_log_whose_first_value_no_longer_comes_out_is_dropped(tmp_path):
    path = tmp_path / "log.jsonl"
    point = np.array([[0.0, 1.0, 0.0]])
    ReplayLog(_bowl, path, 1e-9)(np.array([[0.0, 1.0, 0.0], [1.0, 1.0, 0.0]]))
    changed = ReplayLog(lambda x: _bowl(x) + 1e-6, path, 1e-9)  # the task changed since
    assert path.read_text() == "" and changed.replayed == 0
    ReplayLog(_bowl, path, 1e-9)(point)
    with path.open("a") as fh:
        fh.write('{"x": [[1.0')  # a write the kill tore
    again = ReplayLog(_bowl, path, 1e-9)
    assert len(path.read_text().splitlines()) == 1
    assert again(point).tolist() == _bowl(point).tolist() and again.replayed == 1


def test_a_stopped_league_job_resumes_with_the_same_record_and_its_earlier_seconds(tmp_path):
    task = get_task("paper")
    job = league.Job("paper", "bees", 0, 60)
    whole = league.run_job(job, task)
    log = tmp_path / "in_progress" / "paper-bees-0-60.jsonl"
    stopping = ReplayLog(_stopping_after(2, league.task_objective(task, threads=1)), log, 1e-9)
    with pytest.raises(Stop):  # the first population and one cycle: 42 evaluations logged
        run_optimizer("bees", stopping, task.bounds, max_evals=60, seed=0, vectorized=True)
    entries = [json.loads(line) for line in log.read_text().splitlines()]
    assert sum(len(e["f"]) for e in entries) == 42
    resumed = league.run_job(job, task, log=log)
    for key in ("best_f", "best_x", "history", "evaluations", "best_metrics"):
        assert resumed[key] == whole[key], key
    assert resumed["wall_s"] >= entries[-1]["s"]


def test_the_league_removes_a_finished_jobs_log_and_git_ignores_the_folder(tmp_path):
    import subprocess

    out = tmp_path / "out"
    league.run_league([league.Job("paper", "random", 0, 3)], out, use_ray=False, progress=False)
    assert not list((out / league.IN_PROGRESS).glob("*.jsonl"))
    ignored = subprocess.run(
        ["git", "check-ignore", "-q", "docs/suite_v1/in_progress/a.jsonl"],
        cwd=league._PROJECT_ROOT,
        check=False,
    )
    assert ignored.returncode == 0
