"""Which law holds the band? Every law of ``controllers.laws`` tuned by Bees on every task.

    python -m experiments.studies.controllers [--evals 3000] [--out docs/controllers] [--quick]

For each (task, law): ``bees.minimize`` (Table 1's colony, the package defaults) over the law's
box from its ``x0`` with ``--evals`` evaluations of the task's f_obj (``randomized``: the mean
over its training walls ``TRAIN_WALLS``), then the optimum's contact figures
(``envs.metrics``): f_obj, largest and RMS path error, the Fn band from 0.5 s after the ramp,
contact losses, touch-down overshoot, settling into the 1 N band, and the dt/2 change (control
rate fixed). ``randomized`` optima are scored on held-out walls of the test split and on
out-of-distribution walls (``envs.tasks.OOD_RANGES``). One JSON line per finished (task, law)
goes to ``OUT/results.jsonl`` (a rerun skips those), and ``OUT/../controllers.md`` is generated
from the record (``--page`` rewrites it alone).
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np

import bees
from controllers.laws import BUILTIN_LAWS, get_law
from envs import evaluate, get_task
from envs.contact import REALISTIC_CONTACT
from envs.tasks import OOD_RANGES, RANDOMIZED_RANGES, REALISTIC_SENSOR, Task, task_objective
from experiments.io import read_jsonl, write_atomic

TASK_NAMES = ("wide", "realistic", "randomized")
#: Laws of the study: every registered one, and one schedule (15 parameters).
STUDY_LAWS = (*BUILTIN_LAWS, "force_impedance.phased")
#: Walls a randomized optimum is tuned on (train split) and scored on (test, ood splits).
TRAIN_WALLS, SCORE_WALLS = (0, 1, 2, 3, 4), tuple(range(10))
#: The band (F_d +/- 1 N, [49, 51] N at 50 N: about the paper's Fig. 7 band) and the tracking a
#: force-control engineer asks of a slide.
BAND_HALF_WIDTH, TRACKING = 1.0, 0.005
#: The band search's record (experiments.studies.band_search), which the verdict answers from.
BAND_RECORD = Path("docs/band_search/band_search.json")
QUICK = {"t_contact": 1.0, "t_push": 0.5, "t_slide": 1.5, "approach": 0.1, "c_above": 0.0}


def physics_stamp(task_name: str, law: str) -> dict:
    """What a row's numbers depend on beyond its task and law names: the law's revision, the
    friction contact (tasks with friction) and the drawn ranges (``randomized``)."""
    friction = task_name in ("realistic", "randomized")
    return {
        "law_revision": get_law(law.split(".")[0]).revision,
        "contact": {k: list(v) if isinstance(v, tuple) else v for k, v in REALISTIC_CONTACT.items()}
        if friction
        else None,
        "ranges": [list(r) for r in (*RANDOMIZED_RANGES, *OOD_RANGES)]
        if task_name == "randomized"
        else None,
    }


def stale(row: dict) -> bool:
    """Whether a record row was measured on other physics than today's (``physics_stamp``).

    Rows from before issue 27 carry no stamp: they are stale where issue 27 changed something
    (a law of revision > 1, the friction contact, the randomized ranges).
    """
    if "physics" not in row:
        return get_law(row["law"].split(".")[0]).revision > 1 or row["task"] in (
            "realistic",
            "randomized",
        )
    return row["physics"] != physics_stamp(row["task"], row["law"])


def objective(task: Task, quick: bool):
    """The batch objective of the study for ``task`` (mean over training walls if randomized)."""
    if task.randomized:
        walls = [_maybe_quick(task.scenario_for(s, "train"), quick) for s in TRAIN_WALLS]
        return lambda x: np.mean(
            [evaluate(x, w, controller=task.controller, seed=0) for w in walls], axis=0
        )
    if quick:
        s = _maybe_quick(task.scenario, quick)
        return lambda x: evaluate(x, s, controller=task.controller, seed=0)
    return lambda x: task_objective(task, x)


def _maybe_quick(scenario, quick: bool):
    return scenario.replace(**QUICK) if quick else scenario


def figures(params: np.ndarray, scenario, controller: str) -> dict:
    """The optimum's contact figures on one scenario (seed 0 for its noise)."""
    f, (rec,) = evaluate(params[None], scenario, controller=controller, seed=0, records=1)
    half = scenario.replace(timestep=scenario.timestep / 2)
    f2, (rec2,) = evaluate(params[None], half, controller=controller, seed=0, records=1)
    out = {"f_obj": _num(f[0]), "f_obj_half_dt": _num(f2[0]), "force": scenario.force}
    if rec.diverged or not math.isfinite(f[0]):
        return out | {"diverged": True}
    m, m2 = rec.metrics().to_dict(), rec2.metrics()
    band = rec.force_band()
    return out | {
        "diverged": False,
        "fn_band": [band[0], band[1]],
        "max_path_error_m": rec.max_position_error(),
        "metrics": m,
        "loss_fraction_half_dt": m2.loss_fraction,
    }


def _num(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


def study_row(task_name: str, law: str, evals: int, seed: int, quick: bool) -> dict:
    """Tunes ``law`` on ``task_name`` and measures the optimum."""
    task = get_task(task_name, controller=law)
    t0 = time.perf_counter()
    res = bees.minimize(
        objective(task, quick),
        task.bounds,
        x0=task.initial_params(),
        max_evals=evals,
        seed=seed,
        vectorized=True,
    )
    row = {
        "task": task_name,
        "law": law,
        "dim": task.law.dim,
        "param_names": list(task.law.param_names),
        "params": res.x.tolist(),
        "tuned_f_obj": float(res.fun),
        "evaluations": int(res.nfev),
        "bees_seed": seed,
        "physics": physics_stamp(task_name, law),
        "on_bound": [
            bool(min(x - lo, hi - x) <= 1e-3 * (hi - lo))
            for x, (lo, hi) in zip(res.x, task.bounds, strict=True)
        ],
    }
    if task.randomized:
        for split in ("test", "ood"):
            walls = [
                figures(res.x, _maybe_quick(task.scenario_for(s, split), quick), law)
                for s in SCORE_WALLS
            ]
            row[split] = walls
    else:
        row["nominal"] = figures(res.x, _maybe_quick(task.scenario, quick), law)
    row["seconds"] = time.perf_counter() - t0
    return row


def meets(fig: dict) -> bool:
    """Fn within F_d +/- ``BAND_HALF_WIDTH`` on B -> C while tracking within ``TRACKING``."""
    if fig.get("diverged"):
        return False
    lo, hi = fig["fn_band"]
    target = fig["force"]
    ok_band = target - BAND_HALF_WIDTH <= lo and hi <= target + BAND_HALF_WIDTH
    return ok_band and fig["max_path_error_m"] <= TRACKING


def page(rows: list[dict], command: str, band: dict | None = None) -> str:
    """docs/controllers.md from the record (``band``: the band search's record, which the
    verdict answers from)."""
    out = [
        "# Which law holds the band?",
        "",
        f"Generated by `{command}` from `docs/controllers/results.jsonl` (one line per task and "
        "law); the page alone: `python -m experiments.studies.controllers --page`.",
        "",
        "Each law of `controllers.laws` tuned by the Bees Algorithm (Table 1's colony, package "
        "defaults, seed given per row) over its default box; `randomized` is tuned on the mean "
        f"f_obj of training walls {list(TRAIN_WALLS)} and scored on {len(SCORE_WALLS)} test "
        "walls and on as many out-of-distribution walls (stiffer, steeper, nearer, heavier, "
        "harder pushes; friction in the validated range); a wall is in band when Fn stays "
        "within its own F_d +/- 1 N. Budgets are "
        "in rollouts of the task (a randomized evaluation is "
        f"{len(TRAIN_WALLS)} rollouts). Figures: Eq. 12's f_obj on the true contact force; the "
        "Fn band from 0.5 s after the ramp; path error on the contact window; losses, overshoot "
        "and settling from `envs.metrics`; dt/2 halves the physics step with the 1 kHz control "
        "rate fixed.",
        "",
        *_stale_note(rows),
        *laws_section(),
        "## Fixed walls",
        "",
        "| task | law | dim | evals | f_obj | Fn band [N] | max path err [mm] | losses | "
        "overshoot [N] | settling [s] | dt/2 f_obj | on a bound | meets band + 5 mm |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        if "nominal" not in r:
            continue
        fig = r["nominal"]
        if fig.get("diverged"):
            out.append(
                f"| {r['task']} | {_law_cell(r)} | {r['dim']} | {r['evaluations']} | "
                "diverged | | | | | | | | no |"
            )
            continue
        m = fig["metrics"]
        bounds = [n for n, b in zip(r["param_names"], r["on_bound"], strict=True) if b]
        settle = m["settling_time_s"]
        out.append(
            f"| {r['task']} | {_law_cell(r)} | {r['dim']} | {r['evaluations']} | "
            f"{fig['f_obj']:.4g} | {fig['fn_band'][0]:.2f} - {fig['fn_band'][1]:.2f} | "
            f"{1e3 * fig['max_path_error_m']:.2f} | {m['loss_count']} | "
            f"{m['overshoot_N']:.2f} | {'never' if settle is None else f'{settle:.3f}'} | "
            f"{100 * (fig['f_obj_half_dt'] / fig['f_obj'] - 1):+.2f} % | "
            f"{', '.join(bounds) or '-'} | {'yes' if meets(fig) else 'no'} |"
        )
    out += [
        "",
        "## Randomized walls (tuned on training walls)",
        "",
        "| law | dim | evals | train mean f_obj | test median f_obj | test walls in band + "
        "5 mm | ood median f_obj | ood walls in band + 5 mm | ood diverged | on a bound |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        if "test" not in r:
            continue
        cells = []
        for split in ("test", "ood"):
            f = [w["f_obj"] for w in r[split] if w["f_obj"] is not None]
            med = f"{np.median(f):.4g}" if f else "-"
            cells.append((med, sum(meets(w) for w in r[split]), len(r[split])))
        div = sum(bool(w.get("diverged")) for w in r["ood"])
        bounds = [n for n, b in zip(r["param_names"], r["on_bound"], strict=True) if b]
        out.append(
            f"| {_law_cell(r)} | {r['dim']} | {r['evaluations']} | {r['tuned_f_obj']:.4g} | "
            f"{cells[0][0]} | {cells[0][1]}/{cells[0][2]} | {cells[1][0]} | "
            f"{cells[1][1]}/{cells[1][2]} | {div} | {', '.join(bounds) or '-'} |"
        )
    out += ["", "## Verdict", "", *verdict([r for r in rows if not stale(r)], band)]
    out += force_integral([r for r in rows if not stale(r)])
    return "\n".join(out) + "\n"


def force_integral(rows: list[dict]) -> list[str]:
    """Whether the parallel law's optima use the force integral i_f (issue 27's question)."""
    lines = []
    for r in rows:
        if r["law"] != "force_impedance":
            continue
        j = r["param_names"].index("i_f")
        lo, hi = get_law("force_impedance").box("wide")[j]
        v = r["params"][j]
        used = v > lo + 1e-3 * (hi - lo)
        lines.append(
            f"- {r['task']}: i_f = {v:.4g} 1/s of [{lo:g}, {hi:g}], k_f = "
            f"{r['params'][r['param_names'].index('k_f')]:.4g}: the optimum "
            + ("uses the force integral." if used else "does not use the force integral.")
        )
    if not lines:
        return []
    return [
        "",
        "`force_impedance` (parallel control) has no position integral, so along n only its "
        "force integral can remove a steady force error:",
        *lines,
    ]


#: Marks a row measured on earlier physics.
STALE_MARK = "†"


def _law_cell(row: dict) -> str:
    return f"`{row['law']}`" + (f" {STALE_MARK}" if stale(row) else "")


def _stale_note(rows: list[dict]) -> list[str]:
    old = [f"{r['task']} `{r['law']}`" for r in rows if stale(r)]
    if not old:
        return []
    return [
        f"**{STALE_MARK} Stale rows** ({len(old)} of {len(rows)}: {', '.join(old)}): measured "
        "before issue 27 changed their law (`force_impedance` is now the parallel scheme, "
        "`admittance` exactly discretised) or their wall (the friction contact, the randomized "
        "ranges); their numbers are not today's physics and the verdict leaves them out. "
        "Regenerate them with `python -m experiments.studies.controllers --drop-stale --evals "
        "3000`.",
        "",
    ]


def laws_section() -> list[str]:
    """Each law's equation, source and box, every bound labelled sourced, derived or assumed
    (from the law modules: ``Law.equation``, ``citation``, ``box_sources``, ``bound_kinds``)."""
    out = ["## The laws", ""]
    for law in map(get_law, BUILTIN_LAWS):
        out += [
            f"**`{law.name}`** (`laws.c` law {law.native_id}; {law.citation}): {law.equation}.",
            "",
            "| parameter | unit | `wide` box | x0 | bound | where the bound comes from |",
            "|---|---|---|---|---|---|",
        ]
        box = law.box("wide")
        for j, name in enumerate(law.param_names):
            source = law.box_sources[j].split(":", 1)[-1].strip()
            kind = law.bound_kinds[j] if law.bound_kinds else "-"
            out.append(
                f"| {name} | {law.param_units[j]} | [{box[j][0]:g}, {box[j][1]:g}] | "
                f"{law.x0[j]:g} | {kind} | {source} |"
            )
        out.append("")
    return out


def verdict(rows: list[dict], band: dict | None = None) -> list[str]:
    """Which law meets the band while tracking on realistic: from the band search's record
    (``band``: each law searched for the criterion itself), with this study's f_obj optima
    beside it; without it, from those optima alone."""
    real = [r for r in rows if r["task"] == "realistic" and "nominal" in r]
    if not real:
        return ["(no `realistic` row on today's physics yet: see the stale rows above)"]
    lo_b, hi_b = 50.0 - BAND_HALF_WIDTH, 50.0 + BAND_HALF_WIDTH
    lines = []
    if band is not None:
        lines += [
            "On `realistic`, each law searched for the criterion itself "
            f"([`band_search.md`](band_search/band_search.md): "
            f"max |Fn - F_d| <= {BAND_HALF_WIDTH:g} N and max path error <= "
            f"{1e3 * TRACKING:g} mm as one minimax c <= 1, "
            f"{', '.join(band['optimizers'])} x {band['seeds']} seeds x {band['evals']} "
            "evaluations per law):",
            *band["verdict"],
            "",
            "The f_obj optima of this page (Bees, one seed, tuned for Eq. 12, not for the band):",
        ]
    ok = [r["law"] for r in real if meets(r["nominal"])]
    if ok:
        lines.append(
            f"On `realistic`, {', '.join(f'`{x}`' for x in ok)} meet(s) Fn within "
            f"[{lo_b:g}, {hi_b:g}] N on B -> C while tracking within {1e3 * TRACKING:g} mm."
        )
    else:
        lines.append(
            f"On `realistic`, no law's f_obj optimum meets Fn within [{lo_b:g}, {hi_b:g}] N "
            f"while tracking within {1e3 * TRACKING:g} mm at these budgets."
        )
    for r in real:
        fig = r["nominal"]
        if fig.get("diverged"):
            lines.append(f"- `{r['law']}`: its optimum diverges.")
            continue
        lo, hi = fig["fn_band"]
        lines.append(
            f"- `{r['law']}`: Fn {lo:.2f} - {hi:.2f} N, path error "
            f"{1e3 * fig['max_path_error_m']:.2f} mm, f_obj {fig['f_obj']:.4g}."
        )
    ft = REALISTIC_SENSOR
    lines += [
        "",
        f"The laws that read force regulate the F/T reading, which carries a {ft['ft_bias']:g} N "
        f"bias, {ft['ft_noise']:g} N of noise and a {ft['ft_bandwidth_hz']:g} Hz filter "
        "(`envs.tasks.REALISTIC_SENSOR`), while Eq. 12 and the band score the true force; the "
        "paper's law has no force feedback against the unmodelled payload and the friction along "
        "the slide.",
    ]
    moved = [
        r
        for r in rows
        if "nominal" in r
        and not r["nominal"].get("diverged")
        and abs(r["nominal"]["f_obj_half_dt"] / r["nominal"]["f_obj"] - 1) > 0.01
    ]
    if moved:
        worst = max(abs(r["nominal"]["f_obj_half_dt"] - r["nominal"]["f_obj"]) for r in moved)
        where = ", ".join(
            "{} `{}` {:.2g}".format(r["task"], r["law"], r["nominal"]["f_obj"]) for r in moved
        )
        lines += [
            "",
            f"dt/2 moves f_obj by more than 1 % only where f_obj is small ({where}); the "
            f"largest absolute change there is {worst:.2g}.",
        ]
    return lines


def read_band(path: Path) -> dict | None:
    """The band search's record (``experiments.studies.band_search``), None before it ran."""
    return json.loads(path.read_text()) if path.exists() else None


def read_rows(path: Path) -> list[dict]:
    """The finished rows (a line cut by a kill is skipped)."""
    return [row for _, row in read_jsonl(path)]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m experiments.studies.controllers", description=__doc__.split("\n\n")[0]
    )
    parser.add_argument("--evals", type=int, default=3000, help="Bees budget per row (3000)")
    parser.add_argument("--seed", type=int, default=0, help="Bees seed")
    parser.add_argument("--out", type=Path, default=Path("docs/controllers"))
    parser.add_argument("--tasks", default=",".join(TASK_NAMES))
    parser.add_argument("--laws", default=",".join(STUDY_LAWS))
    parser.add_argument("--quick", action="store_true", help="a short task (for tests)")
    parser.add_argument("--page", action="store_true", help="rewrite the page from the record")
    parser.add_argument(
        "--band-record",
        type=Path,
        default=None,
        help=f"the band search's record, which the verdict answers from (default: {BAND_RECORD}, "
        "if it exists)",
    )
    parser.add_argument(
        "--drop-stale",
        action="store_true",
        help="remove the rows measured on earlier physics (stale) from the record, then run",
    )
    args = parser.parse_args(argv)
    if args.evals < 1:
        parser.error("--evals must be >= 1")
    if args.band_record is not None and not args.band_record.is_file():
        parser.error(f"--band-record: no file {args.band_record}")
    tasks = [t for t in args.tasks.split(",") if t]
    laws = [x for x in args.laws.split(",") if x]
    for t in tasks:
        if t not in TASK_NAMES:
            parser.error(f"--tasks: {t!r} is not one of {TASK_NAMES}")
    for x in laws:
        if x not in STUDY_LAWS:
            parser.error(f"--laws: {x!r} is not one of {STUDY_LAWS}")
    if args.out.exists() and not args.out.is_dir():
        parser.error(f"--out: {args.out} is not a folder")
    args.out.mkdir(parents=True, exist_ok=True)
    record = args.out / "results.jsonl"
    command = f"python -m experiments.studies.controllers --evals {args.evals}" + (
        " --quick" if args.quick else ""
    )
    if args.drop_stale and record.exists():
        keep = [r for r in read_rows(record) if not stale(r)]
        write_atomic(record, "".join(json.dumps(r, allow_nan=False) + "\n" for r in keep))
    if not args.page:
        done = {(r["task"], r["law"]) for r in read_rows(record)}
        for t in tasks:
            for x in laws:
                if (t, x) in done:
                    continue
                row = study_row(t, x, args.evals, args.seed, args.quick)
                with open(record, "a") as f:
                    f.write(json.dumps(row, allow_nan=False) + "\n")
                    f.flush()
                print(
                    f"{t:<11} {x:<24} f_obj {row['tuned_f_obj']:.4g} ({row['seconds']:.0f} s)",
                    flush=True,
                )
    rows = read_rows(record)
    order = {(t, x): i for i, (t, x) in enumerate((t, x) for t in TASK_NAMES for x in STUDY_LAWS)}
    rows.sort(key=lambda r: order.get((r["task"], r["law"]), 1 << 30))
    band = read_band(args.band_record or BAND_RECORD)
    write_atomic(args.out.parent / "controllers.md", page(rows, command, band))
    print(f"wrote {args.out.parent / 'controllers.md'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
