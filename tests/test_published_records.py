"""Every published table is what its tracked records give (docs/**/*.json, *.jsonl).

Each page's table is recomputed here from the records it was generated from, with the same
function that wrote it; a table typed or edited by hand, or records rerun without the page, fail.
"""

import importlib.util
import json
import math
import re
import statistics
import sys
from pathlib import Path

import numpy as np
import pytest

from experiments.rl import baselines
from experiments.studies import contact, friction, reading_study, task_optimum, weight_study

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"


def _benchmark(name: str):
    """A script of benchmarks/ as a module (the folder is not a package)."""
    spec = importlib.util.spec_from_file_location(name, ROOT / "benchmarks" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


def _words(text: str) -> str:
    return " ".join(text.split())


def _flatness_by_hand(timesteps: list, curves: list) -> dict:
    """docs/rl.md's flatness test, written again without numpy (an independent implementation
    of baselines.flatness): over the evaluations of the last 20 % of the budget, each seed's
    least-squares slope of f_obj per episode (its non-finite points left out, three needed);
    flat when the 95 % t-interval of the mean slope over seeds contains 0 (one seed: its own
    slope's interval, n - 2 degrees of freedom)."""
    from scipy.stats import t as student

    final = timesteps[-1]
    tail = [j for j, s in enumerate(timesteps) if s >= 0.8 * final]
    slopes, errors, points = [], [], []
    for c in curves:
        pts = [(timesteps[j] / 1200, float(c[j])) for j in tail
               if c[j] is not None and math.isfinite(float(c[j]))]  # fmt: skip
        if len(pts) < 3:
            continue
        mx = statistics.fmean(x for x, _ in pts)
        my = statistics.fmean(y for _, y in pts)
        sxx = sum((x - mx) ** 2 for x, _ in pts)
        slope = sum((x - mx) * (y - my) for x, y in pts) / sxx
        ssr = sum((y - my - slope * (x - mx)) ** 2 for x, y in pts)
        slopes.append(slope)
        errors.append(math.sqrt(ssr / (len(pts) - 2) / sxx))
        points.append(len(pts))
    start = timesteps[tail[0]]
    if not slopes:
        return {"from_step": start, "slope": None, "ci": None, "slopes": [], "gain": None,
                "flat": None}  # fmt: skip
    mean = statistics.fmean(slopes)
    if len(slopes) > 1:
        half = float(student.ppf(0.975, len(slopes) - 1)) * statistics.stdev(slopes)
        half /= math.sqrt(len(slopes))
    else:
        half = float(student.ppf(0.975, points[0] - 2)) * errors[0]
    return {"from_step": start, "slope": mean, "ci": [mean - half, mean + half],
            "slopes": slopes, "gain": -mean * (final - start) / 1200,
            "flat": bool(mean - half <= 0 <= mean + half)}  # fmt: skip


def test_rl_library_section_states_no_unrecorded_measurement():
    """docs/rl.md's SB3-versus-SBX comparison has no record (issue 25), so its section states no
    measured size, time or throughput: no table, no number with a unit."""
    page = (DOCS / "rl.md").read_text()
    section = page.split("## The library", 1)[1].split("\n## ", 1)[0]
    assert "|---|" not in section
    measured = re.findall(r"\b\d[\d,.]*\s*(?:MB|GB|steps/s|ms|s)\b", section)
    assert not measured, measured


def test_rl_table_is_its_record():
    begin, end = baselines._markers("main")
    page = (DOCS / "rl.md").read_text()
    printed = page.split(begin, 1)[1].split(end, 1)[0].strip()
    assert printed == baselines.table_of_record(DOCS / "rl" / "results.json")


def test_rl_budgets_are_stated_in_episodes_and_equal_budget_bees_rows_exist():
    """Every agent row states its budget; Bees ran at each row's budget and the paper's (an
    `offset` row's budget: its agent's episodes + the 18 243 of its base Bees gains)."""
    r = json.loads((DOCS / "rl" / "results.json").read_text())
    rows = {k: v["timesteps"] // baselines.EPISODE_STEPS for k, v in r["runs"].items()}
    page = (DOCS / "rl.md").read_text()
    paper = baselines.PAPER_EPISODES
    budgets = {e + (paper if k.split("/")[1] == "offset" else 0) for k, e in rows.items()}
    budgets |= {paper}  # every task has every row's budget
    for task, fixed in r["fixed"].items():
        bees = {e["episodes"] for n, e in fixed.items() if n.startswith("Bees")}
        walls = 5 if task == "randomized" else 1  # whole evaluations of 5 walls each
        least = baselines.COLONY_CYCLE if walls > 1 else 1  # a randomized run: one cycle at least
        assert bees == {max(b // walls, least) * walls for b in budgets}, (task, bees)
    for key, v in r["runs"].items():
        task, mode, algo = key.split("/")
        assert f"| {task} | {algo.upper()} | {mode} | {v['episodes']} (" in page  # budget column
    # The results' caption states the record's seeds and held-out episodes per row ...
    seeds = {len(v["seeds"]) for v in r["runs"].values()}
    episodes = {v["n"] // len(v["seeds"]) for v in r["runs"].values()}
    assert len(seeds) == len(episodes) == 1, (seeds, episodes)
    caption = f"mean ± std over {seeds.pop()} training seeds x {episodes.pop()} held-out episodes"
    assert caption in _words(page)
    # ... and the verdicts' section holds no claim beyond its generated block: every number
    # of it is the record's (test_rl_rows_..._recomputed_from_the_curves checks the block).
    section = page.split("## What these budgets show", 1)[1].split("\n## ", 1)[0]
    begin, end = baselines._markers("main-verdicts")
    prose = section.split(begin, 1)[0] + section.split(end, 1)[1]
    assert not re.search(r"\d", prose), prose


def test_rl_rows_record_five_seeds_and_their_flatness_is_recomputed_from_the_curves():
    r = json.loads((DOCS / "rl" / "results.json").read_text())
    modes = {k.split("/")[1] for k in r["runs"]}
    assert {"gains", "offset", "torque"} <= modes
    assert {k.split("/")[0] for k in r["runs"]} == {"paper", "realistic", "randomized"}
    for key, row in r["runs"].items():
        assert len(row["seeds"]) >= 5, key
        curve = row["curve"]
        f = np.array(curve["f_obj"], dtype=float)
        assert f.shape == (len(row["seeds"]), len(curve["timesteps"]))
        mine, theirs = _flatness_by_hand(curve["timesteps"], curve["f_obj"]), row["flatness"]
        assert mine.keys() == theirs.keys(), key
        for name, value in mine.items():
            if value is None or isinstance(value, bool):
                assert theirs[name] is value, (key, name)
            elif isinstance(value, list):
                assert value == pytest.approx(theirs[name], rel=1e-9), (key, name)
            else:
                assert value == pytest.approx(theirs[name], rel=1e-9, nan_ok=True), (key, name)
        if key.startswith("randomized/"):
            assert "ood_mean" in row  # scored beyond the training walls too
    for task, fixed in r["fixed"].items():  # and 5 Bees seeds at every budget
        for name, e in fixed.items():
            if name.startswith("Bees"):
                assert e["seeds"] == list(range(5)) and len(e["seed_means"]) == 5, (task, name)
                assert len(e["gains_by_seed"]) == 5 and e["gains"] == e["gains_by_seed"][0]
    begin, end = baselines._markers("main-verdicts")
    page = (DOCS / "rl.md").read_text()
    printed = page.split(begin, 1)[1].split(end, 1)[0].strip()
    assert printed == baselines.verdicts(r)


def test_contact_study_page_is_its_record():
    record = json.loads((DOCS / "contact_study.json").read_text())
    assert (DOCS / "contact_study.md").read_text() == contact.markdown(record)
    # The record studies the published run's optimum.
    best = json.loads((DOCS / "results" / "results.json").read_text())["best"]
    assert list(record["gains"].values())[-1] == [best["k"], best["b"], best["i"]]


def test_tasks_done_when_table_is_its_records():
    page = (DOCS / "tasks.md").read_text()
    printed = page.split(task_optimum.BEGIN, 1)[1].split(task_optimum.END, 1)[0].strip()
    records = {
        t: json.loads((DOCS / "tasks" / f"optimum_{t}.json").read_text())
        for t in ("wide", "realistic")
    }
    assert printed == task_optimum.done_when_table(records)
    # The wide optimum is stated once, in that table (no other k of it on the page).
    k = f"{records['wide']['gains'][0]:.4g}"
    assert page.count(k) == 1, k


def test_every_realism_value_of_realistic_is_on_the_tasks_page_with_its_source():
    page = (DOCS / "tasks.md").read_text()
    printed = page.split(task_optimum.REALISM_BEGIN, 1)[1].split(task_optimum.REALISM_END, 1)[0]
    assert printed.strip() == task_optimum.realism_table()
    from envs.tasks import REALISTIC_ARM, REALISTIC_SOURCES

    assert set(REALISTIC_SOURCES) >= set(REALISTIC_ARM)  # a source for every value
    assert all(len(REALISTIC_SOURCES[k]) > 20 for k in REALISTIC_ARM)


@pytest.mark.parametrize("name", ["bees_standard", "bees_classic"])
def test_bees_benchmark_tables_are_their_records(name):
    bench = _benchmark("bees_benchmark")
    header, records = bench.read_records(DOCS / "benchmarks" / f"{name}.jsonl")
    page = (ROOT / "benchmarks" / "README.md").read_text()
    if header["suite"] == "classic":  # the "Results" table
        assert bench.problem_table(records, "classic") in page
    else:  # the success matrix
        assert bench.success_matrix(records, "standard") in page


def test_bbob_tables_are_their_records():
    bbob = _benchmark("bbob")
    page = (DOCS / "bbob.md").read_text()
    assert page.count(bbob.MARKER) >= 1
    assert bbob.render_page(page, DOCS) == page


def test_readme_reading_study_numbers_are_the_study_s_records():
    """The front page states the study's count of readings and its verdict; the numbers behind
    the verdict are in docs/reading_study.md (generated from the same records)."""
    lines = (DOCS / "reading_study" / "readings.jsonl").read_text().splitlines()[1:]
    s = reading_study.summary([json.loads(line) for line in lines])
    on_grid = [x for x, _ in s["twin_sampled"] if x <= reading_study.PAPER_RATIO]
    readme = _words((ROOT / "README.md").read_text())
    assert f"Over {s['n_mujoco']} readings" in readme
    assert "no alias-free reading reproduces Table 2" in readme
    assert on_grid  # some twin walls reach the ratio on the 1 ms grid ...
    assert s["twin_exact"][0][0] > reading_study.PAPER_RATIO  # ... none integrated exactly


def test_league_on_the_laws_report_is_its_records():
    from experiments.io import read_jsonl
    from experiments.league.report import table

    folder = DOCS / "league_laws"
    # a later line of a run replaces an earlier one (the stale runs were rerun), as the league reads
    latest = {
        (r["task"], r["optimizer"], r["seed"], r["evals"]): r
        for _, r in read_jsonl(folder / "results.jsonl")
    }
    records = list(latest.values())
    tasks = sorted({r["task"] for r in records}, key=lambda t: t.startswith("wide"))
    optimizers = ["bees", "bees-pypi", "cmaes", "de", "tpe", "random"]
    assert len(records) == len(tasks) * len(optimizers) * 3  # 3 seeds, every cell
    assert table(records, tasks, optimizers) in (folder / "report.md").read_text()
    assert all(r["evaluations"] <= 1000 for r in records)  # the stated budget


def test_league_page_states_the_realistic_numbers_of_its_record():
    """docs/league.md's table is its report's, and its realistic reading is the record's."""
    from experiments.league import jobs as league
    from experiments.league.report import summarise, table
    from experiments.league.results import ResultsFile

    folder = DOCS / "league"
    # a later line of a run replaces an earlier one (the stale runs were rerun), as the league reads
    latest = {league._key(r): r for r in ResultsFile(folder / "results.jsonl").records()}
    records = list(latest.values())
    optimizers = ["bees", "bees-pypi", "cmaes", "de", "tpe", "random"]
    printed = table(records, ["paper", "wide", "realistic"], optimizers)
    page = _words((DOCS / "league.md").read_text())
    assert printed in (DOCS / "league.md").read_text()
    best, cells = summarise(records)
    real = {o: cells[("realistic", o)] for o in optimizers}
    assert f"best known {best['realistic']:.4g}" in page
    hit = [o for o in optimizers if real[o].successes]
    assert len(hit) == 1, hit  # the page's reading: one optimizer reaches 1 %
    bees = real[hit[0]]
    assert f"only `{hit[0]}` reaches 1 % ({bees.successes} of {bees.runs} seeds" in page
    assert f"after a median {bees.evals_to_target:.0f} evaluations; its median" in page
    assert f"its median {bees.median:.4g}, IQR {bees.q1:.4g}-{bees.q3:.4g}" in page
    top = min(optimizers, key=lambda o: real[o].median)
    top_cell = real[top]
    assert (
        f"`{top}` has the best median, {top_cell.median:.4g} "
        f"(IQR {top_cell.q1:.4g}-{top_cell.q3:.4g}), without reaching 1 %"
    ) in page
    rest = [real[o].median for o in optimizers if o not in (hit[0], top)]
    assert f"the other four end at medians of {min(rest):.2f}-{max(rest):.2f}" in page
    pair = (real["bees"].successes, real["bees-pypi"].successes)
    assert f"on `realistic` more successes ({pair[0]} vs {pair[1]})" in page
    assert f"a worse median ({real['bees'].median:.4g} vs {real['bees-pypi'].median:.4g})" in page
    walls = [real[o].wall_s for o in optimizers]
    assert f"`realistic` run takes {min(walls):.0f}-{max(walls):.0f} s" in page


def test_friction_study_page_is_its_record():
    record = json.loads((DOCS / "friction" / "friction_study.json").read_text())
    assert (DOCS / "friction_study.md").read_text() == friction.page(record)


def test_friction_study_s_impedance_sentence_follows_section_3():
    """The verdict's direction for a lower contact impedance is section 3's, per mu."""
    record = json.loads((DOCS / "friction" / "friction_study.json").read_text())
    page = _words((DOCS / "friction_study.md").read_text())
    for mu, seq in friction.impedance_trend(record["damping_impedance"]).items():
        losses = [n for _, n in seq]
        assert len(losses) >= 2
        word = "shrink" if losses[-1] < losses[0] else "grow"
        counts = " -> ".join(map(str, losses))
        assert f"at mu {mu:g} they {word} ({counts} as dmax falls" in page


def test_weight_study_page_is_its_record():
    record = json.loads((DOCS / "weight_study.json").read_text())
    assert (DOCS / "weight_study.md").read_text() == weight_study.markdown(record)
    assert [r["w"] for r in record["rows"]] == [1.0, 1e2, 1e4, 1e6]
    # w = 1 is Eq. 12: its f_obj at (25, 3, 0) is the published run's initial f_obj.
    results = json.loads((DOCS / "results" / "results.json").read_text())
    assert record["rows"][0]["f_obj_initial"] == pytest.approx(
        results["initial"]["f_obj"], rel=1e-9
    )


def test_tasks_speed_section_is_its_record():
    bench = _benchmark("tasks")
    record = json.loads((DOCS / "benchmarks" / "tasks_speed.json").read_text())
    page = (ROOT / "benchmarks" / "README.md").read_text()
    assert bench.with_section(page, record) == page
    # The limit is the same motion: the open-loop replay touches the wall as the controlled run.
    for r in record["rows"]:
        c = r["steps_in_contact"]
        assert c["bare"] == c["controlled"] > r["steps"] // 3, r


def test_env_step_costs_section_is_its_record():
    bench = _benchmark("env_step_costs")
    record = json.loads((DOCS / "benchmarks" / "env_step_costs.json").read_text())
    page = (ROOT / "benchmarks" / "README.md").read_text()
    assert bench.with_section(page, record) == page
    us = record["us_per_vector_step"]
    assert set(us) == set(bench.KINDS)
    assert us["env_rollout"] < us["env_step"]  # the rollout is a part of the step


def test_env_speed_section_is_its_record():
    bench = _benchmark("env_speed")
    record = json.loads((DOCS / "env_speed.json").read_text())
    page = (ROOT / "benchmarks" / "README.md").read_text()
    assert bench.with_section(page, record) == page
    # The hand-written prose around the block states no measured figure (the block does).
    section = page.split("## Environment speed", 1)[1].split("\n## ", 1)[0]
    prose = section.split(bench.BEGIN, 1)[0] + section.split(bench.END, 1)[1]
    prose = re.sub(r"<!-- ([\w-]+):begin -->.*?<!-- \1:end -->", "", prose, flags=re.S)  # blocks
    measured = re.findall(r"\b\d[\d,.]*\s*(?:x|%|us|µs|s|k|steps/s)\b", prose)
    assert not measured, measured
    # The physics limit steps the controlled motion: its open-loop replay follows every
    # controlled episode and touches the wall in the same steps.
    limit = record["limit"]
    assert limit["replay_max_sensordata_gap"] <= 1e-9, limit
    assert limit["replay_max_qpos_gap"] <= 1e-9, limit
    assert limit["episodes_with_other_contact"] == 0, limit
    assert set(limit["by_size"]) == {str(n) for n in record["sizes"]}
    for n, size in limit["by_size"].items():
        c = size["steps_in_contact"]
        assert c["replay"] == c["controlled"] > int(n) * limit["steps"] // 3, (n, c)
    assert record["task"] == "wide" and 64 in record["sizes"]  # the configuration


def test_tasks_benchmark_s_limit_replays_the_controlled_motion():
    """benchmarks/tasks.py's bare physics is the controlled run's torques open loop: the replay
    on evaluate's lean model follows the controlled run's joint angles bit for bit."""
    import mujoco
    import mujoco.rollout

    from envs import get_task
    from envs.engine import native_model, run

    bench = _benchmark("tasks")
    task = get_task("realistic")
    scenario = task.scenario_for(0)
    controlled = run(scenario, task.law, np.array([task.initial_params()]), seed=0)
    model = native_model(scenario, lean=True)
    state0, control, data = bench.open_loop(model, scenario, controlled.ctrl[0])
    state, _ = mujoco.rollout.rollout(model, data, state0, control)
    np.testing.assert_array_equal(state[0][:, 1 : 1 + model.nq], controlled.qpos_after[0])


def test_landscape_page_is_its_records():
    from experiments.studies import landscape

    assert landscape.markdown(DOCS / "landscape") == (DOCS / "landscape.md").read_text()


def test_rollout_speed_section_is_its_record():
    bench = _benchmark("rollout")
    record = json.loads((DOCS / "benchmarks" / "rollout_speed.json").read_text())
    page = (ROOT / "benchmarks" / "README.md").read_text()
    assert bench.with_section(page, record) == page
    assert record["replay_max_qpos_gap"] == 0  # the limit steps evaluate's motion


def test_bees_benchmark_summaries_state_their_records_counts():
    """The prose under the Bees tables quotes the records' totals and medians."""
    bench = _benchmark("bees_benchmark")
    page = _words((ROOT / "benchmarks" / "README.md").read_text())

    def cells(name):
        return bench.summarise(bench.read_records(DOCS / "benchmarks" / f"{name}.jsonl")[1])

    def total(c, optimizer):
        got = [v for (o, _), v in c.items() if o == optimizer]
        return sum(v.success for v in got), sum(v.runs for v in got)

    classic = cells("bees_classic")
    solved, runs = total(classic, "bees (paper defaults)")
    assert f"`bees` solves {solved} of the {runs} runs" in page
    assert total(classic, "bees (no widening)") == (solved, runs)
    assert total(classic, "bees-algorithm (its defaults)") == (solved, runs)
    t1 = "bees-algorithm (Table 1)"
    rb, ak = classic[(t1, "Rosenbrock-2")], classic[(t1, "Ackley-10")]
    assert (
        f"solves {total(classic, t1)[0]} (Rosenbrock-2 {rb.success}/{rb.runs}, "
        f"Ackley-10 {ak.success}/{ak.runs})" in page
    )
    new, old = "bees (paper defaults)", "bees (no widening)"
    for problem, said in (
        ("Sphere-6", "Sphere-6"),
        ("Martin-Gaddy", "Martin-Gaddy"),
        ("Ackley-10", "Ackley-10"),
        ("Rosenbrock-2", "Rosenbrock-2 is the exception,"),
    ):
        a, b = (f"{classic[(o, problem)].evals_to_tol:.0f}" for o in (new, old))
        compact = re.sub(r"(?<=\d) (?=\d{3}\b)", "", page)  # "10 924" as "10924"
        assert f"{said} {a} against {b}" in compact, problem
    extra = [
        classic[(new, p)].evals_to_tol / classic[(old, p)].evals_to_tol - 1
        for p in ("Sphere-6", "Goldstein-Price", "Branin", "Martin-Gaddy", "Ackley-10")
    ]
    assert f"needs {100 * min(extra):.0f}-{100 * max(extra):.0f} % more evaluations" in page

    standard = cells("bees_standard")
    s_new, s_runs = total(standard, new)
    assert f"`bees` solves {s_new} of the {s_runs} runs" in page
    assert f"its own defaults ({total(standard, 'bees-algorithm (its defaults)')[0]})" in page
    assert f"Table 1 colony ({total(standard, t1)[0]})" in page
    assert f"`bees` solved {total(standard, old)[0]}" in page
    assert f"DE ({total(standard, 'scipy DE')[0]}/{s_runs})" in page


def test_reading_study_page_is_its_records(tmp_path):
    """docs/reading_study.md is reading_study.markdown of docs/reading_study/readings.jsonl (its
    figure drawn into tmp_path; the invocation's own wall time is the one number taken from the
    page, as it is no reading's)."""
    lines = (DOCS / "reading_study" / "readings.jsonl").read_text().splitlines()
    header, records = json.loads(lines[0])["header"], [json.loads(x) for x in lines[1:]]
    page = (DOCS / "reading_study.md").read_text()
    seconds = float(re.search(r"this invocation took (\d+) s", page).group(1))
    out = tmp_path / "reading_study"
    out.mkdir()
    command = "python -m experiments.studies.reading_study"
    text = reading_study.markdown(records, out, command, seconds, header["bees_evals"]) + "\n"
    assert text.replace(str(out), "docs/reading_study") == page


def test_rl_residual_agents_end_above_their_base_bees_gains_as_the_page_says():
    """ "Every `offset` row's mean f_obj is above that of the Bees gains it starts from ... on
    every task; only PPO's on `paper` is not separated from its equal-budget Bees row"."""
    r = json.loads((DOCS / "rl" / "results.json").read_text())
    raw = (DOCS / "rl.md").read_text()
    assert "only PPO's on `paper` is not separated from its equal-budget Bees row" in _words(raw)
    verdicts = raw.split("## What these budgets show", 1)[1].split("\n## ", 1)[0]
    offsets = [k for k in r["runs"] if k.split("/")[1] == "offset"]
    assert {k.split("/")[0] for k in offsets} == set(r["fixed"])
    for key in offsets:
        task, _, algo = key.split("/")
        base = min(
            (e for n, e in r["fixed"][task].items() if n.startswith("Bees")),
            key=lambda e: abs(e["episodes"] - baselines.PAPER_EPISODES),
        )
        assert -r["runs"][key]["mean"] > -base["mean"], key  # returns are -f_obj
        section = verdicts.split(f"**`{task}`.**", 1)[1].split("\n- **", 1)[0]
        (line,) = [x for x in section.splitlines() if f"{algo.upper()} `offset` (" in x]
        assert ("is not separated" in line) == ((task, algo) == ("paper", "ppo")), line


def test_rl_left_out_s_budget_and_throughput_shares_are_the_record_s():
    """ "SAC's budget is a fifth of PPO's ... the rows that were not flat trained on to twice it
    ... at about a fifth of PPO's env steps/s"."""
    runs = json.loads((DOCS / "rl" / "results.json").read_text())["runs"]
    page = _words((DOCS / "rl.md").read_text())
    assert "SAC's budget is a fifth of PPO's" in page
    assert "the SAC rows that were not flat trained on to twice it" in page
    assert "at about a fifth of PPO's env steps/s" in page

    def of(algo, key):
        return [v[key] for k, v in runs.items() if k.endswith("/" + algo)]

    sac, ppo = of("sac", "timesteps"), of("ppo", "timesteps")
    assert min(sac) / min(ppo) == pytest.approx(1 / 5, rel=0.1)
    assert set(sac) == {min(sac), 2 * min(sac)}, sorted(set(sac))  # base, and twice it
    speed = statistics.fmean(of("sac", "steps_per_s")) / statistics.fmean(of("ppo", "steps_per_s"))
    assert speed == pytest.approx(1 / 5, rel=0.15), speed


def test_single_env_trees_section_is_its_record():
    bench = _benchmark("single_env_trees")
    record = json.loads((DOCS / "benchmarks" / "single_env_trees.json").read_text())
    page = (ROOT / "benchmarks" / "README.md").read_text()
    assert bench.with_section(page, record) == page
    assert set(record["rows"]) >= {"paper", "wide", "realistic"}


def test_rl_bees_seed_0_at_the_papers_budget_is_the_main_jobs_optimum():
    """The RL page's long Bees runs are prefixes of one traced run per seed (rl.baselines): the
    trace's first 18 243 evaluations of seed 0 must give the main job's published optimum, the
    same Bees run (Table 1, seed 0, the paper task) made by another command."""
    from experiments.rl import baselines as rb

    trace = json.loads((DOCS / "rl" / "runs" / "trace-bees-paper-19471-0.json").read_text())
    best = json.loads((DOCS / "results" / "results.json").read_text())["best"]
    x, f, _ = rb.bees_prefix(trace, rb.PAPER_EPISODES)
    assert x == [best["k"], best["b"], best["i"]]  # bit for bit
    assert f == pytest.approx(best["f_obj"], rel=1e-9)
