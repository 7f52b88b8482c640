"""Does f_obj mean anything? Its sensitivity to the timestep and the contact model.

MuJoCo's contact is soft, so every number we build on is checked here against halving the
timestep (twice), changing the contact's time constant, damping ratio and impedance, the
integrator, and a force-sensor model. For each variant it reports f_obj at the paper's initial
gains, the paper's optimum, (30, 5, 0) and (with ``--results``) the optimum of a
reproduce_paper run, the force band of the last of these, and the best point of a coarse gain
grid (does the optimum move?).

    python -m experiments.studies.contact [--results results/results.json] [--out FILE]

Writes the record ``FILE`` with ``.json`` (default ``docs/contact_study.json``), then the page
from it (``markdown``), so every number on the page is the record's.
"""

from __future__ import annotations

import argparse
import itertools
import json
import time
from pathlib import Path

import numpy as np

from controllers import PAPER_INITIAL, PAPER_OPTIMUM
from envs import Scenario, evaluate, simulate
from envs.objective import integrand
from experiments.io import write_atomic, write_json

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
GRID_AXES = ([0, 0.5, 2, 5, 10, 20, 30], [1, 2, 3, 4, 5], [0, 0.5, 2])
GRID = np.array(list(itertools.product(*GRID_AXES)), float)


def named_gains(results: Path | None) -> dict[str, np.ndarray]:
    """The gains every variant is evaluated at."""
    named = {
        "(25, 3, 0) paper initial": PAPER_INITIAL.as_array(),
        "(25.10, 2.417, 0.541) paper optimum": PAPER_OPTIMUM.as_array(),
        "(30, 5, 0)": np.array([30.0, 5.0, 0.0]),
    }
    if results is not None:
        best = json.loads(results.read_text())["best"]
        g = np.array([best["k"], best["b"], best["i"]])
        named[f"({g[0]:.3g}, {g[1]:.3g}, {g[2]:.3g}) our optimum"] = g
    return named


def run(named: dict[str, np.ndarray], threads: int | None) -> list[dict]:
    """One record per variant: f_obj at each named gain set, the force band of the last one,
    and the best point of the grid."""
    gains = np.array(list(named.values()))
    rows = []
    for label, changes in VARIANTS.items():
        scenario = Scenario(**changes)
        f, recs = evaluate(gains, scenario, threads=threads, records=len(gains))
        band = next(r for r in recs if np.array_equal(r.gains, gains[-1])).force_band()
        grid = evaluate(GRID, scenario, threads=threads)
        rows.append(
            {
                "variant": label,
                "f_obj": f.tolist(),
                "force_band_N": [float(band[0]), float(band[1])],
                "grid_best": GRID[int(np.argmin(grid))].tolist(),
                "grid_best_f_obj": float(grid.min()),
            }
        )
        print(f"{label:<58} " + " ".join(f"{v:8.4f}" for v in f), flush=True)
    return rows


def decomposition(gains: dict[str, np.ndarray]) -> list[dict]:
    """Where f_obj comes from: impact, force ramp and slide; position and force terms."""
    out = []
    for name, g in gains.items():
        tr = simulate(g)
        pos, force = integrand(tr.x_d, tr.x, tr.fn, tr.f_d)
        w, dt = tr.window(), tr.scenario.timestep
        parts = {
            "impact": w & (tr.t < 5.0),
            "ramp": w & (tr.t >= 5.0) & (tr.t < 7.0),
            "slide": w & (tr.t >= 7.0),
        }
        out.append(
            {
                "gains": name,
                "t1": tr.t1,
                "parts": {
                    part: [float(dt * pos[m].sum()), float(dt * force[m].sum())]
                    for part, m in parts.items()
                },
                "total": [float(dt * pos[w].sum()), float(dt * force[w].sum())],
                "f_obj": tr.f_obj,
            }
        )
    return out


def variants_table(record: dict) -> str:
    """The first table of docs/contact_study.md, from the record."""
    named = list(record["gains"])
    rows = record["variants"]
    head = " | ".join(f"f_obj {name}" for name in named)
    lines = [
        f"| variant | {head} | Fn band {named[-1]} [N] | best of grid (k, b, i) | its f_obj |",
        "|---" * (len(named) + 4) + "|",
    ]
    base = rows[0]["f_obj"]
    for row in rows:
        cells = " | ".join(
            f"{v:.4f} ({(v / b - 1) * 100:+.1f} %)" for v, b in zip(row["f_obj"], base, strict=True)
        )
        (lo, hi), best = row["force_band_N"], row["grid_best"]
        lines.append(
            f"| {row['variant']} | {cells} | {lo:.2f} - {hi:.2f} | "
            f"({best[0]:g}, {best[1]:g}, {best[2]:g}) | {row['grid_best_f_obj']:.4f} |"
        )
    return "\n".join(lines)


def decomposition_table(record: dict) -> str:
    """The second table of docs/contact_study.md, from the record."""
    lines = [
        "| gains | part of the window | position term [m^2 s] | force term [N^2 s] | share |",
        "|---|---|---|---|---|",
    ]
    for d in record["decomposition"]:
        labels = {
            "impact": f"impact, t1 = {d['t1']:.3f} s to 5 s",
            "ramp": "force ramp at B, 5-7 s",
            "slide": "slide B -> C, 7-12 s",
        }
        name = d["gains"]
        for part, (p, f) in d["parts"].items():
            share = (p + f) / d["f_obj"] * 100
            lines.append(f"| {name} | {labels[part]} | {p:.4f} | {f:.4f} | {share:.1f} % |")
        p, f = d["total"]
        lines.append(f"| {name} | **total** | {p:.4f} | {f:.4f} | f_obj = {d['f_obj']:.4f} |")
    return "\n".join(lines)


def markdown(record: dict) -> str:
    """docs/contact_study.md: every number from the record (docs/contact_study.json)."""
    axes = ", ".join("{" + ", ".join(f"{v:g}" for v in ax) + "}" for ax in record["grid_axes"])
    n_grid = int(np.prod([len(ax) for ax in record["grid_axes"]]))
    return (
        "# Contact and timestep study\n\n"
        f"Reproduce with `{record['command']}` ({record['wall_s']:.0f} s here); the numbers are "
        "those of `docs/contact_study.json`. `gravity` "
        "feedforward, batched rollouts. Percentages are changes from the default row. The grid "
        f"is k x b x i in {axes} ({n_grid} points).\n\n"
        f"{variants_table(record)}\n\n## Where f_obj comes from (default contact)\n\n"
        f"{decomposition_table(record)}\n"
    )


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--out",
        type=Path,
        default=Path("docs/contact_study.md"),
        help="Markdown file to write (default: docs/contact_study.md); its record is the "
        "same name with .json",
    )
    parser.add_argument(
        "--results",
        type=Path,
        default=None,
        help="a reproduce_paper results.json whose best gains are studied too",
    )
    parser.add_argument("--threads", type=int, default=None, help="worker threads (default all)")
    args = parser.parse_args(argv)
    if args.threads is not None and args.threads < 1:
        parser.error(f"--threads {args.threads} is invalid: at least 1")
    if args.results is not None and not args.results.is_file():
        parser.error(f"--results {args.results}: no such file")
    t0 = time.perf_counter()
    named = named_gains(args.results)
    rows = run(named, args.threads)
    parts = decomposition({k: v for k, v in named.items() if "optimum" not in k or "our" in k})
    cmd = "python -m experiments.studies.contact" + (
        f" --results {args.results}" if args.results else ""
    )
    record = {
        "command": cmd,
        "wall_s": time.perf_counter() - t0,
        "grid_axes": [list(ax) for ax in GRID_AXES],
        "gains": {name: g.tolist() for name, g in named.items()},
        "variants": rows,
        "decomposition": parts,
    }
    write_json(args.out.with_suffix(".json"), record)
    text = markdown(record)
    write_atomic(args.out, text)
    print(text)
    print(f"wrote {args.out} and {args.out.with_suffix('.json')}")


if __name__ == "__main__":
    main()
