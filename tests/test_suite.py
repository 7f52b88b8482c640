"""experiments.league.suite, .scorecard, .external: a frozen suite, its statistics and its
scorecard, and one command that scores any method among the published baselines."""

from __future__ import annotations

import dataclasses
import functools
import json
import sys
import textwrap

import numpy as np
import pytest

import experiments.league.runner as league
from controllers.exceptions import InvalidParameterError
from envs import get_task
from experiments.league import scorecard as sc
from experiments.league.external import load_optimizer, run_external
from experiments.league.jobs import task_objective
from experiments.league.results import RESULTS_NAME, ResultsFile
from experiments.league.suite import (
    SUITE_V1,
    ReferenceMissingError,
    load_reference,
    reference_jobs,
    reference_record,
    suite_hash,
    suite_jobs,
    suite_tasks,
    targets,
)

#: SHA-256 of SUITE_V1's canonical JSON. A suite is immutable: change a field only in a new
#: version (SUITE_V2), never here.
SUITE_V1_SHA256 = "c0e0851ed073b850d415cd0cff12a6edb63fa352ac3cdbd7d6a5e0b408510100"


def test_suite_v1_is_frozen_by_its_hash():
    assert suite_hash(SUITE_V1) == SUITE_V1_SHA256
    with pytest.raises(dataclasses.FrozenInstanceError):
        SUITE_V1.budget = 10  # type: ignore[misc]
    changed = dataclasses.replace(SUITE_V1, seeds=14)
    assert suite_hash(changed) != SUITE_V1_SHA256  # any field change shows in the hash


def test_suite_v1_fixes_the_issue_s_tasks_budget_seeds_and_targets():
    assert SUITE_V1.task_names == (
        "realistic@force_impedance", "wide@wall_impedance.phased", "randomized:test5", "paper"
    )  # fmt: skip
    assert (SUITE_V1.budget, SUITE_V1.seeds, len(SUITE_V1.optimizers)) == (1000, 15, 6)
    ks = np.array(SUITE_V1.target_exponents)
    assert ks[0] == 1.0 and ks[-1] == -3.0 and np.allclose(np.diff(ks), -0.2)
    np.testing.assert_allclose(targets(2.0, SUITE_V1)[[0, -1]], [22.0, 2.002])
    assert SUITE_V1.task("randomized:test5").rollouts_per_evaluation == 5
    # the reference runs: disjoint seeds, 10x the budget
    jobs = reference_jobs(SUITE_V1)
    assert {j.evals for j in jobs} == {10_000}
    assert not {j.seed for j in jobs} & set(range(SUITE_V1.seeds))
    assert len(suite_jobs(SUITE_V1)) == 4 * 6 * 15


def test_the_randomized_task_is_the_mean_over_its_test_walls():
    from envs import evaluate, get_task

    task = suite_tasks(SUITE_V1, ["randomized:test5"])["randomized:test5"]
    x = np.array([[700.0, 40.0, 0.5]])
    base = get_task("randomized")
    each = [float(evaluate(x, base.scenario_for(s, "test"), seed=s, threads=1)[0])
            for s in range(5)]  # fmt: skip
    assert len(set(each)) == 5  # five different walls
    assert task_objective(task)(x)[0] == pytest.approx(np.mean(each), rel=1e-12)


# ---------------------------------------------------------------------------- reference f*


def _run(task, opt, seed, evals, history, x=(1.0, 1.0, 1.0)):
    return {"task": task, "optimizer": opt, "seed": seed, "evals": evals,
            "best_f": history[-1][1], "best_x": list(x), "history": history, "wall_s": 1.0,
            "evaluations": history[-1][0]}  # fmt: skip


def test_f_star_is_unset_until_the_reference_runs_have_written_it(tmp_path):
    with pytest.raises(ReferenceMissingError, match=r"python -m experiments\.league\.suite"):
        load_reference(SUITE_V1, tmp_path / "reference.json")
    runs = [_run(j.task, j.optimizer, j.seed, j.evals, [[1, 9.0], [j.evals, 2.0 + j.seed]])
            for j in reference_jobs(SUITE_V1)]  # fmt: skip
    with pytest.raises(ReferenceMissingError, match="missing"):
        reference_record(SUITE_V1, runs[1:])
    runs[5] = _run(runs[5]["task"], runs[5]["optimizer"], runs[5]["seed"], 10_000, [[3, 1.5]])
    rec = reference_record(SUITE_V1, runs)
    path = tmp_path / "reference.json"
    path.write_text(json.dumps(rec))
    f_star = load_reference(SUITE_V1, path)
    assert f_star[runs[5]["task"]] == 1.5 and set(f_star) == set(SUITE_V1.task_names)
    assert rec["tasks"][runs[5]["task"]]["found_by"]["seed"] == runs[5]["seed"]
    others = [v["f_star"] for k, v in rec["tasks"].items() if k != runs[5]["task"]]
    assert others == [1002.0] * 3  # seed 1000: best_f 2 + seed
    path.write_text(json.dumps({**rec, "suite_hash": "0" * 64}))  # another suite's record
    with pytest.raises(ReferenceMissingError, match="rerun the reference"):
        load_reference(SUITE_V1, path)


def test_a_partial_reference_keeps_the_tasks_done_and_names_the_pending_ones(tmp_path):
    names = list(SUITE_V1.task_names)
    runs = [_run(j.task, j.optimizer, j.seed, j.evals, [[1, 9.0], [j.evals, 2.0 + j.seed]])
            for j in reference_jobs(SUITE_V1)]  # fmt: skip
    second = [r for r in runs if r["task"] == names[1]]
    done = [r for r in runs if r["task"] == names[0]] + second[1:]
    with pytest.raises(ReferenceMissingError, match="missing"):
        reference_record(SUITE_V1, done)  # the default: every task or nothing
    rec = reference_record(SUITE_V1, done, partial=True)
    per_task = len(SUITE_V1.reference_optimizers) * len(SUITE_V1.reference_seeds)
    assert set(rec["tasks"]) == {names[0]}
    assert rec["pending"] == {names[1]: 1, **{n: per_task for n in names[2:]}}
    with pytest.raises(ReferenceMissingError, match="no task"):
        reference_record(SUITE_V1, [], partial=True)
    path = tmp_path / "reference.json"
    path.write_text(json.dumps(rec))
    f_star = load_reference(SUITE_V1, path)
    assert set(f_star) == {names[0]}
    with pytest.raises(KeyError, match=names[1]):  # a scorecard of a pending task says so
        sc.build_record([], SUITE_V1, f_star, tasks=[names[1]], optimizers=["bees"],
                        budgets={"bees": SUITE_V1.budget})  # fmt: skip


# ---------------------------------------------------------------------------- statistics


def test_iqm_is_the_mean_of_the_middle_half():
    assert sc.iqm(np.array([0.0, 1.0, 2.0, 3.0, 100.0, -100.0, 1.5, 2.5])) == pytest.approx(1.75)


def test_intervals_come_from_scipy_s_stratified_bootstrap_and_verdicts_follow_them():
    rng = np.random.default_rng(1)
    good = [rng.normal(1.0, 0.01, 15), rng.normal(1.0, 0.01, 15)]
    bad = [g + 0.5 for g in good]
    poi = sc.interval([*good, *bad], sc._poi(2), confidence=0.95, resamples=2000, seed=0)
    assert poi == (1.0, 1.0, 1.0)  # every run of one side below every run of the other
    assert sc.verdict("a", "bees", poi, 15).startswith("`a` beats `bees`")
    reverse = sc.interval([*bad, *good], sc._poi(2), confidence=0.95, resamples=2000, seed=0)
    assert sc.verdict("a", "bees", reverse, 15).startswith("`bees` beats `a`")
    same = sc.interval([*good, *[g + 0.001 for g in good]], sc._poi(2), confidence=0.95,
                       resamples=2000, seed=0)  # fmt: skip
    assert same[1] < 0.5 < same[2]
    assert "not separated at 15 seeds" in sc.verdict("a", "bees", same, 15)
    assert "no verdict at 3 seeds" in sc.verdict("a", "bees", poi, 3)  # too few for a bootstrap
    # the median's interval brackets the median and is scipy's (same seed, same numbers)
    med = sc.interval(good, sc._pooled(np.median), confidence=0.95, resamples=2000, seed=0)
    assert med[1] < med[0] < med[2] and med[0] == np.median(np.concatenate(good))
    assert med == sc.interval(good, sc._pooled(np.median), confidence=0.95, resamples=2000, seed=0)


def test_the_record_cuts_each_side_at_its_budget_and_counts_hits_per_target():
    f_star = {"paper": 1.0}
    records = [
        _run("paper", "bees", s, 1000, [[1, 30.0], [10, 2.0 + s / 100], [900, 1.0005]])
        for s in range(3)
    ] + [_run("paper", "random", s, 1000, [[1, 30.0], [50, 12.0 + s]]) for s in range(3)]
    budgets = {"bees": 100, "random": 100}
    rec = sc.build_record(
        records, SUITE_V1, f_star, tasks=["paper"], optimizers=["bees", "random"], budgets=budgets
    )
    assert rec["scores"]["paper"]["bees"] == pytest.approx([2.0, 2.01, 2.02])  # cut at 100
    assert rec["scores"]["paper"]["random"] == [12.0, 13.0, 14.0]
    # targets 1 + 10^k: 11 (k=1) is reached by bees at 10, by random never (12 > 11)
    assert rec["hits"]["paper"]["bees"][0][0] == 10 and rec["hits"]["paper"]["random"][0][0] is None
    assert rec["hits"]["paper"]["bees"][0][-1] is None  # 1.001 only at 900, past the budget
    assert "poi" not in rec["stats"]["paper"]["bees"]
    assert rec["stats"]["paper"]["random"]["poi"][0] == 0.0
    with pytest.raises(ValueError, match="no run of tpe"):
        sc.build_record(records, SUITE_V1, f_star, tasks=["paper"], optimizers=["bees", "tpe"],
                        budgets={"bees": 100, "tpe": 100})  # fmt: skip
    with pytest.raises(KeyError, match="wide"):
        sc.build_record(records, SUITE_V1, f_star, tasks=["wide"], optimizers=["bees"],
                        budgets={"bees": 100})  # fmt: skip


# ---------------------------------------------------------------------------- external methods

TOY = textwrap.dedent(
    """
    import numpy as np

    class RandomSearch:
        def __init__(self, bounds, seed):
            self.lo, self.hi = bounds[:, 0], bounds[:, 1]
            self.rng = np.random.default_rng(seed)

        def ask(self):
            return self.lo + self.rng.random((4, len(self.lo))) * (self.hi - self.lo)

        def tell(self, x, f):
            pass

    def minimize(fun, bounds, max_evals, seed):
        rng = np.random.default_rng(seed)
        while True:  # ignores its budget: the counter ends the run
            x = bounds[:, 0] + rng.random((3, len(bounds))) * (bounds[:, 1] - bounds[:, 0])
            fun(x)

    def one_arg(fun):
        return fun

    def lazy(fun, bounds, max_evals, seed):
        return bounds[:, 0]  # returns a point it never evaluated

    class Negative:
        def __init__(self, bounds, seed):
            self.d = len(bounds)

        def ask(self):
            return -np.ones((2, self.d))  # gains below 0: no task can score them

        def tell(self, x, f):
            pass

    NOT_CALLABLE = 3
    """
)


@pytest.fixture
def toy(tmp_path, monkeypatch):
    (tmp_path / "toyopt.py").write_text(TOY)
    monkeypatch.syspath_prepend(str(tmp_path))
    sys.modules.pop("toyopt", None)
    yield "toyopt"
    sys.modules.pop("toyopt", None)


def test_both_shapes_of_method_run_through_the_counter(toy):
    box = np.array([[-1.0, 1.0], [-2.0, 2.0]])
    fun = lambda x: (x**2).sum(axis=1)  # noqa: E731
    for name in ("RandomSearch", "minimize"):
        out = run_external(f"{toy}:{name}", fun, box, max_evals=10, seed=0)
        assert out.evaluations == 10 and out.history[-1][0] == 10  # cut exactly at the budget
        assert out.best_f == min(h[1] for h in out.history) == fun(out.best_x[None])[0]
    a = run_external(f"{toy}:RandomSearch", fun, box, max_evals=10, seed=0)
    assert a.best_f == run_external(f"{toy}:RandomSearch", fun, box, max_evals=10, seed=0).best_f


def test_a_method_that_evaluates_nothing_is_named_not_a_traceback(toy, tmp_path, capsys):
    """It crashed in the report (an IndexError on an empty history)."""
    box = np.array([[-1.0, 1.0], [-2.0, 2.0]])
    with pytest.raises(InvalidParameterError, match="made no evaluation"):
        run_external(f"{toy}:lazy", lambda x: (x**2).sum(axis=1), box, max_evals=10, seed=0)
    argv = ["--suite", "v1", "--optimizer", f"{toy}:lazy", "--tasks", "paper", "--seeds", "1",
            "--evals", "5", "--no-ray", "--workers", "1", "--out", str(tmp_path / "o")]  # fmt: skip
    assert league.main(argv) == 1
    err = capsys.readouterr().err
    assert "toyopt:lazy" in err and "made no evaluation" in err and "Traceback" not in err


def test_a_point_the_task_cannot_score_names_the_method_and_the_field(toy):
    with pytest.raises(InvalidParameterError, match=r"toyopt:Negative.*gains\[0\]\.k=-1"):
        run_external(f"{toy}:Negative", task_objective(get_task("paper"), threads=1),
                     get_task("paper").bounds, max_evals=4, seed=0)  # fmt: skip


@pytest.mark.parametrize(
    "spec, said",
    [
        ("no_such_module_xyz:f", "importable MODULE"),
        ("toyopt:missing", "a NAME defined in toyopt"),
        ("toyopt:one_arg", "minimize(fun, bounds, max_evals, seed)"),
        ("toyopt:NOT_CALLABLE", "ask() and tell(x, f)"),
        ("toyopt", "MODULE:NAME"),
    ],
)
def test_a_bad_method_is_a_usage_error_naming_the_flag(spec, said, toy, tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        league.main(["--suite", "v1", "--optimizer", spec, "--out", str(tmp_path / "o")])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "--optimizer" in err and said in err and "Traceback" not in err
    assert not (tmp_path / "o").exists()
    if spec != "toyopt":
        with pytest.raises(Exception, match="optimizer"):
            load_optimizer(spec)


@pytest.mark.parametrize(
    "argv, said",
    [
        (["--suite", "v9"], "suite"),
        (["--suite", "v1", "--tasks", "wide"], "--tasks"),
        (["--suite", "v1", "--evals", "0"], "--evals"),
        (["--suite", "v1", "--optimizers", "magic"], "--optimizers"),
        (["--optimizer", "toyopt:minimize"], "--optimizer goes with --suite"),
    ],
)
def test_bad_suite_flags_exit_2(argv, said, tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        league.main([*argv, "--out", str(tmp_path / "o")])
    assert exc.value.code == 2 and said in capsys.readouterr().err


def _published(tmp_path, evals=1000, seeds=3):
    """A tiny stand-in for the suite's published baselines on paper, and f* for paper."""
    base = ResultsFile(tmp_path / "baselines.jsonl")
    for i, opt in enumerate(SUITE_V1.optimizers):
        for s in range(seeds):
            # each run ends at X_STAR with what it scores there (the command checks it)
            history = [[1, 50.0], [5, 3.0 + i + s / 10], [evals, f_star()]]
            base.append(_run("paper", opt, s, evals, history, x=X_STAR))
    ref = {"suite": "v1", "suite_hash": suite_hash(SUITE_V1),
           "tasks": {"paper": {"f_star": f_star(), "x_star": list(X_STAR)}}}  # fmt: skip
    (tmp_path / "reference.json").write_text(json.dumps(ref))
    return base.path, tmp_path / "reference.json"


#: A stand-in for paper's x* (the scorecard rolls it out again: f* must be what it scores).
X_STAR = (0.4, 3.8, 0.15)


@functools.cache
def f_star() -> float:
    from envs import get_task
    from envs.tasks import task_objective

    return float(task_objective(get_task("paper"), np.array([X_STAR]), threads=1)[0])


def test_a_reference_that_no_longer_reproduces_is_refused(tmp_path):
    _, reference = _published(tmp_path)
    assert load_reference(SUITE_V1, reference, verify=["paper"]) == {"paper": f_star()}
    rec = json.loads(reference.read_text())
    rec["tasks"]["paper"]["f_star"] = f_star() * 1.01  # as if the task had changed since
    reference.write_text(json.dumps(rec))
    with pytest.raises(ReferenceMissingError, match="no longer reproduces"):
        load_reference(SUITE_V1, reference, verify=["paper"])


def test_a_toy_optimizer_gets_its_scorecard_in_one_run(toy, tmp_path):
    baselines, reference = _published(tmp_path)
    out = tmp_path / "out"
    argv = ["--suite", "v1", "--optimizer", f"{toy}:RandomSearch", "--tasks", "paper",
            "--seeds", "2", "--evals", "8", "--no-ray", "--out", str(out),
            "--baselines", str(baselines), "--reference", str(reference)]  # fmt: skip
    assert league.main(argv) == 0
    runs = list(ResultsFile(out / RESULTS_NAME).records())
    assert [(r["optimizer"], r["evals"], r["evaluations"]) for r in runs] == [
        (f"{toy}:RandomSearch", 8, 8)
    ] * 2  # only the method ran; the baselines were read
    record = json.loads((out / "scorecard.json").read_text())
    page = (out / "scorecard.md").read_text()
    assert page == sc.render(record)  # the page is its record's rendering
    assert record["optimizers"] == [*SUITE_V1.optimizers, f"{toy}:RandomSearch"]
    assert record["budgets"]["bees"] == 8 == record["budgets"][f"{toy}:RandomSearch"]
    # the baselines cut to the method's 8 evaluations: bees at 3.0 + s/10 over f*
    assert record["scores"]["paper"]["bees"] == pytest.approx(
        [3.0 / f_star(), 3.1 / f_star(), 3.2 / f_star()]
    )
    assert record["scores"]["paper"][f"{toy}:RandomSearch"] == pytest.approx(
        [r["best_f"] / f_star() for r in runs]
    )
    for said in ("A quick look", "2 seeds per (task, optimizer), not the suite's 15",
                 "8 evaluations per run, not the suite's 1000", "cut to their first 8",
                 "P(better than `bees`)", "ecdf.png", "profile.png"):  # fmt: skip
        assert said in page, said
    assert "no verdict at 2 seeds, fewer than 5" in page and "` beats `" not in page
    assert (out / "ecdf.png").stat().st_size > 5000 and (out / "profile.png").stat().st_size > 5000


def test_a_realistic_f_star_is_verified_to_its_cross_cpu_tolerance_not_to_1e_9(tmp_path):
    """A realistic arm's rollout is chaotic in libm's last bits (docs/reproducibility.md): its
    f* holds to the measured f_obj tolerance on another CPU, so verification allows that much
    and no more."""
    from experiments.studies.reproducibility import arm_of, tolerance

    name = "realistic@force_impedance"
    task = suite_tasks(SUITE_V1, [name])[name]
    x = [2000.0, 150.0, 0.5, 50.0]  # inside its box
    f = float(task_objective(task)(np.array([x]))[0])
    tol = tolerance("f_obj", arm_of(task.scenario))
    assert tol > 1e-6  # the encoders' arm: chaotic
    path = tmp_path / "reference.json"
    for factor, ok in ((1 + tol / 2, True), (1 + 3 * tol, False)):
        rec = {"suite": "v1", "suite_hash": suite_hash(SUITE_V1),
               "tasks": {name: {"f_star": f * factor, "x_star": x}}}  # fmt: skip
        path.write_text(json.dumps(rec))
        if ok:
            assert load_reference(SUITE_V1, path, verify=[name]) == {name: f * factor}
        else:
            with pytest.raises(ReferenceMissingError, match="no longer reproduces"):
                load_reference(SUITE_V1, path, verify=[name])


def test_baselines_that_no_longer_reproduce_are_refused_before_anything_runs(toy, tmp_path, capsys):
    baselines, reference = _published(tmp_path)
    lines = baselines.read_text().splitlines()
    moved = json.loads(lines[0])
    moved["best_f"] = moved["history"][-1][1] = f_star() * 1.01  # another code's number
    baselines.write_text("\n".join([json.dumps(moved), *lines[1:]]) + "\n")
    out = tmp_path / "out"
    argv = ["--suite", "v1", "--optimizer", f"{toy}:minimize", "--tasks", "paper", "--seeds",
            "1", "--evals", "3", "--no-ray", "--out", str(out), "--baselines", str(baselines),
            "--reference", str(reference)]  # fmt: skip
    assert league.main(argv) == 1
    err = capsys.readouterr().err
    assert "1 published baseline run(s) of paper no longer reproduce" in err
    assert not out.exists()


def test_the_scorecard_refuses_without_f_star_but_keeps_the_runs(toy, tmp_path, capsys):
    baselines, _ = _published(tmp_path)
    out = tmp_path / "out"
    argv = ["--suite", "v1", "--optimizer", f"{toy}:minimize", "--tasks", "paper", "--seeds",
            "1", "--evals", "3", "--no-ray", "--out", str(out), "--baselines", str(baselines),
            "--reference", str(tmp_path / "none.json")]  # fmt: skip
    assert league.main(argv) == 1
    assert "f* of suite v1 is unset" in capsys.readouterr().err
    assert len(list(ResultsFile(out / RESULTS_NAME).records())) == 1
    assert not (out / "scorecard.md").exists()
    argv_nobase = [*argv[:-4], "--baselines", str(tmp_path / "nothing.jsonl")]
    assert league.main(argv_nobase) == 1
    assert "no baselines record" in capsys.readouterr().err


def test_the_suite_s_own_runs_and_scorecard_on_a_tiny_budget(tmp_path):
    """The lead's command (--suite v1 alone), cut to one task, two optimizers, 2 seeds x 6."""
    _, reference = _published(tmp_path)
    out = tmp_path / "suite"
    argv = ["--suite", "v1", "--tasks", "paper", "--optimizers", "bees,random", "--seeds", "2",
            "--evals", "6", "--no-ray", "--out", str(out)]  # fmt: skip
    argv += ["--reference", str(reference)]
    assert league.main(argv) == 0
    runs = list(ResultsFile(out / RESULTS_NAME).records())
    assert sorted((r["optimizer"], r["seed"]) for r in runs) == [
        ("bees", 0), ("bees", 1), ("random", 0), ("random", 1)
    ]  # fmt: skip
    record = json.loads((out / "scorecard.json").read_text())
    assert (
        record["optimizers"] == ["bees", "random"] and "poi" in record["stats"]["paper"]["random"]
    )
    assert (out / "scorecard.md").read_text() == sc.render(record)
    assert record["scores"]["paper"]["random"] == pytest.approx(
        [r["best_f"] / f_star() for r in runs if r["optimizer"] == "random"]
    )


def test_the_reference_command_writes_f_star_from_its_own_runs(tmp_path, monkeypatch):
    from experiments.league import suite as suite_mod

    tiny = dataclasses.replace(
        SUITE_V1, tasks=(SUITE_V1.task("paper"),), budget=2, reference_factor=2
    )
    monkeypatch.setitem(suite_mod.SUITES, "v1", tiny)
    record = tmp_path / "reference.json"
    argv = ["reference", "--runs", str(tmp_path / "runs"), "--record", str(record), "--no-ray"]
    assert suite_mod.main(argv) == 0
    runs = list(ResultsFile(tmp_path / "runs" / RESULTS_NAME).records())
    assert {(r["optimizer"], r["seed"], r["evals"]) for r in runs} == {
        (o, s, 4) for o in tiny.reference_optimizers for s in tiny.reference_seeds
    }
    assert load_reference(tiny, record) == {"paper": min(r["best_f"] for r in runs)}
    assert json.loads(record.read_text())["procedure"].startswith("f* of a task is the best")
    # --record-only rewrites the record from the runs there and runs nothing (no lock taken)
    record.unlink()
    before = (tmp_path / "runs" / RESULTS_NAME).read_text()
    assert suite_mod.main([*argv, "--record-only"]) == 0
    assert load_reference(tiny, record) == {"paper": min(r["best_f"] for r in runs)}
    assert (tmp_path / "runs" / RESULTS_NAME).read_text() == before
    with pytest.raises(SystemExit) as err:  # no runs there: a usage error
        suite_mod.main(["reference", "--runs", str(tmp_path / "none"), "--record",
                        str(record), "--record-only"])  # fmt: skip
    assert err.value.code == 2


def test_the_published_reference_is_its_runs_and_its_f_star_still_comes_out():
    """docs/suite_v1/reference.json: f* of every task whose reference runs are all in (the
    others pending), from docs/suite_v1/reference/results.jsonl, each x_star rolled out again
    to its task's cross-CPU tolerance."""
    from pathlib import Path

    home = Path(__file__).resolve().parents[1] / "docs" / "suite_v1"
    published = json.loads((home / "reference.json").read_text())
    runs = list(ResultsFile(home / "reference" / "results.jsonl").records())
    again = reference_record(SUITE_V1, runs, partial=True)
    assert again["tasks"] == published["tasks"]
    assert again["pending"] == published.get("pending", {})
    assert again["procedure"] == published["procedure"]
    done = list(published["tasks"])
    assert done, "no task has its f* yet"
    for task in published["tasks"].values():  # evaluations used: up to the budget (DE's tol)
        assert all(0 < r["evaluations"] <= r["evals"] for r in task["runs"]), task["runs"]
    f_star = load_reference(SUITE_V1, home / "reference.json", verify=done)
    assert set(f_star) == set(done)


def _close(a: object, b: object, rel: float = 1e-9) -> bool:
    """Two JSON values equal, floats to ``rel`` (a bootstrap's sums in another numpy build)."""
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_close(a[k], b[k], rel) for k in a)
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_close(x, y, rel) for x, y in zip(a, b, strict=True))
    if isinstance(a, float) and isinstance(b, float):
        return a == pytest.approx(b, rel=rel)
    return a == b


def test_the_published_scorecard_is_its_runs_and_the_page_its_record():
    """docs/suite_v1/scorecard.*: rebuilt from the published runs and f* (no rollout), with the
    record's own tasks, optimizers, budgets and quick-look sentences, it is the record; the page
    is its rendering, and it covers the whole suite."""
    from pathlib import Path

    home = Path(__file__).resolve().parents[1] / "docs" / "suite_v1"
    published = json.loads((home / "scorecard.json").read_text())
    assert (home / "scorecard.md").read_text() == sc.render(published)
    runs = list(ResultsFile(home / RESULTS_NAME).records())
    f_star = load_reference(SUITE_V1, home / "reference.json")
    again = sc.build_record(runs, SUITE_V1, f_star, tasks=published["tasks"],
                            optimizers=published["optimizers"], budgets=published["budgets"],
                            quick_look=published["quick_look"],
                            command=published["command"])  # fmt: skip
    assert _close(json.loads(json.dumps(sc.strict(again))), published)
    assert published["optimizers"] == list(SUITE_V1.optimizers)
    assert all(row["seeds"] == SUITE_V1.seeds for row in published["stats"]["all tasks"].values())
    # The whole suite is published (the README says so): every task, no quick-look banner.
    assert published["tasks"] == list(SUITE_V1.task_names)
    assert not published["quick_look"] and "A quick look" not in sc.render(published)
