"""Where does the optimum go if Eq. 12 weighs the path error more?

Eq. 12 adds |x_d - x|^2 in m^2 to (Fn - F_d)^2 in N^2, so 1 cm of path error costs as much as
0.01 N of force error, and in our MuJoCo scenario the Bees Algorithm finds a soft spring
(k ~ 0.4) that gives the path up for the force. This study reruns the optimisation with the
position term weighted by w (``Scenario.position_weight``; w = 1e6 reads positions in mm) and
reports where the optimum lands, its force band and its path error, next to the paper's
gains evaluated under the same weight.

    python -m experiments.studies.weight_study [--evals 1002] [--weights 1 1e2 1e4 1e6] [--out FILE]
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

import numpy as np

from controllers.paper import PAPER_INITIAL, PAPER_OPTIMUM, TABLE1
from envs import Scenario, get_task, simulate
from experiments.io import write_atomic
from experiments.paper.tuning import tune_gains


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--evals", type=int, default=1002, help="Bees budget per weight")
    parser.add_argument(
        "--weights",
        type=float,
        nargs="+",
        default=[1.0, 1e2, 1e4, 1e6],
        help="position weights [N^2/m^2] to study",
    )
    parser.add_argument("--seed", type=int, default=0, help="optimizer seed")
    parser.add_argument("--threads", type=int, default=None, help="rollout threads")
    parser.add_argument(
        "--out",
        type=Path,
        default=Path("docs/weight_study.md"),
        help="Markdown file to write (default docs/weight_study.md)",
    )
    args = parser.parse_args(argv)
    if args.evals < TABLE1["n"]:
        parser.error(f"--evals {args.evals} is invalid: at least {TABLE1['n']}")
    if any(not np.isfinite(w) or w < 0 for w in args.weights):
        parser.error(f"--weights {args.weights} is invalid: finite values >= 0")
    if args.threads is not None and args.threads < 1:
        parser.error(f"--threads {args.threads} is invalid: at least 1")

    t0 = time.perf_counter()
    lines = [
        "| w [N^2/m^2] | optimum (k, b, i) | f_obj optimum | f_obj (25, 3, 0) | f_obj paper "
        "optimum | reduction from (25, 3, 0) | Fn band at optimum [N] | max path error [mm] |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for w in args.weights:
        scenario = Scenario(position_weight=w)
        task = dataclasses.replace(get_task("paper"), scenario=scenario)
        res = tune_gains(task, args.evals, seed=args.seed, threads=args.threads)
        best = simulate(res.x, scenario)
        f0 = simulate(PAPER_INITIAL, scenario).f_obj
        fp = simulate(PAPER_OPTIMUM, scenario).f_obj
        lo, hi = best.force_band()
        lines.append(
            f"| {w:g} | ({res.x[0]:.3f}, {res.x[1]:.3f}, {res.x[2]:.3f}) | {res.fun:.5g} | "
            f"{f0:.5g} | {fp:.5g} | {(1 - res.fun / f0) * 100:.1f} % | {lo:.2f} - {hi:.2f} | "
            f"{best.max_position_error() * 1e3:.1f} |"
        )
        print(lines[-1], flush=True)
    text = (
        "# Position weight study\n\n"
        f"Reproduce with `python -m experiments.studies.weight_study --evals {args.evals}` "
        f"({time.perf_counter() - t0:.0f} s here): the Bees Algorithm (Table 1, seed "
        f"{args.seed}, {args.evals} evaluations, from (25, 3, 0)) on f_w = integral of "
        "w |x_d - x|^2 + (Fn - F_d)^2, `gravity` feedforward, default contact. w = 1 is the "
        "paper's Eq. 12.\n\n" + "\n".join(lines) + "\n"
    )
    write_atomic(args.out, text)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
