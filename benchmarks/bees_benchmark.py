"""Benchmark of ``bees`` against other optimizers at equal evaluation budgets.

Compares, over several seeds and at the same evaluation budget per problem:

* ``bees`` with the paper defaults (Pham et al. 2006, Table 1, plus the budget-adaptive
  shrink/stlim/grow defaults of :mod:`bees.schedule`), without widening (``grow=1``, the
  defaults before it), with the fixed shrink/stlim it had before issue 11 (0.95, 30) and
  with the best colony found by ``--colony-sweep``,
* ``scipy.optimize.differential_evolution`` (``polish=False``, ``tol=0``: all of the budget
  goes to DE itself),
* CMA-ES (``cma`` package, sigma0 = 0.3 * range, started uniformly at random in the box),
* uniform random search,
* the PyPI package ``bees-algorithm`` (GPL; only imported here, inside a function) with the
  Table 1 colony mapped onto its parameters (its own shrink and stlim: x0.8, 10) and with
  all of its own defaults.

``--standard`` runs the same optimizers on :data:`bees.problems.STANDARD` (Ackley-3,
Rastrigin-3, Rosenbrock-3, Griewank-3, Schwefel-2, Levy-3, Styblinski-Tang-3, Sphere-5) at
5 000 evaluations: the check of issue 11 (success = within 1e-3 of the optimum).

Every objective is wrapped in a counter that sees every evaluation, so "evaluations to
1e-3" (the first evaluation whose value is within 1e-3 of the optimum) and the budget cut
are measured identically for all optimizers. Also measured: optimizer overhead per
evaluation on a trivial vectorized objective, ``bees`` next to ``bees-algorithm``.

Usage::

    python benchmarks/bees_benchmark.py              # full run, 10 seeds
    python benchmarks/bees_benchmark.py --quick      # small budgets, 3 seeds
    python benchmarks/bees_benchmark.py --standard --jobs 2        # 5000 evals, STANDARD
    python benchmarks/bees_benchmark.py --seeds 20 --jobs 2
    python benchmarks/bees_benchmark.py --sweep --jobs 2             # shrink x stlim grid
    python benchmarks/bees_benchmark.py --fine-sweep --seeds 20 --jobs 2
    python benchmarks/bees_benchmark.py --colony-sweep --jobs 2      # colony sizes

Requirements: ``pip install -r benchmarks/requirements-bees.txt``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import warnings
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import bees
from bees.problems import PROBLEMS, STANDARD, Problem
from controllers.paper import TABLE1
from experiments.io import write_atomic
from experiments.league.optimizers import BudgetExhausted, Counter

TOL = 1e-3

PAPER: dict[str, Any] = dict(TABLE1)
"""Pham et al. (2006), Table 1; shrink/stlim/grow take the bees defaults."""

NO_GROW: dict[str, Any] = {**PAPER, "grow": 1.0}
"""Table 1 with the budget-adaptive shrink/stlim but patches that never widen (the defaults
before ``grow``)."""

OLD_FIXED: dict[str, Any] = {**PAPER, "shrink": 0.95, "stlim": 30, "grow": 1.0}
"""Table 1 with the fixed shrink/stlim defaults bees had before issue 11 (and no widening)."""

SUITES: dict[str, dict[str, Problem]] = {"classic": PROBLEMS, "standard": STANDARD}

STANDARD_BUDGET = 5000
"""Evaluations per run for ``--standard`` (issue 11's check)."""

TUNED = {"n": 6, "m": 4, "e": 2, "nep": 6, "nsp": 3, "ngh": 0.1}
"""Best single setting of ``--colony-sweep`` (all solvable problems, fewest evaluations)."""


def _counter(problem: Problem, budget: int) -> Counter:
    """The league's evaluation counter (exact budget, best-so-far history) on a problem."""
    return Counter(problem.fun, problem.dim, budget, vectorized=True)


def _error_and_hit(counter: Counter, problem: Problem) -> tuple[float, int | None]:
    """Final error f - f*, and the first evaluation within ``TOL`` of f* (None if never)."""
    hit = next((n for n, f in counter.history if f - problem.f_opt <= TOL), None)
    return counter.best_f - problem.f_opt, hit


# ---------------------------------------------------------------------------- optimizers


def run_bees(params: dict[str, Any]) -> Callable[[Problem, int, int, Counter], None]:
    def run(problem: Problem, budget: int, seed: int, counter: Counter) -> None:
        bees.minimize(
            counter, problem.bounds, vectorized=True, max_evals=budget, seed=seed, **params
        )

    return run


def run_de(problem: Problem, budget: int, seed: int, counter: Counter) -> None:
    from scipy.optimize import differential_evolution

    popsize = 15 * problem.dim
    try:
        differential_evolution(
            lambda x: counter(x.T),
            problem.bounds,
            maxiter=budget // popsize + 2,
            tol=0.0,
            atol=0.0,
            polish=False,
            vectorized=True,
            updating="deferred",
            rng=np.random.default_rng(seed),
        )
    except BudgetExhausted:
        pass


def run_cma(problem: Problem, budget: int, seed: int, counter: Counter) -> None:
    import cma

    lower, upper = np.array(problem.bounds).T
    rng = np.random.default_rng(seed)
    x0 = lower + rng.random(problem.dim) * (upper - lower)
    opts = {
        "bounds": [lower.tolist(), upper.tolist()],
        "seed": seed + 1,
        "verbose": -9,
        "maxfevals": budget,
    }
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        es = cma.CMAEvolutionStrategy(x0, 0.3 * float(np.mean(upper - lower)), opts)
        try:
            while not es.stop():
                xs = es.ask()
                es.tell(xs, counter(np.array(xs)).tolist())
        except BudgetExhausted:
            pass


def run_random(problem: Problem, budget: int, seed: int, counter: Counter) -> None:
    lower, upper = np.array(problem.bounds).T
    rng = np.random.default_rng(seed)
    while counter.nfev < budget:
        k = min(1000, budget - counter.nfev)
        counter(lower + rng.random((k, problem.dim)) * (upper - lower))


def _pypi_parameters(paper: bool) -> tuple[Any, float]:
    from bees_algorithm import BeesParameters

    if not paper:
        return BeesParameters(), 1.0
    # Table 1 colony: n - m = 3 extra scouts, m = 7 sites, e = 4 elite, nep = 5, nsp = 3.
    # bees-algorithm's ngh is a fraction of the full width (+-ngh/2 * range): 0.2 == our 0.1.
    # Shrink and stlim stay the package's own (shrink_factor=0.2, i.e. x0.8; stlim 10).
    params = BeesParameters(
        n_scouts=PAPER["n"] - PAPER["m"],
        n_sites=PAPER["m"],
        n_elite_sites=PAPER["e"],
        n_foragers_elite=PAPER["nep"],
        n_foragers_site=PAPER["nsp"],
    )
    return params, 2 * PAPER["ngh"]


def run_pypi(paper: bool) -> Callable[[Problem, int, int, Counter], None]:
    def run(problem: Problem, budget: int, seed: int, counter: Counter) -> None:
        from bees_algorithm import BeesAlgorithm, SearchSpace

        params, ngh = _pypi_parameters(paper)
        lower, upper = np.array(problem.bounds).T
        space = SearchSpace(lower=lower, upper=upper, initial_ngh=np.full(problem.dim, ngh))
        try:
            alg = BeesAlgorithm(
                counter, space, params, direction="minimize", vectorized=True, seed=seed
            )
            while True:
                alg.step()
        except BudgetExhausted:
            pass

    return run


def optimizers(with_pypi: bool) -> dict[str, Callable[[Problem, int, int, Counter], None]]:
    table: dict[str, Callable[[Problem, int, int, Counter], None]] = {
        "bees (paper defaults)": run_bees(PAPER),
        "bees (no widening)": run_bees(NO_GROW),
        "bees (old fixed 0.95/30)": run_bees(OLD_FIXED),
    }
    if TUNED != PAPER:
        table["bees (tuned)"] = run_bees(TUNED)
    table["scipy DE"] = run_de
    table["CMA-ES"] = run_cma
    table["random search"] = run_random
    if with_pypi:
        table["bees-algorithm (Table 1)"] = run_pypi(paper=True)
        table["bees-algorithm (its defaults)"] = run_pypi(paper=False)
    return table


# ---------------------------------------------------------------------------- running


def budget_for(problem: Problem, quick: bool, suite: str = "classic") -> int:
    """Evaluation budget: 10 000 (2-D, Sphere-6) or 100 000 (10-D); 5000 for ``standard``."""
    if suite == "standard":
        return STANDARD_BUDGET
    base = 10_000 if problem.dim <= 6 else 100_000
    return base // 5 if quick else base


@dataclass
class Cell:
    success: int
    runs: int
    evals_to_tol: float
    median_error: float


def _one(job: tuple[str, str, int, int, bool, str]) -> tuple[str, str, int, float, int | None]:
    opt_name, prob_name, budget, seed, with_pypi, suite = job
    problem = SUITES[suite][prob_name]
    counter = _counter(problem, budget)
    optimizers(with_pypi)[opt_name](problem, budget, seed, counter)
    assert counter.nfev <= budget
    return opt_name, prob_name, seed, *_error_and_hit(counter, problem)


def _summarise(rows: list[tuple[float, int | None]]) -> Cell:
    errors = np.array([r[0] for r in rows])
    hits = [r[1] for r in rows if r[1] is not None]
    return Cell(
        success=len(hits),
        runs=len(rows),
        evals_to_tol=float(np.median(hits)) if hits else float("nan"),
        median_error=float(np.median(errors)),
    )


def _run_all(fn: Any, work: list, jobs: int) -> list:
    """``fn`` over ``work`` in order, on ``jobs`` processes when jobs > 1."""
    if jobs <= 1:
        return [fn(w) for w in work]
    with ProcessPoolExecutor(jobs) as pool:
        return list(pool.map(fn, work, chunksize=4))


def run_records(
    seeds: int, quick: bool, jobs: int, with_pypi: bool, suite: str = "classic"
) -> list[dict[str, Any]]:
    """Every (optimizer, problem, seed) run: its budget, final error f - f* and the first
    evaluation within ``TOL`` of f* (None if never). These are the published records."""
    names = list(optimizers(with_pypi))
    problems = SUITES[suite]
    work = [
        (o, p, budget_for(problems[p], quick, suite), s, with_pypi, suite)
        for o in names
        for p in problems
        for s in range(seeds)
    ]
    budgets = {(o, p, s): b for o, p, b, s, *_ in work}
    return [
        {
            "optimizer": o,
            "problem": p,
            "seed": s,
            "budget": budgets[(o, p, s)],
            "error": err,
            "hit": hit,
        }
        for o, p, s, err, hit in _run_all(_one, work, jobs)
    ]


def summarise(records: list[dict[str, Any]]) -> dict[tuple[str, str], Cell]:
    """The :class:`Cell` of each (optimizer, problem), in the records' order."""
    cells: dict[tuple[str, str], list[tuple[float, int | None]]] = {}
    for r in records:
        cells.setdefault((r["optimizer"], r["problem"]), []).append((r["error"], r["hit"]))
    return {k: _summarise(v) for k, v in cells.items()}


def problem_table(records: list[dict[str, Any]], suite: str = "classic") -> str:
    """One row per problem and optimizer: successes, median evaluations to 1e-3, median error."""
    cells = summarise(records)
    budget = {r["problem"]: r["budget"] for r in records}
    names = list(dict.fromkeys(o for o, _ in cells))
    lines = [
        "| problem (budget) | optimizer | success | median evals to 1e-3 | median f - f* |",
        "|---|---|---|---|---|",
    ]
    for p in SUITES[suite]:
        for o in names:
            c = cells[(o, p)]
            evals = "—" if np.isnan(c.evals_to_tol) else f"{c.evals_to_tol:.0f}"
            lines.append(
                f"| {p} ({budget[p]}) | {o} | {c.success}/{c.runs} | {evals} | "
                f"{c.median_error:.3g} |"
            )
    return "\n".join(lines)


def success_matrix(records: list[dict[str, Any]], suite: str) -> str:
    """One row per optimizer: successes per problem and in total."""
    cells = summarise(records)
    names = list(dict.fromkeys(o for o, _ in cells))
    problems = list(SUITES[suite])
    lines = [
        "| optimizer | " + " | ".join(problems) + " | total |",
        "|---|" + "---|" * (len(problems) + 1),
    ]
    for o in names:
        row = [cells[(o, p)].success for p in problems]
        runs = sum(cells[(o, p)].runs for p in problems)
        lines.append(f"| {o} | " + " | ".join(map(str, row)) + f" | {sum(row)}/{runs} |")
    return "\n".join(lines)


def write_records(path: Path, records: list[dict[str, Any]], header: dict[str, Any]) -> None:
    """The runs as JSON lines after a header line (the command's settings)."""
    lines = [json.dumps({"header": header}), *(json.dumps(r) for r in records)]
    write_atomic(path, "\n".join(lines) + "\n")


def read_records(path: Path) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """(header, runs) of a file written by ``write_records``."""
    first, *rest = path.read_text().splitlines()
    return json.loads(first)["header"], [json.loads(line) for line in rest]


def overhead(evals: int, with_pypi: bool, repeats: int = 3) -> None:
    """Time per evaluation on ``f = sum(x)`` (vectorized, d = 2 and 10), Table 1 colony."""
    print(
        f"\nOverhead per evaluation, f(X) = X.sum(axis=1), vectorized, {evals} evaluations, "
        f"Table 1 colony (32 evaluations per cycle), best of {repeats}:"
    )
    print("| d | bees (µs/eval) | bees-algorithm (µs/eval) | ratio |")
    print("|---|---|---|---|")

    def trivial(x: np.ndarray) -> np.ndarray:
        return x.sum(axis=1)

    for d in (2, 10):
        bounds = [(-5.0, 5.0)] * d
        ours = []
        for r in range(repeats):
            t = time.perf_counter()
            res = bees.minimize(trivial, bounds, vectorized=True, max_evals=evals, seed=r)
            ours.append((time.perf_counter() - t) / res.nfev * 1e6)
        theirs = [float("nan")]
        if with_pypi:
            from bees_algorithm import BeesAlgorithm, SearchSpace

            params, ngh = _pypi_parameters(paper=True)
            space = SearchSpace(lower=[-5.0] * d, upper=[5.0] * d, initial_ngh=[ngh] * d)
            iters = (evals - 32) // 32
            theirs = []
            for r in range(repeats):
                t = time.perf_counter()
                alg = BeesAlgorithm(
                    trivial, space, params, direction="minimize", vectorized=True, seed=r
                )
                alg.optimize(max_iterations=iters)
                theirs.append((time.perf_counter() - t) / (32 * (iters + 1)) * 1e6)
        a, b = min(ours), min(theirs)
        print(f"| {d} | {a:.2f} | {b:.2f} | {b / a:.1f}x faster |")


# ---------------------------------------------------------------------------- sweeps


def _sweep_one(job: tuple[dict[str, Any], str, int, int]) -> tuple[str, str, float, int | None]:
    params, prob_name, budget, seed = job
    problem = PROBLEMS[prob_name]
    counter = _counter(problem, budget)
    run_bees(params)(problem, budget, seed, counter)
    return repr(params), prob_name, *_error_and_hit(counter, problem)


def sweep(configs: list[dict[str, Any]], seeds: int, quick: bool, jobs: int) -> None:
    """Success count and median evaluations to 1e-3 per config and problem."""
    work = [
        (c, p, budget_for(PROBLEMS[p], quick), s)
        for c in configs
        for p in PROBLEMS
        for s in range(seeds)
    ]
    results = _run_all(_sweep_one, work, jobs)
    cells: dict[tuple[str, str], list[tuple[float, int | None]]] = {}
    for c, p, err, hit in results:
        cells.setdefault((c, p), []).append((err, hit))
    short = [p.split("-")[0][:6] + ("-" + p.split("-")[1] if "-" in p else "") for p in PROBLEMS]
    print("| setting | " + " | ".join(short) + " | total successes | sum of median evals |")
    print("|---|" + "---|" * len(PROBLEMS) + "---|---|")
    for c in configs:
        key = repr(c)
        parts, total, evals = [], 0, 0.0
        for p in PROBLEMS:
            s = _summarise(cells[(key, p)])
            total += s.success
            med = s.evals_to_tol if s.success else budget_for(PROBLEMS[p], quick)
            evals += med
            parts.append(f"{s.success} ({'—' if not s.success else f'{s.evals_to_tol:.0f}'})")
        label = ", ".join(f"{k}={v}" for k, v in c.items())
        print(f"| {label} | " + " | ".join(parts) + f" | {total} | {evals:.0f} |")


def shrink_stlim_configs() -> list[dict[str, Any]]:
    configs: list[dict[str, Any]] = []
    for shrink in (1.0, 0.95, 0.9, 0.8, 0.7, 0.6, 0.5):
        for stlim in (None, 3, 5, 10, 20, 50):
            configs.append({**PAPER, "shrink": shrink, "stlim": stlim})
    return configs


def fine_configs() -> list[dict[str, Any]]:
    configs: list[dict[str, Any]] = []
    for shrink in (0.97, 0.95, 0.93, 0.9):
        for stlim in (15, 20, 30, 50, None):
            configs.append({**PAPER, "shrink": shrink, "stlim": stlim})
    return configs


def colony_configs() -> list[dict[str, Any]]:
    base: dict[str, Any] = {"shrink": bees.DEFAULT_SHRINK, "stlim": bees.DEFAULT_STLIM}
    return [
        {**PAPER, **base},
        {**PAPER, **base, "ngh": 0.05},
        {**PAPER, **base, "ngh": 0.2},
        {"n": 10, "m": 5, "e": 2, "nep": 7, "nsp": 4, "ngh": 0.1, **base},
        {"n": 8, "m": 4, "e": 1, "nep": 10, "nsp": 5, "ngh": 0.1, **base},
        {"n": 6, "m": 4, "e": 2, "nep": 6, "nsp": 3, "ngh": 0.1, **base},
        {"n": 20, "m": 10, "e": 3, "nep": 10, "nsp": 4, "ngh": 0.2, "shrink": 0.97, "stlim": 50},
    ]


def main(argv: list[str] | None = None) -> None:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="budgets / 5, 3 seeds (default)")
    parser.add_argument("--seeds", type=int, default=None, help="number of seeds (default 10)")
    parser.add_argument("--jobs", type=int, default=1, help="worker processes")
    parser.add_argument("--no-pypi", action="store_true", help="skip bees-algorithm")
    parser.add_argument("--sweep", action="store_true", help="shrink x stlim sweep only")
    parser.add_argument("--fine-sweep", action="store_true", help="finer shrink x stlim grid")
    parser.add_argument("--colony-sweep", action="store_true", help="colony-size sweep only")
    parser.add_argument(
        "--standard",
        action="store_true",
        help=f"bees.problems.STANDARD at {STANDARD_BUDGET} evaluations (issue 11's check)",
    )
    parser.add_argument(
        "--records",
        type=Path,
        default=None,
        help="also write every run (error, first evaluation within 1e-3) to this JSON-lines "
        "file (docs/benchmarks/*.jsonl: what benchmarks/README.md's tables are computed from)",
    )
    parser.add_argument(
        "--from-records",
        type=Path,
        default=None,
        help="no runs: print the tables of a file written by --records",
    )
    args = parser.parse_args(argv)
    if args.from_records is not None and not args.from_records.is_file():
        parser.error(f"--from-records {args.from_records}: no such file")
    seeds = args.seeds if args.seeds is not None else (3 if args.quick else 10)
    print(f"# bees benchmark: seeds={seeds} quick={args.quick} numpy={np.__version__}")
    if args.sweep or args.fine_sweep or args.colony_sweep:
        if args.sweep:
            configs = shrink_stlim_configs()
        elif args.fine_sweep:
            configs = fine_configs()
        else:
            configs = colony_configs()
        t = time.perf_counter()
        sweep(configs, seeds, args.quick, args.jobs)
        print(f"\nsweep time: {time.perf_counter() - t:.0f} s")
        return
    with_pypi = not args.no_pypi
    if with_pypi:
        try:
            import bees_algorithm  # noqa: F401
        except ImportError:
            print(
                "bees-algorithm is not installed; pip install -r benchmarks/requirements-bees.txt"
            )
            with_pypi = False
    suite = "standard" if args.standard else "classic"
    t = time.perf_counter()
    if args.from_records is not None:
        header, records = read_records(args.from_records)
        suite = header["suite"]
        print(f"# records of: {header['command']}")
    else:
        records = run_records(seeds, args.quick, args.jobs, with_pypi, suite=suite)
        if args.records is not None:
            command = " ".join(["python benchmarks/bees_benchmark.py", *(argv or sys.argv[1:])])
            header = {"command": command, "suite": suite, "seeds": seeds, "quick": args.quick}
            write_records(args.records, records, header)
            print(f"records: {args.records} ({len(records)} runs)")
    print(problem_table(records, suite))
    if suite == "standard":
        print("\n" + success_matrix(records, suite))
    elif args.from_records is None:
        overhead(100_000 if args.quick else 1_000_000, with_pypi)
    print(f"\ntotal time: {time.perf_counter() - t:.0f} s")


if __name__ == "__main__":
    main()
