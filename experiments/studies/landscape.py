"""The landscape of f_obj over a task's gain box: k-b heat maps at the best i, local minima.

    python -m experiments.studies.landscape --task wide [--resolution 12] [--i-values 4] \
        [--out DIR]
    python -m experiments.studies.landscape --markdown docs/landscape.md --out DIR  # the page

For each (k, b) of a grid (log-spaced along an axis whose box spans two decades, 0 included
when the box starts there) f_obj is evaluated at ``--i-values`` integral gains spread over the
box and the best is kept. The figure marks the grid optimum, the paper's optimum and initial
gains; the local minima are the grid points below all their neighbours. Writes
``landscape_<task>.json`` and ``.png`` into ``--out``; ``--markdown`` assembles every task's
JSON there into one page. A randomized task is mapped at its nominal wall (``wide``'s).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from controllers.paper import PAPER_INITIAL, PAPER_OPTIMUM
from envs import TASKS, get_task
from envs.tasks import Task, task_objective
from experiments.studies.task_optimum import check_optimum

#: An axis is logarithmic when its box spans this ratio or more; a box from 0 spans every
#: ratio, so it gets 0 itself and a log grid from hi / FLOOR.
DECADES = 100.0
FLOOR = 300.0


def axis(lo: float, hi: float, n: int) -> tuple[np.ndarray, bool]:
    """Grid values of one gain and whether the axis is logarithmic.

    A box from lo > 0 spanning two decades or more is sampled log-uniformly; a box from 0 as
    [0, geomspace(hi / FLOOR, hi)] (a narrow valley near 0, such as the paper's soft corner at
    k = 0.37 N/m, is on the grid, and so is the bound); any other uniformly.
    """
    if lo == 0 and hi > 0:
        return np.concatenate([[0.0], np.geomspace(hi / FLOOR, hi, n - 1)]), True
    if lo > 0 and hi / lo >= DECADES:
        return np.geomspace(lo, hi, n), True
    return np.linspace(lo, hi, n), False


def landscape(task: Task, resolution: int, n_i: int, threads: int | None = None) -> dict:
    """f_obj on the grid (best over i), its minimiser and local minima, and the paper's gains."""
    (k_lo, k_hi), (b_lo, b_hi), (i_lo, i_hi) = task.bounds
    ks, k_log = axis(k_lo, k_hi, resolution)
    bs, b_log = axis(b_lo, b_hi, resolution)
    i_values = np.linspace(i_lo, i_hi, n_i)
    grid = np.array([(k, b, i) for k in ks for b in bs for i in i_values])
    f = task_objective(task, grid, threads=threads).reshape(resolution, resolution, n_i)
    best_i = np.argmin(np.where(np.isfinite(f), f, np.inf), axis=2)
    fmap = np.take_along_axis(f, best_i[..., None], axis=2)[..., 0]
    minima = []
    padded = np.pad(fmap, 1, constant_values=np.inf)
    for a in range(resolution):
        for c in range(resolution):
            window = padded[a : a + 3, c : c + 3].copy()
            centre = window[1, 1]
            window[1, 1] = np.inf
            if np.isfinite(centre) and centre < window.min():
                minima.append(
                    {"k": ks[a], "b": bs[c], "i": i_values[best_i[a, c]], "f_obj": centre}
                )
    minima.sort(key=lambda m: m["f_obj"])
    paper = task_objective(task, np.array([PAPER_INITIAL.as_array(), PAPER_OPTIMUM.as_array()]))
    return {
        "task": task.name,
        "bounds": task.bounds,
        "k": ks.tolist(),
        "b": bs.tolist(),
        "i": i_values.tolist(),
        "log_k": k_log,
        "log_b": b_log,
        "f_obj": fmap.tolist(),
        "best_i": i_values[best_i].tolist(),
        "local_minima": [{key: float(v) for key, v in m.items()} for m in minima],
        "f_obj_paper_initial": float(paper[0]),
        "f_obj_paper_optimum": float(paper[1]),
    }


def plot(result: dict, path: Path) -> None:
    """The heat map of log10 f_obj with the optimum, the paper's gains and the minima."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ks, bs = np.array(result["k"]), np.array(result["b"])
    f = np.array(result["f_obj"])
    fig, ax = plt.subplots(figsize=(5.2, 4.4), dpi=90)
    mesh = ax.pcolormesh(bs, ks, np.log10(np.where(np.isfinite(f), f, np.nan)), shading="nearest")
    fig.colorbar(mesh, ax=ax, label="log10 f_obj (best i)")
    for values, is_log, set_scale in (
        (ks, result["log_k"], ax.set_yscale),
        (bs, result["log_b"], ax.set_xscale),
    ):
        if is_log and values[0] == 0:
            set_scale("symlog", linthresh=values[1], linscale=0.5)
        elif is_log:
            set_scale("log")
    opt = result["optimum"]
    ax.plot(opt["gains"][1], opt["gains"][0], "w*", ms=14, mec="k", label="optimum (grid)")
    for m in result["local_minima"][1:]:
        ax.plot(m["b"], m["k"], "wo", ms=5, mec="k")
    for gains, marker, label in (
        (PAPER_OPTIMUM, "r^", "paper optimum"),
        (PAPER_INITIAL, "rs", "initial"),
    ):
        ax.plot(gains.b, gains.k, marker, ms=7, mec="k", label=label)
    ax.set_xlabel("b [N s/m]")
    ax.set_ylabel("k [N/m]")
    ax.set_title(f"task {result['task']}")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=3, fontsize=7)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def markdown(out: Path) -> str:
    """The published page: one table row and one figure per task found in ``out``."""
    rows, figures = [], []
    for name in TASKS:
        path = out / f"landscape_{name}.json"
        if not path.exists():
            continue
        r = json.loads(path.read_text())
        o = r["optimum"]
        k, b, i = o["gains"]
        edges = [g for g, m in o["bound_margin"].items() if m < 0.05]
        where = "interior" if not edges else "on a bound (" + ", ".join(edges) + ")"
        lo, hi = o["force_band_N"]
        rows.append(
            f"| {name} | ({k:.4g}, {b:.4g}, {i:.4g}) | {o['f_obj']:.4g} | {where} | "
            f"{1e3 * o['max_path_error_m']:.2f} mm | {lo:.2f}-{hi:.2f} N | "
            f"{r['f_obj_paper_initial']:.4g} | {r['f_obj_paper_optimum']:.4g} | "
            f"{100 * o['dt_change']:.2f} % | {len(r['local_minima'])} |"
        )
        minima = ", ".join(
            f"({m['k']:.4g}, {m['b']:.4g}, {m['i']:.4g}): {m['f_obj']:.4g}"
            for m in r["local_minima"][:5]
        )
        figures.append(
            f"### {name}\n\n![{name}](landscape/landscape_{name}.png)\n\n"
            f"Grid {len(r['k'])} x {len(r['b'])} x {len(r['i'])} (k x b x i), "
            f"{r['seconds']:.0f} s. Local minima (best five): {minima}.\n\n"
            f"Command: `{r['command']}`\n"
        )
    intro = (
        "# The landscape of f_obj per task\n\n"
        "Generated by `python -m experiments.studies.landscape --markdown docs/landscape.md "
        "--out docs/landscape` from the per-task runs below (each figure's command is under it). "
        "The tasks, their boxes and sources, the Bees optimum of `wide` and `realistic` and the "
        "done-when checks are in [tasks.md](tasks.md). Each heat map is log10 f_obj at the best "
        "i of the grid; the white star is the grid optimum, white dots the other local minima, "
        "the red triangle the paper's optimum (Table 2) and the red square its initial gains. "
        "`randomized` is mapped at its nominal wall (the `wide` scenario), so its map is "
        "`wide`'s. 'On a bound' means within 5 % of the box's range from a bound.\n\n"
    )
    head = (
        "| task | optimum (k, b, i) on the grid | f_obj | where | largest path error | "
        "Fn on B->C from 7.5 s | f_obj at paper initial | f_obj at paper optimum | "
        "f_obj change at dt/2 | local minima |\n|---|---|---|---|---|---|---|---|---|---|"
    )
    return intro + "\n".join([head, *rows]) + "\n\n" + "\n".join(figures)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--task", choices=TASKS, help="the task to map")
    parser.add_argument("--resolution", type=int, default=12, help="grid points per axis (12)")
    parser.add_argument("--i-values", type=int, default=4, help="integral gains tried (4)")
    parser.add_argument("--threads", type=int, default=None)
    parser.add_argument("--out", type=Path, default=Path("results/landscape"))
    parser.add_argument("--markdown", type=Path, help="write the page from the JSONs in --out")
    args = parser.parse_args(argv)
    if args.task is None and args.markdown is None:
        parser.error("give --task or --markdown")
    if args.resolution < 3 or args.i_values < 1:
        parser.error("--resolution must be >= 3 and --i-values >= 1")
    if args.task:
        task = get_task(args.task)
        start = time.perf_counter()
        result = landscape(task, args.resolution, args.i_values, args.threads)
        f = np.array(result["f_obj"])
        a, c = np.unravel_index(np.nanargmin(np.where(np.isfinite(f), f, np.nan)), f.shape)
        gains = [result["k"][a], result["b"][c], result["best_i"][a][c]]
        result["optimum"] = check_optimum(task.name, np.array(gains), args.threads)
        result["seconds"] = time.perf_counter() - start
        result["command"] = (
            f"python -m experiments.studies.landscape --task {args.task} "
            f"--resolution {args.resolution} --i-values {args.i_values}"
        )
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / f"landscape_{args.task}.json").write_text(json.dumps(result, indent=1) + "\n")
        plot(result, args.out / f"landscape_{args.task}.png")
        print(json.dumps(result["optimum"], indent=1))
    if args.markdown:
        args.markdown.write_text(markdown(args.out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
