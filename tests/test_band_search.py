"""experiments.studies.band_search: the criterion, its batch order, the command on a tiny budget."""

from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np
import pytest

from experiments.studies import band_search as bs


def _rec(lo, hi, path, diverged=False, t1=5.0):
    return SimpleNamespace(diverged=diverged, t1=t1, f_obj=1.0, force_band=lambda: (lo, hi),
                           max_position_error=lambda: path)  # fmt: skip


def test_c_is_at_most_one_exactly_when_band_and_tracking_both_hold():
    recs = [
        _rec(49.2, 50.9, 0.004),  # meets both: c = max(0.9, 0.8)
        _rec(49.2, 50.9, 0.006),  # tracks 6 mm: c = 1.2
        _rec(48.5, 50.2, 0.001),  # 1.5 N under: c = 1.5
        _rec(49.0, 51.0, 0.005),  # on both edges: c = 1
        _rec(50, 50, 0.0, diverged=True),
        _rec(50, 50, 0.0, t1=None),  # never touched
    ]
    c = bs.criterion(recs, 50.0)
    np.testing.assert_allclose(c[:4], [0.9, 1.2, 1.5, 1.0])
    assert np.isinf(c[4:]).all()


def test_a_batch_scores_each_candidate_at_its_own_row():
    task = bs.band_tasks(["impedance"])["realistic@impedance"]
    x = np.array([[300.0, 20.0, 0.0], [2000.0, 120.0, 10.0], [700.0, 40.0, 5.0]])
    batch = task.objective(x, threads=1)
    alone = [task.objective(row[None], threads=1)[0] for row in x]
    np.testing.assert_array_equal(batch, alone)
    assert len(set(batch.tolist())) == 3


def test_a_moved_physics_changes_only_what_it_names():
    task = bs.band_tasks(["impedance"])["realistic@impedance"]
    base = task.scenario
    half = bs.moved(base, "dt/2")
    assert half.timestep == base.timestep / 2 and half.solref == base.solref
    stiff = bs.moved(base, "solref timeconst x0.5 (stiffer)")
    assert stiff.solref == (base.solref[0] / 2, base.solref[1]) and stiff.timestep == base.timestep
    assert bs.moved(base, "solref dampratio 1.5").solref == (base.solref[0], 1.5)
    # the best point is scored again on each move: a real rollout there, not the nominal one
    x = np.array([[2000.0, 120.0, 10.0]])
    nominal = task.objective(x, threads=1)[0]
    c = [bs.criterion(task.records(x, 1, bs.moved(base, m)), base.force)[0]
         for m in bs.PHYSICS_MOVES]  # fmt: skip
    assert len(set([nominal, *c])) == len(bs.PHYSICS_MOVES) + 1


def test_the_verdict_names_a_point_that_fails_under_a_move():
    law = {"meets": True, "holds_moved": False, "best_c_moved": {"dt/2": 0.9, "soft": 1.3}}
    other = {"meets": False, "holds_moved": False, "best_c_moved": {"dt/2": 2.0, "soft": 2.0}}
    record = {"laws": {"a": law, "b": other}, "physics_moves": ["dt/2", "soft"], "evals": 10,
              "optimizers": ["bees"], "seeds": 5}  # fmt: skip
    text = "\n".join(bs.verdict(record))
    assert "Can meet the band within the tracking: `a`" in text
    assert "seeds: `b`" in text
    assert "`a` (soft: c = 1.3)" in text
    law["holds_moved"] = True
    assert "every one still holds c <= 1" in "\n".join(bs.verdict(record))


def test_the_command_on_a_tiny_budget_writes_the_page_from_its_record(tmp_path):
    argv = ["--laws", "impedance", "--optimizers", "random", "--seeds", "2", "--evals", "3",
            "--no-ray", "--out", str(tmp_path)]  # fmt: skip
    assert bs.main(argv) == 0
    record = json.loads((tmp_path / "band_search.json").read_text())
    page = (tmp_path / "band_search.md").read_text()
    assert page == bs.render(record)
    law = record["laws"]["impedance"]
    assert len(law["runs"]) == 2 and law["best"]["c"] == min(r["c"] for r in law["runs"])
    assert law["meets"] == (law["best"]["c"] <= 1)
    assert set(law["best_c_moved"]) == set(bs.PHYSICS_MOVES)
    assert ("Can meet the band within the tracking: none" in page) != law["meets"]
    # --page rewrites the record from the same runs, running nothing
    assert bs.main([*argv, "--page"]) == 0
    assert (tmp_path / "band_search.md").read_text() == page


@pytest.mark.parametrize(
    "argv, said",
    [
        (["--laws", "magic"], "--laws"),
        (["--optimizers", "nope"], "--optimizers"),
        (["--seeds", "0"], "--seeds"),
    ],
)
def test_bad_flags_exit_2(argv, said, tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        bs.main([*argv, "--out", str(tmp_path)])
    assert exc.value.code == 2 and said in capsys.readouterr().err


def test_the_published_record_is_its_runs_and_the_page_its_record():
    """docs/band_search: the record recomputed from its 60 runs (each law's best point rolled
    out again, nominal and moved) is the published one, to realistic's measured cross-CPU
    tolerances (docs/reproducibility.md; exact on the machine that wrote it), and the page is
    its rendering."""
    from pathlib import Path

    from envs import get_task
    from experiments.league.results import RESULTS_NAME, ResultsFile
    from experiments.studies.reproducibility import arm_of, tolerance

    home = Path(__file__).resolve().parents[1] / "docs" / "band_search"
    published = json.loads((home / "band_search.json").read_text())
    assert (home / "band_search.md").read_text() == bs.render(published)
    assert published["seeds"] >= 5 and published["physics_moves"] == list(bs.PHYSICS_MOVES)
    runs = list(ResultsFile(home / RESULTS_NAME).records())
    again = bs.band_record(runs, list(published["laws"]), published["optimizers"],
                           published["seeds"], published["evals"],
                           command=published["command"])  # fmt: skip
    arm = arm_of(get_task("realistic").scenario)
    band_tol = tolerance("force_band_N", arm)
    path_rel = tolerance("max_path_error_m", arm)
    for law, old in published["laws"].items():
        new = again["laws"][law]
        # the runs, their best c and what follows from them come from results.jsonl: exact
        assert [r["c"] for r in new["runs"]] == [r["c"] for r in old["runs"]]
        assert (new["meets"], new["runs_meeting"]) == (old["meets"], old["runs_meeting"])
        # one rollout of the best point, nominal and moved: chaotic on realistic's encoders
        lo, hi = new["best"]["fn_band"]
        assert lo == pytest.approx(old["best"]["fn_band"][0], abs=band_tol)
        assert hi == pytest.approx(old["best"]["fn_band"][1], abs=band_tol)
        assert new["best"]["max_path_error_m"] == pytest.approx(
            old["best"]["max_path_error_m"], rel=path_rel
        )
        for move, c in old["best_c_moved"].items():
            c_tol = band_tol / bs.BAND_HALF_WIDTH + path_rel * c
            assert new["best_c_moved"][move] == pytest.approx(c, abs=c_tol), (law, move)
        assert new["holds_moved"] == all(c <= 1 for c in new["best_c_moved"].values())
