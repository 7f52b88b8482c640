"""experiments.studies.controllers: rows from real tuning, resume, the page from the record."""

import json

import pytest

from envs import evaluate
from experiments.studies import controllers as cs


def test_quick_study_writes_rows_resumes_and_pages(tmp_path):
    out = tmp_path / "controllers"
    argv = ["--quick", "--evals", "12", "--out", str(out), "--tasks", "wide"]
    assert cs.main([*argv, "--laws", "impedance,force_impedance"]) == 0
    rows = [json.loads(x) for x in (out / "results.jsonl").read_text().splitlines()]
    assert [(r["task"], r["law"], r["dim"]) for r in rows] == [
        ("wide", "impedance", 3),
        ("wide", "force_impedance", 4),
    ]
    for r in rows:
        assert r["evaluations"] <= 12 and r["nominal"]["f_obj"] == pytest.approx(
            r["tuned_f_obj"], rel=1e-12
        )
    page = (tmp_path / "controllers.md").read_text()
    assert "| wide | `force_impedance` | 4 | 12 |" in page
    # a rerun skips finished rows: the record is unchanged
    before = (out / "results.jsonl").read_text()
    assert cs.main([*argv, "--laws", "impedance"]) == 0
    assert (out / "results.jsonl").read_text() == before


def test_meets_uses_each_walls_own_target():
    fig = {"diverged": False, "fn_band": [69.5, 70.4], "max_path_error_m": 0.004, "force": 70.0}
    assert cs.meets(fig)
    assert not cs.meets(fig | {"force": 50.0})
    assert not cs.meets(fig | {"max_path_error_m": 0.006})


@pytest.mark.parametrize(
    "bad",
    [["--tasks", "paper"], ["--laws", "magic"], ["--evals", "0"], ["--band-record", "/nope.json"]],
)
def test_bad_flags_are_usage_errors(bad, tmp_path):
    with pytest.raises(SystemExit) as err:
        cs.main([*bad, "--out", str(tmp_path / "x")])
    assert err.value.code == 2


def test_the_published_page_is_its_record():
    from pathlib import Path

    docs = Path(__file__).resolve().parents[1] / "docs"
    rows = cs.read_rows(docs / "controllers" / "results.jsonl")
    assert {(r["task"], r["law"]) for r in rows} == {
        (t, x) for t in cs.TASK_NAMES for x in cs.STUDY_LAWS
    }
    order = {
        (t, x): i for i, (t, x) in enumerate((t, x) for t in cs.TASK_NAMES for x in cs.STUDY_LAWS)
    }
    rows.sort(key=lambda r: order[(r["task"], r["law"])])
    command = "python -m experiments.studies.controllers --evals 3000"
    band = cs.read_band(docs / "band_search" / "band_search.json")
    assert band is not None, "the verdict answers from the band search's record"
    assert cs.page(rows, command, band) == (docs / "controllers.md").read_text()
    assert "\n".join(band["verdict"]) in (docs / "controllers.md").read_text()


def test_a_published_optimum_reproduces_on_today_s_physics():
    """Every row on today's physics (wide and realistic) reproduces to its arm's measured
    cross-CPU tolerance (docs/reproducibility.md); the contact of issue 27 is what moved the
    realistic optima: on the earlier contact the paper's law scores >10 % differently."""
    from pathlib import Path

    import numpy as np

    from envs import get_task, task_objective
    from experiments.studies.friction import EARLIER_CONTACT
    from experiments.studies.reproducibility import arm_of, tolerance

    docs = Path(__file__).resolve().parents[1] / "docs"
    rows = [r for r in cs.read_rows(docs / "controllers" / "results.jsonl") if not cs.stale(r)]
    fresh = [r for r in rows if r["task"] in ("wide", "realistic")]
    assert {"wide", "realistic"} <= {r["task"] for r in fresh}
    for row in fresh:
        task = get_task(f"{row['task']}@{row['law']}")
        f = task_objective(task, np.array([row["params"]]))[0]
        rel = tolerance("f_obj", arm_of(task.scenario))
        assert f == pytest.approx(row["tuned_f_obj"], rel=rel), (row["task"], row["law"])
    row = next(r for r in fresh if (r["task"], r["law"]) == ("realistic", "impedance"))
    task = get_task("realistic@impedance")
    old = task.scenario.replace(**EARLIER_CONTACT)
    f_then = evaluate(np.array([row["params"]]), old, controller=task.controller, seed=0)[0]
    assert abs(f_then / row["tuned_f_obj"] - 1) > 0.1, f_then
