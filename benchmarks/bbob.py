"""The Bees Algorithm and its peers on the COCO ``bbob`` suite (``cocoex``), scored by ``cocopp``.

Runs every solver on the 24 noiseless ``bbob`` functions at the chosen dimensions, instances
and budgets (``budget = factor * d`` evaluations), one ``cocoex`` observer folder per
(solver, budget, dimension) cell under ``OUT/exdata/b<factor>/<solver>/d<dim>``. A cell that
finished holds ``done.json`` and is skipped on a rerun (a killed run loses only its
unfinished cells). Two worker processes at most.

Solvers, each with its own defaults (``--help`` lists them):

* ``bees``: this repository's ``bees.minimize``, Table 1 colony (controllers.paper.TABLE1),
  default (budget-adaptive) ``shrink``/``stlim``;
* ``bees-pypi``: the PyPI ``bees-algorithm`` package, ``BeesParameters()`` and its default
  whole-box initial neighbourhood;
* ``niapy-bees``: NiaPy's ``BeesAlgorithm()`` (defaults);
* ``mealpy-bees``: mealpy's ``BeesA.OriginalBeesA()`` (defaults);
* ``cmaes``: ``cma.fmin2``, x0 uniform in [-4, 4]^d, sigma0 = 2 (0.2 * range, the
  authors' advice for bbob), IPOP restarts (``restarts=9, incpopsize=2``);
* ``de``: ``scipy.optimize.differential_evolution`` defaults except ``vectorized=True``
  (hence ``updating="deferred"``, for speed), restarted with a fresh seed while budget is
  left (it stops by its own ``tol``; its default L-BFGS-B polish runs inside the budget);
* ``random``: uniform random search in [-5, 5]^d.

Every objective call goes through one counter that cuts the run at exactly ``budget``
evaluations (or as soon as the final target f_opt + 1e-8 is hit, the COCO convention).

Usage::

    python benchmarks/bbob.py --quick                 # smoke run, about a minute
    python benchmarks/bbob.py --out runs/bbob         # the published run (see docs/bbob.md)
    python benchmarks/bbob.py --out runs/bbob --report-only --docs docs   # table + figures

Requirements: ``pip install -r benchmarks/requirements-bbob.txt``.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import time
import warnings
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

TARGETS = 10.0 ** np.linspace(2, -8, 51)
"""The 51 bbob targets f - f_opt = 10^2 ... 10^-8 (cocopp's ECDF targets)."""

DIMS = (2, 3, 5, 10)
FACTORS = (1000, 10000)
INSTANCES = (1, 2, 3, 4, 5)
FUNCTIONS = tuple(range(1, 25))


class BudgetExhausted(Exception):
    """Raised by :class:`Counter` once the budget is spent or the final target is hit."""


class Counter:
    """Vectorized wrapper of a ``cocoex`` problem: counts, cuts at ``budget``, tracks the best.

    ``counter(X)`` evaluates the rows of ``X`` (shape ``(N, d)`` or ``(d,)``) one by one; when
    the budget runs out (or the final target is hit) mid-batch it evaluates the rows that fit,
    then raises :class:`BudgetExhausted`.
    """

    def __init__(self, problem: Any, budget: int) -> None:
        self.problem = problem
        self.budget = int(budget)
        self.nfev = 0
        self.best = np.inf

    def __call__(self, x: Any) -> np.ndarray:
        x = np.atleast_2d(np.asarray(x, dtype=float))
        out = np.empty(x.shape[0])
        for i, row in enumerate(x):
            if self.nfev >= self.budget or self.problem.final_target_hit:
                raise BudgetExhausted
            out[i] = self.problem(row)
            self.nfev += 1
        self.best = min(self.best, float(out.min()))
        return out

    def scalar(self, x: Any) -> float:
        """One point, one value (for solvers that call the objective per point)."""
        return float(self(np.asarray(x, dtype=float)[None, :])[0])


# ---------------------------------------------------------------------------- solvers
# Each takes (counter, lower, upper, seed) and runs until Counter raises BudgetExhausted.


def run_bees(counter: Counter, lower: np.ndarray, upper: np.ndarray, seed: int) -> None:
    import bees
    from controllers.paper import TABLE1

    bounds = list(zip(lower, upper, strict=True))
    bees.minimize(counter, bounds, vectorized=True, max_evals=counter.budget, seed=seed, **TABLE1)


BEES_VARIANTS: dict[str, dict[str, Any]] = {
    "bees-fixed-0.95-30": {"shrink": 0.95, "stlim": 30},  # the fixed defaults before issue 11
    "bees-fixed-0.8-10": {"shrink": 0.8, "stlim": 10},  # bees-algorithm's shrink and stlim
    "bees-auto": {},  # the shipped rule (bees.schedule), spelled out
    "bees-frac-0.5": {"fraction": 0.5},
    "bees-frac-0.125": {"fraction": 0.125},
    "bees-reduction-1e-6": {"reduction": 1e-6},
    "bees-abandon-0.03": {"abandon_at": 0.03},
    "bees-cap-0.98": {"shrink_range": (0.5, 0.98)},
}
"""Schedules compared by ``--tune`` (on instances disjoint from the published ones)."""


def run_bees_variant(
    name: str, counter: Counter, lower: np.ndarray, upper: np.ndarray, seed: int
) -> None:
    """``bees`` with the shrink/stlim of ``BEES_VARIANTS[name]`` passed explicitly."""
    import bees
    from bees.schedule import auto_shrink, auto_stlim
    from controllers.paper import TABLE1

    spec = dict(BEES_VARIANTS[name])
    if "shrink" not in spec:
        abandon = spec.pop("abandon_at", bees.schedule.ABANDON_AT)
        t = TABLE1
        batch = t["e"] * t["nep"] + (t["m"] - t["e"]) * t["nsp"] + t["n"] - t["m"]
        shrink = auto_shrink((counter.budget - t["n"]) // batch, **spec)
        spec = {"shrink": shrink, "stlim": auto_stlim(shrink, abandon_at=abandon)}
    bounds = list(zip(lower, upper, strict=True))
    bees.minimize(
        counter, bounds, vectorized=True, max_evals=counter.budget, seed=seed, **TABLE1, **spec
    )


def run_bees_pypi(counter: Counter, lower: np.ndarray, upper: np.ndarray, seed: int) -> None:
    from bees_algorithm import BeesAlgorithm, SearchSpace

    space = SearchSpace(lower=lower, upper=upper)  # default initial_ngh: the whole box
    alg = BeesAlgorithm(counter, space, direction="minimize", vectorized=True, seed=seed)
    while True:
        alg.step()


def run_niapy_bees(counter: Counter, lower: np.ndarray, upper: np.ndarray, seed: int) -> None:
    from niapy.algorithms.basic import BeesAlgorithm
    from niapy.problems import Problem
    from niapy.task import Task

    class Wrapped(Problem):
        def _evaluate(self, x: np.ndarray) -> float:
            return counter.scalar(x)

    task = Task(Wrapped(lower.size, lower, upper), max_evals=counter.budget)
    algo = BeesAlgorithm(seed=seed)
    algo.run(task)  # in a worker process NiaPy stores exceptions instead of raising them
    exc = getattr(algo, "exception", None)
    if exc is not None and not isinstance(exc, BudgetExhausted):
        raise exc
    raise BudgetExhausted


def run_mealpy_bees(counter: Counter, lower: np.ndarray, upper: np.ndarray, seed: int) -> None:
    from mealpy import FloatVar
    from mealpy.swarm_based.BeesA import OriginalBeesA

    problem = {
        "bounds": FloatVar(lb=lower.tolist(), ub=upper.tolist()),
        "obj_func": counter.scalar,
        "minmax": "min",
        "log_to": None,
    }
    OriginalBeesA().solve(problem, termination={"max_fe": counter.budget}, seed=seed)
    raise BudgetExhausted


def run_cmaes(counter: Counter, lower: np.ndarray, upper: np.ndarray, seed: int) -> None:
    import cma

    rng = np.random.default_rng(seed)
    x0 = rng.uniform(-4.0, 4.0, lower.size)
    opts = {
        "bounds": [lower.tolist(), upper.tolist()],
        "maxfevals": counter.budget,
        "verbose": -9,
        "seed": seed + 1,
    }
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        cma.fmin2(
            None,
            x0,
            2.0,
            opts,
            restarts=9,
            incpopsize=2,
            parallel_objective=lambda xs: counter(np.array(xs)).tolist(),
        )
    while True:  # cma stopped (all restarts done) with budget left: spend it at random
        counter(lower + rng.random((100, lower.size)) * (upper - lower))


def run_de(counter: Counter, lower: np.ndarray, upper: np.ndarray, seed: int) -> None:
    from scipy.optimize import differential_evolution

    rng = np.random.default_rng(seed)
    bounds = list(zip(lower, upper, strict=True))
    while True:  # independent restarts while budget is left
        # vectorized (which implies updating="deferred") only because scipy's per-point
        # loop costs ~90 us an evaluation here; otherwise scipy's defaults.
        differential_evolution(
            lambda x: counter(x.T), bounds, rng=rng, vectorized=True, updating="deferred"
        )


def run_random(counter: Counter, lower: np.ndarray, upper: np.ndarray, seed: int) -> None:
    rng = np.random.default_rng(seed)
    while True:
        counter(lower + rng.random((100, lower.size)) * (upper - lower))


SOLVERS: dict[str, Callable[[Counter, np.ndarray, np.ndarray, int], None]] = {
    "bees": run_bees,
    "bees-pypi": run_bees_pypi,
    "niapy-bees": run_niapy_bees,
    "mealpy-bees": run_mealpy_bees,
    "cmaes": run_cmaes,
    "de": run_de,
    "random": run_random,
}


def run_seed(fid: int, iid: int, dim: int) -> int:
    """The seed of one run: a function of the problem only, the same for every solver."""
    return 100_000 * fid + 1000 * dim + iid


def solve(solver: str, problem: Any, budget: int, seed: int) -> Counter:
    """Run ``solver`` on one ``cocoex`` problem for ``budget`` evaluations; return the counter."""
    counter = Counter(problem, budget)
    lower = np.asarray(problem.lower_bounds, dtype=float)
    upper = np.asarray(problem.upper_bounds, dtype=float)
    try:
        if solver in BEES_VARIANTS:
            run_bees_variant(solver, counter, lower, upper, seed)
        else:
            SOLVERS[solver](counter, lower, upper, seed)
    except BudgetExhausted:
        pass
    if counter.nfev < budget and not problem.final_target_hit:
        raise RuntimeError(f"{solver} stopped after {counter.nfev} of {budget} evaluations")
    return counter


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
        "",
        f"dimensions: {dim} function_indices: {','.join(map(str, functions))} "
        f"instance_indices: {','.join(map(str, instances))}",
    )
    observer = cocoex.Observer(
        "bbob",
        f"outer_folder: {folder.parent} result_folder: {tmp.name} algorithm_name: {solver}",
    )
    for problem in suite:
        problem.observe_with(observer)
        fid, iid = int(problem.id_function), int(problem.id_instance)
        counter = solve(solver, problem, factor * dim, run_seed(fid, iid, dim))
        runs.append({"f": fid, "i": iid, "nfev": counter.nfev, "best": counter.best})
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
    solvers: Sequence[str],
    factors: Sequence[int],
    dims: Sequence[int],
    functions: Sequence[int],
    instances: Sequence[int],
    workers: int,
) -> list[dict[str, Any]]:
    """Run every unfinished cell (``workers`` processes) and return all done records."""
    from tqdm import tqdm

    jobs, records = [], []
    for factor in factors:
        for dim in dims:
            for solver in solvers:
                done = cell_dir(out, solver, factor, dim) / "done.json"
                if done.exists():
                    records.append(json.loads(done.read_text()))
                else:
                    jobs.append((solver, factor, dim, tuple(functions), tuple(instances), str(out)))
    # The biggest cells first, so the two workers finish together.
    jobs.sort(key=lambda j: -j[1] * j[2])
    bar = tqdm(total=len(jobs), desc="bbob cells", unit="cell")
    if workers <= 1:
        for job in jobs:
            records.append(run_cell(job))
            bar.update()
    else:
        with ProcessPoolExecutor(workers) as pool:
            futures = {pool.submit(run_cell, job): job for job in jobs}
            for fut in as_completed(futures):
                rec = fut.result()
                records.append(rec)
                bar.set_postfix_str(f"{rec['solver']} b{rec['factor']} d{rec['dim']}")
                bar.update()
    bar.close()
    return records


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


def figures(out: Path, docs: Path, solvers: Sequence[str], factors: Sequence[int]) -> list[Path]:
    """Run cocopp per budget on the finished cells; copy the all-function ECDFs to ``docs``."""
    import matplotlib

    matplotlib.use("Agg")
    import cocopp

    cocopp.genericsettings.figure_file_formats = ["png"]
    cocopp.genericsettings.isConv = False
    made = []
    target = docs / "bbob"
    target.mkdir(parents=True, exist_ok=True)
    for factor in factors:
        folders = [str(out / "exdata" / f"b{factor}" / s) for s in solvers]
        folders = [f for f in folders if Path(f).exists()]
        if not folders:
            continue
        pp = out / f"ppdata_b{factor}"
        cocopp.main(["-o", str(pp), "--no-svg", *folders])
        for png in sorted(pp.rglob("pprldmany_*D_noiselessall.png")):
            dest = target / f"ecdf_b{factor}_{png.name.split('_')[1]}.png"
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
        epilog="solvers: " + ", ".join(SOLVERS),
    )
    parser.add_argument("--out", type=Path, default=Path("runs/bbob"), help="output folder")
    parser.add_argument("--solvers", default=",".join(SOLVERS), help="comma-separated names")
    parser.add_argument("--dims", default="2,3,5,10", help="dimensions, e.g. 2,3,5")
    parser.add_argument("--factors", default="1000,10000", help="budgets as multiples of d")
    parser.add_argument("--functions", default="1-24", help="bbob function ids, e.g. 1-24")
    parser.add_argument("--instances", default="1-5", help="instance ids, e.g. 1-5")
    parser.add_argument(
        "--skip", default="", help="cells to leave out, e.g. 10000x10 (factor x dim), comma-sep"
    )
    parser.add_argument("--workers", type=int, default=2, choices=(1, 2), help="processes")
    parser.add_argument("--quick", action="store_true", help="smoke run: d=2, f1,f15, i1, 100·d")
    parser.add_argument(
        "--tune",
        action="store_true",
        help="compare the bees schedules of BEES_VARIANTS and bees-pypi on instances 6-7 "
        "(disjoint from the published 1-5), d=2,5, into OUT/tune",
    )
    parser.add_argument("--report-only", action="store_true", help="no new runs: table/figures")
    parser.add_argument("--docs", type=Path, default=None, help="write figures under DOCS/bbob")
    args = parser.parse_args(argv)
    solvers = [s for s in args.solvers.split(",") if s]
    unknown = [s for s in solvers if s not in SOLVERS and s not in BEES_VARIANTS]
    if unknown:
        parser.error(f"--solvers: unknown {unknown}; known: {', '.join(SOLVERS)}")
    dims, factors = _ints(args.dims), _ints(args.factors)
    functions, instances = _ints(args.functions), _ints(args.instances)
    if args.quick:
        dims, factors, functions, instances = [2], [100], [1, 15], [1]
        if args.out == Path("runs/bbob"):
            args.out = Path("runs/bbob-quick")
    if args.tune:
        solvers = [*BEES_VARIANTS, "bees-pypi"]
        dims, instances = [2, 5], [6, 7]
        args.out = args.out / "tune"
    skip = {tuple(map(int, s.split("x"))) for s in args.skip.split(",") if s}
    t = time.perf_counter()
    records = []
    for factor in factors:
        cell_dims = [d for d in dims if (factor, d) not in skip]
        if args.report_only:
            for d in cell_dims:
                for s in solvers:
                    done = cell_dir(args.out, s, factor, d) / "done.json"
                    if done.exists():
                        records.append(json.loads(done.read_text()))
        elif cell_dims:
            records += run_all(
                args.out, solvers, [factor], cell_dims, functions, instances, args.workers
            )
    print(
        f"\n# bbob: functions {args.functions if not args.quick else '1,15'}, "
        f"instances {instances}, dims {dims}, budgets {factors} x d "
        f"(skipped {sorted(skip) or 'none'})\n"
    )
    print(table(records, solvers))
    if args.docs is not None:
        for path in figures(args.out, args.docs, solvers, factors):
            print(f"figure: {path} ({path.stat().st_size // 1024} kB)")
    print(f"\nwall time: {time.perf_counter() - t:.0f} s")


if __name__ == "__main__":
    main()
