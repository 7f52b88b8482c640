"""Evidence for the position weight of the ``wide`` task: where the optimum sits for each weight.

    python -m experiments.studies.wide_weight [--resolution 12] [--out FILE]

One batch of rollouts on the paper's scenario over a log grid k in [10, 3000] N/m,
b in [1, 1000] N s/m (i = 0: the integral never helps on this scenario, docs/landscape.md),
keeping both terms of Eq. 12 per candidate, so that f_obj at any weight w is
w * position term + force term without another rollout. For each weight: the grid optimum,
whether k or b sits on the grid's edge, its largest path error and Fn band, and the f_obj of the
soft corner (k = 10 N/m, the wide box's floor) against the optimum.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from envs import Scenario, evaluate

WEIGHTS = (1.0, 1e2, 1e3, 1e4, 3e4, 1e5, 3e5, 1e6)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--resolution", type=int, default=12)
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args(argv)
    if args.resolution < 3:
        parser.error("--resolution must be >= 3")
    ks = np.geomspace(10.0, 3000.0, args.resolution)
    bs = np.geomspace(1.0, 1000.0, args.resolution)
    grid = np.array([(k, b, 0.0) for k in ks for b in bs])
    scenario = Scenario()
    _, records = evaluate(grid, scenario, records=len(grid))
    ref, dt = scenario.reference(), scenario.timestep
    rows = []
    for r in records:
        if r.t1 is None:  # never touched: f_obj is inf at every weight
            rows.append((r.gains[0], r.gains[1], np.inf, np.inf, np.inf, np.nan, np.nan))
            continue
        start = round(r.t1 / dt)
        e = ref.x[start:] - r.x[start:]
        pos = dt * float(np.sum(e * e))
        force = dt * float(np.sum((r.fn[start:] - ref.force[start:]) ** 2))
        rows.append((r.gains[0], r.gains[1], pos, force, r.max_position_error(), *r.force_band()))
    rows = np.array(rows)
    lines = [
        f"Grid {args.resolution} x {args.resolution}, k in [10, 3000], b in [1, 1000], i = 0. "
        "Command: `python -m experiments.studies.wide_weight`\n",
        "| weight [N^2/m^2] | optimum (k, b) | f_obj | on the grid's edge | largest path error "
        "| Fn on B->C from 7.5 s | best f_obj at k = 10 |",
        "|---|---|---|---|---|---|---|",
    ]
    for w in WEIGHTS:
        f = w * rows[:, 2] + rows[:, 3]
        j = int(np.argmin(f))
        k, b = rows[j, 0], rows[j, 1]
        edge = [n for n, v, axis in (("k", k, ks), ("b", b, bs)) if v in (axis[0], axis[-1])]
        soft = f[rows[:, 0] == ks[0]].min()
        lines.append(
            f"| {w:g} | ({k:.0f}, {b:.1f}) | {f[j]:.4g} | {', '.join(edge) or 'no'} | "
            f"{1e3 * rows[j, 4]:.2f} mm | {rows[j, 5]:.2f}-{rows[j, 6]:.2f} N | {soft:.4g} |"
        )
    text = "\n".join(lines) + "\n"
    print(text)
    if args.out:
        args.out.write_text(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
