"""report.md states what results.json measured: its numbers, and each branch from the data."""

import copy
import json
from pathlib import Path

import pytest

from experiments.paper import report
from experiments.paper import reproduce as reproduce_paper
from experiments.studies import reading_study

ROOT = Path(__file__).resolve().parents[1]


def _write(tmp_path, r: dict) -> str:
    path = tmp_path / "report.md"
    report.write(path, r)
    return path.read_text()


def test_the_numbers_are_the_run_s(quick, tmp_path):
    _, r = quick
    text = _write(tmp_path, r)
    best, initial = r["best"], r["initial"]
    assert f"| f_obj | {initial['f_obj']:.4f} | {best['f_obj']:.4f} |" in text
    assert f"fell {r['reduction'] * 100:.1f} % from {initial['f_obj']:.4f}" in text
    lo, hi = r["force_band_N"]
    assert f"Fn stays within {lo:.2f} - {hi:.2f} N with the optimised gains" in text
    assert f"{r['max_position_error_m'] * 1e3:.1f} mm" in text
    po = r["paper_optimum_in_our_scenario"]["f_obj"]
    assert f"{po / initial['f_obj']:.3f} times the initial gains'" in text
    for row in r["ablation"]:
        assert f"| `{row['feedforward']}` | {row['initial_f_obj']:.5g} |" in text


def test_a_changed_run_changes_the_report(quick, tmp_path):
    _, r = quick
    other = copy.deepcopy(r)
    other["best"]["f_obj"] = r["best"]["f_obj"] / 2
    other["reduction"] = 1 - other["best"]["f_obj"] / r["initial"]["f_obj"]
    assert _write(tmp_path, other) != _write(tmp_path, r)
    assert f"{other['best']['f_obj']:.4f}" in _write(tmp_path, other)


@pytest.mark.parametrize(
    ("gains", "expected", "absent"),
    [
        ({"k": 15.0, "b": 2.5, "i": 2.0}, "The optimum is interior", "sits on the search box"),
        ({"k": 0.3, "b": 2.5, "i": 2.0}, "k = 0.3 at its lower bound", "optimum is interior"),
        ({"k": 15.0, "b": 4.9, "i": 0.01}, "b = 4.9 at its upper bound", "optimum is interior"),
    ],
)
def test_where_the_optimum_lies_follows_the_gains(quick, tmp_path, gains, expected, absent):
    _, r = quick
    other = copy.deepcopy(r)
    other["best"].update(gains)
    text = _write(tmp_path, other)
    assert expected in text and absent not in text
    if gains["i"] == 0.01:
        assert "i = 0.01 at its lower bound" in text


@pytest.mark.parametrize(
    ("band", "verdict"),
    [([49.6, 50.5], "**inside the paper's band**"), ([49.0, 50.5], "by 0.50 N below")],
)
def test_band_verdict_follows_the_band(quick, tmp_path, band, verdict):
    _, r = quick
    other = copy.deepcopy(r)
    other["force_band_N"] = band
    assert verdict in _write(tmp_path, other)


@pytest.mark.parametrize(
    ("error", "phrase"), [(0.003, "within 3.0 mm of the path"), (0.2, "up to 200.0 mm off")]
)
def test_tracking_sentence_follows_the_error(quick, tmp_path, error, phrase):
    _, r = quick
    other = copy.deepcopy(r)
    other["max_position_error_m"] = error
    assert phrase in _write(tmp_path, other)


def test_no_canned_conclusion_left(quick, tmp_path):
    text = _write(tmp_path, quick[1])
    for canned in ("whatever they are", "opposite corner", "needs a cost that rises"):
        assert canned not in text
    other = copy.deepcopy(quick[1])
    other["paper"]["initial"]["f_obj"] = 12.5  # the paper's numbers come from results.json too
    assert "from 12.500" in _write(tmp_path, other) and "from 12.500" not in text


def test_the_wide_comparison_is_the_run_s(quick, tmp_path):
    _, r = quick
    wide = r["wide"]
    text = _write(tmp_path, r)
    assert f"{wide['evaluations']} evaluations) finds ({wide['best']['k']:.4g}," in text
    assert f"largest path error {wide['max_position_error_m'] * 1e3:.2f} mm" in text
    assert "the `wide` task" not in _write(tmp_path, {**r, "wide": None})


def _readings(path, mujoco_ratios, twin_exact):
    """A reading-study file: its header, MuJoCo readings with f(initial) = 10 and the given
    ratios, one twin wall (sampled ratio 0.1, exact ``twin_exact``), and a line cut by a kill."""
    lines = [json.dumps({"header": {"quick": True, "bees_evals": 5, "seed": 0}})]
    for j, ratio in enumerate(mujoco_ratios):
        lines.append(json.dumps({"name": f"r{j}", "axis": "geometry", "f_initial": 10.0,
                                 "f_optimum": 10.0 * ratio}))  # fmt: skip
    twin = {"name": "twin", "axis": "twin", "f_initial": 10.0, "f_optimum": 1.0}
    lines.append(json.dumps(twin | {"f_initial_exact": 10.0, "f_optimum_exact": 10.0 * twin_exact}))
    path.write_text("\n".join(lines) + '\n{"name": "cut')
    return path


@pytest.mark.parametrize(
    ("ratios", "word"), [((0.995, 4.8, 1.2), "reached by none of them"), ((0.3, 2.0), "reached.")]
)
def test_the_reading_study_is_cited_with_its_numbers(quick, tmp_path, ratios, word):
    """reading_study_summary reads a study's records; the report cites what it found."""
    study = reproduce_paper.reading_study_summary(_readings(tmp_path / "r.jsonl", ratios, 1.05))
    assert study["command"] == "python -m experiments.studies.reading_study"
    assert study["readings"] == len(ratios)  # the twin and the torn line are not readings
    assert study["ratio_range"] == {
        "mujoco": [pytest.approx(min(ratios)), pytest.approx(max(ratios))],
        "twin_exact": [pytest.approx(1.05)] * 2,
    }
    assert study["reached"] == (min(ratios) <= reading_study.PAPER_RATIO)
    text = _write(tmp_path, {**quick[1], "reading_study": study})
    assert f"{min(ratios):.3f} - {max(ratios):.3f}" in text and word in text
    assert "1.050 - 1.050 in its analytic twin" in text


def test_the_published_run_cites_the_published_reading_study():
    """docs/results/results.json holds what reading_study_summary finds in the published
    study's records today (a rerun study without a rerun main job would differ)."""
    published = json.loads((ROOT / "docs" / "results" / "results.json").read_text())
    assert published["reading_study"] == reproduce_paper.reading_study_summary()
    absent = reproduce_paper.reading_study_summary(ROOT / "no-such-file.jsonl")
    assert absent["absent"] is True and "readings" not in absent  # said absent, not made up


def test_the_contact_metrics_table_is_the_run_s(quick, tmp_path):
    _, r = quick
    cm = r["contact_metrics"]
    text = _write(tmp_path, r)
    assert "## Contact quality" in text
    for key, label, scale, fmt in report.METRIC_ROWS:
        cells = [report._metric(cm[name], key, scale, fmt) for name in ("initial", "best")]
        assert f"| {label} | {cells[0]} | {cells[1]} |" in text
    best = cm["best"]
    assert f"| {best['peak_force_N']:.2f} |" in text.split("peak Fn at touch-down [N]")[1][:40]
    other = copy.deepcopy(r)
    other["contact_metrics"]["best"]["loss_count"] = best["loss_count"] + 7
    assert f"| {best['loss_count'] + 7} |" in _write(tmp_path, other)
    other["contact_metrics"]["best"]["settling_time_s"] = None  # never entered the band
    assert "| time to enter the force band for good [s] |" in _write(tmp_path, other)
    assert "never |" in _write(tmp_path, other).split("force band for good [s]")[1][:40]
