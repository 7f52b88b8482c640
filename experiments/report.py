"""report.md of a reproduce_paper run: Table 2 side by side, force band, ablation, assumptions."""

from __future__ import annotations

from pathlib import Path

from experiments.figures import FIGURES
from experiments.io import write_atomic

ASSUMPTIONS = [
    "**A/B/C geometry** (the paper's Fig. 3 is missing): B and C on the line where the tip "
    "sphere (r = 2 cm) touches the wall, B 0.2 m below and C 0.6 m above the foot of the "
    "perpendicular from joint 1 along the wall; A 0.4 m from B back along the wall normal. "
    "The wall is the plane n.p = 1 m with n = (cos 25, sin 25), 65 deg to the ground, leaning "
    "over the robot. Elbow-up inverse kinematics.",
    "**Timing**: A -> B on 0-5 s, B -> C on 7-12 s, both quintic (rest to rest); t2 (arrival "
    "at C) = 12 s.",
    "**Force ramp**: F_d rises 0 -> 50 N on 5-7 s (quintic) while holding at B; Eq. 12's 50 N "
    "target follows the ramp, so a correct push is not penalised during it.",
    "**t1** is the first step with a tip-wall contact (detected by MuJoCo, not scheduled).",
    "**Feedforward** (the paper's 'inverse dynamics' torque, state unspecified): g(q) at the "
    "actual state by default (`gravity`); the ablation shows the other readings.",
    "**Contact**: MuJoCo's soft contact with its default solref (0.02, 1) and solimp "
    "(0.9, 0.95, 0.001), frictionless, Euler integrator, dt = 1 ms; the paper's analytic "
    "contact model is not given. See docs/contact_study.md for the sensitivity.",
    "**Fn** is the contact solver's normal force read from a contact sensor (no sensor filter).",
    "**Bees Algorithm**: Table 1, patch size ngh as a fraction of each gain's range "
    "(half-width = 0.1 x (upper - lower)), search box k in [0, 30], b, i in [0, 5], the first "
    "population contains the paper's initial gains; neighbourhood shrinking and site "
    "abandonment as in Pham & Castellani 2009 (see bees/).",
    "**g** = 9.81 m/s^2; links are uniform rods (I = mL^2/12), massless tip sphere.",
]


def _f(x: float | None, fmt: str = ".4f") -> str:
    return "n/a" if x is None else format(x, fmt)


def _change(a: float | None, b: float | None, pct: bool = True) -> str:
    if a is None or b is None:
        return "n/a"
    if pct and a != 0:
        return f"{(b / a - 1) * 100:+.1f} %"
    return f"{b - a:+.3f}"


def _band(b: list[float] | None) -> str:
    return "n/a" if b is None else f"{b[0]:.2f} - {b[1]:.2f} N"


def write(path: Path, r: dict) -> None:
    """Writes the Markdown report of results dict ``r`` (the content of results.json)."""
    p, ours0, ours1 = r["paper"], r["initial"], r["best"]
    lines = ["# Impedance2R: reproduction of the paper's optimal impedance control study", ""]
    if r["partial"]:
        lines += [
            "> **PARTIAL RESULTS**: the run was interrupted after "
            f"{r['evaluations']} of {r['budget']} evaluations; resume with `--resume`.",
            "",
        ]
    lines += [
        f"Feedforward `{r['feedforward']}`, seed {r['seed']}, {r['evaluations']} evaluations "
        f"in {r['cycles']} cycles, {r['wall_time_s']:.0f} s wall time. MuJoCo "
        f"{r['versions']['mujoco']}, numpy {r['versions']['numpy']}, Python "
        f"{r['versions']['python']}.",
        "",
        "## Table 2, side by side",
        "",
        "| | ours: initial | ours: Bees result | ours: change | paper: initial | "
        "paper: Bees result | paper: change |",
        "|---|---|---|---|---|---|---|",
    ]
    for key, fmt in (("k", ".4f"), ("b", ".4f"), ("i", ".4f"), ("f_obj", ".4f")):
        pct = key != "i"
        lines.append(
            f"| {key} | {_f(ours0[key], fmt)} | {_f(ours1[key], fmt)} | "
            f"{_change(ours0[key], ours1[key], pct)} | {_f(p['initial'][key], fmt)} | "
            f"{_f(p['best'][key], fmt)} | {_change(p['initial'][key], p['best'][key], pct)} |"
        )
    po = r["paper_optimum_in_our_scenario"]
    red = r["reduction"]
    lines += [
        "",
        f"Reduction of f_obj: **{_f(None if red is None else red * 100, '.1f')} %** "
        f"(paper: 57 %). The paper's optimum (25.10, 2.417, 0.541) gives f_obj = "
        f"{_f(po['f_obj'])} in our scenario (force band {_band(po['force_band_N'])}).",
        "",
        f"Check: the best gains rolled out again through the reference controller give f_obj "
        f"{_f(r['reference_check']['reference_f_obj'], '.9f')} against "
        f"{_f(r['reference_check']['batched_f_obj'], '.9f')} from the batched rollouts "
        f"(relative difference {r['reference_check']['relative_difference']:.1e}).",
        "",
        "## Force band (Fig. 7)",
        "",
        f"On B -> C from {r['force_band_settle_s']} s after the ramp ends, Fn stays within "
        f"**{_band(r['force_band_N'])}** with the optimised gains "
        f"({_band(r['initial_force_band_N'])} with the initial gains); the paper reports "
        f"49.5 - 50.8 N. " + _band_verdict(r["force_band_N"]),
        "",
        f"First contact at t1 = {_f(r['contact_time_s'], '.3f')} s; largest position error on "
        f"the contact window {r['max_position_error_m'] * 1e3:.1f} mm.",
        "",
        _discussion(r),
        "",
    ]
    if r["ablation"]:
        lines += [
            "## Ablation: the feedforward torque",
            "",
            f"Initial gains (25, 3, 0), and a short Bees run of {r['ablation'][0]['evaluations']}"
            " evaluations per mode (not the full budget).",
            "",
            "| feedforward | f_obj initial | f_obj optimised | optimised gains (k, b, i) | "
            "Fn band optimised | max position error optimised |",
            "|---|---|---|---|---|---|",
        ]
        for row in r["ablation"]:
            best = row.get("best")
            gains = "-" if best is None else f"({best['k']:.2f}, {best['b']:.3f}, {best['i']:.3f})"
            err = row.get("best_max_position_error_m", row["initial_max_position_error_m"])
            lines.append(
                f"| `{row['feedforward']}` | {_f(row['initial_f_obj'], '.5g')} | "
                f"{_f(best['f_obj'], '.5g') if best else '-'} | {gains} | "
                f"{_band(row.get('best_force_band_N', row['initial_force_band_N']))} | "
                f"{_f(None if err is None else err * 1e3, '.2f')} mm |"
            )
        lines += [
            "",
            "`computed_torque` cancels the arm's dynamics exactly (our model is exact), so the "
            "gains hardly matter and f_obj is ~1e-4 whatever they are; `desired` plays "
            "inverse-dynamics torques of the desired path open loop and the folded arm falls "
            "away from it (k <= 30 N/m cannot hold it). Only with `gravity` or `bias` does "
            "tuning k, b, i matter, as in the paper.",
            "",
        ]
    s = r["settings"]
    lines += [
        "## Settings of this run",
        "",
        f"- Bees Algorithm: {s['bees']}, bounds {s['bounds']}, budget {s['evals']} evaluations.",
        f"- Ablation budget: {s['ablation_evals']} evaluations per mode; threads: "
        f"{s['threads'] or 'all cores'}; quick: {s['quick']}.",
        "- Scenario: " + ", ".join(f"{k} = {v}" for k, v in r["scenario"].items()),
        "",
        "## Assumptions (where the paper is silent)",
        "",
        *[f"- {a}" for a in ASSUMPTIONS],
        "",
        "## Figures",
        "",
    ]
    for key, title in (
        ("fig5", "Fig. 5: convergence"),
        ("fig6", "Fig. 6: movement"),
        ("fig7", "Fig. 7: reaction force"),
        ("fig8", "Fig. 8: positions"),
        ("fig9", "Fig. 9: interaction distances"),
    ):
        lines += [f"### {title}", "", f"![{title}]({FIGURES[key]})", ""]
    if r.get("video"):
        lines += [f"Video of the optimised run: [{r['video']}]({r['video']})", ""]
    write_atomic(path, "\n".join(lines))


def _band_verdict(band: list[float]) -> str:
    lo, hi = band
    if lo >= 49.5 and hi <= 50.8:
        return "**Inside the paper's band.**"
    return (
        f"**Outside the paper's band** by {max(49.5 - lo, 0):.2f} N below / "
        f"{max(hi - 50.8, 0):.2f} N above."
    )


def _discussion(r: dict) -> str:
    best, red = r["best"], r["reduction"] or 0.0
    bounds = dict(zip("kbi", r["settings"]["bounds"], strict=True))
    edges = []
    for name, (lo, hi) in bounds.items():
        if min(best[name] - lo, hi - best[name]) < 0.05 * (hi - lo):
            side = "lower" if best[name] - lo < hi - best[name] else "upper"
            edges.append(f"{name} = {best[name]:.3g} at its {side} bound")
    text = [
        "## Where we differ from the paper, and why",
        "",
        f"- **Scale of f_obj**: ours starts at {r['initial']['f_obj']:.3f}, the paper's at "
        "11.096. Eq. 12 integrates squared newtons, so f_obj is almost all force error: at the "
        "initial gains most of it accrues on the slide B -> C, where the arm's inertia "
        "(not compensated by the gravity feedforward) couples the sliding motion into the "
        "normal force, the rest at the impact when the overshooting tip first hits the wall "
        "before 5 s (split in docs/contact_study.md). Both depend on the contact stiffness, "
        "which the paper does not give (the study moves MuJoCo's contact time constant 4x), "
        "and on the unknown geometry of Fig. 3.",
        f"- **Reduction**: {red * 100:.1f} % here against the paper's 57 %."
        + (" We do not reach 57 %." if red < 0.57 else " We exceed the paper's 57 %."),
    ]
    terms = r.get("objective_terms")
    if terms:
        b, i = terms["best"], terms["initial"]
        text.append(
            f"- **What the optimiser trades**: Eq. 12 adds m^2 s to N^2 s, so 1 cm of path error "
            "weighs as much as 0.01 N of force error. At the initial gains the position term is "
            f"{i['position_m2s']:.4f} and the force term {i['force_N2s']:.4f}; at the optimum "
            f"{b['position_m2s']:.4f} and {b['force_N2s']:.4f}, with a largest path error of "
            f"{r['max_position_error_m'] * 1e3:.0f} mm on the contact window."
        )
    if edges:
        text.append(
            f"- **The optimum sits at the edge of the search box** ({'; '.join(edges)}). A soft "
            "spring stops fighting the wall (with k ~ 0 the push F_d n alone sets Fn = F_d) and "
            "a strong damper follows the desired velocity, so the force error, which dominates "
            "f_obj, nearly vanishes while the path error, which Eq. 12 barely weighs, grows. The "
            "paper's optimum (25.1, 2.42, 0.54) lies inside the box. Weighting the path error "
            "more (`Scenario.position_weight`, up to positions in millimetres) does not bring it "
            "there: the optimum jumps to the opposite corner, k and b at their upper bounds, "
            "because in our scenario a stiffer, more damped arm always tracks better "
            "(docs/weight_study.md). An interior optimum needs a cost that rises with the gains, "
            "which the paper does not state: actuator torque limits, force-sensor noise or lag "
            "fed back, a stiffer wall whose impacts grow with k, or a coarser integration step "
            "at which high gains go unstable. The benchmark keeps Eq. 12 as printed and reports "
            "this."
        )
    return "\n".join(text)
