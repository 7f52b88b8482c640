"""The reading study: its t1 / force-target objectives, batching, checkpoint, CLI and verdicts."""

import json

import numpy as np
import pytest

import experiments.studies.reading_study as rs
from envs import Scenario, evaluate, simulate
from envs.objective import integrand

SHORT = {"t_contact": 1.5, "t_push": 0.5, "t_slide": 1.0}


def test_plain_reading_is_evaluates_objective():
    s = Scenario(**SHORT)
    gains = np.array([[25.0, 3.0, 0.0], [30.0, 5.0, 1.0]])
    f, records = evaluate(gains, s, threads=1, records=2)
    for rec in records:
        value = rs.reading_objective(rec.x, rec.fn, rec.t1, s, "detected", "ramp")
        assert value == pytest.approx(rec.f_obj, rel=1e-12)
    assert sorted(f) == pytest.approx(sorted(r.f_obj for r in records))


def test_scheduled_t1_and_flat_target_by_hand():
    s = Scenario(**SHORT)
    tr = simulate((25.0, 3.0, 0.0), s)
    dt, k5 = s.timestep, round(s.t_contact / s.timestep)
    assert tr.t1 < s.t_contact  # the tip touches early: the two readings of t1 differ
    pos, force = integrand(tr.x_d[k5:], tr.x[k5:], tr.fn[k5:], tr.f_d[k5:])
    scheduled = rs.reading_objective(tr.x, tr.fn, tr.t1, s, "scheduled", "ramp")
    assert scheduled == pytest.approx(dt * (pos.sum() + force.sum()), rel=1e-12)
    k1 = round(tr.t1 / dt)
    pos, force = integrand(tr.x_d[k1:], tr.x[k1:], tr.fn[k1:], np.full(s.n_steps - k1, 50.0))
    flat = rs.reading_objective(tr.x, tr.fn, tr.t1, s, "detected", "flat")
    assert flat == pytest.approx(dt * (pos.sum() + force.sum()), rel=1e-12)
    assert flat > tr.f_obj  # the ramp's 0 -> 50 N is now counted as error
    assert rs.reading_objective(tr.x, tr.fn, None, s, "detected", "ramp") == np.inf


def test_batched_reading_keeps_row_order_and_duplicates():
    reading = rs.Reading("t", "t1 and force target", dict(SHORT), t1="scheduled", target="flat")
    fun = rs.mujoco_objective(reading, threads=1)
    gains = np.array([[30.0, 5.0, 0.0], [25.0, 3.0, 0.0], [30.0, 5.0, 0.0]])
    out = fun(gains)
    s = reading.scenario()
    for j in (0, 1):
        tr = simulate(gains[j], s)
        assert out[j] == pytest.approx(
            rs.reading_objective(tr.x, tr.fn, tr.t1, s, "scheduled", "flat"), rel=1e-9
        )
    assert out[0] == out[2] and out[0] != out[1]


def test_readings_are_unique_and_valid():
    for quick in (True, False):
        readings = rs.one_axis_readings(quick) + rs.joint_readings(quick)
        names = [r.name for r in readings]
        assert len(names) == len(set(names))
        for r in readings:
            r.scenario()  # every reading is a valid scenario
    assert all(r.t1 in rs.T1_MODES and r.target in rs.TARGET_MODES for r in readings)


def test_checkpoint_resumes_and_refuses_other_settings(tmp_path, monkeypatch):
    calls = []
    tiny = [rs.Reading("a", "baseline", dict(SHORT), bees=False), rs.Reading("b", "units")]

    def fake_run(reading, bees_evals, seed, threads):
        calls.append(reading.name)
        return {"name": reading.name, "axis": reading.axis, "f_initial": 2.0, "f_optimum": 1.0}

    monkeypatch.setattr(rs, "one_axis_readings", lambda quick: tiny)
    monkeypatch.setattr(rs, "joint_readings", lambda quick: [])
    monkeypatch.setattr(rs, "twin_readings", lambda quick: [])
    monkeypatch.setattr(rs, "FIDELITY_TIMESTEPS", ())
    monkeypatch.setattr(rs, "run_reading", fake_run)
    kw = {"quick": True, "bees_evals": 5, "seed": 0, "threads": 1, "fresh": False}
    first = rs.run_study(tmp_path, **kw)
    assert calls == ["a", "b"] and [r["name"] for r in first] == ["a", "b"]
    with open(tmp_path / "readings.jsonl", "a") as f:
        f.write('{"name": "cut by a k')  # a kill in the middle of a line
    second = rs.run_study(tmp_path, **kw)
    assert calls == ["a", "b"] and second == first
    with pytest.raises(ValueError, match="other settings"):
        rs.run_study(tmp_path, **{**kw, "bees_evals": 6})
    rs.run_study(tmp_path, **{**kw, "fresh": True})
    assert calls == ["a", "b", "a", "b"]
    header = json.loads((tmp_path / "readings.jsonl").read_text().splitlines()[0])
    assert header == {"header": {"quick": True, "bees_evals": 5, "seed": 0}}


def test_summary_verdicts_follow_the_numbers():
    def rec(name, axis, fi, fo, **extra):
        return {"name": name, "axis": axis, "f_initial": fi, "f_optimum": fo, **extra}

    records = [
        rec("x", "geometry", 10.0, 12.0, own_f=5.0, own_optimum=[1, 2, 3]),
        rec("y", "contact", 10.0, 9.0),
        rec("z", "geometry", None, 3.0),  # diverged: no ratio
        rec("w", "twin", 10.0, 4.0, f_initial_exact=10.0, f_optimum_exact=11.0, K=1, C=1),
    ]
    s = rs.summary(records)
    assert s["mujoco"] == [(0.9, "y"), (1.2, "x")]
    assert s["twin_sampled"] == [(0.4, "w")] and s["twin_exact"] == [(1.1, "w")]
    assert s["own"] == [(0.5, "x")]
    assert s["twin_sampled"][0][0] <= rs.PAPER_RATIO < s["mujoco"][0][0]
    assert s["near_table2"] == [(0.4, "w"), (0.9, "y"), (1.2, "x")]  # f(initial) 10 ~ 11.096
    text = rs.conclusion(s)
    assert "aliasing" in text and "0.400" in text and "1.100" in text


def test_cli_rejects_bad_flags(capsys):
    with pytest.raises(SystemExit) as exc:
        rs.main(["--bees-evals", "-1"])
    assert exc.value.code == 2 and "--bees-evals" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        rs.main(["--threads", "0"])
    assert exc.value.code == 2 and "--threads" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        rs.main(["--no-such-flag"])
    assert exc.value.code == 2


def test_markdown_and_figure_from_records(tmp_path):
    rng = np.random.default_rng(0)
    records = []
    for r in rs.one_axis_readings(True) + rs.joint_readings(True):
        fi = float(rng.uniform(1, 20))
        records.append({"name": r.name, "axis": r.axis, "f_initial": fi, "f_optimum": fi * 1.1})
    records[0].update(own_optimum=[1.0, 2.0, 0.5], own_f=1.0)
    records.append(
        {
            "name": "twin K 1e+06 zeta 1",
            "axis": "twin",
            "K": 1e6,
            "C": 2722.0,
            "f_initial": 10.0,
            "f_optimum": 3.0,
            "f_initial_exact": 10.0,
            "f_optimum_exact": 11.0,
        }
    )
    out = tmp_path / "rs"
    out.mkdir()
    text = rs.markdown(records, out, "python -m experiments.studies.reading_study", 1.0, 5)
    assert "## Conclusion (computed)" in text and "aliasing" in text
    assert "solref / solimp -> (K, C)" in text
    png = out / "ratio.png"
    assert png.is_file() and 0 < png.stat().st_size < 300_000
