"""How close evaluate() gets to MuJoCo's own stepping cost, side by side in one run.

Prints, on the default scenario:
  bare      the bare physics of the same motion: one controlled run's applied torques (ctrl)
            replayed open loop through ``mujoco.rollout`` on evaluate's lean model, its law's
            plugin inert, 1 thread (the limit, as issue 30 defines it)
  evaluate  per simulated step on 1 thread and on all threads (a population of --batch gains)
  simulate  one rollout on the engine, recording everything (per simulated step)
  python    the Python controller (simulate(..., python_controller=True)) per simulated step
and the ratios against the issue's targets.

    python benchmarks/rollout.py [--batch 32] [--repeat 3] [--json FILE]
    python benchmarks/rollout.py --markdown docs/benchmarks/rollout_speed.json [--readme]

``--json`` writes the run's record, ``--markdown`` prints benchmarks/README.md's section of a
record and ``--readme`` writes it there (``tests/test_published_records.py`` checks it).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

import mujoco
import mujoco.rollout
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from readme_blocks import replace_block  # the sibling module

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "benchmarks" / "README.md"
BEGIN, END = "<!-- rollout-speed:begin -->", "<!-- rollout-speed:end -->"


def best_of(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def batch_repeat_args(description: str, batch: int, repeat: int) -> argparse.Namespace:
    """``--batch`` (candidates per evaluate call) and ``--repeat`` (best of), both >= 1."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--batch", type=int, default=batch, help="candidates per evaluate call")
    parser.add_argument("--repeat", type=int, default=repeat, help="rounds (the best kept)")
    parser.add_argument("--json", type=Path, default=None, help="write the run's record here")
    parser.add_argument(
        "--markdown", type=Path, default=None, help="print the README section of a record"
    )
    parser.add_argument(
        "--readme", action="store_true", help="with --markdown: write it into benchmarks/README.md"
    )
    args = parser.parse_args()
    if args.batch < 1 or args.repeat < 1:
        parser.error("--batch and --repeat must be >= 1")
    return args


def open_loop(model: mujoco.MjModel, scenario, ctrl: np.ndarray):
    """The replay: (state0, control (1, n, nu), data) for ``mujoco.rollout`` of ``ctrl``."""
    from envs.model import initial_state

    data = mujoco.MjData(model)
    initial_state(model, scenario, data)  # the law's row all zero: the plugin is inert
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state0 = np.empty((1, mujoco.mj_stateSize(model, spec)))
    mujoco.mj_getState(model, data, state0[0], spec)
    return state0, np.ascontiguousarray(ctrl[None]), data


LABELS = {
    "bare": "bare physics (open-loop replay, limit)",
    "evaluate_1": "evaluate, 1 thread",
    "evaluate_all": "evaluate, {threads} threads",
    "simulate": "simulate (engine, full record)",
    "python": "Python controller (simulate)",
}


def measure(batch: int, repeat: int) -> dict:
    from controllers.laws import DEFAULT_LAW, get_law
    from envs import Scenario, evaluate, simulate
    from envs.engine import native_model, run

    scenario = Scenario()
    n = scenario.n_steps
    threads = len(os.sched_getaffinity(0))
    gains = np.random.default_rng(0).uniform([10, 1, 0], [30, 5, 5], size=(batch, 3))
    evaluate(gains[:2], threads=1)  # compile the law and cache the model
    controlled = run(scenario, get_law(DEFAULT_LAW), gains[:1])
    model = native_model(scenario, lean=True)
    state0, control, data = open_loop(model, scenario, controlled.ctrl[0])
    state, _ = mujoco.rollout.rollout(model, data, state0, control)
    gap = float(np.max(np.abs(state[0][:, 1 : 1 + model.nq] - controlled.qpos_after[0])))

    def bare() -> None:
        mujoco.rollout.rollout(model, data, state0, control)

    t = dict.fromkeys(LABELS, np.inf)
    for _ in range(repeat):  # round by round, so that a load change hits every row
        t["bare"] = min(t["bare"], best_of(bare, 5) / n)
        t["evaluate_1"] = min(t["evaluate_1"], best_of(lambda: evaluate(gains, threads=1), 1))
        t["evaluate_all"] = min(
            t["evaluate_all"], best_of(lambda: evaluate(gains, threads=threads), 1)
        )
        t["simulate"] = min(t["simulate"], best_of(lambda: simulate(gains[0]), 1) / n)
        t["python"] = min(
            t["python"], best_of(lambda: simulate(gains[0], python_controller=True), 1) / n
        )
    t["evaluate_1"] /= n * batch
    t["evaluate_all"] /= n * batch
    return {
        "command": f"python benchmarks/rollout.py --batch {batch} --repeat {repeat}",
        "versions": {
            "mujoco": mujoco.__version__,
            "numpy": np.__version__,
            "python": platform.python_version(),
        },
        "threads": threads,
        "load_average": [round(x, 2) for x in os.getloadavg()],
        "batch": batch,
        "repeat": repeat,
        "steps": n,
        "replay_max_qpos_gap": gap,
        "us_per_step": {k: v * 1e6 for k, v in t.items()},
    }


def printed(record: dict) -> str:
    """The run's printout, from its record."""
    v, n, us = record["versions"], record["steps"], record["us_per_step"]
    th = record["threads"]
    lines = [
        f"mujoco {v['mujoco']}, numpy {v['numpy']}, python {v['python']}, {th} threads, "
        f"batch {record['batch']}, {n} steps per rollout",
        f"{'what':<40}{'us/step':>10}{'ms/rollout':>12}",
    ]
    for key, label in LABELS.items():
        lines.append(f"{label.format(threads=th):<40}{us[key]:>10.2f}{us[key] * n / 1e3:>12.1f}")
    r = ratios(record)
    lines += [
        "",
        f"evaluate 1 thread / bare           {r['one_over_bare']:6.2f}x   (target <= 1.50)",
        f"throughput {th} threads / 1 thread   {r['scaling']:6.2f}x   (target >= 1.80)",
        f"Python controller / evaluate all   {r['python_over_all']:6.2f}x   (target >= 6)",
        f"18243 evaluations (the paper's budget) at {th} threads: "
        f"{18243 * n * us['evaluate_all'] / 1e6:.0f} s",
    ]
    return "\n".join(lines)


def ratios(record: dict) -> dict:
    us = record["us_per_step"]
    return {
        "one_over_bare": us["evaluate_1"] / us["bare"],
        "scaling": us["evaluate_1"] / us["evaluate_all"],
        "python_over_all": us["python"] / us["evaluate_all"],
    }


def markdown(record: dict) -> str:
    """benchmarks/README.md's generated part of the section: command, printout, verdict."""
    r, th = ratios(record), record["threads"]
    same = (
        "bit for bit"
        if record["replay_max_qpos_gap"] == 0
        else f"to {record['replay_max_qpos_gap']:.3g} rad"
    )
    verdict = (
        f"`evaluate` on one thread costs {r['one_over_bare']:.2f}x the open-loop replay of the "
        f"same motion (the replay follows the controlled run's joint angles {same}); "
        f"target 1.5x {'met' if r['one_over_bare'] <= 1.5 else 'missed'}. "
        f"{th} threads give {r['scaling']:.2f}x one thread (target 1.8x "
        f"{'met' if r['scaling'] >= 1.8 else 'missed'}), and the Python controller costs "
        f"{r['python_over_all']:.2f}x `evaluate` on all threads (target 6x "
        f"{'met' if r['python_over_all'] >= 6 else 'missed'})."
    )
    return "\n".join(
        [
            f"Command ({th}-core machine, load average {record['load_average'][0]:g} at the end; "
            f"{record['repeat']} rounds, the best of each row kept):",
            "",
            "```",
            record["command"] + " --json docs/benchmarks/rollout_speed.json",
            "```",
            "",
            "```",
            printed(record),
            "```",
            "",
            verdict,
        ]
    )


def with_section(readme: str, record: dict) -> str:
    """``readme`` with its generated block replaced by ``markdown(record)``."""
    return replace_block(readme, BEGIN, END, markdown(record))


def main() -> None:
    args = batch_repeat_args(__doc__.splitlines()[0], batch=32, repeat=3)
    if args.markdown is not None:
        record = json.loads(args.markdown.read_text())
        if args.readme:
            README.write_text(with_section(README.read_text(), record))
            print(f"wrote {README}")
        else:
            print(markdown(record))
        return
    record = measure(args.batch, args.repeat)
    print(printed(record))
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(record, indent=1) + "\n")
        print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
