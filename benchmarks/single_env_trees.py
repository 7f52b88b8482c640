"""The single env's speed in two checkouts, side by side: is ``Impedance2R-v0`` slower than before?

    python benchmarks/single_env_trees.py --base BASE_CHECKOUT [--base-python BASE_VENV/bin/python]
        [--rounds 3] [--seconds 2] [--json docs/benchmarks/single_env_trees.json] [--readme]

Each round times, in the base checkout and then in this one (each in its own interpreter, the
tree's code first on the path), ``gym.make("Impedance2R-v0", task=T)`` stepped with pre-sampled
random actions (reset at each episode end) for ``--seconds``, for every task of ``--tasks``;
the best of the rounds is kept, so a busy moment hurts neither side more. The same timing code
runs on both sides (``TIMER``). ``--readme`` writes the record's table into
``benchmarks/README.md`` between its ``single-env-trees`` markers.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from readme_blocks import replace_block  # the sibling module

HERE = Path(__file__).resolve().parents[1]
BEGIN, END = "<!-- single-env-trees:begin -->", "<!-- single-env-trees:end -->"

#: Run in each tree: env steps/s of the single env of each task (argv: seconds, tasks...).
TIMER = """
import sys, time
import gymnasium as gym
import envs
seconds, tasks = float(sys.argv[1]), sys.argv[2:]
for task in tasks:
    env = gym.make("Impedance2R-v0", task=task)
    env.reset(seed=0)
    env.action_space.seed(0)
    actions = [env.action_space.sample() for _ in range(64)]
    for k in range(20):
        env.step(actions[k])
    n, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        for _ in range(100):
            out = env.step(actions[n % 64])
            n += 1
            if out[2] or out[3]:
                env.reset()
    print(task, n / (time.perf_counter() - start))
"""


def run(tree: Path, python: str, seconds: float, tasks: list[str]) -> dict[str, float]:
    """Env steps/s per task in ``tree``."""
    out = subprocess.run(
        [python, "-c", TIMER, str(seconds), *tasks],
        cwd=tree,
        env={**os.environ, "PYTHONPATH": str(tree)},  # the tree's code, whatever is installed
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    return {line.split()[0]: float(line.split()[1]) for line in out.splitlines()}


def table(record: dict) -> str:
    """The printed table of a record."""
    lines = [
        f"{record['header']}; best of {record['rounds']} alternating rounds of "
        f"{record['seconds']:g} s",
        f"{'task':<12}{'before':>12}{'after':>12}{'after/before':>14}",
    ]
    for task, row in record["rows"].items():
        ratio = row["this"] / row["base"]
        lines.append(f"{task:<12}{row['base']:>12,.0f}{row['this']:>12,.0f}{ratio:>14.2f}")
    return "\n".join(lines)


def section(record: dict) -> str:
    """The README block of a record (what goes between the markers)."""
    return (
        f"Command (base: {record['base_commit']}):\n\n```\n{record['command']}\n```\n\n"
        f"```\n{table(record)}\n```"
    )


def with_section(readme: str, record: dict) -> str:
    """``readme`` with its block replaced by the record's."""
    return replace_block(readme, BEGIN, END, section(record))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--base", type=Path, required=True, help="the checkout to compare with")
    p.add_argument("--base-python", default=sys.executable, help="its interpreter")
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--seconds", type=float, default=2.0)
    p.add_argument("--tasks", nargs="+", default=["paper", "wide", "realistic"])
    p.add_argument("--json", type=Path, default=None, help="write the record here")
    p.add_argument("--readme", action="store_true", help="write the block of benchmarks/README.md")
    args = p.parse_args(argv)
    if args.rounds < 1 or not args.seconds > 0:
        p.error("--rounds must be >= 1 and --seconds > 0")
    best: dict[str, dict[str, float]] = {"base": {}, "this": {}}
    for _ in range(args.rounds):
        for side, tree, python in (
            ("base", args.base, args.base_python),
            ("this", HERE, sys.executable),
        ):
            for task, rate in run(tree, python, args.seconds, args.tasks).items():
                best[side][task] = max(best[side].get(task, 0.0), rate)
    commit = subprocess.run(
        ["git", "-C", str(args.base), "rev-parse", "--short", "HEAD"],
        capture_output=True,
        text=True,
    ).stdout.strip()
    record = {
        "command": "python benchmarks/single_env_trees.py " + " ".join(argv or sys.argv[1:]),
        "header": f"env steps/s, python {platform.python_version()}, "
        f"load average {os.getloadavg()[0]:.1f} at the end",
        "base_commit": commit or str(args.base),
        "rounds": args.rounds,
        "seconds": args.seconds,
        "rows": {t: {"base": best["base"][t], "this": best["this"][t]} for t in args.tasks},
    }
    print(table(record))
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(record, indent=1) + "\n")
    if args.readme:
        page = HERE / "benchmarks" / "README.md"
        page.write_text(with_section(page.read_text(), record))
    return 0


if __name__ == "__main__":
    sys.exit(main())
