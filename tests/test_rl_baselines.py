"""experiments.rl.baselines: its plan of jobs, their runner, the flatness test and the budgets."""

from __future__ import annotations

import json
import sys

import numpy as np
import pytest

from experiments.rl import baselines as rb


def test_flatness_says_no_while_the_last_fifth_improves_more_than_the_seed_spread():
    t = np.arange(0, 101, 10)
    still = np.array([100.0 - t, 101.0 - t, 99.0 - t])  # falls 20 over the last 20 %
    result = rb.flatness(t, still)
    assert result["from_step"] == 80 and result["gain"] == pytest.approx(20.0)
    assert result["spread"] == pytest.approx(1.0) and not result["flat"]
    flat = np.array([np.r_[100.0 - t[:8], [20, 20, 20]] + d for d in (-5.0, 0.0, 5.0)])
    assert rb.flatness(t, flat)["flat"] and rb.flatness(t, flat)["gain"] == 0.0
    never = np.full((3, len(t)), np.nan)  # no seed ever finished an episode in contact
    assert rb.flatness(t, never)["flat"] is None


def test_the_plan_has_bees_at_each_agent_budget_and_offset_waits_for_the_long_bees(tmp_path):
    argv = ["--tasks", "paper", "randomized", "--out", str(tmp_path)]
    args = rb.build_parser().parse_args([*argv, "--ppo-steps", "24000", "--sac-steps", "120000"])
    jobs = {j.name: j for j in rb.plan(args)}
    assert rb.bees_budgets(args) == [20, 100, 18_243]  # PPO's, SAC's, the paper's
    assert {n for n in jobs if n.startswith("bees paper")} == {
        "bees paper 20", "bees paper 100", "bees paper 18243"
    }  # fmt: skip
    offset = jobs["randomized/offset/sac/1"]
    assert offset.needs == ("bees randomized 18243",) and offset.prepare is not None
    assert "--hyperparams" in offset.argv and "--num-envs" in offset.argv
    assert jobs["paper/gains/ppo/0"].needs == () and "paper/torque/sac/2" in jobs
    assert "randomized/torque/ppo/0" not in jobs  # torque on --torque-tasks only
    # a randomized task's Bees averages 5 train walls: its files name the evaluations
    assert rb.bees_file("randomized", 100, 5, tmp_path).name == "bees-randomized-20-0-walls5.json"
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
    assert f"bees paper {ppo_episodes}" in {j.name for j in planned[1]}  # Bees at the new budget
