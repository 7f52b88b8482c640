"""experiments.league: names refused up front, atomic lines, resume, Ray == no Ray, two nodes."""

from __future__ import annotations

import json

import numpy as np
import pytest

import experiments.league.jobs as league
from controllers.exceptions import InvalidParameterError, UnknownNameError
from controllers.paper import GAIN_BOUNDS
from envs import Scenario, Task
from experiments.league import runner
from experiments.league.jobs import Job, make_jobs, run_league
from experiments.league.optimizers import OPTIMIZERS
from experiments.league.report import best_so_far, summarise, table, write_report
from experiments.league.results import RESULTS_NAME, ResultsFile
from tests.fs_helpers import BAD_OUT_CASES, bad_out, install_packages, run_installed

# A short episode (1.2 s instead of 12 s): the same physics and objective, ~10x cheaper.
SHORT = Task(
    "short",
    Scenario().replace(t_contact=0.5, t_push=0.2, t_slide=0.5),
    GAIN_BOUNDS,
    "the paper's task with short phases (tests only)",
)
TASKS = {"short": SHORT}


def jobs(optimizers=("bees", "random"), seeds=2, evals=24) -> list[Job]:
    return [Job("short", o, s, evals) for o in optimizers for s in range(seeds)]


def by_key(records):
    return {(r["optimizer"], r["seed"]): r for r in records}


# ---------------------------------------------------------------------------- names


def test_unknown_names_are_refused_and_listed():
    with pytest.raises(UnknownNameError) as err:
        make_jobs(["paper"], ["bees", "pso"], 1, 10)
    assert all(name in str(err.value) for name in OPTIMIZERS)
    with pytest.raises(UnknownNameError, match="paper"):
        make_jobs(["nope"], ["bees"], 1, 10)
    # A task whose wall is redrawn per env reset has no fixed f_obj: not a league task.
    with pytest.raises(UnknownNameError, match="realistic") as err:
        make_jobs(["randomized"], ["bees"], 1, 10)
    assert "randomized" not in str(err.value).split("choose one of")[1]


@pytest.mark.parametrize(
    ("argv", "flag"),
    [
        (["--tasks", "paper,nope"], "--tasks"),
        (["--optimizers", "bees,pso"], "--optimizers"),
        (["--seeds", "0"], "--seeds"),
        (["--evals", "many"], "--evals"),
        (["--bogus"], "--bogus"),
        (["--tasks", "paper", "--evals-for", "wide=10"], "--evals-for"),
        (["--evals-for", "paper=0"], "--evals-for"),
    ],
)
def test_cli_exits_2_naming_the_flag_before_running(argv, flag, tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        runner.main([*argv, "--out", str(tmp_path / "out")])
    assert exc.value.code == 2
    assert flag in capsys.readouterr().err
    assert not (tmp_path / "out").exists()  # nothing ran


def test_per_task_budgets():
    work = make_jobs(["paper", "realistic"], ["random"], 2, 500, {"realistic": 200})
    assert [(j.task, j.evals) for j in work] == [("paper", 500)] * 2 + [("realistic", 200)] * 2


def test_help_exits_0(capsys):
    with pytest.raises(SystemExit) as exc:
        runner.main(["--help"])
    assert exc.value.code == 0
    assert "--address" in capsys.readouterr().out


# ---------------------------------------------------------------------------- the file


def record(seed, **extra):
    """The fields the league reads of a record (``experiments.league.results.check_record``)."""
    return {"task": "short", "optimizer": "bees", "seed": seed, "evals": 9, "best_f": 1.0,
            "best_x": [1.0, 2.0, 0.0], **extra}  # fmt: skip


def test_lines_are_whole_and_a_torn_tail_is_cut(tmp_path):
    results = ResultsFile(tmp_path / RESULTS_NAME)
    results.append(record(1, x=[0.5, np.inf]))
    with results.path.open("ab") as fh:  # a write interrupted by a kill
        fh.write(b'{"task": "short", "seed": 2, "x": [0.')
    assert [r["seed"] for r in results.records()] == [1]
    assert next(results.records())["x"] == [0.5, np.inf]
    results.repair()
    results.append(record(3))
    assert [r["seed"] for r in results.records()] == [1, 3]
    assert results.path.read_bytes().count(b"\n") == 2


def test_rerun_skips_finished_runs_and_a_killed_driver_loses_only_unfinished(tmp_path, monkeypatch):
    real = league.run_job
    calls: list[tuple] = []

    def dies_on_third(job, task, node_id="local", log=None):
        calls.append(job.key)
        if len(calls) == 3:
            raise KeyboardInterrupt  # the driver is killed in the third run
        return real(job, task, node_id, log=log)

    monkeypatch.setattr(league, "run_job", dies_on_third)
    with pytest.raises(KeyboardInterrupt):
        run_league(jobs(), tmp_path, tasks=TASKS, use_ray=False, progress=False)
    lines = (tmp_path / RESULTS_NAME).read_text().splitlines()
    assert len(lines) == 2  # the two finished runs are on disk
    first = [json.loads(x) for x in lines]

    calls.clear()
    monkeypatch.setattr(
        league, "run_job", lambda *a, **k: (calls.append(a[0].key), real(*a, **k))[1]
    )
    records = run_league(jobs(), tmp_path, tasks=TASKS, use_ray=False, progress=False)
    assert calls == [j.key for j in jobs()[2:]]  # only the unfinished ones ran
    assert records[:2] == first and len(records) == 4
    calls.clear()
    run_league(jobs(), tmp_path, tasks=TASKS, use_ray=False, progress=False)
    assert calls == []  # everything was there
    assert len((tmp_path / RESULTS_NAME).read_text().splitlines()) == 4


def test_a_run_whose_task_changed_is_rerun_not_skipped(tmp_path, monkeypatch, capsys):
    first = run_league(jobs(), tmp_path, tasks=TASKS, use_ray=False, progress=False)
    # The same names, another task: the wall moved, so the recorded best_f are another task's.
    moved = {"short": Task("short", SHORT.scenario.replace(wall_distance=1.05), GAIN_BOUNDS, "")}
    assert league.stale_keys(first, TASKS) == set()
    assert league.stale_keys(first, moved) == {j.key for j in jobs()}
    real, calls = league.run_job, []
    monkeypatch.setattr(
        league, "run_job", lambda *a, **k: (calls.append(a[0].key), real(*a, **k))[1]
    )
    again = run_league(jobs(), tmp_path, tasks=moved, use_ray=False, progress=False)
    assert calls == [j.key for j in jobs()]
    assert "no longer reproduce" in capsys.readouterr().err
    assert all(a["best_f"] != b["best_f"] for a, b in zip(first, again, strict=True))
    # The new lines supersede the old ones: a third call finds everything done.
    calls.clear()
    assert run_league(jobs(), tmp_path, tasks=moved, use_ray=False, progress=False) == again
    assert calls == []


def test_record_fields_and_budget(tmp_path):
    (record,) = run_league(jobs(("de",), 1, 30), tmp_path, tasks=TASKS, use_ray=False)
    for field in ("task", "optimizer", "seed", "best_f", "best_x", "evaluations", "history"):
        assert field in record
    assert record["evaluations"] == 30 == record["history"][-1][0]
    assert record["best_f"] == record["history"][-1][1] == min(h[1] for h in record["history"])
    assert record["versions"]["de"] and record["node_id"] == "local"


# ---------------------------------------------------------------------------- report


def test_report_table_and_figure(tmp_path):
    records = run_league(jobs(seeds=3), tmp_path, tasks=TASKS, use_ray=False, progress=False)
    best_known, cells = summarise(records)
    assert best_known["short"] == min(r["best_f"] for r in records)
    assert sum(c.runs for c in cells.values()) == len(records)
    text = table(records, ["short"], ["bees", "random"])
    assert text.count("\n") == 3 and "/3 |" in text
    paths = write_report(records, tmp_path, ["short"], ["bees", "random"], command="x")
    assert paths[1].stat().st_size > 5000 and "convergence_short.png" in paths[0].read_text()


def _record(opt: str, seed: int, history: list[list[float]]) -> dict:
    return {"task": "short", "optimizer": opt, "seed": seed, "best_f": history[-1][1],
            "history": history, "wall_s": 1.0, "evaluations": int(history[-1][0])}  # fmt: skip


def test_a_run_succeeds_when_it_comes_within_1_percent_of_the_best_known():
    """Best known 2.0 (random, seed 0), so the target is 2.02: bees seed 0 gets there at
    evaluation 30 (2.015), bees seed 1 never does (2.03), random seed 1 at 12 (2.019)."""
    records = [
        _record("bees", 0, [[10, 5.0], [30, 2.015], [40, 2.01]]),
        _record("bees", 1, [[10, 3.0], [40, 2.03]]),
        _record("random", 0, [[5, 4.0], [20, 2.0]]),
        _record("random", 1, [[12, 2.019]]),
    ]
    best_known, cells = summarise(records)
    assert best_known == {"short": 2.0}
    bees, rand = cells[("short", "bees")], cells[("short", "random")]
    assert (bees.successes, bees.evals_to_target) == (1, 30.0)
    assert (rand.successes, rand.evals_to_target) == (2, 16.0)  # median of 20 and 12
    assert (bees.median, rand.median) == (pytest.approx(2.02), pytest.approx(2.0095))
    assert "1/2 |" in table(records, ["short"], ["bees"])


def test_best_so_far_is_the_step_function():
    grid = np.array([1, 5, 9, 10, 20])
    np.testing.assert_array_equal(
        best_so_far([[5, 3.0], [10, 2.0]], grid), [np.nan, 3.0, 3.0, 2.0, 2.0]
    )


# ---------------------------------------------------------------------------- Ray


@pytest.mark.slow  # a Ray cluster
def test_two_node_cluster_runs_on_both_nodes_and_equals_no_ray(tmp_path):
    ray = pytest.importorskip("ray")
    from ray.cluster_utils import Cluster

    work = jobs(("bees", "random", "cmaes"), seeds=2, evals=20)
    plain = by_key(run_league(work, tmp_path / "plain", tasks=TASKS, use_ray=False))
    cluster = Cluster(
        initialize_head=True,
        head_node_args={"num_cpus": 1, "object_store_memory": 80 * 2**20},
    )
    try:
        cluster.add_node(num_cpus=1, object_store_memory=80 * 2**20)
        cluster.wait_for_nodes()
        records = run_league(
            work, tmp_path / "ray", tasks=TASKS, address=cluster.address, progress=False
        )
    finally:
        ray.shutdown()
        cluster.shutdown()
    assert len({r["node_id"] for r in records}) == 2  # both nodes ran jobs
    for key, r in by_key(records).items():
        assert r["best_f"] == plain[key]["best_f"]
        assert r["history"] == plain[key]["history"] and r["best_x"] == plain[key]["best_x"]


@pytest.mark.slow  # a Ray cluster
def test_the_command_runs_on_local_ray_and_writes_the_report(tmp_path):
    pytest.importorskip("ray")
    import subprocess
    import sys

    out = tmp_path / "out"
    argv = ["--tasks", "paper", "--optimizers", "random", "--seeds", "1", "--evals", "3"]
    cmd = [sys.executable, "-m", "experiments.league", *argv, "--workers", "1", "--out", str(out)]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300, check=False)
    assert done.returncode == 0, done.stderr[-2000:]
    (record,) = ResultsFile(out / RESULTS_NAME).records()
    assert record["evaluations"] == 3 and record["node_id"] != "local"
    assert (out / "report.md").exists() and (out / "convergence_paper.png").exists()


# ---------------------------------------------------------------------------- damaged records


def test_each_bad_line_is_skipped_with_its_number_and_its_run_rerun(tmp_path, monkeypatch):
    first = run_league(jobs(), tmp_path, tasks=TASKS, use_ray=False, progress=False)
    path = tmp_path / RESULTS_NAME
    lines = path.read_bytes().splitlines(keepends=True)
    no_seed = {k: v for k, v in json.loads(lines[1]).items() if k != "seed"}
    null_best = {**json.loads(lines[2]), "best_f": None}
    path.write_bytes(
        lines[0].replace(b'"short"', b'"sh\xffrt"', 1)  # bytes that are not UTF-8
        + json.dumps(no_seed).encode() + b"\n"
        + json.dumps(null_best).encode() + b"\n"
        + lines[3][: len(lines[3]) // 2] + b"\n"  # garbled, but a whole line
    )  # fmt: skip
    real, calls = league.run_job, []
    monkeypatch.setattr(
        league, "run_job", lambda *a, **k: (calls.append(a[0].key), real(*a, **k))[1]
    )
    with pytest.warns(UserWarning) as caught:
        again = run_league(jobs(), tmp_path, tasks=TASKS, use_ray=False, progress=False)
    said = " ".join(str(w.message) for w in caught)
    for number, why in ((1, "not UTF-8"), (2, "'seed'"), (3, "'best_f'"), (4, "not JSON")):
        assert f"line {number} skipped: {why}" in said
    assert sorted(calls) == sorted(j.key for j in jobs())  # every damaged run ran again
    assert [r["best_f"] for r in again] == [r["best_f"] for r in first]  # to the same result
    calls.clear()
    with pytest.warns(UserWarning):  # the damaged lines stay, still skipped; nothing reruns
        run_league(jobs(), tmp_path, tasks=TASKS, use_ray=False, progress=False)
    assert calls == []


# ---------------------------------------------------------------------------- misuse


@pytest.mark.parametrize("flag", ["--tasks", "--optimizers"])
def test_an_empty_name_list_is_a_usage_error_and_leaves_nothing(flag, tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        runner.main([flag, "", "--seeds", "1", "--evals", "3", "--out", str(tmp_path / "out")])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert flag in err and "Traceback" not in err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("case", BAD_OUT_CASES)
def test_a_bad_out_is_a_usage_error_before_anything_runs(case, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(league, "run_job", lambda *a, **k: pytest.fail("a run started"))
    argv = ["--tasks", "paper", "--optimizers", "random", "--seeds", "1", "--evals", "3"]
    argv += ["--no-ray", "--no-report"]
    out, guard = bad_out(case, tmp_path)
    with guard, pytest.raises(SystemExit) as exc:
        runner.main([*argv, "--out", str(out)])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "--out" in err and "Traceback" not in err
    left = sorted(p.name for p in tmp_path.iterdir())
    assert left == (["ro"] if case == "read-only" else ["FILE"])


# ---------------------------------------------------------------------------- two leagues


_RUN_SHORT = """
import sys, warnings
sys.path.insert(0, sys.argv[2])
from tests.test_league import TASKS, jobs
from experiments.league import jobs as league
try:
    league.run_league(jobs(), sys.argv[1], tasks=TASKS, use_ray=False, progress=False)
except getattr(league, "LeagueBusyError", ()) as err:
    print(err)
    sys.exit(3)
"""


def test_two_leagues_on_one_out_never_run_a_job_twice(tmp_path):
    import os
    import subprocess
    import sys
    from pathlib import Path

    root = str(Path(__file__).resolve().parents[1])
    env = {**os.environ, "PYTHONPATH": root}
    cmd = [sys.executable, "-c", _RUN_SHORT, str(tmp_path), root]
    procs = [
        subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        for _ in range(2)
    ]
    outs = [(p.wait(timeout=300), *p.communicate()) for p in procs]
    codes = sorted(code for code, _, _ in outs)
    assert codes in ([0, 0], [0, 3]), outs
    busy = [o for code, o, _ in outs if code == 3]
    assert all("another league" in o and "pid" in o for o in busy)
    lines = (tmp_path / RESULTS_NAME).read_text().splitlines()
    assert len(lines) == len(jobs())  # each job once: 4 lines for 4 runs, never 8


def test_a_second_league_refuses_while_the_first_holds_the_folder(tmp_path, capsys):
    import subprocess
    import sys

    hold = (
        "import sys; from experiments.league.jobs import league_lock\n"
        "with league_lock(sys.argv[1]):\n    print('held', flush=True); sys.stdin.read()\n"
    )
    holder = subprocess.Popen(
        [sys.executable, "-c", hold, str(tmp_path)],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert holder.stdout.readline().strip() == "held"
        with pytest.raises(league.LeagueBusyError, match=f"pid {holder.pid}"):
            run_league(jobs(), tmp_path, tasks=TASKS, use_ray=False, progress=False)
        argv = ["--tasks", "paper", "--optimizers", "random", "--seeds", "1", "--evals", "3"]
        assert runner.main([*argv, "--no-ray", "--out", str(tmp_path)]) == 1
        assert "another league" in capsys.readouterr().err
        assert not (tmp_path / RESULTS_NAME).exists()
    finally:
        holder.stdin.close()
        holder.wait(timeout=30)
    assert len(run_league(jobs(), tmp_path, tasks=TASKS, use_ray=False, progress=False)) == 4


# ---------------------------------------------------------------------------- provenance


def test_commit_is_recorded_only_from_the_projects_own_checkout(tmp_path):
    import subprocess
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    assert (
        league._git_commit()
        == subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, check=True
        ).stdout.strip()
    )
    # An install (no pyproject.toml beside the packages) in a venv inside another repository.
    outer = tmp_path / "other-repo"
    site = install_packages(outer / "venv" / "lib" / "site-packages")
    git = ["git", "-c", "user.name=t", "-c", "user.email=t@t", "-C", str(outer)]
    subprocess.run(["git", "init", "-q", str(outer)], check=True)
    subprocess.run([*git, "add", "-A"], check=True)
    subprocess.run([*git, "commit", "-qm", "other project"], check=True)
    code = (
        "import json; from experiments.league import jobs as league\n"
        "r = league.run_job(league.Job('paper', 'random', 0, 1), league.get_task('paper'))\n"
        "print(json.dumps([league.__file__, r['versions']]))"
    )
    out = run_installed(code, site, tmp_path, {"PATH": "/usr/bin:/bin", "MUJOCO_GL": "egl"})
    where, versions = json.loads(out)
    assert where.startswith(str(site))
    assert versions["impedance2r_commit"] is None  # not the other repository's HEAD
    assert versions["impedance2r"] == league._version("impedance2r") is not None


def test_a_league_task_may_name_its_law():
    jobs = make_jobs(["wide@force_impedance", "realistic@wall_impedance.phased"], ["random"], 1, 5)
    assert [j.task for j in jobs] == ["wide@force_impedance", "realistic@wall_impedance.phased"]
    with pytest.raises(UnknownNameError, match="controller"):
        make_jobs(["wide@magic"], ["random"], 1, 5)
    with pytest.raises(InvalidParameterError, match="paper"):
        make_jobs(["paper@admittance"], ["random"], 1, 5)  # the new laws have no paper box


def test_a_record_of_another_parameter_vector_is_stale_not_an_error():
    """A law that changed its parameters (issue 27's force_impedance: 5 -> 4) makes its old
    records another task's: stale, rerun, never evaluated with the wrong dimension."""
    from envs import get_task

    task = get_task("paper")
    x = [25.0, 3.0, 1.0]
    f = float(league.task_objective(task)(np.array([x]))[0])
    rows = [
        {"task": "paper", "optimizer": "de", "seed": 0, "evals": 10, "best_f": f, "best_x": x},
        {"task": "paper", "optimizer": "de", "seed": 1, "evals": 10, "best_f": f + 1, "best_x": x},
        {
            "task": "paper",
            "optimizer": "de",
            "seed": 2,
            "evals": 10,
            "best_f": f,
            "best_x": [*x, 1.0],
        },
    ]
    assert league.stale_keys(rows, {"paper": task}, threads=1) == {
        ("paper", "de", 1, 10),
        ("paper", "de", 2, 10),
    }


def test_a_realistic_run_is_stale_beyond_its_cross_cpu_tolerance_only():
    """On another CPU a realistic arm's f_obj moves in its last digits and more (chaotic
    encoders, docs/reproducibility.md): a published run within the measured tolerance is not
    stale there, one beyond it is; a noise-free arm keeps 1e-9."""
    from envs import get_task

    task = get_task("realistic@force_impedance")
    tol = league.reproduction_rtol(task)
    assert tol > 1e-6 and league.reproduction_rtol(get_task("paper")) == 1e-9
    x = [2000.0, 150.0, 0.5, 50.0]
    f = float(league.task_objective(task)(np.array([x]))[0])
    rows = [
        {"task": "realistic", "optimizer": "de", "seed": s, "evals": 10, "best_f": f * k,
         "best_x": x}
        for s, k in enumerate((1.0, 1 + tol / 2, 1 + 3 * tol))
    ]  # fmt: skip
    assert league.stale_keys(rows, {"realistic": task}, threads=1) == {("realistic", "de", 2, 10)}
