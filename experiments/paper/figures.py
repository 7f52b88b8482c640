"""One PNG per figure of the paper (Fig. 5 to 9), drawn headless with matplotlib's Agg backend."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # no display anywhere
import matplotlib.pyplot as plt
import numpy as np

from controllers.paper import FORCE_BAND
from envs import Scenario, Trajectory

FIGURES = {
    "fig5": "fig5_convergence.png",
    "fig6": "fig6_arm.png",
    "fig7": "fig7_force.png",
    "fig8": "fig8_positions.png",
    "fig9": "fig9_interaction.png",
}


def _save(fig: plt.Figure, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def convergence(
    history: np.ndarray,
    out: Path,
    paper: tuple[float, float] | None = None,
    initial: float | None = None,
) -> Path:
    """Fig. 5: best f_obj against the number of evaluations (log scale: it spans decades)."""
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    ax.step(history[:, 0], history[:, 1], where="post", label="Bees Algorithm, best so far")
    if initial is not None:
        ax.axhline(initial, ls="-.", c="tab:blue", lw=1, label=f"ours, initial gains {initial:.3f}")
    if paper:
        ax.axhline(paper[0], ls=":", c="grey", label=f"paper initial {paper[0]:.3f}")
        ax.axhline(paper[1], ls="--", c="grey", label=f"paper optimum {paper[1]:.3f}")
    ax.set_yscale("log")
    ax.set_xlabel("objective evaluations")
    ax.set_ylabel("best f_obj")
    ax.set_title("Fig. 5: convergence")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3, which="both")
    return _save(fig, out)


def arm(
    tr: Trajectory, out: Path, instants: tuple[float, ...] = (0, 2.5, 4.2, 5, 7, 9.5, 12)
) -> Path:
    """Fig. 6: the arm drawn at several instants with the wall and the path A -> B -> C."""
    s = tr.scenario
    fig, ax = plt.subplots(figsize=(6.0, 6.0))
    _wall(ax, s)
    ax.plot(tr.x_d[:, 0], tr.x_d[:, 1], "k--", lw=1, label="desired path")
    ax.plot(tr.x[:, 0], tr.x[:, 1], c="tab:red", lw=1, label="tip")
    cmap = plt.get_cmap("viridis")
    l1 = s.link_lengths[0]
    for j, t in enumerate(instants):
        k = min(round(t / s.timestep), len(tr.t) - 1)
        q = tr.q[k]
        elbow = l1 * np.array([np.cos(q[0]), np.sin(q[0])])
        tip = tr.x[k]
        c = cmap(j / max(len(instants) - 1, 1))
        ax.plot(
            [0, elbow[0], tip[0]],
            [0, elbow[1], tip[1]],
            "-o",
            c=c,
            ms=4,
            lw=2,
            label=f"t = {tr.t[k]:.1f} s",
        )
    for name in ("a", "b", "c"):
        p = getattr(s, f"point_{name}")
        ax.annotate(name.upper(), p, textcoords="offset points", xytext=(-12, 4), weight="bold")
    ax.axhline(0, c="saddlebrown", lw=2)
    ax.set_aspect("equal")
    ax.set_xlim(-0.5, 1.4)
    ax.set_ylim(-0.1, 1.5)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title("Fig. 6: movement of the robot")
    ax.legend(fontsize=7, loc="upper left")
    return _save(fig, out)


def _wall(ax: plt.Axes, s: Scenario) -> None:
    foot = s.wall_distance * s.normal
    ends = [foot - (s.b_below + 0.3) * s.tangent, foot + (s.c_above + 0.3) * s.tangent]
    ax.plot(*np.array(ends).T, c="peru", lw=4, label=f"wall ({s.wall_angle_deg:g} deg)")


def force(trs: dict[str, Trajectory], out: Path, target: float) -> Path:
    """Fig. 7: the wall's reaction with the target, a +-1 % band and the paper's band."""
    fig, (ax, zoom) = plt.subplots(2, 1, figsize=(7.0, 6.0))
    for label, tr in trs.items():
        ax.plot(tr.t, tr.fn, lw=1, label=label)
        zoom.plot(tr.t, tr.fn, lw=1, label=label)
    some = next(iter(trs.values()))
    for a in (ax, zoom):
        a.plot(some.t, some.f_d, "k--", lw=1, label="F_d")
        a.axhspan(0.99 * target, 1.01 * target, color="green", alpha=0.15, label="+-1 %")
        a.axhline(FORCE_BAND[0], c="grey", ls=":", lw=1)
        a.axhline(FORCE_BAND[1], c="grey", ls=":", lw=1, label="paper's band 49.5-50.8 N")
        a.set_ylabel("Fn [N]")
        a.grid(alpha=0.3)
    zoom.set_xlim(some.scenario.t_contact, some.t[-1])
    zoom.set_ylim(0.9 * target, 1.1 * target)
    zoom.set_xlabel("t [s]")
    ax.set_title("Fig. 7: reaction force of the wall")
    ax.legend(fontsize=7)
    return _save(fig, out)


def positions(tr: Trajectory, out: Path) -> Path:
    """Fig. 8: desired and actual x and y of the tip."""
    fig, ax = plt.subplots(figsize=(7.0, 4.0))
    for axis, name in enumerate("xy"):
        ax.plot(tr.t, tr.x_d[:, axis], "--", lw=1, label=f"{name}_d")
        ax.plot(tr.t, tr.x[:, axis], lw=1, label=f"{name}_2")
    ax.axvline(tr.scenario.t_contact, c="grey", ls=":", lw=1)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("position [m]")
    ax.set_title("Fig. 8: desired and actual tip position")
    ax.legend()
    ax.grid(alpha=0.3)
    return _save(fig, out)


def interaction(trs: dict[str, Trajectory], out: Path) -> Path:
    """Fig. 9: the interaction distances x_d - x and y_d - y."""
    fig, axes = plt.subplots(2, 1, figsize=(7.0, 5.0), sharex=True)
    for label, tr in trs.items():
        e = (tr.x_d - tr.x) * 1e3
        for axis, a in enumerate(axes):
            a.plot(tr.t, e[:, axis], lw=1, label=label)
    for axis, a in enumerate(axes):
        a.set_ylabel(f"{'xy'[axis]}_d - {'xy'[axis]}_2 [mm]")
        a.axvline(next(iter(trs.values())).scenario.t_contact, c="grey", ls=":", lw=1)
        a.grid(alpha=0.3)
    axes[0].set_title("Fig. 9: interaction distances")
    axes[0].legend()
    axes[1].set_xlabel("t [s]")
    return _save(fig, out)


def all_figures(
    out: Path,
    history: np.ndarray,
    initial: Trajectory,
    best: Trajectory,
    paper_f: tuple[float, float] | None = None,
) -> dict[str, Path]:
    """Writes Fig. 5 to 9 into ``out``; returns their paths by figure key."""
    out = Path(out)
    both = {"initial gains": initial, "optimised gains": best}
    return {
        "fig5": convergence(history, out / FIGURES["fig5"], paper_f, initial.f_obj),
        "fig6": arm(best, out / FIGURES["fig6"]),
        "fig7": force(both, out / FIGURES["fig7"], best.scenario.force),
        "fig8": positions(best, out / FIGURES["fig8"]),
        "fig9": interaction(both, out / FIGURES["fig9"]),
    }
