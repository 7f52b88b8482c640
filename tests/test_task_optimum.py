"""experiments.studies.task_optimum: an optimum's done-when numbers, a tiny search, its flags."""

import json
import subprocess
import sys

import pytest

from envs import get_task, simulate
from experiments.studies import task_optimum


def test_check_optimum_numbers_are_the_rollouts():
    out = task_optimum.check_optimum("paper", [15.0, 0.25, 5.0])
    assert out["bound_margin"] == pytest.approx({"k": 0.5, "b": 0.05, "i": 0.0})
    tr = simulate((15.0, 0.25, 5.0))
    assert out["f_obj"] == pytest.approx(tr.f_obj, rel=1e-9)
    assert out["max_path_error_m"] == pytest.approx(tr.max_position_error(), rel=1e-9)
    assert out["force_band_N"] == pytest.approx(list(tr.force_band()), rel=1e-9)
    half = simulate((15.0, 0.25, 5.0), tr.scenario.replace(timestep=5e-4)).f_obj
    assert out["dt_change"] == pytest.approx(abs(half - tr.f_obj) / tr.f_obj, rel=1e-6)


def test_a_tiny_search_stays_in_the_box_and_writes_its_record(tmp_path):
    assert task_optimum.main(["--task", "paper", "--evals", "12", "--out", str(tmp_path)]) == 0
    out = json.loads((tmp_path / "optimum_paper.json").read_text())
    assert out["evaluations"] <= 12
    for x, (lo, hi) in zip(out["gains"], get_task("paper").bounds, strict=True):
        assert lo <= x <= hi


@pytest.mark.parametrize("args", [["--task", "nope"], ["--task", "wide", "--evals", "0"]])
def test_bad_flags_exit_2(args):
    out = subprocess.run(
        [sys.executable, "-m", "experiments.studies.task_optimum", *args],
        capture_output=True,
        text=True,
    )
    assert out.returncode == 2 and "error" in out.stderr
