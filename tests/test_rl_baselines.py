"""experiments.rl.baselines: its plan of jobs, their runner, the flatness test and the budgets."""

from __future__ import annotations

import json
import sys

import numpy as np
import pytest

from experiments.rl import baselines as rb


def test_a_still_improving_curve_fails_the_flatness_test_and_a_flat_noisy_one_passes():
    t = np.arange(0, 101, 10) * rb.EPISODE_STEPS  # 11 evaluations, one every 10 episodes
    rng = np.random.default_rng(0)
    # The published page's paper/SAC/gains: still falling over the last 20 % (by 6, say) while
    # the seeds' final values spread by ~44. The old test (gain < spread) called it flat.
    offsets = np.array([-60.0, -30.0, 0.0, 30.0, 60.0])
    still = np.array([200.0 + o - 0.3 * t / rb.EPISODE_STEPS + rng.normal(0, 0.2, t.size)
                      for o in offsets])  # fmt: skip
    assert 0.3 * 20 < np.std(still[:, -1], ddof=1)  # what the old criterion compared
    result = rb.flatness(t, still)
    assert result["from_step"] == 80 * rb.EPISODE_STEPS and result["flat"] is False
    assert result["ci"][1] < 0 and result["slope"] == pytest.approx(-0.3, abs=0.05)
    assert result["gain"] == pytest.approx(6.0, abs=1.0) and len(result["slopes"]) == 5
    # flat at the end with noise around each seed's level: the slope's interval holds 0
    flat = np.array([np.r_[200.0 - t[:8] / rb.EPISODE_STEPS, [120.0] * 3] + o for o in offsets])
    flat[:, 8:] += rng.normal(0, 1.0, (5, 3))
    assert rb.flatness(t, flat)["flat"] is True
    worse = flat.copy()
    worse[:, 8:] += np.array([0.0, 5.0, 10.0])  # rising at the end: not flat either
    assert rb.flatness(t, worse)["flat"] is False
    never = np.full((3, len(t)), np.nan)  # no seed ever finished an episode in contact
    assert rb.flatness(t, never)["flat"] is None
    # one seed: its own slope's t-interval
    assert rb.flatness(t, still[:1])["flat"] is False and rb.flatness(t, flat[:1])["flat"]


def test_the_plan_has_bees_at_each_agent_budget_and_offset_waits_for_the_long_bees(tmp_path):
    argv = ["--tasks", "paper", "randomized", "--out", str(tmp_path)]
    args = rb.build_parser().parse_args([*argv, "--ppo-steps", "24000", "--sac-steps", "120000"])
    jobs = {j.name: j for j in rb.plan(args)}
    # PPO's, SAC's, the paper's, and the offset rows' agent + base: 18 243 + 20, 18 243 + 100
    assert rb.bees_budgets(args) == [20, 100, 18_243, 18_263, 18_343]
    assert {n for n in jobs if n.startswith("bees paper")} == {
        f"bees paper {e} seed {s}" for e in (20, 100, 18_243, 18_263, 18_343) for s in range(5)
    }  # five Bees seeds per budget
    assert sorted({n.rsplit("/", 1)[1] for n in jobs if "/" in n}) == ["0", "1", "2", "3", "4"]
    offset = jobs["randomized/offset/sac/1"]
    assert offset.needs == ("bees randomized 18243 seed 0",) and offset.prepare is not None
    assert "--hyperparams" in offset.argv and "--num-envs" in offset.argv
    assert jobs["paper/gains/ppo/0"].needs == () and "paper/torque/sac/2" in jobs
    assert "randomized/torque/ppo/0" not in jobs  # torque on --torque-tasks only
    # a randomized task's Bees averages 5 train walls: its files name the evaluations
    assert rb.bees_file("randomized", 500, 5, tmp_path).name == "bees-randomized-100-0-walls5.json"
    # never less than one colony cycle (32 evaluations): 100 episodes / 5 walls = 20 -> 32
    assert rb.COLONY_CYCLE == 32
    assert rb.bees_file("randomized", 100, 5, tmp_path).name == "bees-randomized-32-0-walls5.json"
    assert rb.bees_file("paper", 100, 5, tmp_path).name == "bees-paper-100-0.json"


def _job(name, tmp_path, code, needs=()):
    done = tmp_path / f"{name}.done"
    argv = [sys.executable, "-c", f"{code}; open({str(done)!r}, 'a').write({name!r})"]
    return rb.Job(name, argv, done, needs)


def test_jobs_run_after_what_they_need_and_a_failure_stops_the_rest(tmp_path):
    order = tmp_path / "order.txt"
    log = f"open({str(order)!r}, 'a').write"
    slow = _job("a", tmp_path, f"import time; time.sleep(0.6); {log}('a')")
    after = _job("b", tmp_path, f"{log}('b')", needs=("a",))
    free = _job("c", tmp_path, f"{log}('c')")
    rb.run_jobs([after, slow, free], n_parallel=2)
    assert order.read_text() in ("cab", "acb")  # b started only after a had finished
    rb.run_jobs([after, slow, free], n_parallel=2)  # all done: nothing runs again
    assert len(order.read_text()) == 3
    bad = rb.Job("bad", [sys.executable, "-c", "raise SystemExit(3)"], tmp_path / "never")
    with pytest.raises(SystemExit) as exc:
        rb.run_jobs([bad, _job("d", tmp_path, "pass", needs=("bad",))], n_parallel=1)
    assert exc.value.code == 3 and not (tmp_path / "d.done").exists()


def test_budgets_are_written_in_episodes():
    assert rb.budget_episodes({"timesteps": 120_000}) == "100 (120000 env steps)"
    assert rb.budget_episodes({"episodes": 510, "nfev": 102, "train_walls": 5}) == (
        "510 (102 evaluations x 5 walls)"
    )
    assert rb.budget_episodes({}) == "0 (Table 2's gains)"
    # an offset agent's budget includes its base gains'
    assert rb.budget_episodes({"timesteps": 150_000, "base_episodes": 18_243}).startswith(
        "18368 (125 agent"
    )


def test_an_offset_row_is_judged_against_bees_at_base_plus_agent_with_an_interval():
    def bees(eps, f):
        spread = (0.0, 0.01, 0.02, 0.03, 0.04)
        return {"episodes": eps, "mean": -f, "gains": [1.0, 2.0, 3.0],
                "seed_means": [-f - d for d in spread]}  # fmt: skip

    results = {
        "fixed": {"paper": {"Bees, 125 episodes": bees(125, 1.028),
                            "Bees, 18243 episodes": bees(18_243, 0.734),
                            "Bees, 18368 episodes": bees(18_368, 0.733)}},
        "runs": {"paper/offset/sac": {
            "timesteps": 150_000, "base_episodes": 18_243, "episodes": 18_368, "mean": -0.797,
            "seed_means": [-0.79, -0.80, -0.78, -0.81, -0.805], "flatness": {"flat": True}}},
    }  # fmt: skip
    text = rb.verdicts(results)
    assert "(18368 episodes, 18243 of them its base gains'" in text
    assert "trails Bees at 18368 episodes" in text and "Bees at 125 episodes" not in text
    assert "P(an agent seed ends lower) = 0.00 [0.00, 0.00], 5 vs 5 seeds" in text
    results["runs"]["paper/offset/sac"]["seed_means"] = [-0.738, -0.748, -0.758, -0.728, -0.768]
    assert "is not separated from Bees at 18368" in rb.verdicts(results)
    results["runs"]["paper/offset/sac"]["seed_means"] = [-0.79, -0.80, -0.78]  # three seeds
    assert "is not judged (fewer than 5 seeds a side) against Bees" in rb.verdicts(results)


def test_seed_comparison_separates_only_where_the_interval_excludes_a_half():
    assert rb.seed_comparison([-1.0] * 5, [-2.0] * 5)[1:] == [1.0, 1.0]  # agent lower f_obj
    p = rb.seed_comparison([-1.0, -2.0, -1.5, -1.7, -1.2], [-1.1, -1.9, -1.4, -1.8, -1.3])
    assert p[1] < 0.5 < p[2]


def test_a_training_job_is_done_only_at_its_budget(tmp_path):
    final = tmp_path / "final.json"
    job = rb.Job("r", ["true"], final, steps=1200)
    assert not job.finished()
    final.write_text(json.dumps({"timesteps": 600}))
    assert not job.finished()
    final.write_text(json.dumps({"timesteps": 1200}))
    assert job.finished()


def test_bees_only_needs_no_rl_extra_and_a_stray_budget_flag_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as exc:
        rb.main(["--bees-episodes", "10"])
    assert exc.value.code == 2 and "--bees-only" in capsys.readouterr().err


def test_rows_that_have_not_flattened_train_on_to_twice_their_budget(tmp_path, monkeypatch):
    args = rb.build_parser().parse_args(
        ["--tasks", "paper", "--modes", "gains", "torque", "--out", str(tmp_path), "--extend", "2"]
    )
    planned = []
    monkeypatch.setattr(rb, "run_jobs", lambda jobs, n: planned.append(list(jobs)))
    flat_after = {("paper", "gains", "ppo"): 2, ("paper", "gains", "sac"): 1}  # rounds
    calls = dict.fromkeys(flat_after, 0)

    def fake_flatness(args, row, steps):
        if row[1] == "torque":  # never a finite f_obj: nothing to measure, not trained on
            return {"flat": None}
        calls[row] += 1
        return {"flat": calls[row] >= flat_after[row]}

    monkeypatch.setattr(rb, "row_flatness", fake_flatness)
    budgets = rb.train_until_flat(args)
    base = rb.base_budgets(args)
    assert budgets == {**base, ("paper", "gains", "ppo"): 2 * base["paper", "gains", "ppo"]}
    assert len(planned) == 2  # the plan, then the unflat row at twice its budget
    steps = {j.name: j.steps for j in planned[1] if "/" in j.name}
    assert steps["paper/gains/ppo/0"] == 2 * base["paper", "gains", "ppo"]
    assert steps["paper/gains/sac/0"] == base["paper", "gains", "sac"]
    ppo_episodes = 2 * base["paper", "gains", "ppo"] // rb.EPISODE_STEPS
    assert f"bees paper {ppo_episodes} seed 4" in {j.name for j in planned[1]}  # at the new budget


def test_fixed_gains_rows_score_every_bees_seed(tmp_path, monkeypatch):
    from experiments.rl.evaluation import EpisodeScores

    argv = ["--tasks", "paper", "--modes", "gains", "--algos", "sac", "--sac-steps", "12000"]
    args = rb.build_parser().parse_args([*argv, "--out", str(tmp_path)])
    assert args.seeds == [0, 1, 2, 3, 4] and rb.bees_seeds(args) == [0, 1, 2, 3, 4]

    def read_bees(args, task, episodes, seed=0):
        return {"gains": [1.0 + seed, 2.0, 0.0], "episodes": episodes, "nfev": episodes,
                "seed": seed, "f_obj_task": 1.0}  # fmt: skip

    def scores(task, gains, n, split="test"):  # f_obj = k of the gains on every episode
        k = np.full(n, gains.as_array()[0])
        return EpisodeScores(-k, np.ones(n, bool), np.zeros(n, bool), np.full(n, 5.0),
                             np.full(n, 1200))  # fmt: skip

    monkeypatch.setattr(rb, "read_bees", read_bees)
    monkeypatch.setattr(rb, "fixed_gains_scores", scores)
    fixed = rb.fixed_record(args, "paper")
    row = fixed["Bees, 10 episodes"]
    assert row["seed_means"] == [-1.0, -2.0, -3.0, -4.0, -5.0] and row["seeds"] == [0, 1, 2, 3, 4]
    assert row["mean"] == -3.0 and row["n"] == 5 * args.eval_episodes
    assert row["gains_by_seed"][4] == [5.0, 2.0, 0.0] and row["gains"] == [1.0, 2.0, 0.0]
    assert fixed["paper optimum"]["seed_means"] == pytest.approx(
        [-fixed["paper optimum"]["gains"][0]]
    )


# -- Bees budgets as prefixes of one run ---------------------------------------------------------
def _bowl(spec, walls):  # a cheap f_obj over the paper box, minimum inside it
    return lambda x: np.sum((x - np.array([3.0, 1.0, 0.2])) ** 2, axis=1)


def test_a_bees_budget_is_the_prefix_of_a_longer_run_with_its_schedule(tmp_path, monkeypatch):
    monkeypatch.setattr(rb, "_bees_objective", _bowl)
    # both resolve shrink 0.95 (the clipped schedule of every long budget): one evaluation order
    assert rb.bees_schedule("paper", 12_345) == rb.bees_schedule("paper", 13_000)
    paper = rb.envs.get_task("paper")
    direct = rb.tune_gains(paper, 12_345, seed=3, objective=_bowl(paper, 1))  # no trace
    derived = rb.bees_optimum("paper", 12_345, tmp_path / "traced", seed=3, trace=13_000)
    assert derived["gains"] == direct.x.tolist() and derived["f_obj_task"] == direct.fun
    assert derived["nfev"] == direct.nfev == derived["episodes"] == 12_345
    assert derived["prefix_of"] == "trace-bees-paper-13000-3.json"
    trace = json.loads((tmp_path / "traced" / derived["prefix_of"]).read_text())
    assert trace["nfev"] == 13_000 and trace["improvements"][-1][1] <= direct.fun
    # the whole trace is the run of its own budget (which is how a budget alone runs)
    whole = rb.tune_gains(paper, 13_000, seed=3, objective=_bowl(paper, 1))
    assert rb.bees_prefix(trace, 13_000)[:2] == (whole.x.tolist(), whole.fun)
    alone = rb.bees_optimum("paper", 13_000, tmp_path / "alone", seed=3)
    assert alone["prefix_of"] == "trace-bees-paper-13000-3.json"
    assert (alone["gains"], alone["f_obj_task"]) == (whole.x.tolist(), whole.fun)
    # another seed is another run
    other = rb.bees_optimum("paper", 12_345, tmp_path / "traced", seed=4, trace=13_000)
    assert other["gains"] != derived["gains"]


def test_a_stopped_bees_run_resumes_from_its_log_to_the_same_trace(tmp_path, monkeypatch):
    calls, points = [0], [0]

    def stopping(spec, walls):
        bowl = _bowl(spec, walls)

        def fun(x):
            calls[0] += 1
            if calls[0] == 40:  # the process is stopped in the middle of the run
                raise KeyboardInterrupt
            points[0] += len(x)
            return bowl(x)

        return fun

    monkeypatch.setattr(rb, "_bees_objective", stopping)
    with pytest.raises(KeyboardInterrupt):
        rb.bees_trace("paper", 3_000, tmp_path / "stopped", seed=2)
    partial = tmp_path / "stopped" / "trace-bees-paper-3000-2.partial.jsonl"
    logged = [json.loads(line) for line in partial.read_text().splitlines()]
    assert sum(len(b["f"]) for b in logged) == 10 + 38 * 32  # 39 calls kept
    points[0] = 0
    resumed = rb.bees_trace("paper", 3_000, tmp_path / "stopped", seed=2)
    assert not partial.exists() and calls[0] > 40
    assert points[0] == 1 + 3_000 - (10 + 38 * 32)  # one point checked, the logged not redone
    monkeypatch.setattr(rb, "_bees_objective", _bowl)
    whole = rb.bees_trace("paper", 3_000, tmp_path / "whole", seed=2)
    assert resumed["improvements"] == whole["improvements"]
    assert [n for n, _ in resumed["clock"]] == [n for n, _ in whole["clock"]]
    assert resumed["nfev"] == whole["nfev"] == 3_000


def test_a_trace_with_another_schedule_is_refused(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(rb, "_bees_objective", _bowl)
    assert rb.bees_schedule("paper", 614) != rb.bees_schedule("paper", 19_471)
    with pytest.raises(ValueError, match="does not contain a run of 614"):
        rb.bees_optimum("paper", 614, tmp_path, trace=19_471)
    with pytest.raises(ValueError, match="does not contain"):
        rb.bees_optimum("paper", 700, tmp_path, trace=600)  # shorter
    assert not list(tmp_path.iterdir())  # refused before any run
    with pytest.raises(SystemExit) as exc:
        rb.main(["--bees-only", "--tasks", "paper", "--bees-episodes", "614", "--bees-trace",
                 "19471", "--bees-seed", "0", "--out", str(tmp_path)])  # fmt: skip
    assert exc.value.code == 2 and "--bees-trace 19471" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        rb.main(["--bees-trace", "100"])
    assert exc.value.code == 2 and "--bees-trace goes with --bees-only" in capsys.readouterr().err


@pytest.mark.parametrize("task", ["paper", "realistic"])  # realistic: noise, and a cut batch
def test_on_the_real_task_a_short_bees_run_is_the_prefix_of_a_longer_one(tmp_path, task):
    assert rb.bees_schedule(task, 64) == rb.bees_schedule(task, 128)  # shrink 0.5 both
    spec = rb.envs.get_task(task)
    direct = rb.tune_gains(spec, 64, seed=0, objective=rb._bees_objective(spec, 1))  # no trace
    derived = rb.bees_optimum(task, 64, tmp_path / "traced", trace=128)
    assert derived["gains"] == direct.x.tolist() and derived["f_obj_task"] == direct.fun


def test_the_plan_runs_each_schedule_once_per_seed_and_derives_the_other_budgets(tmp_path):
    argv = ["--tasks", "paper", "randomized", "--out", str(tmp_path)]
    args = rb.build_parser().parse_args([*argv, "--ppo-steps", "24000", "--sac-steps", "120000"])
    jobs = {j.name: j for j in rb.plan(args)}
    # paper: 20, 100 and their doubles share shrink 0.5 (the largest candidate 200 = 2 x 100);
    # 18 243, 18 263, 18 343 and the doubled offset rows share shrink 0.95 (largest 18 443)
    assert rb.bees_trace_episodes(args, "paper", 20) == 200
    assert rb.bees_trace_episodes(args, "paper", 18_243) == 18_443
    traces = {n for n in jobs if n.startswith("bees trace paper")}
    assert traces == {f"bees trace paper {e} seed {s}" for e in (200, 18_443) for s in range(5)}
    assert jobs["bees paper 18263 seed 2"].needs == ("bees trace paper 18443 seed 2",)
    assert jobs["bees paper 18263 seed 2"].argv[-2:] == ["--bees-trace", "18443"]
    assert jobs["bees trace paper 18443 seed 2"].done.name == "trace-bees-paper-18443-2.json"
    names = list(jobs)
    assert names.index("bees trace paper 18443 seed 4") < names.index("bees paper 18243 seed 0")
    # randomized (5 walls): 18 243 and 18 283 episodes are 3 648 and 3 656 evaluations, the
    # same 113 cycles, so one schedule; 18 343 and 18 443 (3 668, 3 688: 114 cycles) another
    assert rb.bees_trace_episodes(args, "randomized", 18_243) == 18_283
    assert rb.bees_trace_episodes(args, "randomized", 18_343) == 18_443
    # at the published budgets its long runs (3 648, 3 673, 3 771 evaluations) differ
    published = rb.build_parser().parse_args(argv)
    assert [
        rb.bees_trace_episodes(published, "randomized", e) for e in (18_243, 18_368, 18_857)
    ] == [None] * 3


def test_the_page_states_where_the_long_bees_budgets_share_one_schedule():
    from pathlib import Path

    page = " ".join((Path(__file__).parents[1] / "docs" / "rl.md").read_text().split())
    assert "every fixed-task budget from 11 530 evaluations (360 cycles) up" in page
    long = rb.bees_schedule("paper", 18_243)
    assert rb.bees_schedule("paper", 11_529) != long == rb.bees_schedule("paper", 11_530)
    assert long[0] == 0.95 and rb.bees_schedule("realistic", 11_530) == long


def test_a_bees_job_stops_on_run_jobs_sigint_even_if_its_shell_ignored_it(tmp_path):
    import signal
    import subprocess
    import time

    argv = [sys.executable, "-m", "experiments.rl.baselines", "--bees-only", "--tasks", "paper",
            "--bees-episodes", "5000", "--bees-seed", "0", "--out", str(tmp_path)]  # fmt: skip
    ignoring = lambda: signal.signal(signal.SIGINT, signal.SIG_IGN)  # noqa: E731  (a `cmd &` job)
    proc = subprocess.Popen(argv, preexec_fn=ignoring, stderr=subprocess.PIPE, text=True)
    time.sleep(6)  # started and evaluating
    proc.send_signal(signal.SIGINT)
    try:
        _, err = proc.communicate(timeout=30)
    finally:
        proc.kill()  # only if it ignored the signal (the test then fails)
    assert proc.returncode != 0 and "KeyboardInterrupt" in err
