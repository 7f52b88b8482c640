"""``python -m experiments.league --suite v1 ...``: a suite's runs and its scorecard.

    # the suite itself: 15 seeds x 6 optimizers x 4 tasks at 1000 evaluations (resumable)
    python -m experiments.league --suite v1 --workers 2 --out docs/suite_v1
    # any method, placed among the published baselines (read from their record, not rerun)
    python -m experiments.league --suite v1 --optimizer mypkg.opt:RandomSearch --out DIR

``--seeds N``, ``--evals N`` and ``--tasks`` shrink either for a quick look; the scorecard
says so in its first lines. With ``--evals`` below the baselines' budget their runs are cut to
it (their best-so-far history at that evaluation), so both sides keep the same budget.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from controllers.exceptions import InvalidParameterError, UnknownNameError
from experiments.io import discard_output_dir, prepare_output_dir
from experiments.league.external import load_optimizer
from experiments.league.jobs import LeagueBusyError, run_league, stale_keys
from experiments.league.optimizers import OPTIMIZERS
from experiments.league.results import RESULTS_NAME, ResultsFile
from experiments.league.scorecard import build_record, write_scorecard
from experiments.league.suite import (
    ReferenceMissingError,
    get_suite,
    load_reference,
    suite_jobs,
    suite_tasks,
)

__all__ = ["suite_main"]


def _names(text: str) -> list[str]:
    return [n.strip() for n in text.split(",") if n.strip()]


def suite_main(args: argparse.Namespace, parser: argparse.ArgumentParser, argv: list | None) -> int:
    """The ``--suite`` branch of the league's command; returns the exit status."""
    try:
        suite = get_suite(args.suite)
    except UnknownNameError as err:
        parser.error(f"--suite: {err}")
    if args.evals_for:
        parser.error("--evals-for does not go with --suite (the suite fixes one budget)")
    if args.optimizer is not None and args.optimizers is not None:
        parser.error("--optimizer (a method to score) and --optimizers (suite baselines) exclude "
                     "each other")  # fmt: skip
    tasks = list(suite.task_names) if args.tasks is None else _names(args.tasks)
    if not tasks:
        parser.error(f"--tasks {args.tasks!r} names no task: a comma list of {suite.task_names}")
    for t in tasks:
        try:
            suite.task(t)
        except UnknownNameError as err:
            parser.error(f"--tasks: {err}")
    if args.optimizer is not None:
        try:
            load_optimizer(args.optimizer)
        except InvalidParameterError as err:
            parser.error(f"--optimizer: {err}")
        optimizers = [args.optimizer]
    else:
        optimizers = list(suite.optimizers) if args.optimizers is None else _names(args.optimizers)
        bad = [o for o in optimizers if o not in OPTIMIZERS]
        if bad or not optimizers:
            parser.error(f"--optimizers {args.optimizers!r}: each one of {OPTIMIZERS}")
    seeds = suite.seeds if args.seeds is None else args.seeds
    evals = suite.budget if args.evals is None else args.evals
    quick = []
    if seeds != suite.seeds:
        quick.append(f"{seeds} seeds per (task, optimizer), not the suite's {suite.seeds}")
    if evals != suite.budget:
        quick.append(f"{evals} evaluations per run, not the suite's {suite.budget}")
    if tasks != list(suite.task_names):
        quick.append(f"tasks {', '.join(tasks)} only, not the suite's {len(suite.tasks)}")
    home = Path("docs") / f"suite_{suite.version}"
    reference = args.reference or home / "reference.json"
    baselines_path = args.baselines or home / RESULTS_NAME
    external = args.optimizer is not None
    published = []
    if external:
        if not baselines_path.exists():
            print(f"league: no baselines record {baselines_path}: the suite's published runs "
                  "are not there yet (or pass --baselines)", file=sys.stderr)  # fmt: skip
            return 1
        published = [r for r in ResultsFile(baselines_path).records()
                     if r["optimizer"] in suite.optimizers and r["task"] in tasks]  # fmt: skip
        latest = {(r["task"], r["optimizer"], r["seed"], r["evals"]): r for r in published}
        # the baselines are not rerun, so they must still be this code's numbers (one rollout
        # of each run's best point)
        stale = stale_keys(list(latest.values()), suite_tasks(suite, tasks), threads=args.workers)
        if stale:
            hit = ", ".join(sorted({k[0] for k in stale}))
            print(f"league: {len(stale)} published baseline run(s) of {hit} no longer reproduce "
                  f"their best_f on this code (the task changed since {baselines_path} was "
                  "published): rerun the suite's baselines first", file=sys.stderr)  # fmt: skip
            return 1
    try:
        created = prepare_output_dir(args.out)
    except ValueError as err:
        parser.error(f"--out {args.out}: {err}")
    jobs = suite_jobs(suite, optimizers=optimizers, tasks=tasks, seeds=seeds, evals=evals)
    try:
        records = run_league(
            jobs,
            args.out,
            tasks=suite_tasks(suite, tasks),
            use_ray=not args.no_ray,
            address=args.address,
            workers=args.workers,
        )
    except LeagueBusyError as err:
        discard_output_dir(args.out, created)
        print(f"league: {err}", file=sys.stderr)
        return 1
    except InvalidParameterError as err:  # a method scored here that breaks its contract
        print(f"league: {err}; the finished runs are kept in {args.out}", file=sys.stderr)
        return 1
    if args.no_report:
        return 0
    try:
        f_star = load_reference(suite, reference, verify=tasks)
    except ReferenceMissingError as err:
        print(f"league: {err}. The runs are kept in {args.out}; the same command writes the "
              "scorecard once f* exists.", file=sys.stderr)  # fmt: skip
        return 1
    budgets = dict.fromkeys(optimizers, evals)
    if external:
        base_budget = min(evals, suite.budget)
        budgets = {**dict.fromkeys(suite.optimizers, base_budget), **budgets}
        if evals > suite.budget:
            quick.append(f"the baselines at their published {suite.budget} evaluations, the "
                         f"method at {evals}: not equal budgets")  # fmt: skip
        elif evals < suite.budget:
            quick.append(f"the baselines' published runs cut to their first {evals} evaluations")
        quick.append(f"baselines read from `{baselines_path}`, not rerun")
        records = [*published, *records]
        ranked = [*suite.optimizers, *optimizers]
    else:
        ranked = optimizers
    if suite.baseline not in ranked:
        quick.append(f"no `{suite.baseline}` runs: no probability of improvement")
    command = "python -m experiments.league " + " ".join(sys.argv[1:] if argv is None else argv)
    try:
        record = build_record(records, suite, f_star, tasks=tasks, optimizers=ranked,
                              budgets=budgets, quick_look=quick, command=command)  # fmt: skip
    except (KeyError, ValueError) as err:
        print(f"league: {err}", file=sys.stderr)
        return 1
    for path in write_scorecard(record, args.out):
        print(path)
    return 0
