"""A suite's scorecard: its record (``scorecard.json``), its page (``scorecard.md``), two figures.

Every number of the page comes from the record, and the record from the runs' results file:

* the score of a run is f_final / f*, its best f_obj within its side's budget over the task's
  reference value (``experiments.league.suite.load_reference``; 1 is the reference, lower is
  better, below 1 beats it);
* per task and over all tasks: the median and the IQM (the mean of the middle 50 %,
  ``scipy.stats.trim_mean(x, 0.25)``) of the scores, each with a 95 % percentile interval
  from ``scipy.stats.bootstrap`` resampling the seeds within each task (the stratified
  bootstrap of Agarwal et al. 2021; over all tasks the runs of every task are pooled);
* the probability of improvement over the baseline (Bees): P(a run of A ends lower than a run of
  Bees), ties counted half, averaged over tasks, with the same bootstrap over both sides' seeds;
* verdicts: "A beats Bees" only where that interval lies above 1/2, "Bees beats A" where it lies
  below, otherwise "not separated at N seeds" (none below ``MIN_VERDICT_SEEDS`` seeds a side);
* the runtime ECDF (COCO): per (run, target) pair, the first evaluation whose best-so-far
  reaches f* x (1 + 10^k), pooled over the targets (and over tasks in the last panel, each task
  weighing the same); and the performance profile: the share of runs whose f_final / f* - 1 is
  at most tau, over tau, averaged over tasks.
"""

from __future__ import annotations

import json
import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats

from experiments.io import write_atomic, write_json
from experiments.league.report import best_so_far, first_hit
from experiments.league.suite import Suite, suite_hash, targets

__all__ = [
    "ALL",
    "build_record",
    "interval",
    "iqm",
    "probability_of_improvement",
    "render",
    "verdict",
    "write_scorecard",
]

ALL = "all tasks"
"""The scope of the aggregated statistics."""


# -- statistics ----------------------------------------------------------------------------------
def iqm(x: np.ndarray, axis: int = -1) -> np.ndarray:
    """The interquartile mean: the mean of the middle 50 % (25 % trimmed from each end)."""
    return stats.trim_mean(x, 0.25, axis=axis)


def _pooled(statistic: Any) -> Any:
    def pooled(*samples: np.ndarray, axis: int = -1) -> np.ndarray:
        return statistic(np.concatenate(samples, axis=axis), axis=axis)

    return pooled


def _poi(n_tasks: int) -> Any:
    def poi(*samples: np.ndarray, axis: int = -1) -> np.ndarray:
        a, b = samples[:n_tasks], samples[n_tasks:]
        per_task = []
        for x, y in zip(a, b, strict=True):
            x, y = np.moveaxis(x, axis, -1)[..., :, None], np.moveaxis(y, axis, -1)[..., None, :]
            per_task.append((x < y).mean(axis=(-2, -1)) + 0.5 * (x == y).mean(axis=(-2, -1)))
        return np.mean(per_task, axis=0)

    return poi


def interval(
    samples: Sequence[np.ndarray], statistic: Any, *, confidence: float, resamples: int, seed: int
) -> tuple[float, float, float]:
    """(point, low, high): ``statistic(*samples)`` and its percentile bootstrap interval.

    Each sample (a task's seeds) is resampled on its own: a stratified bootstrap. An interval
    needs two runs in every sample; with fewer it is (nan, nan).
    """
    samples = [np.asarray(s, dtype=float) for s in samples]
    point = float(statistic(*samples, axis=-1))
    if any(s.size < 2 for s in samples):
        return point, float("nan"), float("nan")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # degenerate samples (all equal) give a point interval
        res = stats.bootstrap(
            samples,
            statistic,
            vectorized=True,
            n_resamples=resamples,
            confidence_level=confidence,
            method="percentile",
            rng=np.random.default_rng(seed),
        )
    return point, float(res.confidence_interval.low), float(res.confidence_interval.high)


def probability_of_improvement(a: Sequence[np.ndarray], b: Sequence[np.ndarray]) -> float:
    """P(a run of A scores lower than one of B), ties half, averaged over the tasks' samples."""
    return float(_poi(len(a))(*map(np.asarray, a), *map(np.asarray, b)))


MIN_VERDICT_SEEDS = 5
"""Seeds per side below which no verdict is drawn: a bootstrap of 2-4 runs has too few distinct
resamples for its percentile interval to mean a 95 % one."""


def verdict(name: str, baseline: str, poi: Sequence[float], seeds: int) -> str:
    """A beats B where the interval of P(A better than B) excludes 1/2, else not separated
    (and no verdict below ``MIN_VERDICT_SEEDS`` seeds a side)."""
    p, lo, hi = (np.nan if v is None else v for v in poi)
    said = f"P({name} better) = {p:.2f} [{lo:.2f}, {hi:.2f}]"
    if seeds < MIN_VERDICT_SEEDS:
        return (f"`{name}` and `{baseline}`: no verdict at {seeds} seeds, fewer than "
                f"{MIN_VERDICT_SEEDS} ({said})")  # fmt: skip
    if lo > 0.5:
        return f"`{name}` beats `{baseline}` ({said})"
    if hi < 0.5:
        return f"`{baseline}` beats `{name}` ({said})"
    return f"`{name}` and `{baseline}` not separated at {seeds} seeds ({said})"


# -- the record ----------------------------------------------------------------------------------
def _latest(records: Sequence[Mapping[str, Any]]) -> list[Mapping[str, Any]]:
    """One record per (task, optimizer, seed, budget): the last line wins (the league's rule)."""
    out: dict[tuple, Mapping[str, Any]] = {}
    for r in records:
        out[(r["task"], r["optimizer"], int(r["seed"]), int(r["evals"]))] = r
    return list(out.values())


def build_record(
    records: Sequence[Mapping[str, Any]],
    suite: Suite,
    f_star: Mapping[str, float],
    *,
    tasks: Sequence[str],
    optimizers: Sequence[str],
    budgets: Mapping[str, int],
    quick_look: Sequence[str] = (),
    command: str = "",
) -> dict[str, Any]:
    """The scorecard's record from run records.

    Args:
        records: league run records (a results file's lines; several budgets may be there).
        suite: the ``experiments.league.suite.Suite``.
        f_star: f* per task.
        tasks, optimizers: what the scorecard ranks, in order (the baseline among them).
        budgets: each optimizer's budget in evaluations: its runs of at least that budget count,
            cut to it (the best-so-far history at that evaluation).
        quick_look: sentences on where this scorecard departs from the suite (printed first).
        command: the command that made it.

    Raises:
        KeyError: a task without f*, naming it.
        ValueError: an optimizer with no run on a task at its budget.
    """
    missing = [t for t in tasks if t not in f_star]
    if missing:
        raise KeyError(f"no f* for task(s) {missing} in the reference record")
    runs: dict[tuple[str, str], list[Mapping[str, Any]]] = {}
    for r in _latest(records):
        if r["task"] in tasks and r["optimizer"] in optimizers:
            if int(r["evals"]) >= budgets[r["optimizer"]]:
                runs.setdefault((r["task"], r["optimizer"]), []).append(r)
    scores: dict[str, dict[str, list[float]]] = {t: {} for t in tasks}
    hits: dict[str, dict[str, list[list[int | None]]]] = {t: {} for t in tasks}
    for t in tasks:
        goals = targets(f_star[t], suite).tolist()
        for o in optimizers:
            rs = runs.get((t, o))
            if not rs:
                raise ValueError(f"no run of {o} on {t} with a budget of {budgets[o]} evaluations")
            # one run per seed: the smallest budget that covers the side's (cut to it)
            by_seed: dict[int, Mapping[str, Any]] = {}
            for r in sorted(rs, key=lambda r: -int(r["evals"])):
                by_seed[int(r["seed"])] = r
            b = budgets[o]
            cut = [[h for h in by_seed[s]["history"] if h[0] <= b] for s in sorted(by_seed)]
            final = [float(best_so_far(h, np.array([b]))[0]) for h in cut]
            scores[t][o] = [f / f_star[t] for f in final]
            hits[t][o] = [[first_hit(h, g) for g in goals] for h in cut]
    conf, n_boot, seed = suite.confidence, suite.bootstrap_resamples, suite.bootstrap_seed
    base = suite.baseline
    table: dict[str, dict[str, dict[str, Any]]] = {}
    for scope in [*tasks, ALL]:
        ts = list(tasks) if scope == ALL else [scope]
        table[scope] = {}
        for o in optimizers:
            s = [np.array(scores[t][o]) for t in ts]
            row: dict[str, Any] = {
                "seeds": min(len(x) for x in s),
                "median": interval(s, _pooled(np.median), confidence=conf, resamples=n_boot,
                                   seed=seed),
                "iqm": interval(s, _pooled(iqm), confidence=conf, resamples=n_boot, seed=seed),
            }  # fmt: skip
            if o != base and base in optimizers:
                b = [np.array(scores[t][base]) for t in ts]
                row["poi"] = interval(
                    [*s, *b], _poi(len(ts)), confidence=conf, resamples=n_boot, seed=seed
                )
            table[scope][o] = row
    return {
        "suite": suite.version,
        "suite_hash": suite_hash(suite),
        "command": command,
        "quick_look": list(quick_look),
        "tasks": list(tasks),
        "optimizers": list(optimizers),
        "baseline": base,
        "budgets": {o: int(budgets[o]) for o in optimizers},
        "commits": sorted(
            {
                str((r.get("versions") or {}).get("impedance2r_commit") or "unrecorded")
                for rs in runs.values()
                for r in rs
            }
        ),
        "rollouts_per_evaluation": {t: suite.task(t).rollouts_per_evaluation for t in tasks},
        "f_star": {t: float(f_star[t]) for t in tasks},
        "target_exponents": list(suite.target_exponents),
        "confidence": conf,
        "bootstrap_resamples": n_boot,
        "scores": scores,
        "hits": hits,
        "stats": table,
    }


# -- the page ------------------------------------------------------------------------------------
def strict(value: Any) -> Any:
    """``value`` with every non-finite float as None: strict JSON (an inf score is a run
    that never had a finite f_obj; a nan interval one with a single seed)."""
    if isinstance(value, dict):
        return {k: strict(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [strict(v) for v in value]
    if isinstance(value, float | np.floating) and not np.isfinite(value):
        return None
    return value


def _num(v: float | None, fmt: str) -> str:
    return "inf" if v is None else f"{v:{fmt}}"


def _ci(v: Sequence[float | None], fmt: str = ".5g") -> str:
    p, lo, hi = v
    if lo is None or hi is None:
        return f"{_num(p, fmt)} [n/a]"
    return f"{_num(p, fmt)} [{lo:{fmt}}, {hi:{fmt}}]"


def _scores(values: Sequence[float | None]) -> np.ndarray:
    return np.array([np.inf if v is None else v for v in values], dtype=float)


def render(record: Mapping[str, Any]) -> str:
    """The scorecard page from its record (``scorecard.md`` is exactly this)."""
    base, conf = record["baseline"], record["confidence"]
    pct = f"{100 * conf:.0f} %"
    ks = record["target_exponents"]
    lines = [f"# Suite {record['suite']} scorecard", ""]
    if record["command"]:
        lines += [f"Command: `{record['command']}`", ""]
    if record["quick_look"]:
        lines += ["**A quick look, not the suite:**", ""]
        lines += [f"- {q}" for q in record["quick_look"]] + [""]
    budgets = ", ".join(f"`{o}` {b}" for o, b in record["budgets"].items())
    rollouts = ", ".join(f"`{t}` {n}" for t, n in record["rollouts_per_evaluation"].items())
    lines += [
        f"Suite hash `{record['suite_hash'][:16]}`. Budget per run, in evaluations: {budgets}. "
        f"Rollouts (12 s episodes) per evaluation: {rollouts}. Runs made at commit(s): "
        + ", ".join(f"`{c[:12]}`" for c in record["commits"])
        + ".",
        "",
        f"Score of a run: f_final / f* (lower is better; below 1 beats the reference). "
        f"Intervals: {pct} percentile intervals of a stratified bootstrap (scipy.stats.bootstrap, "
        f"{record['bootstrap_resamples']} resamples of the seeds within each task). "
        f"P(better than `{base}`): the probability that a run ends lower than a run of `{base}` "
        "(ties half), averaged over tasks. ECDF targets: f* x (1 + 10^k) for k = "
        f"{ks[0]:g}, {ks[1]:g}, ..., {ks[-1]:g} ({len(ks)} targets).",
        "",
        "| task | f* | runs below f* |",
        "|---|---|---|",
    ]
    for t in record["tasks"]:
        below = sum(int((_scores(record["scores"][t][o]) < 1).sum()) for o in record["optimizers"])
        total = sum(len(record["scores"][t][o]) for o in record["optimizers"])
        lines.append(f"| {t} | {record['f_star'][t]:.6g} | {below} of {total} |")
    for scope, rows in record["stats"].items():
        title = "All tasks (pooled, stratified by task)" if scope == ALL else f"`{scope}`"
        lines += [
            "",
            f"## {title}",
            "",
            f"| optimizer | seeds | budget [evaluations] | median f_final/f* [{pct} CI] "
            f"| IQM f_final/f* [{pct} CI] | P(better than `{base}`) [{pct} CI] |",
            "|---|---|---|---|---|---|",
        ]
        for o, row in rows.items():
            poi = _ci(row["poi"], ".2f") if "poi" in row else "—"
            lines.append(
                f"| `{o}` | {row['seeds']} | {record['budgets'][o]} | {_ci(row['median'])} "
                f"| {_ci(row['iqm'])} | {poi} |"
            )
        lines.append("")
        for o, row in rows.items():
            if "poi" in row:
                seeds = min(row["seeds"], rows[base]["seeds"])
                lines.append(f"- {verdict(o, base, row['poi'], seeds)}.")
    lines += [
        "",
        "![runtime ECDF](ecdf.png)",
        "",
        "![performance profile](profile.png)",
        "",
    ]
    return "\n".join(lines)


# -- the figures ---------------------------------------------------------------------------------
def _ecdf(hits: Sequence[Sequence[int | None]], grid: np.ndarray) -> np.ndarray:
    flat = np.array([np.inf if h is None else h for run in hits for h in run], dtype=float)
    return (flat[None, :] <= grid[:, None]).mean(axis=1)


def ecdf_figure(record: Mapping[str, Any], path: Path) -> Path:
    """Runtime ECDFs: one panel per task and one over all tasks (each task weighs the same)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tasks, opts = record["tasks"], record["optimizers"]
    top = max(record["budgets"].values())
    grid = np.unique(np.geomspace(1, top, 300).round())
    fig, axes = plt.subplots(1, len(tasks) + 1, figsize=(3.4 * (len(tasks) + 1), 3.4),
                             squeeze=False, sharey=True)  # fmt: skip
    for i, o in enumerate(opts):
        color = f"C{i}"
        per = [_ecdf(record["hits"][t][o], grid) for t in tasks]
        for ax, y in zip(axes[0], per, strict=False):
            ax.step(grid, y, where="post", color=color, label=o)
        axes[0][-1].step(grid, np.mean(per, axis=0), where="post", color=color, label=o)
    for ax, title in zip(axes[0], [*tasks, ALL], strict=True):
        ax.set_xscale("log")
        ax.set_xlabel("evaluations")
        ax.set_title(title, fontsize=8)
        ax.grid(alpha=0.3)
    n = len(record["target_exponents"])
    axes[0][0].set_ylabel(f"share of (run, target) pairs reached ({n} targets)", fontsize=7)
    axes[0][-1].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def profile_figure(record: Mapping[str, Any], path: Path) -> Path:
    """Performance profile: share of runs with f_final / f* - 1 <= tau, averaged over tasks."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    taus = np.geomspace(1e-4, 1e2, 400)
    fig, ax = plt.subplots(figsize=(5.2, 3.6))
    for i, o in enumerate(record["optimizers"]):
        shares = [
            (_scores(record["scores"][t][o])[None, :] - 1 <= taus[:, None]).mean(axis=1)
            for t in record["tasks"]
        ]
        ax.step(taus, np.mean(shares, axis=0), where="post", color=f"C{i}", label=o)
    ax.set_xscale("log")
    ax.set_xlabel("tau: f_final / f* - 1")
    ax.set_ylabel("share of runs with f_final / f* - 1 <= tau")
    ax.set_title(f"{len(record['tasks'])} task(s), each weighing the same", fontsize=8)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def write_scorecard(record: Mapping[str, Any], out: str | Path) -> list[Path]:
    """Writes ``scorecard.json``, ``scorecard.md``, ``ecdf.png`` and ``profile.png`` in ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_json(out / "scorecard.json", strict(record))
    # Page and figures are drawn from the record as written (what a reader can check them with).
    written = json.loads((out / "scorecard.json").read_text())
    write_atomic(out / "scorecard.md", render(written))
    return [
        out / "scorecard.md",
        out / "scorecard.json",
        ecdf_figure(written, out / "ecdf.png"),
        profile_figure(written, out / "profile.png"),
    ]
