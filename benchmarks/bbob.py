"""The Bees Algorithm and its peers on the COCO ``bbob`` suite (``cocoex``), scored by ``cocopp``.

Runs every solver on the 24 noiseless ``bbob`` functions at the chosen dimensions, instances
and budgets (``budget = factor * d`` evaluations), one ``cocoex`` observer folder per
(solver, budget, dimension) cell under ``OUT/exdata/b<factor>/<solver>/d<dim>``. A cell that
finished holds ``done.json`` and is skipped on a rerun (a killed run loses only its
unfinished cells). Two worker processes at most.

Solvers: the adapters of ``experiments.league.optimizers`` (one call, ``run_optimizer``, shared with
the league; each peer with its own defaults, see ``experiments.league.optimizers.SETTINGS``):
``bees`` (Table 1 colony, default budget-adaptive shrink/stlim), ``bees-pypi``
(``bees-algorithm`` defaults), ``niapy-bees``, ``mealpy-bees`` (as shipped), ``cmaes`` (IPOP),
``de`` (scipy defaults, ``polish=False``), ``random``. ``--tune`` adds the ``BEES_VARIANTS``.

The objective stops a run as soon as cocoex reports the final target f_opt + 1e-8 hit (the
COCO convention); a solver that stops on its own with budget left (DE at its ``tol``) is
restarted with a fresh seed, as in COCO's example experiment. Evaluations never exceed the
budget (checked per run).

Usage::

    python benchmarks/bbob.py --quick                 # smoke run, about a minute
    benchmarks/bbob_published.sh                      # the published runs (docs/bbob.md)
    python benchmarks/bbob.py --out results/bbob --report-only --docs docs   # table + figures
    python benchmarks/bbob.py --render docs/bbob.md   # its tables from docs/bbob/*.jsonl

Requirements: ``pip install -r benchmarks/requirements-bbob.txt``.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any

import numpy as np

import bees
from experiments.io import write_atomic
from experiments.league.optimizers import OPTIMIZERS, BudgetExhausted, run_optimizer

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

TARGETS = 10.0 ** np.linspace(2, -8, 51)
"""The 51 bbob targets f - f_opt = 10^2 ... 10^-8 (cocopp's ECDF targets)."""

DIMS = (2, 3, 5, 10)
FACTORS = (1000, 10000)
PUBLISHED_INSTANCES = frozenset((*range(1, 6), *range(81, 91)))
"""The instances of the published tables (docs/bbob.md); ``--tune`` refuses them."""
FUNCTIONS = tuple(range(1, 25))


#: The solvers of issue 11: the adapters of experiments.league.optimizers less ``tpe`` (a
#: hyperparameter sampler, not a BBOB peer).
SOLVERS: tuple[str, ...] = tuple(name for name in OPTIMIZERS if name != "tpe")

BEES_VARIANTS: dict[str, dict[str, Any]] = {
    # The defaults before the patch could widen (grow=1), and the options tried against them.
    "bees-no-grow": {"grow": 1.0},
    "bees-no-grow-restart-recruits": {"grow": 1.0, "restart": "recruits"},
    # Widening an improving patch by a fixed factor, or by the factor that balances the shrink
    # at a success rate p (grow = shrink ** (-(1 - p) / p); p = 0.5 is the default 1 / shrink).
    "bees-grow-1.2": {"grow": 1.2},
    "bees-grow-1.5": {"grow": 1.5},
    "bees-grow-p0.33": {"balance": 1 / 3},
    "bees-grow-p0.4": {"balance": 0.4},
    "bees-grow-p0.6": {"balance": 0.6},
    # Not Table 1: bees-algorithm's default colony (10 scouts + 5 sites, 1 elite, 15/10
    # foragers, whole-box patches) in our implementation, to separate colony from code.
    "bees-pypi-colony": {"n": 15, "m": 5, "e": 1, "nep": 15, "nsp": 10, "ngh": 0.5},
}
"""Settings compared by ``--tune`` (on instances disjoint from the published ones) against the
default ``bees``: ``grow`` fixed or balancing the shrink at another success rate
(``balance``), and the defaults without widening (``grow=1``), alone and with bees-algorithm's
``restart`` rule; every other setting is the default's."""

_SCHEDULE_KEYS = ("fraction", "reduction", "shrink_range", "abandon_at", "balance")


def _variant(name: str, budget: int) -> dict[str, Any]:
    """The ``bees.minimize`` keywords of ``BEES_VARIANTS[name]`` (Table 1 unless overridden,
    explicit shrink/stlim)."""
    from bees.schedule import ABANDON_AT, auto_shrink, auto_stlim
    from controllers.paper import TABLE1

    spec = {**TABLE1, **BEES_VARIANTS[name]}
    rule = {k: spec.pop(k) for k in _SCHEDULE_KEYS if k in spec}
    if rule:
        abandon = rule.pop("abandon_at", ABANDON_AT)
        balance = rule.pop("balance", None)
        t = spec
        batch = t["e"] * t["nep"] + (t["m"] - t["e"]) * t["nsp"] + t["n"] - t["m"]
        first = spec.get("n_init", t["n"])
        shrink = auto_shrink((budget - first) // batch, **rule)
        spec.update(shrink=shrink, stlim=auto_stlim(shrink, abandon_at=abandon))
        if balance is not None:
            spec["grow"] = shrink ** (-(1 - balance) / balance)
    return spec


def run_seed(fid: int, iid: int, dim: int) -> int:
    """The seed of one run: a function of the problem only, the same for every solver."""
    return 100_000 * fid + 1000 * dim + iid


def solve(solver: str, problem: Any, budget: int, seed: int) -> int:
    """Run ``solver`` on one ``cocoex`` problem within ``budget`` evaluations.

    The objective stops the run (``BudgetExhausted``) once cocoex reports the final target
    f_opt + 1e-8 hit (the COCO convention); a solver that stops on its own with budget left
    is restarted independently with the next seed, as in COCO's example experiment.

    Returns:
        The number of restarts (0 when the first run used the budget or hit the target).
    """
    box = np.c_[problem.lower_bounds, problem.upper_bounds].astype(float)

    def fun(x: np.ndarray) -> np.ndarray:
        out = np.empty(x.shape[0])
        for i, row in enumerate(x):
            if problem.final_target_hit:
                raise BudgetExhausted
            out[i] = problem(row)
        return out

    restarts = -1
    while problem.evaluations < budget and not problem.final_target_hit:
        restarts += 1
        left = budget - problem.evaluations
        run = seed + 7919 * restarts
        if solver in BEES_VARIANTS:
            try:
                bees.minimize(
                    fun, box, vectorized=True, max_evals=left, seed=run, **_variant(solver, budget)
                )
            except BudgetExhausted:
                pass
        else:
            run_optimizer(solver, fun, box, max_evals=left, seed=run, vectorized=True)
    if problem.evaluations > budget:
        raise RuntimeError(f"{solver} spent {problem.evaluations} > {budget} evaluations")
    return max(restarts, 0)


# ---------------------------------------------------------------------------- cells


def cell_dir(out: Path, solver: str, factor: int, dim: int) -> Path:
    """The observer folder of one (solver, budget, dimension) cell."""
    return out / "exdata" / f"b{factor}" / solver / f"d{dim}"


def _fopts(folder: Path) -> dict[tuple[int, int], float]:
    """f_opt per (function, run index) from the headers the bbob observer writes."""
    fopt: dict[tuple[int, int], float] = {}
    for dat in folder.rglob("*.dat"):
        fid = int(dat.name.split("_f")[1].split("_")[0])
        k = 0
        for line in dat.read_text().splitlines():
            if line.startswith("%") and "Fopt (" in line:
                fopt[(fid, k)] = float(line.split("Fopt (")[1].split(")")[0])
                k += 1
    return fopt


def run_cell(job: tuple[str, int, int, Sequence[int], Sequence[int], str]) -> dict[str, Any]:
    """Run one (solver, factor, dim) cell over ``functions`` x ``instances``; write done.json."""
    import cocoex

    solver, factor, dim, functions, instances, out = job
    folder = cell_dir(Path(out), solver, factor, dim)
    if folder.exists():
        shutil.rmtree(folder)  # an unfinished cell starts over
    folder.parent.mkdir(parents=True, exist_ok=True)
    tmp = folder.parent / f"_tmp_d{dim}"
    shutil.rmtree(tmp, ignore_errors=True)
    t0 = time.process_time()
    runs = []
    suite = cocoex.Suite(
        "bbob",
        f"instances: {','.join(map(str, instances))}",
        f"dimensions: {dim} function_indices: {','.join(map(str, functions))}",
    )
    observer = cocoex.Observer(
        "bbob",
        f"outer_folder: {folder.parent} result_folder: {tmp.name} algorithm_name: {solver}",
    )
    for problem in suite:
        problem.observe_with(observer)
        fid, iid = int(problem.id_function), int(problem.id_instance)
        restarts = solve(solver, problem, factor * dim, run_seed(fid, iid, dim))
        runs.append(
            {
                "f": fid,
                "i": iid,
                "nfev": int(problem.evaluations),
                "best": float(problem.best_observed_fvalue1),
                "hit": bool(problem.final_target_hit),
                "restarts": restarts,
            }
        )
        problem.free()
    del observer, suite
    tmp.rename(folder)
    fopt = _fopts(folder)
    seen: dict[int, int] = {}
    for r in runs:
        k = seen.get(r["f"], 0)
        seen[r["f"]] = k + 1
        r["delta"] = r["best"] - fopt[(r["f"], k)]
    record = {
        "solver": solver,
        "factor": factor,
        "dim": dim,
        "cpu_s": time.process_time() - t0,
        "runs": runs,
    }
    (folder / "done.json").write_text(json.dumps(record))
    return record


def solved_fraction(runs: Sequence[dict[str, Any]]) -> float:
    """Mean over runs of the fraction of the 51 targets reached (f - f_opt <= target)."""
    if not runs:
        return float("nan")
    # A run that hit the final target (cocoex's own check) reached all of them.
    deltas = np.array([-np.inf if r.get("hit") else r["delta"] for r in runs])
    return float(np.mean(deltas[:, None] <= TARGETS[None, :] * (1 + 1e-12)))


def run_all(
    out: Path,
    cells: Sequence[tuple[str, int, int]],
    functions: Sequence[int],
    instances: Sequence[int],
    workers: int,
) -> list[dict[str, Any]]:
    """Run every unfinished (solver, factor, dim) cell on ``workers`` processes.

    Cells run in the given order (the published run lists the cheap, complete matrix first),
    so a run cut short leaves whole cells behind and a rerun resumes the rest.

    Returns:
        The done records of all ``cells`` (finished earlier or now).
    """
    from tqdm import tqdm

    jobs, records = [], []
    for solver, factor, dim in cells:
        done = cell_dir(out, solver, factor, dim) / "done.json"
        if done.exists():
            records.append(json.loads(done.read_text()))
        else:
            jobs.append((solver, factor, dim, tuple(functions), tuple(instances), str(out)))
    bar = tqdm(total=len(jobs), desc="bbob cells", unit="cell")
    if workers <= 1:
        for job in jobs:
            records.append(run_cell(job))
            bar.update()
    else:
        with ProcessPoolExecutor(workers) as pool:
            futures = [pool.submit(run_cell, job) for job in jobs]
            for fut in as_completed(futures):
                rec = fut.result()
                records.append(rec)
                bar.set_postfix_str(f"{rec['solver']} b{rec['factor']} d{rec['dim']}")
                bar.update()
    bar.close()
    return records


RUN_FIELDS = ("f", "i", "nfev", "delta", "hit", "restarts")
"""The fields of one run in a published record, in the order of its row."""


def write_records(path: Path, records: Sequence[dict[str, Any]], instances: Sequence[int]) -> None:
    """The per-run records of finished cells as JSON lines (one cell a line, one row a run).

    These are what docs/bbob.md's tables are computed from: ``read_records`` gives back the
    records ``table`` takes, ``f - f_opt`` to full precision.
    """
    lines = []
    for r in records:
        rows = [[run[k] for k in RUN_FIELDS] for run in r["runs"]]
        cell = {k: r[k] for k in ("solver", "factor", "dim")}
        lines.append(json.dumps({**cell, "instances": list(instances), "cpu_s": r["cpu_s"],
                                 "runs": rows}))  # fmt: skip
    write_atomic(path, "\n".join(lines) + "\n")


def read_records(path: Path) -> list[dict[str, Any]]:
    """The cell records of a file written by ``write_records`` (``run_cell``'s format)."""
    records = []
    for line in path.read_text().splitlines():
        cell = json.loads(line)
        cell["runs"] = [dict(zip(RUN_FIELDS, row, strict=True)) for row in cell["runs"]]
        records.append(cell)
    return records


MARKER = "<!-- bbob-table: "
"""Starts the line before each table of docs/bbob.md: ``<!-- bbob-table: FILE SOLVERS -->``
(FILE relative to the page's folder, SOLVERS comma-separated, the table's rows in order)."""


def render_page(text: str, folder: Path) -> str:
    """``text`` (docs/bbob.md) with every marked table recomputed from its records.

    The block after a marker is the table and its CPU line, exactly as ``table`` prints them.
    """
    lines = text.split("\n")
    out: list[str] = []
    k = 0
    while k < len(lines):
        line = lines[k]
        out.append(line)
        k += 1
        if not line.startswith(MARKER):
            continue
        name, solvers = line[len(MARKER) :].removesuffix(" -->").split()
        out.extend(table(read_records(folder / name), solvers.split(",")).split("\n"))
        while k < len(lines) and lines[k].startswith("|"):
            k += 1  # the old table
        if k + 1 < len(lines) and not lines[k] and lines[k + 1].startswith("CPU time of these"):
            k += 2  # and its CPU line
    return "\n".join(out)


def parse_only(text: str) -> dict[tuple[int, int], list[str]]:
    """``"10000x10=bees+bees-pypi,..."`` -> ``{(10000, 10): ["bees", "bees-pypi"]}``."""
    only: dict[tuple[int, int], list[str]] = {}
    for item in filter(None, text.split(",")):
        cell, _, names = item.partition("=")
        factor, _, dim = cell.partition("x")
        only[(int(factor), int(dim))] = [n for n in names.split("+") if n]
    return only


def table(records: Sequence[dict[str, Any]], solvers: Sequence[str]) -> str:
    """Markdown table: solved fraction of (function, instance, target) per budget and dim."""
    cells = {(r["solver"], r["factor"], r["dim"]): r for r in records}
    factors = sorted({r["factor"] for r in records})
    dims = sorted({r["dim"] for r in records})
    cols = [(f, d) for f in factors for d in dims if any((s, f, d) in cells for s in solvers)]
    head = "| solver | " + " | ".join(f"{f}·d, d={d}" for f, d in cols) + " |"
    lines = [head, "|---|" + "---|" * len(cols)]
    for s in solvers:
        vals = []
        for f, d in cols:
            rec = cells.get((s, f, d))
            vals.append("—" if rec is None else f"{solved_fraction(rec['runs']):.3f}")
        lines.append(f"| {s} | " + " | ".join(vals) + " |")
    cpu = sum(r["cpu_s"] for r in records)
    lines.append("")
    lines.append(f"CPU time of these cells: {cpu:.0f} s.")
    return "\n".join(lines)


def figures(
    out: Path, docs: Path, solvers: Sequence[str], factors: Sequence[int], prefix: str = "ecdf"
) -> list[Path]:
    """Run cocopp per budget on the finished cells; copy the all-function ECDFs to
    ``docs/bbob/<prefix>_b<factor>_<d>D.png``."""
    import matplotlib

    matplotlib.use("Agg")
    import cocopp

    cocopp.genericsettings.figure_file_formats = ["png"]
    cocopp.genericsettings.isConv = False
    # Only the ECDFs are published: skip per-function ECDFs, tables, scatter and loss plots.
    cocopp.genericsettings.isRldOnSingleFcts = False
    cocopp.genericsettings.isTab = False
    cocopp.genericsettings.isScatter = False
    cocopp.genericsettings.isLogLoss = False
    cocopp.genericsettings.len_of_names_in_pprldmany_legend = 16  # "bees-pypi-colony"
    made = []
    target = docs / "bbob"
    target.mkdir(parents=True, exist_ok=True)
    for factor in factors:
        folders = [str(out / "exdata" / f"b{factor}" / s) for s in solvers]
        folders = [f for f in folders if Path(f).exists()]
        if not folders:
            continue
        pp = out / f"ppdata_b{factor}"
        shutil.rmtree(pp, ignore_errors=True)
        cocopp.main(["-o", str(pp), "--no-svg", *folders])
        for png in sorted(pp.rglob("pprldmany_*D_noiselessall.png")):
            dest = target / f"{prefix}_b{factor}_{png.name.split('_')[1]}.png"
            shutil.copyfile(png, dest)
            made.append(dest)
    return made


def _ints(text: str) -> list[int]:
    out: list[int] = []
    for part in text.split(","):
        if "-" in part:
            a, b = part.split("-")
            out.extend(range(int(a), int(b) + 1))
        else:
            out.append(int(part))
    return out


def main(argv: list[str] | None = None) -> None:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0],
        epilog="solvers: " + ", ".join(SOLVERS) + "; --tune variants: " + ", ".join(BEES_VARIANTS),
    )
    parser.add_argument("--out", type=Path, default=Path("results/bbob"), help="output folder")
    parser.add_argument(
        "--solvers", default=None, help="comma-separated names (default: all SOLVERS)"
    )
    parser.add_argument(
        "--only",
        default="",
        help="solvers of chosen cells, e.g. 10000x10=bees+bees-pypi (FACTORxDIM=NAMES, "
        "comma-separated; an empty NAMES leaves the cell out)",
    )
    parser.add_argument("--dims", default="2,3,5,10", help="dimensions, e.g. 2,3,5")
    parser.add_argument("--factors", default="1000,10000", help="budgets as multiples of d")
    parser.add_argument("--functions", default="1-24", help="bbob function ids, e.g. 1-24")
    parser.add_argument(
        "--instances",
        default="1-5",
        help="bbob instance ids, e.g. 1-5 or 1-5,81-90 (71-80 are the tuning instances)",
    )
    parser.add_argument("--workers", type=int, default=2, choices=(1, 2), help="processes")
    parser.add_argument("--quick", action="store_true", help="smoke run: d=2, f1,f15, i1, 100·d")
    parser.add_argument(
        "--tune",
        action="store_true",
        help="compare bees, bees-pypi and the BEES_VARIANTS (or --solvers) on tuning "
        "instances (default 71-75; never the published 1-5, 81-90): every solver at d=5,10, "
        "bees, bees-pypi and bees-no-grow at d=2,3, both budgets, into OUT/tune/iA-B",
    )
    parser.add_argument("--report-only", action="store_true", help="no new runs: table/figures")
    parser.add_argument(
        "--publish",
        type=Path,
        default=None,
        help="also write the per-run records of the table's cells to this JSON-lines file "
        "(docs/bbob/*.jsonl: what docs/bbob.md's tables are computed from)",
    )
    parser.add_argument(
        "--render",
        type=Path,
        default=None,
        metavar="PAGE",
        help="no runs: recompute every marked table of PAGE (docs/bbob.md) from its records",
    )
    parser.add_argument(
        "--records",
        type=Path,
        default=None,
        help="with --report-only: read the cells from a file written by --publish, not OUT",
    )
    parser.add_argument("--docs", type=Path, default=None, help="write figures under DOCS/bbob")
    parser.add_argument(
        "--figure-prefix", default="ecdf", help="figure names PREFIX_b<factor>_<d>D.png"
    )
    args = parser.parse_args(argv)
    if args.render is not None:
        if not args.render.is_file():
            parser.error(f"--render {args.render}: no such file")
        args.render.write_text(render_page(args.render.read_text(), args.render.parent))
        print(f"rendered {args.render}")
        return
    solvers = [s for s in (args.solvers or ",".join(SOLVERS)).split(",") if s]
    unknown = [s for s in solvers if s not in SOLVERS and s not in BEES_VARIANTS]
    if unknown:
        parser.error(f"--solvers: unknown {unknown}; known: {', '.join(SOLVERS)}")
    dims, factors = _ints(args.dims), _ints(args.factors)
    functions, instances = _ints(args.functions), _ints(args.instances)
    if args.quick:
        dims, factors, functions, instances = [2], [100], [1, 15], [1]
        if args.out == Path("results/bbob"):
            args.out = Path("results/bbob-quick")
    only: dict[tuple[int, int], list[str]] = {}
    if args.tune:
        if args.instances == "1-5":  # never tune on the published instances
            instances = list(range(71, 76))
        if set(instances) & PUBLISHED_INSTANCES:
            parser.error(f"--tune: instances {args.instances} overlap the published ones")
        if args.solvers is None:
            solvers = ["bees", "bees-pypi", *(v for v in BEES_VARIANTS if v != "bees-pypi-colony")]
        dims = [2, 3, 5, 10]
        few = [s for s in ("bees", "bees-pypi", "bees-no-grow") if s in solvers]
        only = {(f, d): few for f in factors for d in (2, 3)}  # low dimensions: a check
        args.out = args.out / "tune" / f"i{instances[0]}-{instances[-1]}"
    try:
        only.update(parse_only(args.only))
    except ValueError:
        parser.error(f"--only: expected FACTORxDIM=NAME+NAME,..., got {args.only!r}")
    bad = sorted({n for names in only.values() for n in names} - set(solvers))
    if bad:
        parser.error(f"--only: {bad} not among --solvers")
    # Budget by budget, dimension by dimension: the small cells first.
    cells = [(s, f, d) for f in factors for d in dims for s in only.get((f, d), solvers)]
    t = time.perf_counter()
    if args.records is not None and not args.report_only:
        parser.error("--records: only with --report-only")
    if args.records is not None:
        if not args.records.is_file():
            parser.error(f"--records {args.records}: no such file")
        wanted = set(cells)
        records = [
            r for r in read_records(args.records) if (r["solver"], r["factor"], r["dim"]) in wanted
        ]
    elif args.report_only:
        records = []
        for s, f, d in cells:
            done = cell_dir(args.out, s, f, d) / "done.json"
            if done.exists():
                records.append(json.loads(done.read_text()))
    else:
        records = run_all(args.out, cells, functions, instances, args.workers)
    print(
        f"\n# bbob: functions {args.functions if not args.quick else '1,15'}, "
        f"instances {instances}, dims {dims}, budgets {factors} x d, "
        f"per-cell solvers {args.only or 'all'}\n"
    )
    print(table(records, solvers))
    if args.publish is not None:
        write_records(args.publish, records, instances)
        print(f"records: {args.publish} ({len(records)} cells)")
    if args.docs is not None:
        for path in figures(args.out, args.docs, solvers, factors, args.figure_prefix):
            print(f"figure: {path} ({path.stat().st_size // 1024} kB)")
    print(f"\nwall time: {time.perf_counter() - t:.0f} s")


if __name__ == "__main__":
    main()
