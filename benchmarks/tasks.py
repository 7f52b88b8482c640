"""evaluate()'s speed for every (task, law) pair against bare physics, side by side in one run.

For each task (a randomized one at the wall of seed 0) and each law of ``controllers.laws``:
  bare      the bare physics of the same motion: one controlled run's applied torques (ctrl,
            the first of the batch) replayed open loop through ``mujoco.rollout`` on evaluate's
            (lean) model with the law's plugin inert (no magic in its row), 1 thread: the
            limit as issue 30 defines it. The replay's steps in contact are recorded beside
            the controlled run's, so the limit is shown to step the same contact.
  batch     evaluate per simulated step on 1 thread, a population of --batch parameter vectors
            drawn from the law's box (target: <= 1.5 x bare)
  single    evaluate of one candidate (DE and TPE ask one point at a time; target: <= 2 x bare)

    python benchmarks/tasks.py [--batch 16] [--repeat 2] [--json FILE]   # --repeat: rounds
    python benchmarks/tasks.py --markdown docs/benchmarks/tasks_speed.json [--readme]

``--json`` writes the run's record; ``--markdown`` prints the README section of a record and
``--readme`` writes it between the markers of benchmarks/README.md
(``tests/test_published_records.py`` checks that benchmarks/README.md holds it).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
from pathlib import Path

import mujoco
import mujoco.rollout
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from readme_blocks import replace_block  # the sibling module
from rollout import best_of, open_loop  # benchmarks/rollout.py

#: The issue's targets: evaluate per step over bare physics per step.
BATCH_TARGET, SINGLE_TARGET = 1.5, 2.0
ROOT = Path(__file__).resolve().parents[1]
RECORD = ROOT / "docs" / "benchmarks" / "tasks_speed.json"
README = ROOT / "benchmarks" / "README.md"
BEGIN, END = "<!-- tasks-speed:begin -->", "<!-- tasks-speed:end -->"


def _args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batch", type=int, default=16, help="candidates per evaluate call")
    parser.add_argument("--repeat", type=int, default=2, help="rounds (the best of each kept)")
    parser.add_argument("--json", type=Path, default=None, help="write the run's record here")
    parser.add_argument(
        "--markdown", type=Path, default=None, help="print the README section of a record"
    )
    parser.add_argument(
        "--readme", action="store_true", help="with --markdown: write it into benchmarks/README.md"
    )
    args = parser.parse_args(argv)
    if args.batch < 1 or args.repeat < 1:
        parser.error("--batch and --repeat must be >= 1")
    return args


def measure_pair(name: str, law: str, batch: int, repeat: int) -> dict:
    from envs import evaluate, get_task
    from envs.engine import native_model, run
    from envs.model import sensor_slice

    task = get_task(name, controller=law)
    scenario = task.scenario_for(0)
    n = scenario.n_steps
    lo, hi = np.array(task.bounds).T
    params = np.random.default_rng(0).uniform(lo, hi, size=(batch, len(lo)))
    seed = task.noise_seeds[0] if task.noise_seeds else 0
    opts = {"controller": law, "threads": 1, "seed": seed}
    evaluate(params[:1], scenario, **opts)  # compile and cache
    controlled = run(scenario, task.law, params[:1], seed=seed)  # the torques it applied
    full = sensor_slice(native_model(scenario, lean=False), "wall_contact").start
    model = native_model(scenario, lean=True)  # the model evaluate steps
    state0, control, data = open_loop(model, scenario, controlled.ctrl[0])
    state, sensordata = mujoco.rollout.rollout(model, data, state0, control)
    qpos = state[0][:, 1 : 1 + model.nq]  # mjSTATE_FULLPHYSICS: time, then qpos
    lean = sensor_slice(model, "wall_contact").start
    in_contact = {
        "controlled": int(np.sum(controlled.sensordata[0][:, full] > 0)),
        "bare": int(np.sum(sensordata[0][:, lean] > 0)),
    }

    def bare() -> None:
        mujoco.rollout.rollout(model, data, state0, control)

    t_bare = t_batch = t_one = np.inf
    for _ in range(repeat):  # round by round, so that a load change hits all three
        t_bare = min(t_bare, best_of(bare, 3) / n)
        t_batch = min(t_batch, best_of(lambda: evaluate(params, scenario, **opts), 1) / (n * batch))
        t_one = min(t_one, best_of(lambda: evaluate(params[:1], scenario, **opts), 2) / n)
    return {
        "task": name,
        "law": law,
        "steps": n,
        "steps_in_contact": in_contact,
        "replay_max_qpos_gap": float(np.max(np.abs(qpos - controlled.qpos_after[0]))),
        "bare_us": t_bare * 1e6,
        "batch_us": t_batch * 1e6,
        "single_us": t_one * 1e6,
    }


def measure(batch: int, repeat: int) -> dict:
    from controllers.laws import LAWS
    from envs import TASKS, get_task

    rows = []
    for name in TASKS:
        for law in LAWS:
            if get_task(name).family not in LAWS[law].boxes:
                continue  # the paper task's box exists for the paper's law only
            rows.append(measure_pair(name, law, batch, repeat))
            print(line(rows[-1]), flush=True)
    return {
        "command": f"python benchmarks/tasks.py --batch {batch} --repeat {repeat}",
        "versions": {
            "mujoco": mujoco.__version__,
            "numpy": np.__version__,
            "python": platform.python_version(),
        },
        "cores": len(os.sched_getaffinity(0)),
        "load_average": [round(x, 2) for x in os.getloadavg()],
        "threads": 1,
        "batch": batch,
        "repeat": repeat,
        "targets": {"batch": BATCH_TARGET, "single": SINGLE_TARGET},
        "rows": rows,
    }


def head(record: dict) -> str:
    v = record["versions"]
    return (
        f"mujoco {v['mujoco']}, numpy {v['numpy']}, python {v['python']}, "
        f"{record['threads']} thread, batch {record['batch']}\n"
        f"{'task':<12}{'law':<18}{'bare us':>9}{'batch us':>10}{'ratio':>7}"
        f"{'single us':>11}{'ratio':>7}  contact bare/controlled"
    )


def line(r: dict) -> str:
    c = r["steps_in_contact"]
    return (
        f"{r['task']:<12}{r['law']:<18}{r['bare_us']:>9.2f}{r['batch_us']:>10.2f}"
        f"{r['batch_us'] / r['bare_us']:>7.2f}{r['single_us']:>11.2f}"
        f"{r['single_us'] / r['bare_us']:>7.2f}{c['bare']:>12}/{c['controlled']}"
    )


def _range(values: list[float]) -> str:
    return f"{min(values):.2f}-{max(values):.2f}x"


def summary(record: dict) -> str:
    """The verdict on the targets, every number computed from the record's rows."""
    rows = record["rows"]
    single = [r["single_us"] / r["bare_us"] for r in rows]
    batch = [r["batch_us"] / r["bare_us"] for r in rows]
    ts, tb = record["targets"]["single"], record["targets"]["batch"]
    met_single = sum(x <= ts for x in single)
    met_batch = sum(x <= tb for x in batch)
    missed = [
        f"`{r['task']}`@`{r['law']}` ({x:.3f}x)" for r, x in zip(rows, batch, strict=True) if x > tb
    ]
    contact = [r["steps_in_contact"] for r in rows]
    gap = max(abs(c["bare"] - c["controlled"]) for c in contact)
    qgap = max(r["replay_max_qpos_gap"] for r in rows)
    text = (
        f"One candidate at a time meets its {ts:g}x target on {met_single} of {len(rows)} pairs "
        f"({_range(single)}). The batch of {record['batch']} meets {tb:g}x on {met_batch} of "
        f"{len(rows)} pairs ({_range(batch)})"
    )
    text += (": every pair." if not missed else f"; it misses on {', '.join(missed)}.") + " "
    span = f"{min(c['bare'] for c in contact)}-{max(c['bare'] for c in contact)}"
    same = (
        "bit for bit (the same steps in contact, the same joint angles)"
        if gap == 0 and qgap == 0
        else f"to {gap} steps in contact and {qgap:.3g} rad"
    )
    text += (
        f"The limit steps the controlled run's motion {same}: in contact for {span} of "
        f"{rows[0]['steps']} steps."
    )
    below = sum(x < 1 for x in single + batch)
    if below:
        text += (
            f" {below} of the {2 * len(rows)} ratios are below 1, faster than the open-loop "
            f"replay itself (load average {record['load_average'][0]:g} at the end): there the "
            "law's cost is not separated from the replay's at this resolution."
        )
    return text


def markdown(record: dict) -> str:
    """The README section's generated part: the command, the printed table, the verdict."""
    load = record["load_average"]
    return "\n".join(
        [
            f"Command ({record['cores']}-core machine, load average {load[0]:g} at the end; "
            f"{record['repeat']} rounds, each timing bare 3 times, the batch once and one "
            "candidate twice; the best of each kept):",
            "",
            "```",
            record["command"] + " --json docs/benchmarks/tasks_speed.json",
            "```",
            "",
            "```",
            head(record),
            *(line(r) for r in record["rows"]),
            "```",
            "",
            summary(record),
        ]
    )


def with_section(readme: str, record: dict) -> str:
    """``readme`` with its generated block replaced by ``markdown(record)``."""
    return replace_block(readme, BEGIN, END, markdown(record))


def main(argv: list[str] | None = None) -> None:
    args = _args(argv)
    if args.markdown is not None:
        record = json.loads(args.markdown.read_text())
        if args.readme:
            README.write_text(with_section(README.read_text(), record))
            print(f"wrote {README}")
        else:
            print(markdown(record))
        return
    print(f"batch {args.batch}, best of {args.repeat}")
    record = measure(args.batch, args.repeat)
    print(summary(record))
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(record, indent=1) + "\n")
        print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
