"""Does f_obj mean anything? Its sensitivity to the timestep and the contact model.

MuJoCo's contact is soft, so every number we build on is checked here against halving the
timestep (twice), changing the contact's time constant, damping ratio and impedance, the
integrator, and a force-sensor model. For each variant it reports f_obj at the paper's initial
gains, the paper's optimum and (30, 5, 0), the force band on B -> C, and the best point of a
coarse gain grid (does the optimum move?).

    python -m experiments.contact_study [--out docs/contact_study.md] [--threads T]
"""

from __future__ import annotations

import argparse
import itertools
import time
from pathlib import Path

import numpy as np

from controllers import PAPER_INITIAL, PAPER_OPTIMUM
from envs import Scenario, evaluate, simulate
from envs.objective import integrand

VARIANTS: dict[str, dict] = {
    "default (dt 1 ms, solref 0.02 1, solimp 0.9 0.95 0.001)": {},
    "dt 0.5 ms": {"timestep": 5e-4},
    "dt 0.25 ms": {"timestep": 2.5e-4},
    "solref timeconst 0.01 (stiffer)": {"solref": (0.01, 1.0)},
    "solref timeconst 0.04 (softer)": {"solref": (0.04, 1.0)},
    "solref dampratio 0.7": {"solref": (0.02, 0.7)},
    "solref dampratio 1.5": {"solref": (0.02, 1.5)},
    "solimp 0.95 0.99 0.001": {"solimp": (0.95, 0.99, 0.001, 0.5, 2.0)},
    "solimp width 0.01": {"solimp": (0.9, 0.95, 0.01, 0.5, 2.0)},
    "integrator implicitfast": {"integrator": "implicitfast"},
    "force sensor 50 Hz low-pass": {"force_filter_hz": 50.0},
}
GRID = np.array(
    list(itertools.product([10, 15, 20, 25, 30], [1, 2, 3, 4, 5], [0, 1, 2.5, 5])), float
)
NAMED = {
    "paper initial (25, 3, 0)": PAPER_INITIAL.as_array(),
    "paper optimum (25.10, 2.417, 0.541)": PAPER_OPTIMUM.as_array(),
    "(30, 5, 0)": np.array([30.0, 5.0, 0.0]),
}


def run(threads: int | None) -> str:
    rows = []
    for label, changes in VARIANTS.items():
        scenario = Scenario(**changes)
        named, recs = evaluate(np.array(list(NAMED.values())), scenario, threads=threads, records=3)
        band = next(r for r in recs if np.array_equal(r.gains, NAMED["(30, 5, 0)"])).force_band()
        grid = evaluate(GRID, scenario, threads=threads)
        best = GRID[int(np.argmin(grid))]
        rows.append((label, *named, band, best, float(grid.min())))
        print(f"{label:<58} " + " ".join(f"{v:8.4f}" for v in named), flush=True)
    base = rows[0]
    lines = [
        "| variant | f_obj (25, 3, 0) | f_obj paper optimum | f_obj (30, 5, 0) | Fn band at "
        "(30, 5, 0) [N] | best of grid (k, b, i) | its f_obj |",
        "|---|---|---|---|---|---|---|",
    ]
    for label, f0, f1, f2, band, best, fbest in rows:
        lines.append(
            f"| {label} | {f0:.4f} ({(f0 / base[1] - 1) * 100:+.1f} %) | "
            f"{f1:.4f} ({(f1 / base[2] - 1) * 100:+.1f} %) | "
            f"{f2:.4f} ({(f2 / base[3] - 1) * 100:+.1f} %) | {band[0]:.2f} - {band[1]:.2f} | "
            f"({best[0]:g}, {best[1]:g}, {best[2]:g}) | {fbest:.4f} |"
        )
    return "\n".join(lines)


def decomposition() -> str:
    """Where f_obj comes from at the paper's initial gains: impact versus steady pushing."""
    tr = simulate(PAPER_INITIAL)
    pos, force = integrand(tr.x_d, tr.x, tr.fn, tr.f_d)
    w = tr.window()
    dt = tr.scenario.timestep
    parts = {
        "impact, t1 to 5 s (F_d = 0)": w & (tr.t < 5.0),
        "force ramp at B, 5 to 7 s": w & (tr.t >= 5.0) & (tr.t < 7.0),
        "slide B -> C, 7 to 12 s": w & (tr.t >= 7.0),
    }
    lines = [
        "| part of the window | position term | force term | share of f_obj |",
        "|---|---|---|---|",
    ]
    for label, m in parts.items():
        p, f = dt * pos[m].sum(), dt * force[m].sum()
        lines.append(f"| {label} | {p:.4f} | {f:.4f} | {(p + f) / tr.f_obj * 100:.1f} % |")
    lines.append(
        f"| total (t1 = {tr.t1:.3f} s) | {dt * pos[w].sum():.4f} | "
        f"{dt * force[w].sum():.4f} | f_obj = {tr.f_obj:.4f} |"
    )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--out",
        type=Path,
        default=Path("docs/contact_study.md"),
        help="Markdown file to write (default: docs/contact_study.md)",
    )
    parser.add_argument("--threads", type=int, default=None, help="worker threads (default all)")
    args = parser.parse_args(argv)
    if args.threads is not None and args.threads < 1:
        parser.error("--threads must be >= 1")
    t0 = time.perf_counter()
    table = run(args.threads)
    parts = decomposition()
    text = (
        "# Contact and timestep study\n\n"
        "Reproduce with `python -m experiments.contact_study` "
        f"({time.perf_counter() - t0:.0f} s here). `gravity` feedforward, batched rollouts. "
        "Percentages are changes from the default row. The grid is k in {10, 15, 20, 25, 30}, "
        "b in {1, ..., 5}, i in {0, 1, 2.5, 5}.\n\n"
        f"{table}\n\n## Where f_obj comes from (paper's initial gains, default contact)\n\n"
        f"{parts}\n"
    )
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text)
    print(text)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
