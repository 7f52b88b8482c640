"""Can any reading of the paper reproduce its Table 2? The readings it leaves open, swept.

The paper's signature is the ratio f_obj(optimum) / f_obj(initial) = 4.772 / 11.096 = 0.43 of
Table 2. For each reading this reports f_obj at the paper's initial gains and at its optimum,
their ratio, and (for the one-axis readings) where that reading's own optimum lies after a short
Bees run over the paper's box from (25, 3, 0). Readings:

- the A/B/C geometry (``b_below``, ``c_above``, ``approach``, ``wall_distance``);
- MuJoCo's contact (``solref``, ``solimp``);
- the feedforward mode (``gravity``, ``bias``, ``computed_torque``, ``desired``);
- t1: detected first contact (ours) or the scheduled 5 s of the paper's text;
- the force target in Eq. 12: our quintic ramp, or a flat 50 N from t1 (Eq. 12 as printed);
- the physics timestep and integrator; the units of Eq. 12 (position in m or mm);
- jointly: geometry x contact time constant x t1 x force target (ratio only);
- the analytic twin (``experiments.studies.analytic_twin``) with a Kelvin-Voigt wall of
  stiffness K and damping C, Eq. 12 sampled every 1 ms (as MuJoCo's) and integrated exactly.

t1 and the force target are recomputed here from the recorded trajectories (``evaluate(...,
records=N)``) with ``envs.objective.integrand``; nothing in ``envs`` is changed.

    python -m experiments.studies.reading_study [--out DIR] [--quick] [--bees-evals N] [--fresh]

Each finished reading is one JSON line in ``DIR/readings.jsonl``; a rerun skips those already
there (same settings), so a killed run resumes. The Markdown (``DIR/../reading_study.md`` by
default ``docs/reading_study.md``) and the figure are written from that file alone.
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from tqdm import tqdm

from controllers.exceptions import InvalidParameterError
from controllers.paper import (
    F_OBJ_INITIAL,
    F_OBJ_OPTIMUM,
    PAPER_INITIAL,
    PAPER_OPTIMUM,
)
from envs import Scenario, evaluate, get_task
from envs.objective import integrand
from experiments.io import append_jsonl, read_jsonl, write_atomic
from experiments.paper.tuning import tune_gains

PAPER_RATIO = F_OBJ_OPTIMUM / F_OBJ_INITIAL
T1_MODES: tuple[str, ...] = ("detected", "scheduled")
TARGET_MODES: tuple[str, ...] = ("ramp", "flat")
DEFAULT_OUT = Path("docs/reading_study")
#: Bees budget of a twin reading (a twin rollout costs ~10x a batched MuJoCo one).
TWIN_BEES_EVALS = 96
#: "Near Table 2": f(initial) within this fraction of 11.096.
NEAR_TABLE2 = 0.2


@dataclass(frozen=True)
class Reading:
    """One way of reading the paper.

    Attributes:
        name: unique label (the checkpoint key).
        axis: which open question it belongs to (the table it goes in).
        changes: ``Scenario`` fields changed from our defaults.
        feedforward: ``evaluate``'s feedforward mode.
        t1: "detected" (first sample in contact) or "scheduled" (t_contact = 5 s).
        target: "ramp" (F_d follows the quintic ramp) or "flat" (50 N from t1).
        wall: None for MuJoCo; (K [N/m], C [N s/m]) of the analytic twin's Kelvin-Voigt wall,
            or "mujoco" for the twin with MuJoCo's soft contact written out.
        bees: whether to run a short Bees search for this reading's own optimum.
    """

    name: str
    axis: str
    changes: dict = field(default_factory=dict)
    feedforward: str = "gravity"
    t1: str = "detected"
    target: str = "ramp"
    wall: tuple[float, float] | str | None = None
    bees: bool = True

    def scenario(self) -> Scenario:
        return Scenario(**self.changes)


# -- the readings ---------------------------------------------------------------------------


def one_axis_readings(quick: bool = False) -> list[Reading]:
    """Each open question moved alone from our defaults (with a Bees run each)."""
    r = [Reading("ours (defaults)", "baseline")]
    geometry = {
        "b_below": (-0.2, 0.0, 0.4),
        "c_above": (0.2, 1.0),
        "approach": (0.2, 0.8),
        "wall_distance": (0.8, 1.2),
    }
    contact = {
        "solref timeconst 0.005": {"solref": (0.005, 1.0)},
        "solref timeconst 0.1": {"solref": (0.1, 1.0)},
        "solref dampratio 0.5": {"solref": (0.02, 0.5)},
        "solref dampratio 2": {"solref": (0.02, 2.0)},
        "solimp 0.95 0.99 0.001": {"solimp": (0.95, 0.99, 0.001, 0.5, 2.0)},
        "solimp 0.5 0.9 0.01": {"solimp": (0.5, 0.9, 0.01, 0.5, 2.0)},
    }
    physics = {
        "dt 0.5 ms": {"timestep": 5e-4, "control_period": 5e-4},
        "dt 5 ms": {"timestep": 5e-3, "control_period": 5e-3},
        "integrator implicitfast": {"integrator": "implicitfast"},
        "integrator implicit": {"integrator": "implicit"},
    }
    if quick:
        geometry, contact, physics = (
            {"b_below": (0.0,)},
            {},
            {"dt 5 ms": {"timestep": 5e-3, "control_period": 5e-3}},
        )
    for fld, values in geometry.items():
        r += [Reading(f"{fld} {v:g}", "geometry", {fld: v}) for v in values]
    r += [Reading(name, "contact", ch) for name, ch in contact.items()]
    for mode in ("bias", "computed_torque", "desired") if not quick else ("bias",):
        r.append(Reading(f"feedforward {mode}", "feedforward", feedforward=mode))
    r += [
        Reading("t1 scheduled 5 s", "t1 and force target", t1="scheduled"),
        Reading("force target flat 50 N", "t1 and force target", target="flat"),
        Reading("t1 scheduled, target flat", "t1 and force target", t1="scheduled", target="flat"),
    ]
    r += [Reading(name, "timestep and integrator", ch) for name, ch in physics.items()]
    if not quick:
        r.append(Reading("position in mm (weight 1e6)", "units", {"position_weight": 1e6}))
    return r


JOINT_AXES: dict[str, tuple] = {
    "b_below": (-0.2, 0.0, 0.2, 0.4),
    "c_above": (0.2, 0.6, 1.0),
    "approach": (0.2, 0.4, 0.8),
    "solref timeconst": (0.005, 0.02, 0.1),
}


def joint_readings(quick: bool = False) -> list[Reading]:
    """Geometry x contact time constant x t1 x force target, ratio only (no Bees)."""
    axes = {k: v[:2] for k, v in JOINT_AXES.items()} if quick else JOINT_AXES
    out = []
    for b, c, a, tc in itertools.product(*axes.values()):
        changes = {"b_below": b, "c_above": c, "approach": a, "solref": (tc, 1.0)}
        try:
            Scenario(**changes)
        except InvalidParameterError:
            continue  # e.g. C not above B: not a reading of the figure
        for t1, target in itertools.product(T1_MODES, TARGET_MODES):
            out.append(
                Reading(
                    f"joint b {b:g} c {c:g} a {a:g} tc {tc:g} t1 {t1} target {target}",
                    "joint",
                    changes,
                    t1=t1,
                    target=target,
                    bees=False,
                )
            )
    return out


def twin_readings(quick: bool = False) -> list[Reading]:
    """Kelvin-Voigt walls of the analytic twin: K x damping ratio (with the arm's mass)."""
    from experiments.studies.analytic_twin import effective_mass, mujoco_equivalent_kc

    m = effective_mass(Scenario())
    stiff = (1e4, 1e6) if quick else (1e4, 1e5, 1e6, 1e7)
    zetas = (1.0,) if quick else (0.1, 1.0, 5.0)
    kc = mujoco_equivalent_kc(Scenario())
    out = [
        Reading("twin MuJoCo soft wall (fidelity)", "twin", wall="mujoco", bees=False),
        Reading(
            "twin KV static match K = k d / R, C = b / R",
            "twin",
            wall=(kc["K"], kc["C"]),
            bees=False,
        ),
        Reading(
            "twin KV mass-normalised K = m k d, C = m b",
            "twin",
            wall=(kc["K_mass_normalised"], kc["C_mass_normalised"]),
            bees=False,
        ),
    ]
    for k, z in itertools.product(stiff, zetas):
        c = 2.0 * z * math.sqrt(k * m)
        out.append(Reading(f"twin K {k:.0e} zeta {z:g}", "twin", wall=(k, c), bees=False))
    # Where do the most paper-like walls put their own optimum (grid and exact objective)?
    if not quick:
        for label, wall in (
            ("KV static match", (kc["K"], kc["C"])),
            ("K 1e+06 zeta 1", (1e6, 2.0 * math.sqrt(1e6 * m))),
        ):
            out.append(Reading(f"twin bees {label}", "twin bees", wall=wall, bees=True))
    # Does the 1 ms sampling of Eq. 12 decide the ratio? The same walls sampled every 0.1 ms.
    fine = {"timestep": 1e-4, "control_period": 1e-4}
    if not quick:
        out += [
            Reading(
                "twin KV static match, sampled 0.1 ms",
                "twin",
                fine,
                wall=(kc["K"], kc["C"]),
                bees=False,
            ),
            Reading(
                "twin K 1e+06 zeta 1, sampled 0.1 ms",
                "twin",
                fine,
                wall=(1e6, 2.0 * math.sqrt(1e6 * m)),
                bees=False,
            ),
        ]
    return out


#: Gains and timesteps of the twin-vs-MuJoCo fidelity check (the twin with MuJoCo's soft wall).
FIDELITY_GAINS: dict[str, tuple[float, float, float]] = {
    "paper initial": tuple(PAPER_INITIAL.as_array()),
    "paper optimum": tuple(PAPER_OPTIMUM.as_array()),
    "stiffer (30, 5, 2)": (30.0, 5.0, 2.0),
}
FIDELITY_TIMESTEPS: tuple[float, ...] = (1e-3, 2.5e-4)


def fidelity_record(label: str, gains: tuple, dt: float) -> dict:
    """The twin-vs-``simulate`` gaps at one gain set and timestep (a JSON-ready dict)."""
    from experiments.studies.analytic_twin import compare_with_mujoco

    t0 = time.perf_counter()
    out = compare_with_mujoco(gains, Scenario(timestep=dt, control_period=dt))
    out.update(name=f"fidelity {label} dt {dt * 1e3:g} ms", axis="fidelity", gains=list(gains))
    out["timestep"], out["seconds"] = dt, round(time.perf_counter() - t0, 2)
    return _finite_json(out)


# -- evaluating a reading ---------------------------------------------------------------------


def reading_objective(
    x: np.ndarray, fn: np.ndarray, t1: float | None, scenario: Scenario, t1_mode: str, target: str
) -> float:
    """Eq. 12 of one recorded trajectory under a reading of t1 and of the force target."""
    if t1 is None:
        return math.inf
    ref, dt = scenario.reference(), scenario.timestep
    k1 = round(t1 / dt) if t1_mode == "detected" else round(scenario.t_contact / dt)
    f_d = ref.force[k1:] if target == "ramp" else np.full(ref.n - k1, scenario.force)
    pos, force = integrand(ref.x[k1:], x[k1:], fn[k1:], f_d)
    return float(dt * (scenario.position_weight * np.sum(pos) + np.sum(force)))


def mujoco_objective(reading: Reading, threads: int | None) -> Callable[[np.ndarray], np.ndarray]:
    """f_obj of a batch of gains under ``reading``, through ``evaluate``."""
    scenario = reading.scenario()
    plain = reading.t1 == "detected" and reading.target == "ramp"

    def fun(gains: np.ndarray) -> np.ndarray:
        gains = np.atleast_2d(gains)
        if plain:
            return evaluate(gains, scenario, feedforward=reading.feedforward, threads=threads)
        _, records = evaluate(
            gains, scenario, feedforward=reading.feedforward, threads=threads, records=len(gains)
        )
        out = np.full(len(gains), math.inf)
        rows = {}
        for j, g in enumerate(gains):
            rows.setdefault(g.tobytes(), []).append(j)
        for rec in records:
            if math.isfinite(rec.f_obj) and not rec.diverged:
                value = reading_objective(
                    rec.x, rec.fn, rec.t1, scenario, reading.t1, reading.target
                )
                for j in rows[rec.gains.tobytes()]:
                    out[j] = value
        return out

    return fun


def twin_values(reading: Reading, gains: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Sampled (1 ms grid) and exactly integrated f_obj of the twin for each row of gains."""
    from controllers.exceptions import SimulationDivergedError
    from experiments.studies.analytic_twin import KelvinVoigtWall, MujocoSoftWall, twin_simulate

    scenario = reading.scenario()
    if reading.wall == "mujoco":
        wall = MujocoSoftWall.from_scenario(scenario)
    else:
        wall = KelvinVoigtWall(*reading.wall)
    sampled, exact = [], []
    for g in gains:
        try:
            tr = twin_simulate(g, scenario, wall=wall, feedforward=reading.feedforward)
            sampled.append(tr.f_obj)
            exact.append(tr.f_obj_continuous)
        except SimulationDivergedError:
            sampled.append(math.inf)
            exact.append(math.inf)
    return np.array(sampled), np.array(exact)


def run_reading(reading: Reading, bees_evals: int, seed: int, threads: int | None) -> dict:
    """Everything the study records for one reading (a JSON-ready dict)."""
    t0 = time.perf_counter()
    paper = np.array([PAPER_INITIAL.as_array(), PAPER_OPTIMUM.as_array()])
    out: dict = {"name": reading.name, "axis": reading.axis}
    if reading.wall is not None:
        sampled, exact = twin_values(reading, paper)
        kc = reading.wall if reading.wall != "mujoco" else (None, None)
        out.update(
            K=kc[0],
            C=kc[1],
            f_initial=float(sampled[0]),
            f_optimum=float(sampled[1]),
            f_initial_exact=float(exact[0]),
            f_optimum_exact=float(exact[1]),
        )
        if reading.bees and bees_evals > 0:
            budget = min(bees_evals, TWIN_BEES_EVALS)
            for key, col in (("own", 0), ("own_exact", 1)):

                def fun(gains: np.ndarray, col: int = col) -> np.ndarray:
                    return twin_values(reading, np.atleast_2d(gains))[col]

                res = tune_gains(get_task("paper"), budget, seed=seed, objective=fun)
                out[f"{key}_optimum"] = res.x.tolist()
                out[f"{key}_f"] = float(res.fun)
                out[f"{key}_nfev"] = int(res.nfev)
    else:
        fun = mujoco_objective(reading, threads)
        f = fun(paper)
        out.update(f_initial=float(f[0]), f_optimum=float(f[1]))
        if reading.bees and bees_evals > 0:
            res = tune_gains(get_task("paper"), bees_evals, seed=seed, objective=fun)
            out.update(own_optimum=res.x.tolist(), own_f=float(res.fun), own_nfev=int(res.nfev))
    out["seconds"] = round(time.perf_counter() - t0, 2)
    return _finite_json(out)


def _ratio(a: float | None, b: float | None) -> float | None:
    if a is None or b is None or not (math.isfinite(a) and math.isfinite(b)) or a <= 0:
        return None
    return b / a


def _finite_json(d: dict) -> dict:
    """inf/NaN as None, so the checkpoint stays standard JSON."""
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in d.items()}


# -- checkpoint -------------------------------------------------------------------------------


def load_done(path: Path, settings: dict) -> dict[str, dict]:
    """The finished readings of a previous run with the same settings (empty if none)."""
    done: dict[str, dict] = {}
    header = None
    for number, obj in read_jsonl(path, _reading_line):
        if header is None:
            header = obj.get("header") if number == 1 else None
            if header != settings:
                raise ValueError(
                    f"{path} was written with other settings {header}; pass --fresh to restart"
                )
            continue
        if "name" in obj:
            done[obj["name"]] = obj
    return done


def _reading_line(obj: object) -> str | None:
    if not isinstance(obj, dict):
        return f"a JSON {type(obj).__name__}, not an object"
    return None if "header" in obj or isinstance(obj.get("name"), str) else "no 'name'"


def run_study(
    out: Path, *, quick: bool, bees_evals: int, seed: int, threads: int | None, fresh: bool
) -> list[dict]:
    """Runs every reading not yet in ``out/readings.jsonl`` and returns all their records."""
    out.mkdir(parents=True, exist_ok=True)
    path = out / "readings.jsonl"
    settings = {"quick": quick, "bees_evals": bees_evals, "seed": seed}
    if fresh and path.exists():
        path.unlink()
    done = load_done(path, settings)
    if not path.exists():
        write_atomic(path, json.dumps({"header": settings}) + "\n")
    readings = one_axis_readings(quick) + joint_readings(quick) + twin_readings(quick)
    names = [r.name for r in readings]
    assert len(set(names)) == len(names), "reading names must be unique"
    todo = [r for r in readings if r.name not in done]
    fidelity = [
        (label, g, dt)
        for dt in (FIDELITY_TIMESTEPS[:1] if quick else FIDELITY_TIMESTEPS)
        for label, g in (list(FIDELITY_GAINS.items())[:1] if quick else FIDELITY_GAINS.items())
    ]
    fid_names = [f"fidelity {label} dt {dt * 1e3:g} ms" for label, _, dt in fidelity]
    fid_todo = [f for f, n in zip(fidelity, fid_names, strict=True) if n not in done]
    with tqdm(total=len(todo) + len(fid_todo), desc="readings", unit="reading") as bar:
        for reading in todo:
            record = run_reading(reading, bees_evals, seed, threads)
            append_jsonl(path, record)
            done[reading.name] = record
            bar.update()
        for label, g, dt in fid_todo:
            record = fidelity_record(label, g, dt)
            append_jsonl(path, record)
            done[record["name"]] = record
            bar.update()
    return [done[n] for n in names + fid_names]


# -- the report ---------------------------------------------------------------------------------


def _fmt(v: float | None, spec: str = ".4g") -> str:
    return "—" if v is None else format(v, spec)


def _table(rows: list[dict], bees_col: bool) -> list[str]:
    head = "| reading | f(initial) | f(initial) / 11.096 | f(optimum) | ratio |"
    sep = "|---|---|---|---|---|"
    if bees_col:
        head += " own optimum (k, b, i) | its f | its f / f(initial) |"
        sep += "---|---|---|"
    lines = [head, sep]
    for r in rows:
        ratio = _ratio(r["f_initial"], r["f_optimum"])
        cells = (
            f"| {r['name']} | {_fmt(r['f_initial'])} | "
            f"{_fmt(None if r['f_initial'] is None else r['f_initial'] / F_OBJ_INITIAL, '.3f')}"
            f" | {_fmt(r['f_optimum'])} | {_fmt(ratio, '.3f')} |"
        )
        if bees_col:
            if "own_optimum" in r:
                k, b, i = r["own_optimum"]
                cells += (
                    f" ({k:.3g}, {b:.3g}, {i:.3g}) | {_fmt(r['own_f'])} | "
                    f"{_fmt(_ratio(r['f_initial'], r['own_f']), '.3f')} |"
                )
            else:
                cells += " — | — | — |"
        lines.append(cells)
    return lines


def _twin_table(rows: list[dict]) -> list[str]:
    lines = [
        "| wall | K [N/m] | C [N s/m] | f(initial) grid | f(optimum) grid | ratio grid "
        "| f(initial) exact | f(optimum) exact | ratio exact |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['name']} | {_fmt(r['K'], '.3g')} | {_fmt(r['C'], '.4g')} | "
            f"{_fmt(r['f_initial'])} | "
            f"{_fmt(r['f_optimum'])} | {_fmt(_ratio(r['f_initial'], r['f_optimum']), '.3f')} | "
            f"{_fmt(r['f_initial_exact'])} | {_fmt(r['f_optimum_exact'])} | "
            f"{_fmt(_ratio(r['f_initial_exact'], r['f_optimum_exact']), '.3f')} |"
        )
    return lines


def summary(records: list[dict]) -> dict:
    """Ratio ranges per family, the closest reading to 0.43 and whether any reaches it."""
    mj = [r for r in records if r["axis"] not in ("twin", "twin bees", "fidelity")]
    twin = [r for r in records if r["axis"] == "twin"]

    def ratios(rows: list[dict], a: str = "f_initial", b: str = "f_optimum") -> list[tuple]:
        out = [(_ratio(r[a], r[b]), r["name"]) for r in rows]
        return sorted((x, n) for x, n in out if x is not None)

    own = [
        (_ratio(r["f_initial"], r.get("own_f")), r["name"])
        for r in mj
        if r.get("own_f") is not None
    ]
    own = sorted((x, n) for x, n in own if x is not None)
    s = {
        "mujoco": ratios(mj),
        "twin_sampled": ratios(twin),
        "twin_exact": ratios(twin, "f_initial_exact", "f_optimum_exact"),
        "own": own,
    }
    s["n_mujoco"], s["n_twin"] = len(mj), len(twin)
    s["fine"] = [
        (
            _ratio(r["f_initial"], r["f_optimum"]),
            _ratio(r["f_initial_exact"], r["f_optimum_exact"]),
            r["name"],
        )
        for r in twin
        if "0.1 ms" in r["name"] and _ratio(r["f_initial"], r["f_optimum"]) is not None
    ]
    # Readings whose f(initial) lands near Table 2's 11.096 (within NEAR_TABLE2).
    s["near_table2"] = ratios(
        [
            r
            for r in mj + twin
            if r["f_initial"] is not None
            and abs(r["f_initial"] / F_OBJ_INITIAL - 1.0) <= NEAR_TABLE2
        ]
    )
    return s


def _range(pairs: list[tuple]) -> str:
    if not pairs:
        return "none"
    return f"{pairs[0][0]:.3f} ({pairs[0][1]}) to {pairs[-1][0]:.3f} ({pairs[-1][1]})"


#: Joint-grid axes: the key in a joint reading's name, and the one-axis readings of that axis.
AXIS_KEYS: dict[str, tuple[str, str]] = {
    "b_below": ("b", "b_below "),
    "c_above": ("c", "c_above "),
    "approach": ("a", "approach "),
    "solref timeconst": ("tc", "solref timeconst "),
}
AXIS_LABELS: dict[str, str] = {
    "b_below": "b_below: B below the foot of the perpendicular [m]",
    "c_above": "c_above: C above the foot of the perpendicular [m]",
    "approach": "approach: A back from B along -n [m]",
    "solref timeconst": "solref time constant [s]",
}


def influential_axes(records: list[dict]) -> list[tuple[float, str]]:
    """Joint-grid axes ranked by the spread of the ratio over their one-axis readings."""
    base = next((r for r in records if r["axis"] == "baseline"), None)
    ranked = []
    for axis, (_, prefix) in AXIS_KEYS.items():
        rows = [r for r in records if r["name"].startswith(prefix) and r["axis"] != "joint"]
        ratios = [_ratio(r["f_initial"], r["f_optimum"]) for r in [*rows, base] if r]
        ratios = [x for x in ratios if x is not None]
        ranked.append((max(ratios) - min(ratios) if ratios else 0.0, axis))
    return sorted(ranked, reverse=True)


def figure(records: list[dict], path: Path, axes_pair: tuple[str, str]) -> str:
    """Heat maps of the ratio over two joint-grid axes: others at our defaults, and the minimum
    over every other axis, t1 reading and force target."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    xkey, ykey = (AXIS_KEYS[a][0] for a in axes_pair)
    defaults = {"b": 0.2, "c": 0.6, "a": 0.4, "tc": 0.02}
    joint = [r for r in records if r["axis"] == "joint"]
    xs = sorted({_parse(r["name"], xkey) for r in joint})
    ys = sorted({_parse(r["name"], ykey) for r in joint})

    def at_defaults(name: str) -> bool:
        others = [k for k in defaults if k not in (xkey, ykey)]
        return (
            all(_parse(name, k) == defaults[k] for k in others)
            and "t1 detected" in name
            and "target ramp" in name
        )

    fig, axes = plt.subplots(1, 2, figsize=(9.5, 3.6), constrained_layout=True)
    rest = ", ".join(f"{k} {defaults[k]:g}" for k in defaults if k not in (xkey, ykey))
    for ax, (title, pick) in zip(
        axes,
        (
            (f"{rest}, t1 detected, ramp", at_defaults),
            ("minimum over the other axes and t1 (ramp target)", lambda n: "target ramp" in n),
        ),
        strict=True,
    ):
        grid = np.full((len(ys), len(xs)), np.nan)
        for r in joint:
            if not pick(r["name"]):
                continue
            i, j = ys.index(_parse(r["name"], ykey)), xs.index(_parse(r["name"], xkey))
            ratio = _ratio(r["f_initial"], r["f_optimum"])
            if ratio is not None:
                grid[i, j] = ratio if np.isnan(grid[i, j]) else min(grid[i, j], ratio)
        im = ax.imshow(grid, origin="lower", cmap="viridis", aspect="auto", vmin=0.4, vmax=2.5)
        for i, j in itertools.product(range(len(ys)), range(len(xs))):
            if not np.isnan(grid[i, j]):
                ax.text(j, i, f"{grid[i, j]:.2f}", ha="center", va="center", color="w", size=9)
        ax.set_xticks(range(len(xs)), [f"{v:g}" for v in xs])
        ax.set_yticks(range(len(ys)), [f"{v:g}" for v in ys])
        ax.set_xlabel(AXIS_LABELS[axes_pair[0]], fontsize=8)
        ax.set_ylabel(AXIS_LABELS[axes_pair[1]], fontsize=8)
        ax.set_title(title, fontsize=9)
    fig.colorbar(im, ax=axes, label=f"f(optimum) / f(initial)  (paper: {PAPER_RATIO:.2f})")
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path.name


def _parse(name: str, key: str) -> float:
    parts = name.split()
    return float(parts[parts.index(key) + 1])


def mapping_section(scenario: Scenario) -> list[str]:
    """MuJoCo's contact of ``scenario`` as a Kelvin-Voigt wall, with the numbers."""
    from experiments.studies.analytic_twin import mujoco_equivalent_kc

    kc = mujoco_equivalent_kc(scenario)
    (tc, zeta), dmax = scenario.solref, scenario.solimp[1]
    omega = math.sqrt(kc["k_ref"] * kc["impedance"])
    return [
        "### MuJoCo's contact as a wall: solref / solimp -> (K, C)",
        "",
        f"MuJoCo (solref = ({tc:g}, {zeta:g}), solimp = {scenario.solimp}) asks the contact's "
        "acceleration to follow a_ref = b p' + k d(p) p with k = 1 / (dmax^2 tc^2 zeta^2) = "
        f"{kc['k_ref']:.1f} s^-2 and b = 2 / (dmax tc) = {kc['b_ref']:.2f} s^-1 (dmax = "
        f"{dmax:g}); its force is f = max(0, (a_ref - a0) / (A + R)) with A = n.J M^-1 J^T n "
        f"the exact inverse effective mass (at B, m = 1/A = {kc['effective_mass']:.3f} kg), "
        "a0 the unconstrained outward acceleration and R = (1 - d) / d A0, where A0 = "
        f"{kc['diag_approx']:.5f} kg^-1 is MuJoCo's approximation of A (`body_invweight0` of "
        "the tip's body, at q = 0; checked against `efc_R` in tests/test_analytic_twin.py). "
        "Eliminating a0, in one dimension this is exactly a Kelvin-Voigt wall K = k d / R, "
        "C = b / R whose normal inertia is raised by 1/R. At the static push of "
        f"{scenario.force:g} N: penetration {kc['penetration'] * 1e3:.4f} mm, d = "
        f"{kc['impedance']:.4f}, R = {kc['regulariser']:.5f} kg^-1, so **K = "
        f"{kc['K']:.4g} N/m, C = {kc['C']:.4g} N s/m, added normal mass 1/R = "
        f'{kc["added_mass"]:.1f} kg**. The "mass-normalised" reading K = m k d = '
        f"{kc['K_mass_normalised']:.4g} N/m, C = m b = {kc['C_mass_normalised']:.4g} N s/m "
        f"keeps MuJoCo's reference response (sqrt(k d) = {omega:.1f} rad/s, damping ratio "
        f"{kc['b_ref'] / (2 * omega):.2f}) on the arm's own mass instead, with a static "
        "penetration 50 / K unlike MuJoCo's. Both are rows of the twin table; only the full "
        "soft-wall law (its first row) gives MuJoCo's f_obj (compare with the defaults row).",
        "",
    ]


def conclusion(s: dict) -> str:
    """The verdict in words, every number taken from ``summary``."""
    mj, ts, te = s["mujoco"], s["twin_sampled"], s["twin_exact"]
    hit_mj = [x for x in mj if x[0] <= PAPER_RATIO]
    if hit_mj:
        return (
            f"{len(hit_mj)} MuJoCo reading(s) reach the paper's ratio {PAPER_RATIO:.2f}, the "
            f"lowest {hit_mj[0][0]:.3f} ({hit_mj[0][1]}): that reading reproduces Table 2's "
            "signature and is a candidate task."
        )
    text = (
        f"No MuJoCo reading tried reproduces Table 2: over {s['n_mujoco']} readings the ratio "
        f"f(optimum) / f(initial) stays between {mj[0][0]:.3f} and {mj[-1][0]:.3f}, never "
        f"near {PAPER_RATIO:.2f}; the paper's optimum is no better than its initial gains "
        "under any of them."
        if mj
        else "No MuJoCo reading was run."
    )
    hit_ts = [x for x in ts if x[0] <= PAPER_RATIO]
    if hit_ts and not any(x[0] <= PAPER_RATIO for x in te):
        text += (
            f" The analytic twin's Kelvin-Voigt walls reach it only when Eq. 12 is sampled on "
            f"the control grid: {len(hit_ts)} wall(s) give a grid ratio at or below "
            f"{PAPER_RATIO:.2f} (lowest {hit_ts[0][0]:.3f}, {hit_ts[0][1]}), but integrated "
            f"exactly along the same solutions every wall's ratio lies between "
            f"{te[0][0]:.3f} and {te[-1][0]:.3f}. A stiff wall on the arm's own inertia "
            "answers the impact with a force transient about as short as the sample period, "
            "and the samples catch an arbitrary part of it (aliasing): the grid value, and "
            "with it the ratio, records where the samples fell, not how good the gains are."
        )
        for grid, exact, name in s.get("fine", []):
            text += (
                f" Sampled every 0.1 ms, {name.split(',')[0]} gives {grid:.3f} (exact {exact:.3f})."
            )
    elif te and not any(x[0] <= PAPER_RATIO for x in te):
        text += (
            f" The analytic twin's walls do not reach it either (exact ratio "
            f"{te[0][0]:.3f} to {te[-1][0]:.3f})."
        )
    return text


_AXIS_TITLES = {
    "baseline": "Our defaults",
    "geometry": "Geometry of Fig. 3 (one field at a time)",
    "contact": "MuJoCo contact",
    "feedforward": "Feedforward (the state Eq. 6 is evaluated at)",
    "t1 and force target": "t1 and the force target of Eq. 12",
    "timestep and integrator": "Timestep and integrator",
    "units": "Units of Eq. 12",
}


def _intro_section(
    records: list[dict], out: Path, command: str, seconds: float, bees_evals: int
) -> list[str]:
    """The title, how to reproduce the page, and the paper's signature it is measured against."""
    return [
        "# Reading study: can any reading of the paper reproduce its Table 2?",
        "",
        f"Reproduce with `{command}`. The per-reading wall times recorded add up to "
        f"{sum(r.get('seconds', 0.0) for r in records):.0f} s (on the shared 2-core machine); "
        f"this invocation took {seconds:.0f} s, reusing the readings already in "
        f"`{out}/readings.jsonl` (`--fresh` recomputes them all).",
        "",
        f"The paper's signature: f(optimum) / f(initial) = {F_OBJ_OPTIMUM:.4g} / "
        f"{F_OBJ_INITIAL:.5g} = **{PAPER_RATIO:.3f}** at its initial gains "
        f"({PAPER_INITIAL.k:g}, {PAPER_INITIAL.b:g}, {PAPER_INITIAL.i:g}) and optimum "
        f"({PAPER_OPTIMUM.k:.4g}, {PAPER_OPTIMUM.b:.4g}, {PAPER_OPTIMUM.i:.3g}). "
        "A ratio below 1 means the paper's optimum is better than its initial gains under that "
        "reading. `f(initial) / 11.096` compares the absolute value with Table 2. "
        f"Own optimum: a Bees run (Table 1's colony, {bees_evals} evaluations, seed 0) over the "
        "paper's box from (25, 3, 0) under that reading.",
        "",
    ]


def _summary_section(s: dict) -> list[str]:
    """The ratio ranges of ``summary`` and whether each family reaches the paper's ratio."""
    mj_min = s["mujoco"][0] if s["mujoco"] else None
    reached_mj = bool(mj_min and mj_min[0] <= PAPER_RATIO)
    tw_s, tw_e = s["twin_sampled"], s["twin_exact"]
    reached_ts = bool(tw_s and tw_s[0][0] <= PAPER_RATIO)
    reached_te = bool(tw_e and tw_e[0][0] <= PAPER_RATIO)
    return [
        "## Summary (computed)",
        "",
        f"- MuJoCo readings ({s['n_mujoco']}): ratio from {_range(s['mujoco'])}. "
        f"Reaches {PAPER_RATIO:.2f}: **{'yes' if reached_mj else 'no'}**.",
        f"- Analytic twin walls ({s['n_twin']}: MuJoCo's soft wall, two matched Kelvin-Voigt "
        "walls and a K x damping-ratio grid), Eq. 12 on the sample grid: "
        f"ratio from {_range(tw_s)}. Reaches {PAPER_RATIO:.2f}: "
        f"**{'yes' if reached_ts else 'no'}**.",
        f"- The same walls, Eq. 12 integrated exactly along the solution: ratio from "
        f"{_range(tw_e)}. Reaches {PAPER_RATIO:.2f}: **{'yes' if reached_te else 'no'}**.",
        f"- Readings with f(initial) within {NEAR_TABLE2:.0%} of {F_OBJ_INITIAL:.5g} "
        f"({len(s['near_table2'])}): ratio from {_range(s['near_table2'])}.",
        f"- Own optimum / f(initial) over the Bees readings: {_range(s['own'])}.",
        "",
    ]


def _conclusion_section(s: dict, figure_link: str, ranked: list[tuple[float, str]]) -> list[str]:
    """The verdict in words, then the ratio figure (``figure_link``) and its caption."""
    pair = (ranked[0][1], ranked[1][1])
    return [
        "## Conclusion (computed)",
        "",
        conclusion(s),
        "",
        f"![ratio over {pair[0]} and {pair[1]}]({figure_link})",
        "",
        "The figure's axes are the two joint-grid axes whose one-axis readings spread the ratio "
        "most (spread: "
        + ", ".join(f"{a} {v:.3f}" for v, a in ranked)
        + "); left panel: the other axes at our defaults; right panel: the lowest ratio over "
        "every other joint-grid axis and both t1 readings, with the ramp target (the flat "
        "target pulls every ratio to about 1, see below).",
        "",
    ]


def _one_axis_sections(by_axis: dict[str, list[dict]]) -> list[str]:
    """One table per one-axis family of readings (``_AXIS_TITLES``), in that order."""
    lines: list[str] = []
    for axis, title in _AXIS_TITLES.items():
        if axis in by_axis:
            lines += [f"## {title}", "", *_table(by_axis[axis], True), ""]
    return lines


def _joint_section(joint_records: list[dict]) -> list[str]:
    """The joint grid: its ten lowest ratios, then the ten lowest with the ramp target."""
    joint = sorted(joint_records, key=lambda r: _ratio(r["f_initial"], r["f_optimum"]) or math.inf)
    axes = "; ".join(
        f"{k} in {{{', '.join(f'{v:g}' for v in vals)}}}" for k, vals in JOINT_AXES.items()
    )
    return [
        "## Jointly: geometry x contact time constant x t1 x force target",
        "",
        f"{len(joint)} readings ({axes}; t1 detected or scheduled; target ramp or flat). "
        "The ten lowest ratios:",
        "",
        *_table(joint[:10], False),
        "",
        "The ten lowest with the force target following the ramp (a flat 50 N target adds "
        "the same large ramp error to both gain sets and pulls every ratio to 1):",
        "",
        *_table([r for r in joint if "target ramp" in r["name"]][:10], False),
        "",
    ]


def _twin_section(twin_records: list[dict]) -> list[str]:
    """The analytic twin's Kelvin-Voigt walls: Eq. 12 on the sample grid and exactly."""
    return [
        "## Analytic twin: Kelvin-Voigt walls",
        "",
        "`experiments.studies.analytic_twin` with fn = max(0, K p + C p') while the tip "
        "penetrates by p (the arm's own effective mass along the normal; damping ratio zeta = "
        "C / (2 sqrt(K m))). `grid`: Eq. 12 on the sample grid (1 ms, or 0.1 ms where the "
        "name says so), as MuJoCo's samples are scored; `exact`: the same integral "
        "integrated along the continuous solution.",
        "",
        *_twin_table(twin_records),
        "",
    ]


def _twin_bees_section(bees_records: list[dict]) -> list[str]:
    """The twin walls' own Bees optima, on the grid-sampled and the exact objective."""
    lines = [
        "### The twin walls' own optima",
        "",
        f"A Bees run ({TWIN_BEES_EVALS} evaluations, Table 1's colony, seed 0, from "
        "(25, 3, 0)) on each objective: the grid-sampled Eq. 12 and the exact integral.",
        "",
        "| wall | objective | own optimum (k, b, i) | its f | its f / f(initial) |",
        "|---|---|---|---|---|",
    ]
    for r in bees_records:
        for key, label, base in (
            ("own", "grid", "f_initial"),
            ("own_exact", "exact", "f_initial_exact"),
        ):
            if f"{key}_optimum" in r:
                k, b, i = r[f"{key}_optimum"]
                lines.append(
                    f"| {r['name'].removeprefix('twin bees ')} | {label} | "
                    f"({k:.3g}, {b:.3g}, {i:.3g}) | {_fmt(r[f'{key}_f'])} | "
                    f"{_fmt(_ratio(r[base], r[f'{key}_f']), '.3f')} |"
                )
    lines.append("")
    return lines


def _fidelity_section(fidelity_records: list[dict]) -> list[str]:
    """The twin with MuJoCo's soft wall against ``simulate``: f_obj, t1, tip and Fn gaps."""
    lines = [
        "## Fidelity: the twin with MuJoCo's soft wall against `simulate`",
        "",
        "`gravity` feedforward, our default scenario at two timesteps (the twin samples "
        "its continuous solution on the same grid). Slide: from 0.5 s after the ramp ends.",
        "",
        "| gains | dt | f_obj MuJoCo | f_obj twin | gap | t1 MuJoCo / twin [s] "
        "| max tip gap [mm] | max Fn gap [N] | max Fn gap on the slide [N] |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in fidelity_records:
        lines.append(
            f"| ({', '.join(f'{g:.4g}' for g in r['gains'])}) | {r['timestep'] * 1e3:g} ms "
            f"| {r['f_mujoco']:.4f} | {r['f_twin']:.4f} | {r['f_rel_gap'] * 100:.2f} % "
            f"| {_fmt(r['t1_mujoco'], '.5g')} / {_fmt(r['t1_twin'], '.5g')} "
            f"| {r['max_dx'] * 1e3:.3f} | {r['max_dfn']:.3f} | {r['max_dfn_slide']:.4f} |"
        )
    lines.append("")
    return lines


def markdown(records: list[dict], out: Path, command: str, seconds: float, bees_evals: int) -> str:
    """The published note, generated from the records alone (and ``out/ratio.png`` drawn).

    Each section is written by its own helper; the page joins them in this order: intro,
    summary, conclusion and figure, the one-axis tables, the joint grid, the analytic twin,
    MuJoCo's contact as a wall (``mapping_section``), the twin's own optima, fidelity.
    """
    s = summary(records)
    ranked = influential_axes(records)
    fig = figure(records, out / "ratio.png", (ranked[0][1], ranked[1][1]))
    by_axis: dict[str, list[dict]] = {}
    for r in records:
        by_axis.setdefault(r["axis"], []).append(r)
    lines = [
        *_intro_section(records, out, command, seconds, bees_evals),
        *_summary_section(s),
        *_conclusion_section(s, f"{out.name}/{fig}", ranked),
        *_one_axis_sections(by_axis),
    ]
    if "joint" in by_axis:
        lines += _joint_section(by_axis["joint"])
    if "twin" in by_axis:
        lines += _twin_section(by_axis["twin"])
    lines += mapping_section(Scenario())
    if "twin bees" in by_axis:
        lines += _twin_bees_section(by_axis["twin bees"])
    if "fidelity" in by_axis:
        lines += _fidelity_section(by_axis["fidelity"])
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--out", type=Path, default=DEFAULT_OUT, help="folder of the checkpoint and figure"
    )
    parser.add_argument(
        "--doc", type=Path, default=None, help="Markdown file (default: OUT/../reading_study.md)"
    )
    parser.add_argument("--quick", action="store_true", help="a few readings, for tests")
    parser.add_argument(
        "--bees-evals", type=int, default=None, help="Bees budget per reading (default 300)"
    )
    parser.add_argument("--seed", type=int, default=0, help="Bees seed (default 0)")
    parser.add_argument("--threads", type=int, default=None, help="worker threads (default all)")
    parser.add_argument("--fresh", action="store_true", help="ignore and replace the checkpoint")
    args = parser.parse_args(argv)
    bees_evals = args.bees_evals if args.bees_evals is not None else (40 if args.quick else 300)
    if bees_evals < 0:
        parser.error(f"--bees-evals {bees_evals} is invalid: at least 0")
    if args.threads is not None and args.threads < 1:
        parser.error(f"--threads {args.threads} is invalid: at least 1")
    doc = args.doc or args.out.parent / "reading_study.md"
    t0 = time.perf_counter()
    try:
        records = run_study(
            args.out,
            quick=args.quick,
            bees_evals=bees_evals,
            seed=args.seed,
            threads=args.threads,
            fresh=args.fresh,
        )
    except ValueError as exc:
        parser.error(str(exc))
    command = "python -m experiments.studies.reading_study" + (" --quick" if args.quick else "")
    if args.out != DEFAULT_OUT:
        command += f" --out {args.out}"
    text = markdown(records, args.out, command, time.perf_counter() - t0, bees_evals)
    write_atomic(doc, text + "\n")
    print(text)
    print(f"wrote {doc}")


if __name__ == "__main__":
    main()
