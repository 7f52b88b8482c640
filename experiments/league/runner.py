"""The league's command line: ``python -m experiments.league`` (``experiments.league.__main__``).

    python -m experiments.league --tasks paper,wide \\
        --optimizers bees,bees-pypi,cmaes,de,tpe,random \\
        --seeds 5 --evals 1000 --out runs/league [--address RAY_ADDRESS | --no-ray]

Each (task, optimizer, seed) runs as one Ray task (``--address`` joins a running cluster,
otherwise a local Ray instance starts on ``--workers`` cores; ``--no-ray`` runs them in this
process, to the same numbers); the runs, their resume and the lock on OUT are
``experiments.league.jobs``'. Results: ``OUT/results.jsonl``, one line per finished run; a rerun
with the same OUT skips the runs already there (repeating those whose task changed since) and
resumes a stopped run from its evaluation log (``OUT/in_progress/``, ``experiments.league.replay``),
and a second league started on the same OUT refuses at once (exit status 1). At the end the report
(``OUT/report.md``: median [IQR] best f_obj, evaluations to within 1 % of the best known f_obj,
success rate) and one convergence figure per task (``OUT/convergence_<task>.png``) are written
from the file. ``--suite VERSION`` runs a frozen suite and writes its scorecard instead
(``experiments.league.suite_cli``).

This module is the top of the league: it imports the runs (``experiments.league.jobs``) and the
suite's command (``experiments.league.suite_cli``), and nothing of the league imports it. The run
names it re-exports (``Job``, ``make_jobs``, ``run_league``, ...) are ``experiments.league.jobs``'.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from controllers.exceptions import InvalidParameterError, UnknownNameError
from experiments.io import discard_output_dir, prepare_output_dir
from experiments.league.jobs import (
    DEFAULT_OPTIMIZERS,
    LEAGUE_TASKS,
    Job,
    LeagueBusyError,
    make_jobs,
    run_job,
    run_league,
)
from experiments.league.optimizers import OPTIMIZERS

__all__ = [
    "DEFAULT_OPTIMIZERS",
    "LEAGUE_TASKS",
    "Job",
    "LeagueBusyError",
    "build_parser",
    "main",
    "make_jobs",
    "run_job",
    "run_league",
]


def _names(text: str) -> list[str]:
    return [n.strip() for n in text.split(",") if n.strip()]


def _positive(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an int") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value} is invalid: an int >= 1")
    return value


def _budgets(text: str) -> dict[str, int]:
    out = {}
    for item in _names(text):
        name, sep, value = item.partition("=")
        if not sep:
            raise argparse.ArgumentTypeError(f"{item!r} is not TASK=N")
        out[name.strip()] = _positive(value)
    return out


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m experiments.league",
        description="The optimizer league: each (task, optimizer, seed) run as one Ray task, "
        "results streamed to OUT/results.jsonl (a rerun skips finished runs), then a report "
        "and convergence figures.",
    )
    parser.add_argument(
        "--tasks",
        default=None,
        help=f"comma list of {', '.join(LEAGUE_TASKS)}, each optionally TASK@LAW (a law of "
        "controllers.laws, e.g. realistic@force_impedance.phased; default: the tasks' own laws); "
        "with --suite: of the suite's tasks (default: all of them)",
    )
    parser.add_argument(
        "--optimizers",
        default=None,
        help=f"comma list of {', '.join(OPTIMIZERS)} (default: {','.join(DEFAULT_OPTIMIZERS)}; "
        "with --suite: the suite's)",
    )
    parser.add_argument(
        "--seeds", type=_positive, default=None, help="seeds 0..N-1 (default 5; --suite: its own)"
    )
    parser.add_argument(
        "--evals",
        type=_positive,
        default=None,
        help="evaluations per run (default 1000; --suite: its budget)",
    )
    suite = parser.add_argument_group(
        "suite",
        "a frozen suite (experiments.league.suite): its runs and its scorecard "
        "(OUT/scorecard.md, scorecard.json, ecdf.png, profile.png); --seeds, --evals and --tasks "
        "override it for a quick look, and the scorecard says so",
    )
    suite.add_argument("--suite", default=None, help="the suite's version (v1)")
    suite.add_argument(
        "--optimizer",
        default=None,
        metavar="MODULE:NAME",
        help="score one method among the suite's published baselines (not rerun): NAME is "
        "minimize(fun, bounds, max_evals, seed) -> x_best or a class NAME(bounds, seed) with "
        "ask() and tell(x, f)",
    )
    suite.add_argument(
        "--baselines",
        type=Path,
        default=None,
        help="the baselines' results file (default docs/suite_VERSION/results.jsonl)",
    )
    suite.add_argument(
        "--reference",
        type=Path,
        default=None,
        help="the suite's f* record (default docs/suite_VERSION/reference.json)",
    )
    parser.add_argument(
        "--evals-for",
        type=_budgets,
        default={},
        metavar="TASK=N,...",
        help="per-task budgets replacing --evals, e.g. realistic=200",
    )
    parser.add_argument("--out", type=Path, required=True, help="results folder")
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--address", help="Ray cluster address to join (ray start --head)")
    where.add_argument("--no-ray", action="store_true", help="run in this process, no Ray")
    parser.add_argument(
        "--workers", type=_positive, default=None, help="local Ray CPUs (default: all cores)"
    )
    parser.add_argument("--no-report", action="store_true", help="skip report and figures")
    return parser


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.suite is not None:
        # Imported here for its cost, not for a circle (suite_cli imports nothing of this
        # module): the scorecard's scipy.stats and matplotlib take seconds to import, which
        # --help and a plain league need not pay.
        from experiments.league.suite_cli import suite_main

        return suite_main(args, parser, argv)
    for flag in ("optimizer", "baselines", "reference"):
        if getattr(args, flag) is not None:
            parser.error(f"--{flag} goes with --suite")
    args.tasks = ",".join(LEAGUE_TASKS) if args.tasks is None else args.tasks
    args.optimizers = ",".join(DEFAULT_OPTIMIZERS) if args.optimizers is None else args.optimizers
    args.seeds = 5 if args.seeds is None else args.seeds
    args.evals = 1000 if args.evals is None else args.evals
    tasks, optimizers = _names(args.tasks), _names(args.optimizers)
    if not tasks:
        parser.error(f"--tasks {args.tasks!r} names no task: a comma list of {LEAGUE_TASKS}")
    if not optimizers:
        parser.error(
            f"--optimizers {args.optimizers!r} names no optimizer: a comma list of {OPTIMIZERS}"
        )
    try:
        make_jobs(tasks, ["random"], 1, 1)
    except UnknownNameError as err:
        parser.error(f"--tasks: {err}")
    try:
        make_jobs(tasks, optimizers, 1, 1)
    except UnknownNameError as err:
        parser.error(f"--optimizers: {err}")
    try:
        jobs = make_jobs(tasks, optimizers, args.seeds, args.evals, args.evals_for)
    except InvalidParameterError as err:
        parser.error(f"--evals-for: {err}")
    try:
        created = prepare_output_dir(args.out)
    except ValueError as err:
        parser.error(f"--out {args.out}: {err}")
    try:
        records = run_league(
            jobs, args.out, use_ray=not args.no_ray, address=args.address, workers=args.workers
        )
    except LeagueBusyError as err:
        discard_output_dir(args.out, created)
        print(f"league: {err}", file=sys.stderr)
        return 1
    if not args.no_report:
        from experiments.league.report import write_report  # matplotlib: only for the report

        command = "python -m experiments.league " + " ".join(sys.argv[1:] if argv is None else argv)
        for path in write_report(records, args.out, tasks, optimizers, command=command):
            print(path)
    return 0


if __name__ == "__main__":
    # Run the imported module's main, not this __main__ copy (``python -m
    # experiments.league.runner``): one copy of the module, and nothing of __main__ for Ray to
    # pickle by value (its workers could not resolve that copy's globals).
    from experiments.league.runner import main as _main

    sys.exit(_main())
