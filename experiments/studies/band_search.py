"""Can a law hold [F_d - 1, F_d + 1] N while tracking within 5 mm on ``realistic``? A search for
the criterion itself, not for f_obj.

    python -m experiments.studies.band_search --seeds 5 --evals 3000 --workers 2 \\
        --out docs/band_search

Each law of ``LAWS`` on ``realistic`` (its default box, the task's noise seed) is searched by
each optimizer of ``--optimizers`` (``experiments.league.optimizers``; default Bees and CMA-ES)
with ``--seeds`` seeds for the minimax criterion

    c(x) = max(max |Fn - F_d| / 1 N, max path error / 5 mm)

with Fn over the controllers study's force window (B -> C from 0.5 s after the force ramp,
``envs.metrics.force_band``) and the path error over the objective window
(``envs.metrics.max_position_error``); a rollout that diverges or never touches scores +inf.
The constraints are the two terms, so c(x) <= 1 exactly when x meets both: a run that ends with
c <= 1 is a point that holds the band, and a law "can meet it" when any run found one. A law
none of whose runs did "did not within the budget": no proof that no such point exists. Each
law's best point is scored again with the physics moved (``PHYSICS_MOVES``: dt/2, solref's time
constant halved and doubled, its damping ratio 0.7 and 1.5), and the verdict names a point that
no longer holds c <= 1 there.

The runs are the league's (``experiments.league.jobs.run_league``: one JSON line per run in
``OUT/results.jsonl``, resumable, Ray or in-process); the record ``OUT/band_search.json`` and
its page ``OUT/band_search.md`` are generated from it (``--page`` rewrites them alone).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from experiments.league.suite import DerivedTask
from experiments.studies.controllers import BAND_HALF_WIDTH, STUDY_LAWS, TRACKING

__all__ = [
    "BAND_HALF_WIDTH",
    "PHYSICS_MOVES",
    "STUDY_LAWS",
    "TRACKING",
    "BandTask",
    "band_record",
    "criterion",
    "main",
    "moved",
    "render",
    "verdict",
]

# The band's half width [N] and the largest path error [m] the criterion normalises by, and
# the laws searched: the controllers study's, whose verdict this study answers.
TASK = "realistic"
#: Where each law's best point is scored again, the physics moved within reason (the contact
#: study's moves, docs/contact.md): a point that holds the band only at the nominal physics
#: would be an artefact of it.
PHYSICS_MOVES: tuple[str, ...] = (
    "dt/2",
    "solref timeconst x0.5 (stiffer)",
    "solref timeconst x2 (softer)",
    "solref dampratio 0.7",
    "solref dampratio 1.5",
)


def moved(scenario: Any, move: str) -> Any:
    """``scenario`` with one of ``PHYSICS_MOVES`` applied."""
    tc, zeta = scenario.solref
    changes = {
        "dt/2": {"timestep": scenario.timestep / 2},
        "solref timeconst x0.5 (stiffer)": {"solref": (tc / 2, zeta)},
        "solref timeconst x2 (softer)": {"solref": (tc * 2, zeta)},
        "solref dampratio 0.7": {"solref": (tc, 0.7)},
        "solref dampratio 1.5": {"solref": (tc, 1.5)},
    }
    return scenario.replace(**changes[move])


def criterion(records: Sequence[Any], force: float) -> np.ndarray:
    """c of each candidate record (``envs.batch.CandidateRecord``): +inf if it diverged or
    never touched the wall."""
    out = np.full(len(records), np.inf)
    for i, rec in enumerate(records):
        if rec.diverged or rec.t1 is None or not np.isfinite(rec.f_obj):
            continue
        lo, hi = rec.force_band()
        band = max(abs(lo - force), abs(hi - force)) / BAND_HALF_WIDTH
        out[i] = max(band, rec.max_position_error() / TRACKING)
    return out


def figures(rec: Any, force: float) -> dict[str, Any]:
    """The band and the path error of one candidate (None where it diverged or never touched)."""
    if rec.diverged or rec.t1 is None or not np.isfinite(rec.f_obj):
        return {"fn_band": None, "max_path_error_m": None, "f_obj": None}
    lo, hi = rec.force_band()
    return {"fn_band": [lo, hi], "max_path_error_m": rec.max_position_error(),
            "f_obj": float(rec.f_obj), "force": force}  # fmt: skip


@dataclass(frozen=True)
class BandTask(DerivedTask):
    """``realistic`` with a law, its objective the band criterion c (what the league runs)."""

    def records(self, x: np.ndarray, threads: int | None = None, scenario: Any = None) -> list[Any]:
        """Each candidate's record, in the order of ``x`` (on ``scenario``: the task's)."""
        from envs import evaluate

        x = np.atleast_2d(np.asarray(x, dtype=float))
        seed = self.base.noise_seeds[0] if self.base.noise_seeds else None
        scenario = self.scenario if scenario is None else scenario
        _, recs = evaluate(x, scenario, controller=self.controller,
                           feedforward=self.feedforward, threads=threads, records=len(x),
                           seed=seed)  # fmt: skip
        # records come best f_obj first: put each back at its candidate's row
        ordered: list[Any] = [None] * len(x)
        for rec in recs:
            for i in np.flatnonzero(np.all(x == rec.gains, axis=1)):
                if ordered[i] is None:
                    ordered[i] = rec
                    break
        return ordered

    def objective(self, x: np.ndarray, threads: int | None = None) -> np.ndarray:
        """c of a batch (N, d)."""
        return criterion(self.records(x, threads), self.scenario.force)


def band_tasks(laws: Sequence[str]) -> dict[str, BandTask]:
    """The task object of each law, by its league task name ``realistic@LAW``."""
    from envs import get_task

    return {f"{TASK}@{law}": BandTask(f"{TASK}@{law}", get_task(TASK, law)) for law in laws}


# -- the record and its page ---------------------------------------------------------------------
def band_record(
    records: Sequence[Mapping[str, Any]],
    laws: Sequence[str],
    optimizers: Sequence[str],
    seeds: int,
    evals: int,
    *,
    command: str = "",
) -> dict[str, Any]:
    """The study's record from its runs: each law's runs, its best c and a verdict.

    Raises:
        ValueError: a (law, optimizer, seed) run missing, naming it.
    """
    latest = {(r["task"], r["optimizer"], int(r["seed"]), int(r["evals"])): r for r in records}
    tasks = band_tasks(laws)
    out: dict[str, Any] = {}
    for law in laws:
        name = f"{TASK}@{law}"
        runs = []
        for o in optimizers:
            for s in range(seeds):
                r = latest.get((name, o, s, evals))
                if r is None:
                    raise ValueError(f"no run of {o} seed {s} on {name} at {evals} evaluations")
                runs.append({"optimizer": o, "seed": s, "c": float(r["best_f"]),
                             "x": r["best_x"]})  # fmt: skip
        best = min(runs, key=lambda r: r["c"])
        task = tasks[name]
        x = np.array([best["x"]])
        (rec,) = task.records(x, threads=1)
        force = task.scenario.force
        moves = {}
        for move in PHYSICS_MOVES:
            c = criterion(task.records(x, threads=1, scenario=moved(task.scenario, move)), force)
            moves[move] = float(c[0]) if np.isfinite(c[0]) else None
        out[law] = {
            "dim": len(task.bounds),
            "runs": runs,
            "best": {**best, **figures(rec, force)},
            "meets": bool(best["c"] <= 1.0),
            "runs_meeting": sum(r["c"] <= 1.0 for r in runs),
            "best_c_moved": moves,
            "holds_moved": all(c is not None and c <= 1.0 for c in moves.values()),
        }
    record = {
        "command": command,
        "task": TASK,
        "band_half_width_n": BAND_HALF_WIDTH,
        "tracking_m": TRACKING,
        "physics_moves": list(PHYSICS_MOVES),
        "optimizers": list(optimizers),
        "seeds": seeds,
        "evals": evals,
        "laws": out,
    }
    record["verdict"] = verdict(record)  # the lines the controllers page quotes
    return record


def _g(v: float | None, fmt: str = ".4g") -> str:
    return "inf" if v is None or not np.isfinite(v) else f"{v:{fmt}}"


def render(record: Mapping[str, Any]) -> str:
    """The page from its record (``band_search.md`` is exactly this)."""
    half, track = record["band_half_width_n"], record["tracking_m"]
    lines = [
        "# Band search: which law holds the force band while tracking?",
        "",
        f"Command: `{record['command']}`" if record["command"] else "",
        "",
        f"Task `{record['task']}`; each law searched for c(x) = max(max |Fn - F_d| / {half:g} N, "
        f"max path error / {track * 1000:g} mm) by {', '.join(record['optimizers'])} with "
        f"{record['seeds']} seeds each at {record['evals']} evaluations (12 s rollouts) per "
        "run. c <= 1 holds the band and the tracking at once.",
        "",
        "| law | parameters | runs with c <= 1 | best c | its Fn band [N] | its max path error "
        "[mm] | c per run (min, median, max) | best point's c, physics moved (largest) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for law, e in record["laws"].items():
        cs = np.array([np.inf if r["c"] is None else r["c"] for r in e["runs"]], dtype=float)
        b = e["best"]
        band = "—" if b["fn_band"] is None else f"[{b['fn_band'][0]:.2f}, {b['fn_band'][1]:.2f}]"
        path = "—" if b["max_path_error_m"] is None else f"{1000 * b['max_path_error_m']:.2f}"
        worst = _worst(e["best_c_moved"])
        lines.append(
            f"| `{law}` | {e['dim']} | {e['runs_meeting']} of {len(e['runs'])} | {_g(b['c'])} "
            f"| {band} | {path} | {_g(cs.min())}, {_g(float(np.median(cs)))}, {_g(cs.max())} "
            f"| {_g(worst[1])} ({worst[0]}) |"
        )
    lines += ["", *record["verdict"], ""]
    return "\n".join(lines)


def _worst(moves: Mapping[str, float | None]) -> tuple[str, float | None]:
    """The physics move with the largest c (None: diverged or never touched, the worst)."""
    return max(moves.items(), key=lambda m: np.inf if m[1] is None else m[1])


def verdict(record: Mapping[str, Any]) -> list[str]:
    """Which laws can meet the band within the tracking, and which did not within the budget."""
    laws = record["laws"]
    can = [law for law, e in laws.items() if e["meets"]]
    cannot = [law for law, e in laws.items() if not e["meets"]]
    # each law that holds c <= 1 nominally but not under some move: its worst move
    fragile = {x: _worst(laws[x]["best_c_moved"]) for x in can if not laws[x]["holds_moved"]}
    moves = ", ".join(record["physics_moves"])
    lines = [
        "- Can meet the band within the tracking: "
        + (", ".join(f"`{x}`" for x in can) if can else "none")
        + " (a run found a point with c <= 1).",
        f"- Did not within {record['evals']} evaluations x {len(record['optimizers'])} "
        f"optimizer(s) x {record['seeds']} seeds: "
        + (", ".join(f"`{x}`" for x in cannot) if cannot else "none")
        + " (no run found one; not a proof that none exists).",
    ]
    if can:
        lines.append(
            "- The best point of each law that can, scored again with the physics moved "
            f"({moves}): "
            + (
                "every one still holds c <= 1."
                if not fragile
                else "c > 1 under some move for "
                + ", ".join(f"`{x}` ({move}: c = {_g(c)})" for x, (move, c) in fragile.items())
                + "; the others still hold c <= 1."
            )
        )
    return lines


def write_page(record: Mapping[str, Any], out: Path) -> list[Path]:
    """Writes ``band_search.json`` and ``band_search.md`` (the page from the written record)."""
    from experiments.io import write_atomic, write_json
    from experiments.league.scorecard import strict

    out.mkdir(parents=True, exist_ok=True)
    write_json(out / "band_search.json", strict(record))
    write_atomic(out / "band_search.md", render(json.loads((out / "band_search.json").read_text())))
    return [out / "band_search.md", out / "band_search.json"]


# -- command line --------------------------------------------------------------------------------
def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m experiments.studies.band_search",
        description="Each law on realistic searched for the band criterion itself (max "
        "|Fn - F_d| / 1 N and max path error / 5 mm, their max minimised); resumable runs, "
        "then OUT/band_search.md and its record.",
    )
    p.add_argument("--laws", default=",".join(STUDY_LAWS), help="comma list (default: %(default)s)")
    p.add_argument("--optimizers", default="bees,cmaes", help="comma list (default: %(default)s)")
    p.add_argument("--seeds", type=int, default=5, help="seeds 0..N-1 per (law, optimizer)")
    p.add_argument("--evals", type=int, default=3000, help="evaluations per run")
    p.add_argument("--out", type=Path, required=True, help="results folder")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--address", help="Ray cluster address to join")
    where.add_argument("--no-ray", action="store_true", help="run in this process, no Ray")
    p.add_argument("--workers", type=int, default=None, help="local Ray CPUs")
    p.add_argument("--page", action="store_true", help="only rewrite the record and page")
    return p


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point; returns the exit status."""
    from envs import get_task
    from experiments.league.jobs import Job, LeagueBusyError, run_league
    from experiments.league.optimizers import OPTIMIZERS
    from experiments.league.results import RESULTS_NAME, ResultsFile

    parser = build_parser()
    args = parser.parse_args(argv)
    laws = [x.strip() for x in args.laws.split(",") if x.strip()]
    optimizers = [x.strip() for x in args.optimizers.split(",") if x.strip()]
    for law in laws:
        try:
            get_task(TASK, law)
        except Exception as err:  # an unknown law, or one without a box for realistic
            parser.error(f"--laws: {err}")
    bad = [o for o in optimizers if o not in OPTIMIZERS]
    if bad or not optimizers:
        parser.error(f"--optimizers: each one of {OPTIMIZERS}, got {args.optimizers!r}")
    for flag, value in (("--seeds", args.seeds), ("--evals", args.evals)):
        if value < 1:
            parser.error(f"{flag} {value}: an int >= 1")
    tasks = band_tasks(laws)
    jobs = [Job(t, o, s, args.evals) for t in tasks for o in optimizers for s in range(args.seeds)]
    if not args.page:
        try:
            run_league(jobs, args.out, tasks=tasks, use_ray=not args.no_ray,
                       address=args.address, workers=args.workers)  # fmt: skip
        except LeagueBusyError as err:
            print(f"band_search: {err}", file=sys.stderr)
            return 1
    # the command that runs the study (--page only rewrites what it wrote)
    given = [a for a in (sys.argv[1:] if argv is None else argv) if a != "--page"]
    command = "python -m experiments.studies.band_search " + " ".join(given)
    records = list(ResultsFile(args.out / RESULTS_NAME).records())
    try:
        record = band_record(records, laws, optimizers, args.seeds, args.evals, command=command)
    except ValueError as err:
        print(f"band_search: {err}", file=sys.stderr)
        return 1
    for path in write_page(record, args.out):
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
