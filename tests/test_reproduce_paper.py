"""The main job end to end (--quick), its outputs, resume after an interruption, bad flags."""

import json
import subprocess
import sys

import matplotlib.image as mpimg
import numpy as np
import pytest

from controllers import paper
from envs import simulate
from experiments.paper import reproduce as reproduce_paper
from experiments.paper.figures import FIGURES
from tests.fs_helpers import BAD_OUT_CASES, bad_out, run_installed, sigint_as_a_terminal_sends_it

KEYS = (
    "initial",
    "best",
    "reduction",
    "evaluations",
    "cycles",
    "seed",
    "history",
    "force_band_N",
    "max_position_error_m",
    "contact_time_s",
    "wall_time_s",
    "scenario",
    "versions",
    "paper",
    "ablation",
    "reference_check",
)


def test_results_have_the_keys_and_sane_values(quick):
    _, r = quick
    for key in KEYS:
        assert key in r, key
    assert not r["partial"]
    assert 0 < r["best"]["f_obj"] <= r["initial"]["f_obj"]
    assert r["evaluations"] <= reproduce_paper.QUICK["evals"]
    assert r["reduction"] == pytest.approx(1 - r["best"]["f_obj"] / r["initial"]["f_obj"])
    hist = np.array(r["history"])
    assert np.all(np.diff(hist[:, 1]) <= 0) and hist[-1, 0] == r["evaluations"]
    assert hist[-1, 1] == r["best"]["f_obj"]
    assert r["reference_check"]["relative_difference"] < 1e-9
    lo, hi = r["force_band_N"]
    assert 40 < lo <= hi < 60
    assert r["initial"]["f_obj"] == pytest.approx(3.558, rel=0.01)  # the published baseline
    assert [row["feedforward"] for row in r["ablation"]] == [
        "gravity",
        "bias",
        "computed_torque",
        "desired",
    ]
    # The paper's optimum is rolled out in our scenario (not copied from Table 2): the report's
    # "x times the initial gains'" is this f_obj over the initial one.
    po = r["paper_optimum_in_our_scenario"]
    assert [po[g] for g in "kbi"] == paper.PAPER_OPTIMUM.as_array().tolist()
    assert po["f_obj"] == pytest.approx(simulate(paper.PAPER_OPTIMUM).f_obj, rel=1e-9)
    assert po["f_obj"] != pytest.approx(paper.F_OBJ_OPTIMUM, rel=0.01)
    assert r["versions"]["mujoco"].startswith("4.")


def test_every_figure_is_a_non_blank_png_named_in_the_report(quick):
    out, _ = quick
    report = (out / "report.md").read_text()
    for name in FIGURES.values():
        img = mpimg.imread(out / name)
        assert img.ndim == 3 and img.shape[0] > 100 and img.shape[1] > 100
        assert img[..., :3].std() > 0.05, f"{name} looks blank"
        assert f"]({name})" in report


def test_checkpoint_has_a_line_per_cycle(quick):
    out, r = quick
    lines = (out / "checkpoint.jsonl").read_text().splitlines()
    assert "header" in json.loads(lines[0])
    assert len(lines) - 1 == r["cycles"] + 1  # the initial population, then every cycle


@pytest.mark.slow  # runs of the main job
def test_resume_gives_exactly_the_uninterrupted_result(tmp_path):
    common = [
        "--evals",
        "138",
        "--ablation-evals",
        "0",
        "--wide-evals",
        "0",
        "--no-video",
        "--seed",
        "3",
    ]
    whole, cut = tmp_path / "whole", tmp_path / "cut"
    assert reproduce_paper.main([*common, "--out", str(whole)]) == 0
    assert reproduce_paper.main([*common, "--out", str(cut), "--stop-after", "2"]) == 130
    partial = json.loads((cut / "results.json").read_text())
    assert partial["partial"] and partial["evaluations"] < 138
    assert "PARTIAL" in (cut / "report.md").read_text()
    assert reproduce_paper.main([*common, "--out", str(cut), "--resume"]) == 0
    a = json.loads((whole / "results.json").read_text())
    b = json.loads((cut / "results.json").read_text())
    for key in ("best", "evaluations", "cycles", "history", "force_band_N"):
        assert a[key] == b[key], key


@pytest.mark.slow  # runs of the main job
def test_resume_refuses_other_settings(tmp_path):
    out = tmp_path / "r"
    args = [
        "--evals",
        "42",
        "--ablation-evals",
        "0",
        "--wide-evals",
        "0",
        "--no-video",
        "--out",
        str(out),
    ]
    assert reproduce_paper.main(args) == 0
    with pytest.raises(SystemExit, match="checkpoint was made with"):
        reproduce_paper.main([*args[:-2], "--seed", "9", "--out", str(out), "--resume"])


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--evals", "3"], "--evals"),
        (["--threads", "0"], "--threads"),
        (["--feedforward", "magic"], "--feedforward"),
        (["--seed", "-1"], "--seed"),
        (["--ablation-evals", "5"], "--ablation-evals"),
        (["--resume", "--out", "/nonexistent/nowhere"], "--resume"),
        (["--evals", "many"], "--evals"),
        (["--task", "nowhere"], "paper, wide, realistic"),
        (
            ["--task", "realistic@admittance"],
            "another law's tuning is python -m experiments.league",
        ),
        (["--wide-evals", "4"], "--wide-evals"),
    ],
)
def test_bad_flags_exit_non_zero_with_a_message(flags, message):
    proc = subprocess.run(
        [sys.executable, "-m", "experiments.reproduce_paper", *flags],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2
    assert message in proc.stderr


def test_help_explains_every_flag():
    proc = subprocess.run(
        [sys.executable, "-m", "experiments.reproduce_paper", "--help"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0
    for flag in (
        "--quick",
        "--evals",
        "--seed",
        "--threads",
        "--out",
        "--feedforward",
        "--no-video",
        "--resume",
        "--stop-after",
        "--ablation-evals",
        "--task",
        "--wide-evals",
    ):
        assert flag in proc.stdout


@pytest.mark.slow  # runs of the main job
def test_ctrl_c_writes_partial_results_and_exits_cleanly(tmp_path):
    """A real SIGINT mid-run: partial results.json and report, exit status 130, no traceback."""
    import os
    import signal
    import time

    out = tmp_path / "interrupted"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "experiments.reproduce_paper",
            "--evals",
            "5000",
            "--ablation-evals",
            "0",
            "--no-video",
            "--out",
            str(out),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=os.environ.copy(),
        preexec_fn=sigint_as_a_terminal_sends_it,
    )
    ckpt = out / "checkpoint.jsonl"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        if ckpt.exists() and len(ckpt.read_text().splitlines()) >= 3:
            break
        time.sleep(0.2)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    r = json.loads((out / "results.json").read_text())
    assert r["partial"] and 0 < r["evaluations"] < 5000
    assert "PARTIAL" in (out / "report.md").read_text()


@pytest.mark.parametrize("case", BAD_OUT_CASES)
def test_a_bad_out_is_a_usage_error_before_the_baseline_runs(case, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(reproduce_paper, "_rollout", lambda *a: pytest.fail("a rollout ran"))
    out, guard = bad_out(case, tmp_path)
    before = sorted(p.name for p in tmp_path.iterdir())  # FILE or ro: what the case made
    with guard, pytest.raises(SystemExit) as exc:
        reproduce_paper.main(["--evals", "42", "--no-video", "--out", str(out)])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "--out" in err and "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == before
    if case == "read-only":
        assert list(out.iterdir()) == []


def test_an_install_without_docs_says_the_reading_study_is_absent(quick, tmp_path):
    """A wheel ships no docs/: the summary and the report say the record is absent."""
    import copy
    import os

    from experiments.paper import report
    from tests.fs_helpers import install_packages

    site = install_packages(tmp_path / "site-packages")
    code = (
        "import json; from experiments.paper import reproduce as r\n"
        "print(json.dumps([r.__file__, r.reading_study_summary()]))"
    )
    where, summary = json.loads(run_installed(code, site, tmp_path, dict(os.environ)))
    assert where.startswith(str(site))
    assert summary["absent"] is True and summary["file"] == "docs/reading_study/readings.jsonl"
    _, results = quick
    assert "absent" not in results["reading_study"]  # the checkout has the record
    path = tmp_path / "report.md"
    report.write(path, {**copy.deepcopy(results), "reading_study": summary})
    text = path.read_text()
    assert "docs/reading_study/readings.jsonl` is absent from this install" in text
    assert "python -m experiments.studies.reading_study" in text
