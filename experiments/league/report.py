"""The league's report: a table per task x optimizer and one convergence figure per task.

"Best known" f_obj of a task is the best over all runs of that task in the records; a run
"succeeds" when its best-so-far comes within 1 % of it, and "evaluations to 1 %" is the first
evaluation at which it does (median over the runs that succeed).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")  # no display anywhere
import matplotlib.pyplot as plt
import numpy as np

from experiments.io import write_atomic

__all__ = ["TOLERANCE", "Cell", "best_so_far", "summarise", "table", "write_report"]

TOLERANCE = 0.01
"""Within 1 % of the best known f_obj."""


@dataclass(frozen=True)
class Cell:
    """Statistics of one task x optimizer over its seeds."""

    runs: int
    median: float
    q1: float
    q3: float
    successes: int
    evals_to_target: float  # median over successful runs; nan when none
    wall_s: float  # median wall time of a run
    used: float  # median evaluations spent (an optimizer may stop before the budget)


def target_of(best_known: float) -> float:
    """The success threshold: within 1 % of the best known value."""
    return best_known + TOLERANCE * abs(best_known)


def first_hit(history: Sequence[Sequence[float]], target: float) -> int | None:
    """The first evaluation whose best-so-far is <= target, or None."""
    for nfev, best in history:
        if best <= target:
            return int(nfev)
    return None


def best_so_far(history: Sequence[Sequence[float]], grid: np.ndarray) -> np.ndarray:
    """The step function of ``history`` at each evaluation count of ``grid`` (nan before)."""
    h = np.asarray(history, dtype=float).reshape(-1, 2)
    idx = np.searchsorted(h[:, 0], grid, side="right") - 1
    return np.where(idx >= 0, h[np.maximum(idx, 0), 1], np.nan)


def summarise(
    records: Sequence[Mapping[str, Any]],
) -> tuple[dict[str, float], dict[tuple[str, str], Cell]]:
    """Best known f_obj per task and the :class:`Cell` of each (task, optimizer)."""
    best_known: dict[str, float] = {}
    for r in records:
        best_known[r["task"]] = min(best_known.get(r["task"], np.inf), float(r["best_f"]))
    groups: dict[tuple[str, str], list[Mapping[str, Any]]] = {}
    for r in records:
        groups.setdefault((r["task"], r["optimizer"]), []).append(r)
    cells = {}
    for (task, opt), runs in groups.items():
        f = np.array([float(r["best_f"]) for r in runs])
        target = target_of(best_known[task])
        hits = [h for r in runs if (h := first_hit(r["history"], target)) is not None]
        q1, med, q3 = np.percentile(f, [25, 50, 75])
        cells[(task, opt)] = Cell(
            runs=len(runs),
            median=float(med),
            q1=float(q1),
            q3=float(q3),
            successes=len(hits),
            evals_to_target=float(np.median(hits)) if hits else float("nan"),
            wall_s=float(np.median([r["wall_s"] for r in runs])),
            used=float(np.median([r["evaluations"] for r in runs])),
        )
    return best_known, cells


def _g(x: float) -> str:
    return f"{x:.4g}"


def table(
    records: Sequence[Mapping[str, Any]], tasks: Sequence[str], optimizers: Sequence[str]
) -> str:
    """Markdown table: task, optimizer, median [IQR] best f_obj, evals to 1 %, success, wall."""
    best_known, cells = summarise(records)
    lines = [
        "| task (best known f_obj) | optimizer | median [IQR] best f_obj | "
        "evals to within 1 % (median of successes) | success | evals used | median wall s/run |",
        "|---|---|---|---|---|---|---|",
    ]
    for task in tasks:
        for opt in optimizers:
            c = cells.get((task, opt))
            if c is None:
                continue
            evals = "—" if np.isnan(c.evals_to_target) else f"{c.evals_to_target:.0f}"
            lines.append(
                f"| {task} ({_g(best_known[task])}) | {opt} | {_g(c.median)} "
                f"[{_g(c.q1)}, {_g(c.q3)}] | {evals} | {c.successes}/{c.runs} | {c.used:.0f} | "
                f"{c.wall_s:.1f} |"
            )
    return "\n".join(lines)


def convergence_figure(
    records: Sequence[Mapping[str, Any]], task: str, optimizers: Sequence[str], path: Path
) -> Path:
    """Median and IQR band of the best-so-far f_obj against evaluations, per optimizer."""
    runs = [r for r in records if r["task"] == task]
    budget = max(int(r["evals"]) for r in runs)
    grid = np.unique(np.geomspace(1, budget, 200).round().astype(int))
    best_known = min(float(r["best_f"]) for r in runs)
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for opt in optimizers:
        curves = np.array([best_so_far(r["history"], grid) for r in runs if r["optimizer"] == opt])
        if curves.size == 0:
            continue
        curves = np.where(np.isfinite(curves), curves, np.nan)
        ok = np.isfinite(curves).sum(axis=0) > 0
        if not ok.any():
            continue
        q1, med, q3 = np.nanpercentile(curves[:, ok], [25, 50, 75], axis=0)
        (line,) = ax.plot(grid[ok], med, label=f"{opt} ({len(curves)} seeds)")
        ax.fill_between(grid[ok], q1, q3, color=line.get_color(), alpha=0.2, linewidth=0)
    ax.axhline(target_of(best_known), color="k", linestyle=":", linewidth=1, label="best + 1 %")
    ax.set_xscale("log")
    if best_known > 0:
        ax.set_yscale("log")
    ax.set_xlabel("evaluations (rollouts)")
    ax.set_ylabel("best f_obj so far")
    ax.set_title(f"task {task}: median and IQR over seeds")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def write_report(
    records: Sequence[Mapping[str, Any]],
    out: str | Path,
    tasks: Sequence[str],
    optimizers: Sequence[str],
    *,
    command: str = "",
) -> list[Path]:
    """Writes ``out/report.md`` and ``out/convergence_<task>.png``; returns their paths."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    budgets = {t: sorted({int(r["evals"]) for r in records if r["task"] == t}) for t in tasks}
    budget_text = ", ".join(f"{t} {'/'.join(map(str, b))}" for t, b in budgets.items() if b)
    seeds = sorted({int(r["seed"]) for r in records})
    nodes = sorted({str(r.get("node_id")) for r in records})
    hosts = sorted({str(r.get("host")) for r in records})
    settings = {r["optimizer"]: r["settings"] for r in records}
    text = [
        "# League report",
        "",
        f"Command: `{command}`" if command else "",
        "",
        f"{len(records)} runs; budget per run (evaluations): {budget_text}; "
        f"seeds {seeds[0]}..{seeds[-1]}; {len(nodes)} Ray node id(s) (each local Ray start is a "
        f"new one) on {len(hosts)} host(s); "
        f"{sum(r['wall_s'] for r in records):.0f} s of run time in all.",
        "",
        table(records, tasks, optimizers),
        "",
        "Settings (each optimizer's own defaults):",
        "",
        *[f"- `{o}`: {settings[o]}" for o in optimizers if o in settings],
        "",
    ]
    paths = []
    for task in tasks:
        if any(r["task"] == task for r in records):
            png = convergence_figure(records, task, optimizers, out / f"convergence_{task}.png")
            text.append(f"![convergence on {task}]({png.name})")
            paths.append(png)
    report = out / "report.md"
    write_atomic(report, "\n".join(text) + "\n")
    return [report, *paths]
