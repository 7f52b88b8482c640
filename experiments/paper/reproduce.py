"""Reproduce Erdemir & Kalyoncu's optimal impedance control study in MuJoCo, end to end.

    python -m experiments.reproduce_paper [--task NAME] [--quick] [--evals N] [--seed S]
        [--threads T] [--out DIR] [--feedforward MODE] [--ablation-evals N] [--wide-evals N]
        [--no-video] [--resume] [--stop-after CYCLES]

1. Baseline: one rollout of the task (default ``paper``) at the paper's initial gains (25, 3, 0).
2. The Bees Algorithm (Table 1) over batched rollouts from those gains in the task's box, with
   the paper's budget of 18243 evaluations; every cycle is appended to ``DIR/checkpoint.jsonl``.
3. The best gains rolled out again through the Python controller (same f_obj), and the
   paper's own optimum evaluated in our scenario.
4. An ablation over the feedforward modes (initial gains and a short optimisation each).
5. The ``wide`` task's optimum (3000 evaluations), set beside the paper's claim of precise
   force and position tracking.
6. ``results.json``, ``report.md``, Fig. 5-9 as PNG and ``best.mp4`` in DIR.

Ctrl-C (or --stop-after) writes partial results and a report marked partial; --resume goes
on from the checkpoint and ends with exactly the result of an uninterrupted run.

``main`` parses the flags (``build_parser``, validated by ``parse_args``), runs the study
(``run``), builds results.json from what it measured (``build_results``) and writes it with the
report (``write_results``).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import platform
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
from tqdm import tqdm

import bees
from controllers import FEEDFORWARD_MODES, ImpedanceGains, paper
from controllers.paper import PAPER_INITIAL, PAPER_OPTIMUM, TABLE1
from envs import TASKS, Scenario, Task, Trajectory, get_task, integrand, simulate
from envs.metrics import metric_settings
from envs.scenario import PHASES
from experiments.io import Checkpoint, prepare_output_dir, read_jsonl, write_json
from experiments.paper import figures, report
from experiments.paper.tuning import tune_gains
from experiments.studies import reading_study

#: The paper's Table 2 and Fig. 7 as results.json records them (from ``controllers.paper``).
PAPER = {
    "initial": {**vars(PAPER_INITIAL), "f_obj": paper.F_OBJ_INITIAL},
    "best": {**vars(PAPER_OPTIMUM), "f_obj": paper.F_OBJ_OPTIMUM},
    "reduction": 1.0 - paper.F_OBJ_OPTIMUM / paper.F_OBJ_INITIAL,
    "evaluations": paper.EVALUATIONS,
    "force_band_N": list(paper.FORCE_BAND),
}
QUICK = {"evals": 330, "ablation_evals": 42, "wide_evals": 102}
#: The `wide` comparison: the budget at which the tasks' done-when check is stated.
DEFAULT_WIDE_EVALS = 3000
#: The published reading study the report cites (``python -m experiments.studies.reading_study``).
READING_STUDY = Path(__file__).resolve().parents[2] / "docs" / "reading_study" / "readings.jsonl"
DEFAULT_ABLATION_EVALS = 106  # the initial population and 3 cycles


@dataclass(frozen=True)
class Settings:
    """The validated command line."""

    evals: int
    ablation_evals: int
    seed: int
    threads: int | None
    out: Path
    feedforward: str
    video: bool
    resume: bool
    stop_after: int | None
    quick: bool
    task: str
    wide_evals: int

    def header(self) -> dict:
        """What a checkpoint must agree on to be resumed."""
        return {
            "task": self.task,
            "evals": self.evals,
            "seed": self.seed,
            "feedforward": self.feedforward,
            "bees": TABLE1,
            "bounds": [list(b) for b in get_task(self.task).bounds],
        }

    def make_task(self) -> Task:
        """The task this run tunes, with the feedforward of ``--feedforward``."""
        return dataclasses.replace(get_task(self.task), feedforward=self.feedforward)


def build_parser() -> argparse.ArgumentParser:
    """The command line of ``python -m experiments.reproduce_paper`` (``--help``; a bad flag
    exits with status 2); ``parse_args`` validates what it parses."""
    p = argparse.ArgumentParser(
        prog="python -m experiments.reproduce_paper",
        description="Reproduce the paper's Bees-Algorithm tuning of the impedance controller "
        "in MuJoCo and write results.json, report.md, figures and a video.",
    )
    p.add_argument(
        "--quick",
        action="store_true",
        help=f"smoke test: {QUICK['evals']} evaluations, a {QUICK['ablation_evals']}-"
        "evaluation ablation, a small video (under a minute)",
    )
    p.add_argument(
        "--task",
        default="paper",
        help=f"the task to tune, one of {', '.join(TASKS)} (default paper: the paper's box and "
        "Eq. 12 as printed)",
    )
    p.add_argument(
        "--evals",
        type=int,
        default=None,
        help=f"Bees Algorithm evaluations (default {paper.EVALUATIONS}: the paper's)",
    )
    p.add_argument(
        "--ablation-evals",
        type=int,
        default=None,
        help=f"evaluations per feedforward mode in the ablation (default "
        f"{DEFAULT_ABLATION_EVALS}; 0 = initial gains only)",
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the optimizer (default 0)")
    p.add_argument("--threads", type=int, default=None, help="rollout threads (default: all cores)")
    p.add_argument(
        "--out", type=Path, default=Path("results"), help="output folder (default results/)"
    )
    p.add_argument(
        "--wide-evals",
        type=int,
        default=None,
        help=f"evaluations of the `wide` task's optimum reported beside the paper's claims "
        f"(default {DEFAULT_WIDE_EVALS}, {QUICK['wide_evals']} with --quick; 0 skips it; "
        "ignored with --task wide)",
    )
    p.add_argument(
        "--feedforward",
        default=None,
        help=f"feedforward torque mode, one of {', '.join(FEEDFORWARD_MODES)} (default: the "
        "task's, gravity)",
    )
    p.add_argument("--no-video", action="store_true", help="skip rendering best.mp4")
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue from DIR/checkpoint.jsonl with the same settings",
    )
    p.add_argument(
        "--stop-after",
        type=int,
        default=None,
        metavar="CYCLES",
        help="checkpoint and stop after this many cycles (go on later with --resume)",
    )
    return p


def parse_args(argv: list[str] | None) -> Settings:
    """Parses and validates the flags; exits (status 2) with a message naming the bad one."""
    p = build_parser()
    a = p.parse_args(argv)

    def budget(value: int | None, key: str, default: int) -> int:
        """A flag's value, else its --quick value, else its default."""
        return value if value is not None else (QUICK[key] if a.quick else default)

    evals = budget(a.evals, "evals", paper.EVALUATIONS)
    ablation = budget(a.ablation_evals, "ablation_evals", DEFAULT_ABLATION_EVALS)
    wide = budget(a.wide_evals, "wide_evals", DEFAULT_WIDE_EVALS)
    if evals < TABLE1["n"]:
        p.error(f"--evals {evals} is invalid: at least {TABLE1['n']} (one initial population)")
    if a.task not in TASKS:
        other_law = "@" in a.task and a.task.partition("@")[0] in TASKS
        p.error(
            f"--task {a.task!r} is invalid: one of {', '.join(TASKS)}"
            + (
                " (this job tunes the paper's law, with its k, b, i; another law's tuning is "
                "python -m experiments.league --tasks TASK@LAW or "
                "python -m experiments.studies.band_search)"
                if other_law
                else ""
            )
        )
    if wide != 0 and wide < TABLE1["n"]:
        p.error(f"--wide-evals {wide} is invalid: 0 or at least {TABLE1['n']}")
    feedforward = a.feedforward or get_task(a.task).feedforward
    if ablation != 0 and ablation < TABLE1["n"]:
        p.error(f"--ablation-evals {ablation} is invalid: 0 or at least {TABLE1['n']}")
    if a.threads is not None and a.threads < 1:
        p.error(f"--threads {a.threads} is invalid: at least 1")
    if a.seed < 0:
        p.error(f"--seed {a.seed} is invalid: an integer >= 0")
    if feedforward not in FEEDFORWARD_MODES:
        p.error(f"--feedforward {feedforward!r} is invalid: one of {', '.join(FEEDFORWARD_MODES)}")
    if a.stop_after is not None and a.stop_after < 0:
        p.error(f"--stop-after {a.stop_after} is invalid: cycles >= 0")
    if a.resume and not (a.out / "checkpoint.jsonl").is_file():
        p.error(f"--resume: no checkpoint at {a.out / 'checkpoint.jsonl'}")
    try:  # before anything runs: a bad folder must not cost the baseline and the search
        prepare_output_dir(a.out)
    except ValueError as err:
        p.error(f"--out {a.out} is invalid: {err}")
    return Settings(
        evals,
        ablation,
        a.seed,
        a.threads,
        a.out,
        feedforward,
        not a.no_video,
        a.resume,
        a.stop_after,
        a.quick,
        a.task,
        0 if a.task == "wide" else wide,
    )


class _Stop(Exception):
    """Raised from the callback to stop after --stop-after cycles."""


def optimise(settings: Settings, task: Task) -> tuple[bees.BeesResult | None, dict | None, bool]:
    """Runs (or resumes) the Bees Algorithm; returns the result, the last state and whether it
    was cut short (Ctrl-C or --stop-after)."""
    ckpt = Checkpoint(settings.out / "checkpoint.jsonl")
    state = None
    if settings.resume:
        header, records = ckpt.load()
        if header != settings.header():
            raise SystemExit(
                f"--resume: the checkpoint was made with {header}, not "
                f"{settings.header()}; rerun without --resume or with those flags"
            )
        if records:
            state = records[-1]["state"]
    else:
        ckpt.start(settings.header())

    last: dict = {"state": state}
    bar = tqdm(
        total=settings.evals,
        unit="eval",
        desc="Bees",
        dynamic_ncols=True,
        initial=0 if state is None else int(state.get("nfev", 0)),
        file=sys.stderr,
        disable=None,
    )

    def callback(res: bees.BeesResult) -> bool:
        st = res.state_dict()
        ckpt.append(
            {
                "nit": int(res.nit),
                "nfev": int(res.nfev),
                "best_f": float(res.fun),
                "best_x": np.asarray(res.x).tolist(),
                "state": st,
            }
        )
        last["state"] = st
        bar.update(int(res.nfev) - bar.n)
        bar.set_postfix(best=f"{res.fun:.4f}")
        if settings.stop_after is not None and res.nit >= settings.stop_after:
            raise _Stop
        return False

    try:
        res = tune_gains(
            task,
            settings.evals,
            seed=settings.seed,
            threads=settings.threads,
            callback=callback,
            state=state,
        )
    except (KeyboardInterrupt, _Stop):
        bar.close()
        return None, last["state"], True
    bar.close()
    return res, last["state"], False


def _gains_dict(g: np.ndarray, f: float) -> dict:
    return {"k": float(g[0]), "b": float(g[1]), "i": float(g[2]), "f_obj": _num(f)}


def _num(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def ablation(settings: Settings, task: Task) -> list[dict]:
    """f_obj at the initial gains and after a short optimisation, for each feedforward mode."""
    rows = []
    for mode in FEEDFORWARD_MODES:
        t0 = time.perf_counter()
        mode_task = dataclasses.replace(task, feedforward=mode)
        initial = _rollout(mode_task, task.x0)
        row = {
            "feedforward": mode,
            "initial_f_obj": _num(initial.f_obj),
            "initial_force_band_N": _band(initial),
            "initial_max_position_error_m": _num(initial.max_position_error()),
            "evaluations": settings.ablation_evals,
        }
        if settings.ablation_evals:
            res = tune_gains(
                mode_task, settings.ablation_evals, seed=settings.seed, threads=settings.threads
            )
            best = _rollout(mode_task, res.x)
            row.update(
                best=_gains_dict(res.x, res.fun),
                best_force_band_N=_band(best),
                best_max_position_error_m=_num(best.max_position_error()),
            )
        row["wall_time_s"] = time.perf_counter() - t0
        rows.append(row)
        print(
            f"ablation {mode:<16} initial f_obj {initial.f_obj:.5g}"
            + (f"  optimised {row['best']['f_obj']}" if "best" in row else ""),
            flush=True,
        )
    return rows


def _rollout(task: Task, gains: ImpedanceGains | np.ndarray) -> Trajectory:
    """One rollout through the Python controller as the task scores it (first noise seed)."""
    seed = task.noise_seeds[0] if task.noise_seeds else None
    return simulate(gains, task.scenario, feedforward=task.feedforward, seed=seed)


def wide_optimum(settings: Settings) -> dict | None:
    """The `wide` task's optimum and its tracking, for the report's comparison with the paper's
    claims of precise force and position (None when ``--wide-evals 0``)."""
    if not settings.wide_evals:
        return None
    task = get_task("wide")
    res = tune_gains(task, settings.wide_evals, seed=settings.seed, threads=settings.threads)
    tr = _rollout(task, res.x)
    print(f"wide task: best {np.round(res.x, 4).tolist()}, f_obj {res.fun:.6g}", flush=True)
    return {
        "bounds": [list(b) for b in task.bounds],
        "position_weight": task.scenario.position_weight,
        "evaluations": int(res.nfev),
        "best": _gains_dict(res.x, res.fun),
        "max_position_error_m": tr.max_position_error(),
        "force_band_N": _band(tr),
        "best_distance_to_c_m": float(np.linalg.norm(tr.x[-1] - task.scenario.point_c)),
    }


def reading_study_summary(path: Path = READING_STUDY) -> dict | None:
    """What the published reading study measured: the ratio f(paper optimum) / f(paper
    initial) over its MuJoCo readings and its twin's exact walls.

    When its record is not there (an install from a wheel ships no ``docs/``) the summary says
    so (``"absent": True``) and the report states it, instead of dropping the paragraph; None
    when the record holds no MuJoCo reading.
    """
    if not path.is_file():
        return {
            "absent": True,
            "file": "docs/reading_study/readings.jsonl",
            "command": "python -m experiments.studies.reading_study",
        }
    records = [obj for _, obj in read_jsonl(path) if isinstance(obj, dict) and "header" not in obj]
    s = reading_study.summary(records)
    if not s["mujoco"]:
        return None
    ratios = {key: [s[key][0][0], s[key][-1][0]] for key in ("mujoco", "twin_exact") if s[key]}
    return {
        "file": "docs/reading_study.md",
        "command": "python -m experiments.studies.reading_study",
        "readings": s["n_mujoco"],
        "ratio_range": ratios,
        "paper_ratio": reading_study.PAPER_RATIO,
        "reached": any(lo <= reading_study.PAPER_RATIO for lo, _ in ratios.values()),
    }


def _error_by_phase(tr: Trajectory) -> dict[str, float]:
    """Eq. 12 integrated over each phase of the objective window (approach part: the impact)."""
    s = tr.scenario
    pos, force = integrand(tr.x_d, tr.x, tr.fn, tr.f_d)
    value = s.timestep * (s.position_weight * pos + force)
    phase, window = s.phase(tr.t), tr.window()
    return {name: float(value[window & (phase == j)].sum()) for j, name in enumerate(PHASES)}


def _band(tr) -> list[float] | None:
    return None if tr.diverged else list(tr.force_band())


@dataclass(frozen=True, eq=False)
class Outcome:
    """What one run measured, complete or cut short: everything results.json is built from."""

    task: Task
    partial: bool
    initial: Trajectory
    best: Trajectory
    paper_optimum: Trajectory
    best_x: np.ndarray
    best_f: float
    history: np.ndarray
    nfev: int
    nit: int
    reference_check: float
    ablation: list[dict]
    wide: dict | None
    figures: dict[str, Path]
    video: Path | None


def run(settings: Settings) -> Outcome | None:
    """The study: the baseline, the search (or its resumption), the best gains and the paper's
    optimum rolled out again, then (unless cut short) the ablation and the ``wide`` optimum,
    the figures and the video. None when interrupted before the first cycle finished."""
    settings.out.mkdir(parents=True, exist_ok=True)
    task = settings.make_task()
    initial = _rollout(task, task.x0)
    print(
        f"task {task.name}, baseline {task.x0.as_array().tolist()}, {task.feedforward} "
        f"feedforward: f_obj = {initial.f_obj:.6g}",
        flush=True,
    )
    res, state, partial = optimise(settings, task)
    if partial:
        if state is None:
            print("interrupted before the first cycle finished; nothing to report", flush=True)
            return None
        best_x, best_f = np.asarray(state["best_x"], float), float(state["best_f"])
        history = np.array([[e, math.inf if f is None else f] for e, f in state["history"]])
        nfev, nit = int(state["nfev"]), int(state["nit"])
    else:
        best_x, best_f, history, nfev, nit = res.x, res.fun, res.history, res.nfev, res.nit

    best = _rollout(task, best_x)
    paper_opt = _rollout(task, PAPER_OPTIMUM)
    check = abs(best.f_obj - best_f) / max(abs(best_f), 1e-300)
    print(
        f"best {np.round(best_x, 5).tolist()}: f_obj {best_f:.6g} (batched), "
        f"{best.f_obj:.6g} (reference controller, rel. diff {check:.1e})",
        flush=True,
    )

    rows = [] if partial else ablation(settings, task)
    wide = None if partial else wide_optimum(settings)
    figs = figures.all_figures(
        settings.out, history, initial, best, (PAPER["initial"]["f_obj"], PAPER["best"]["f_obj"])
    )
    video = None
    if settings.video and not partial:
        video = _render(settings, task.scenario, best_x)
    return Outcome(
        task=task,
        partial=partial,
        initial=initial,
        best=best,
        paper_optimum=paper_opt,
        best_x=best_x,
        best_f=best_f,
        history=history,
        nfev=nfev,
        nit=nit,
        reference_check=check,
        ablation=rows,
        wide=wide,
        figures=figs,
        video=video,
    )


def build_results(settings: Settings, o: Outcome, started: float) -> dict:
    """The content of results.json from a run's settings and outcome; ``started`` is the
    ``time.perf_counter()`` of the run's start (its wall time is measured up to here)."""
    task, initial, best = o.task, o.initial, o.best
    scenario = task.scenario
    return {
        "partial": o.partial,
        "task": task.name,
        "initial": _gains_dict(task.x0.as_array(), initial.f_obj),
        "best": _gains_dict(o.best_x, o.best_f),
        "reduction": _num(1.0 - o.best_f / initial.f_obj),
        "evaluations": o.nfev,
        "budget": settings.evals,
        "cycles": o.nit,
        "seed": settings.seed,
        "feedforward": task.feedforward,
        "history": [[int(e), float(f)] for e, f in o.history],
        "force_band_N": list(best.force_band()),
        "force_band_settle_s": 0.5,
        "max_position_error_m": best.max_position_error(),
        "best_distance_to_c_m": float(np.linalg.norm(best.x[-1] - scenario.point_c)),
        "error_by_phase": {"initial": _error_by_phase(initial), "best": _error_by_phase(best)},
        "contact_time_s": best.t1,
        "reference_check": {
            "batched_f_obj": o.best_f,
            "reference_f_obj": _num(best.f_obj),
            "relative_difference": o.reference_check,
        },
        "paper_optimum_in_our_scenario": _gains_dict(
            PAPER_OPTIMUM.as_array(), o.paper_optimum.f_obj
        )
        | {"force_band_N": _band(o.paper_optimum)},
        "objective_terms": {
            name: dict(zip(("position_m2s", "force_N2s"), tr.objective_terms(), strict=True))
            for name, tr in (("initial", initial), ("best", best))
        },
        "initial_force_band_N": _band(initial),
        "initial_max_position_error_m": initial.max_position_error(),
        "contact_metrics": {  # envs.metrics: None for a rollout that diverged
            name: None if tr.diverged else tr.metrics().to_dict()
            for name, tr in (("initial", initial), ("best", best))
        }
        | {"settings": metric_settings()},
        "ablation": o.ablation,
        "wide": o.wide,
        "reading_study": reading_study_summary(),
        "wall_time_s": time.perf_counter() - started,
        "scenario": scenario.to_dict(),
        "settings": {
            "evals": settings.evals,
            "ablation_evals": settings.ablation_evals,
            "threads": settings.threads,
            "quick": settings.quick,
            "bees": TABLE1
            | {
                "shrink": bees.DEFAULT_SHRINK,
                "stlim": bees.DEFAULT_STLIM,
                "grow": bees.DEFAULT_GROW,
                "ngh_mode": "relative",
            },
            "bounds": [list(b) for b in task.bounds],
            "wide_evals": settings.wide_evals,
        },
        "versions": {
            "mujoco": mujoco.__version__,
            "numpy": np.__version__,
            "python": platform.python_version(),
        },
        "paper": PAPER,
        "figures": {k: p.name for k, p in o.figures.items()},
        "video": o.video.name if o.video else None,
    }


def write_results(settings: Settings, o: Outcome, results: dict) -> None:
    """Writes ``DIR/results.json`` and ``DIR/report.md`` and says so, with the run's numbers."""
    write_json(settings.out / "results.json", results)
    report.write(settings.out / "report.md", results)
    status = "PARTIAL (interrupted)" if o.partial else "done"
    f0 = o.initial.f_obj
    print(
        f"{status}: f_obj {f0:.4f} -> {o.best_f:.4f} "
        f"({(1 - o.best_f / f0) * 100:.1f} %), {o.nfev} evaluations, "
        f"{results['wall_time_s']:.0f} s; wrote {settings.out / 'results.json'}, "
        f"{settings.out / 'report.md'}",
        flush=True,
    )


def main(argv: list[str] | None = None) -> int:
    """Runs the study; returns the exit status (0 done, 130 interrupted or stopped)."""
    settings = parse_args(argv)
    started = time.perf_counter()
    outcome = run(settings)
    if outcome is None:
        return 130
    write_results(settings, outcome, build_results(settings, outcome, started))
    return 130 if outcome.partial else 0


def _render(settings: Settings, scenario: Scenario, gains: np.ndarray) -> Path | None:
    try:
        from envs.video import record_episode
    except ImportError as err:  # rendering stack missing: results stand without the video
        print(f"video skipped: {err}", flush=True)
        return None
    # Offscreen rendering is CPU-bound (llvmpipe): a modest size keeps the video short to make.
    size = (
        {"width": 320, "height": 240, "fps": 15}
        if settings.quick
        else {"width": 480, "height": 360, "fps": 25}
    )
    path = record_episode(
        ImpedanceGains.from_array(gains),
        settings.out / "best.mp4",
        scenario=scenario,
        feedforward=settings.feedforward,
        **size,
    )
    print(f"video: {path}", flush=True)
    return Path(path)


if __name__ == "__main__":
    try:
        sys.exit(main())
    except KeyboardInterrupt:  # a second Ctrl-C while writing the partial results
        sys.exit(130)
