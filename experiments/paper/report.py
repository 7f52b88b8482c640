"""report.md of a reproduce_paper run, written from its results.json alone.

Every sentence that states a result is computed from the run's numbers; what the run did not
measure is cited from the study that did, with that study's command (``STUDIES``).
"""

from __future__ import annotations

from pathlib import Path

from controllers.paper import FORCE_BAND
from experiments.io import write_atomic
from experiments.paper.figures import FIGURES

#: A gain within this fraction of its range from a bound counts as "on the bound".
EDGE = 0.05
#: A path error up to this [m] counts as tracking the path (the tasks' done-when threshold).
TRACKS = 0.005
#: The studies the report cites for what a single run cannot measure: (file, command).
STUDIES = {
    "contact": ("docs/contact_study.md", "python -m experiments.studies.contact"),
    "weight": ("docs/weight_study.md", "python -m experiments.studies.weight_study --evals 1002"),
}
PHASE_LABELS = {"approach": "impact, t1 to t_contact", "push": "force ramp at B", "slide": "B -> C"}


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


def _cite(key: str) -> str:
    path, command = STUDIES[key]
    return f"`{path}` (`{command}`)"


def write(path: Path, r: dict) -> None:
    """Writes the Markdown report of results dict ``r`` (the content of results.json)."""
    sections = [
        _header(r),
        _table2(r),
        _force_and_path(r),
        _contact_metrics(r),
        _optimum_location(r),
        _differences(r),
        _ablation(r),
        _settings(r),
        _figures(r),
    ]
    write_atomic(path, "\n".join(line for sec in sections for line in [*sec, ""]))


def _header(r: dict) -> list[str]:
    lines = ["# Impedance2R: reproduction of the paper's optimal impedance control study", ""]
    if r["partial"]:
        lines += [
            "> **PARTIAL RESULTS**: the run was interrupted after "
            f"{r['evaluations']} of {r['budget']} evaluations; resume with `--resume`.",
            "",
        ]
    v = r["versions"]
    lines.append(
        f"Task `{r.get('task', 'paper')}`, feedforward `{r['feedforward']}`, seed {r['seed']}, "
        f"{r['evaluations']} evaluations in {r['cycles']} cycles, {r['wall_time_s']:.0f} s wall "
        f"time. MuJoCo {v['mujoco']}, numpy {v['numpy']}, Python {v['python']}."
    )
    return lines


def _table2(r: dict) -> list[str]:
    p, ours0, ours1 = r["paper"], r["initial"], r["best"]
    lines = [
        "## Table 2, side by side",
        "",
        "| | ours: initial | ours: Bees result | ours: change | paper: initial | "
        "paper: Bees result | paper: change |",
        "|---|---|---|---|---|---|---|",
    ]
    for key in ("k", "b", "i", "f_obj"):
        pct = key != "i"
        lines.append(
            f"| {key} | {_f(ours0[key])} | {_f(ours1[key])} | "
            f"{_change(ours0[key], ours1[key], pct)} | {_f(p['initial'][key])} | "
            f"{_f(p['best'][key])} | {_change(p['initial'][key], p['best'][key], pct)} |"
        )
    po, red = r["paper_optimum_in_our_scenario"], r["reduction"]
    ratio = None if po["f_obj"] is None else po["f_obj"] / ours0["f_obj"]
    verdict = (
        "n/a"
        if ratio is None
        else ("better than" if ratio < 1 else "no better than") + " the initial gains"
    )
    check = r["reference_check"]
    return [
        *lines,
        "",
        f"Here f_obj fell {_f(None if red is None else red * 100, '.1f')} % from "
        f"{_f(ours0['f_obj'])}; the paper reports {p['reduction'] * 100:.0f} % from "
        f"{p['initial']['f_obj']:.3f}. The two percentages start from different f_obj in "
        "different contact models, so they are not one measurement compared twice.",
        "",
        f"The paper's optimum ({p['best']['k']:.2f}, {p['best']['b']:.3f}, "
        f"{p['best']['i']:.3f}) gives f_obj = {_f(po['f_obj'])} in our scenario, "
        f"{_f(ratio, '.3f')} times the initial gains' ({verdict}; the paper's ratio is "
        f"{p['best']['f_obj'] / p['initial']['f_obj']:.3f}), force band "
        f"{_band(po['force_band_N'])}.",
        "",
        f"Check: the best gains rolled out again through the Python controller give f_obj "
        f"{_f(check['reference_f_obj'], '.9f')} against {_f(check['batched_f_obj'], '.9f')} "
        f"from the batched rollouts (relative difference {check['relative_difference']:.1e}).",
    ]


def _force_and_path(r: dict) -> list[str]:
    lo, hi = r["force_band_N"]
    plo, phi = FORCE_BAND
    inside = lo >= plo and hi <= phi
    verdict = (
        "**inside the paper's band**"
        if inside
        else f"**outside the paper's band** by {max(plo - lo, 0):.2f} N below and "
        f"{max(hi - phi, 0):.2f} N above"
    )
    err, miss = r["max_position_error_m"], r.get("best_distance_to_c_m")
    tracking = (
        f"within {err * 1e3:.1f} mm of the path on the whole contact window"
        if err <= TRACKS
        else f"up to {err * 1e3:.1f} mm off the path on the contact window"
    )
    lines = [
        "## Force band (Fig. 7) and path (Fig. 8)",
        "",
        f"On B -> C from {r['force_band_settle_s']} s after the ramp ends, Fn stays within "
        f"{_band(r['force_band_N'])} with the optimised gains ({_band(r['initial_force_band_N'])}"
        f" with the initial gains): {verdict} ({plo} - {phi} N).",
        "",
        f"First contact at t1 = {_f(r['contact_time_s'], '.3f')} s. The optimised tip stays "
        f"{tracking}"
        + ("." if miss is None else f" and ends {miss * 1e3:.1f} mm from C at t2.")
        + f" With the initial gains the largest error is "
        f"{r['initial_max_position_error_m'] * 1e3:.1f} mm.",
    ]
    terms = r.get("objective_terms")
    if terms:
        i, b = terms["initial"], terms["best"]
        lines += [
            "",
            f"Eq. 12's two terms: position {i['position_m2s']:.4g} m^2 s and force "
            f"{i['force_N2s']:.4g} N^2 s at the initial gains; {b['position_m2s']:.4g} and "
            f"{b['force_N2s']:.4g} at the optimum (position weight "
            f"{r['scenario'].get('position_weight', 1.0):g} N^2/m^2).",
        ]
    return lines


#: Rows of the contact-metrics table: (key of ContactMetrics.to_dict, label, scale, format).
METRIC_ROWS = (
    ("loss_count", "contact losses on B -> C (count)", 1.0, "d"),
    ("loss_time_s", "time without contact on B -> C [ms]", 1e3, ".1f"),
    ("loss_fraction", "B -> C samples without contact [%]", 100.0, ".2f"),
    ("peak_force_N", "peak Fn at touch-down [N]", 1.0, ".2f"),
    ("overshoot_N", "overshoot at touch-down [N]", 1.0, ".2f"),
    ("overshoot_pct", "overshoot at touch-down [% of F_d]", 1.0, ".1f"),
    ("settling_time_s", "time to enter the force band for good [s]", 1.0, ".3f"),
    ("rms_force_error_N", "RMS force error on B -> C [N]", 1.0, ".3f"),
    ("rms_path_error_m", "RMS path error on B -> C [mm]", 1e3, ".2f"),
    ("max_path_error_m", "max path error on [t1, t2) [mm]", 1e3, ".2f"),
)
#: What a None (a non-finite value) stands for in a metric (envs.metrics.ContactMetrics).
METRIC_NONE = {"settling_time_s": "never", "max_path_error_m": "never touched"}


def _metric(m: dict | None, key: str, scale: float, fmt: str) -> str:
    if m is None:
        return "diverged"
    v = m[key]
    if v is None:
        return METRIC_NONE.get(key, "n/a")
    return format(int(v) if fmt == "d" else v * scale, fmt)


def _contact_metrics(r: dict) -> list[str]:
    cm = r.get("contact_metrics")
    if not cm:
        return []
    c = cm["settings"]
    lines = [
        "## Contact quality",
        "",
        f"Definitions and sources: `envs/metrics.py` (no contact: flag off or Fn < "
        f"{c['contact_force_min_N']:g} N; touch-down window {c['touchdown_window_s']:g} s "
        f"after first contact; force band F_d +/- {c['force_tolerance_N']:g} N).",
        "",
        "| metric | initial gains | optimised gains |",
        "|---|---|---|",
    ]
    for key, label, scale, fmt in METRIC_ROWS:
        cells = (_metric(cm[name], key, scale, fmt) for name in ("initial", "best"))
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return lines


def on_bounds(gains: dict, bounds: list[list[float]], edge: float = EDGE) -> list[str]:
    """Descriptions of the gains that lie within ``edge`` of their range from a bound."""
    out = []
    for name, (lo, hi) in zip("kbi", bounds, strict=True):
        value = gains[name]
        if min(value - lo, hi - value) < edge * (hi - lo):
            side = "lower" if value - lo < hi - value else "upper"
            out.append(f"{name} = {value:.3g} at its {side} bound ({lo:g} - {hi:g})")
    return out


def _optimum_location(r: dict) -> list[str]:
    edges = on_bounds(r["best"], r["settings"]["bounds"])
    lines = ["## Where the optimum lies", ""]
    if edges:
        lines.append(
            f"The optimum sits on the search box: {'; '.join(edges)} (within "
            f"{EDGE * 100:.0f} % of the range)."
        )
    else:
        lines.append(
            f"The optimum is interior: every gain lies more than {EDGE * 100:.0f} % of its "
            "range from both bounds."
        )
    lines += [
        "",
        f"Where the optimum of the paper's box moves when Eq. 12 weights the path more is "
        f"measured in {_cite('weight')}.",
    ]
    wide = r.get("wide")
    if wide:
        w = wide["best"]
        wide_edges = on_bounds(w, wide["bounds"])
        lines += [
            "",
            f"For comparison, the `wide` task (box {wide['bounds']}, position weight "
            f"{wide['position_weight']:g} N^2/m^2, {wide['evaluations']} evaluations) finds "
            f"({w['k']:.4g}, {w['b']:.4g}, {w['i']:.4g}): "
            + ("interior" if not wide_edges else "; ".join(wide_edges))
            + f", largest path error {wide['max_position_error_m'] * 1e3:.2f} mm, Fn "
            f"{_band(wide['force_band_N'])} on B -> C. The paper claims that the endpoint "
            "follows both the desired force and the desired position precisely.",
        ]
    return lines


def _differences(r: dict) -> list[str]:
    lines = [
        "## Where we differ from the paper",
        "",
        f"- **Scale of f_obj**: ours starts at {r['initial']['f_obj']:.3f}, the paper's at "
        f"{r['paper']['initial']['f_obj']:.3f}.",
    ]
    split = r.get("error_by_phase")
    if split:
        for name in ("initial", "best"):
            parts = split[name]
            total = sum(parts.values()) or 1.0
            shares = ", ".join(
                f"{PHASE_LABELS[ph]} {v / total * 100:.1f} %" for ph, v in parts.items()
            )
            lines.append(f"- **Where Eq. 12 accrues** ({name} gains): {shares}.")
    study = r.get("reading_study")
    if study and study.get("absent"):
        lines.append(
            f"- **Other readings of the paper**: not reported here: the reading study's record "
            f"`{study['file']}` is absent from this install (a wheel ships no `docs/`); run "
            f"`{study['command']}` in a checkout of the project to measure it."
        )
    elif study:
        mj = study["ratio_range"]["mujoco"]
        twin = study["ratio_range"].get("twin_exact")
        lines.append(
            f"- **Other readings of the paper**: the reading study `{study['file']}` "
            f"(`{study['command']}`) measured f(paper optimum) / f(paper initial) under "
            f"{study['readings']} MuJoCo readings of what the paper leaves open: "
            f"{mj[0]:.3f} - {mj[1]:.3f}"
            + (
                ""
                if twin is None
                else f", and {twin[0]:.3f} - {twin[1]:.3f} in its analytic "
                "twin's Kelvin-Voigt walls integrated exactly"
            )
            + f"; the paper's ratio {study['paper_ratio']:.3f} is "
            + ("reached." if study["reached"] else "reached by none of them.")
        )
    lines.append(
        f"- **Contact and timestep**: how f_obj moves with MuJoCo's contact parameters and the "
        f"timestep is measured in {_cite('contact')}."
    )
    return lines


def _ablation(r: dict) -> list[str]:
    if not r["ablation"]:
        return []
    lines = [
        "## Ablation: the feedforward torque",
        "",
        f"Initial gains (25, 3, 0), and a short Bees run of {r['ablation'][0]['evaluations']}"
        " evaluations per mode (not the full budget).",
        "",
        "| feedforward | f_obj initial | f_obj optimised | change | optimised gains (k, b, i) | "
        "Fn band optimised | max position error optimised |",
        "|---|---|---|---|---|---|---|",
    ]
    for row in r["ablation"]:
        best = row.get("best")
        gains = "-" if best is None else f"({best['k']:.2f}, {best['b']:.3f}, {best['i']:.3f})"
        err = row.get("best_max_position_error_m", row["initial_max_position_error_m"])
        lines.append(
            f"| `{row['feedforward']}` | {_f(row['initial_f_obj'], '.5g')} | "
            f"{_f(best['f_obj'], '.5g') if best else '-'} | "
            f"{_change(row['initial_f_obj'], best['f_obj']) if best else '-'} | {gains} | "
            f"{_band(row.get('best_force_band_N', row['initial_force_band_N']))} | "
            f"{_f(None if err is None else err * 1e3, '.2f')} mm |"
        )
    return lines


def _settings(r: dict) -> list[str]:
    s, sc = r["settings"], r["scenario"]
    a, b, c, n = (sc[k] for k in ("point_a", "point_b", "point_c", "normal"))
    return [
        "## Settings of this run (where the paper is silent, our reading)",
        "",
        f"- Bees Algorithm: {s['bees']}, bounds {s['bounds']}, budget {s['evals']} evaluations;"
        f" the first population contains the initial gains.",
        f"- Ablation budget: {s['ablation_evals']} evaluations per mode; threads: "
        f"{s['threads'] or 'all cores'}; quick: {s['quick']}.",
        f"- Geometry (the paper's Fig. 3 is missing): wall {sc['wall_angle_deg']} deg to the "
        f"ground, its face {sc['wall_distance']} m from joint 1 along n = "
        f"({n[0]:.4f}, {n[1]:.4f}); A = ({a[0]:.4f}, {a[1]:.4f}), B = ({b[0]:.4f}, {b[1]:.4f}),"
        f" C = ({c[0]:.4f}, {c[1]:.4f}) m; elbow {sc['elbow']}.",
        f"- Timing: A -> B on 0 - {sc['t_contact']} s, force ramp 0 -> {sc['force']} N on "
        f"{sc['t_push']} s at B, B -> C in {sc['t_slide']} s (quintic); t1 = the first step "
        "in contact (detected), t2 = arrival at C.",
        f"- Contact: MuJoCo soft contact, solref {sc['solref']}, solimp {sc['solimp']}, "
        f"friction {sc['friction']}; {sc['integrator']} at dt = {sc['timestep'] * 1e3:g} ms; "
        f"force sensor {'raw' if sc['force_filter_hz'] is None else sc['force_filter_hz']}.",
        "- Scenario, every field: " + ", ".join(f"{k} = {v}" for k, v in sc.items()),
    ]


def _figures(r: dict) -> list[str]:
    lines = ["## Figures", ""]
    for key, title in (
        ("fig5", "Fig. 5: convergence"),
        ("fig6", "Fig. 6: movement"),
        ("fig7", "Fig. 7: reaction force"),
        ("fig8", "Fig. 8: positions"),
        ("fig9", "Fig. 9: interaction distances"),
    ):
        lines += [f"### {title}", "", f"![{title}]({FIGURES[key]})", ""]
    if r.get("video"):
        lines += [f"Video of the optimised run: [{r['video']}]({r['video']})"]
    return lines
