"""Env steps per second of ``Impedance2R-v0``: single, Sync/AsyncVectorEnv, native, physics limit.

    python benchmarks/env_speed.py [--task wide] [--seconds 2] [--repeats 2] [--pairs 5]
                                   [--sizes 1 16 64 256] [--async-max 64] [--json FILE]
    python benchmarks/env_speed.py --markdown docs/env_speed.json [--readme]

One run measures, side by side, env steps/s (vector steps x N) of

- the single env, ``gym.make("Impedance2R-v0", task=...)`` (Gymnasium's default wrappers
  included), and Gymnasium's ``Reacher-v5`` the same way;
- ``gym.make_vec(..., vectorization_mode="sync")`` (a SyncVectorEnv of N single envs) and
  ``"async"`` (an AsyncVectorEnv: one process per env) of both envs;
- the native vector env of Impedance2R-v0 (``vectorization_mode="vector_entry_point"``,
  ``envs.vector_env``: one ``mujoco.batch`` on all cores, the law an engine plugin);
- the physics limit of issue 30: the env's own model (the unwrapped single env's ``model`` of
  the task, its law's plugin inert: its plugin_state row zero, as ``envs.model.initial_state``
  leaves it) stepping the motor controls of N controlled episodes open loop through
  ``mujoco.rollout`` on ``default_threads()`` threads (one MjData each), nothing recorded;
  env steps/s = N x steps per episode / seconds / frame_skip. The episodes are
  ``envs.engine.run(scenario, task.law, params)`` with parameter vectors drawn uniformly from
  the task's box (seed 0; at every N the first N of one draw; a randomized task's all on the
  wall of seed 0), each held for a whole episode, where the timed env configs step random
  actions (in the default ``gains`` mode, new gains every env step). Before the rounds the
  replay is checked against those runs: every episode's sensordata (max |gap|) and steps in
  contact, episode 0's joint angles; beside it the record keeps the share of env steps in
  contact of the native env's timed run and of the replayed episodes (frames of frame_skip
  steps), so the two motions can be compared;

at each N of ``--sizes``, the Impedance2R-v0 configs on ``--task``, the vector envs stepped
with pre-sampled random actions (each autoresets). The timed runs are interleaved round by
round (each config is rebuilt, warmed up and timed for ``--seconds``; the best of
``--repeats`` is kept), so a busy machine slows all alike. The native env and the limit are
timed over whole episodes (at least one, at least ``--seconds``), so both step the approach
and the contact of every episode; the other configs over ``--seconds`` from a reset.
AsyncVectorEnv above ``--async-max`` envs is skipped: one Python process per env (~100 MB
each). Physics steps/s = env steps/s x frame_skip (Impedance2R 10, Reacher 2). The physics
floor is timed too: one ``mj_step`` of the env's model with its law running (best of
``--repeats``), and the env steps/s that the cores could reach doing nothing else.

The target (native >= 0.8 of the limit at N = 64) is judged on ``--pairs`` adjacent timings
of the two at N = 64 after the rounds, in alternating order: the median of the pairs' ratios.
On a shared machine the limit alone moves by 10-20 % between minutes, so the best of each
side, taken at different moments, is a noisier ratio than a pair timed back to back.

``--json`` writes the run's record; ``--markdown`` prints benchmarks/README.md's section of a
record and ``--readme`` writes it between the section's markers
(``tests/test_published_records.py`` checks that the README holds it).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import mujoco
import mujoco.rollout
import numpy as np

import envs  # registers Impedance2R-v0
from envs.vector_env import default_threads

sys.path.insert(0, str(Path(__file__).resolve().parent))
from readme_blocks import replace_block  # the sibling module

IMPEDANCE, REACHER = "Impedance2R-v0", "Reacher-v5"
FRAME_SKIP = {IMPEDANCE: 10, REACHER: 2}
#: The issue's target at N = 64: native env steps/s over the physics limit's.
LIMIT_TARGET, TARGET_N = 0.8, 64
#: Controlled episodes run and checked at a time (bounds the memory of their records).
CHUNK = 32
LABELS = {"limit": "physics limit"}  # a kind's name in the printed table
ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "benchmarks" / "README.md"
BEGIN, END = "<!-- env-speed:begin -->", "<!-- env-speed:end -->"

Config = tuple[str, str, int]  # (env id, kind, N)


def build(env_id: str, kind: str, n: int, task: str) -> gym.Env | gym.vector.VectorEnv:
    """The env (or vector env) of one configuration."""
    kwargs = {"task": task} if env_id == IMPEDANCE else {}
    if kind == "single":
        return gym.make(env_id, **kwargs)
    mode = {"sync": "sync", "async": "async", "native": "vector_entry_point"}[kind]
    return gym.make_vec(env_id, num_envs=n, vectorization_mode=mode, **kwargs)


def time_config(
    env_id: str, kind: str, n: int, seconds: float, task: str, episode: int
) -> tuple[float, float | None]:
    """Env steps/s of one configuration over about ``seconds`` of stepping, and for the native
    env the share of its env steps in contact (``info["in_contact"]``).

    The native env is timed over whole episodes (``episode`` env steps each, at least one), as
    the physics limit replays them: from a reset, in chunks of ``episode + 1`` calls (the last
    one autoresets every env), counting only the env steps that step physics. The others keep
    this benchmark's older way, ``--seconds`` of calls from a reset (for the vector envs over
    N = 16 that is the start of an episode only, before contact).
    """
    env = build(env_id, kind, n, task)
    try:
        env.action_space.seed(0)
        actions = [env.action_space.sample() for _ in range(64)]
        env.reset(seed=0)
        native = kind == "native"
        per_call = 1 if kind == "single" else n
        stepped = touched = 0
        ended = np.zeros(n, bool)  # native: the envs that autoreset on the next call

        def run(calls: int) -> None:
            nonlocal stepped, touched, ended
            for k in range(calls):
                out = env.step(actions[k % len(actions)])
                if kind == "single" and (out[2] or out[3]):
                    env.reset()
                elif native:
                    stepped += n - int(np.count_nonzero(ended))
                    touched += int(np.count_nonzero(out[4]["in_contact"]))
                    ended = out[2] | out[3]

        run(5)  # warm up (first calls build buffers, start workers)
        if native:
            env.reset(seed=0)  # the timed run starts an episode
            ended[:] = False
        stepped = touched = calls = 0
        chunk = episode + 1 if native else max(1, 2048 // per_call)
        start = time.perf_counter()
        while True:
            run(chunk)
            calls += chunk
            elapsed = time.perf_counter() - start
            if elapsed >= seconds:
                if native:
                    return stepped / elapsed, touched / stepped
                return calls * per_call / elapsed, None
    finally:
        env.close()


@dataclass
class Motion:
    """The physics limit's input: N controlled episodes' motor controls on the env's model."""

    model: mujoco.MjModel
    state0: np.ndarray  # (nstate,) mjSTATE_FULLPHYSICS at the start, the law's row zero
    ctrl: np.ndarray  # (N, steps, nu): the controls each controlled episode applied
    frame_skip: int
    check: dict  # the replay against the controlled runs (the record's "limit")


def _pool(threads: int) -> mujoco.rollout.Rollout:
    return mujoco.rollout.Rollout(nthread=threads if threads > 1 else 0)


def limit_motion(task_name: str, n_max: int, threads: int, seed: int = 0) -> Motion:
    """Runs ``n_max`` controlled episodes of the task and checks their open-loop replay."""
    from envs import get_task
    from envs.engine import run
    from envs.model import initial_state, sensor_slice

    single = gym.make(IMPEDANCE, task=task_name)
    env = single.unwrapped
    env.reset(seed=0)  # a randomized task: the wall of seed 0
    model, scenario, frame_skip = env.model, env.scenario, int(env.frame_skip)
    single.close()
    task = get_task(task_name)
    lo, hi = np.array(task.bounds, dtype=float).T
    params = np.random.default_rng(seed).uniform(lo, hi, size=(n_max, lo.size))
    noise_seed = task.noise_seeds[0] if task.noise_seeds else 0
    data = mujoco.MjData(model)
    initial_state(model, scenario, data)  # the law's row all zero: the plugin is inert
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state0 = np.empty(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, data, state0, spec)
    nstep, col = scenario.n_steps, sensor_slice(model, "wall_contact").start
    motion = Motion(model, state0, np.empty((n_max, nstep, model.nu)), frame_skip, {})
    contact = {"controlled": np.empty(n_max, np.int64), "replay": np.empty(n_max, np.int64)}
    frames = np.empty(n_max)  # share of each replayed episode's frames in contact
    sd_gap, qpos_gap = 0.0, math.nan
    datas = [mujoco.MjData(model) for _ in range(threads)]
    with _pool(threads) as pool:
        for a in range(0, n_max, CHUNK):
            b = min(a + CHUNK, n_max)
            ran = run(scenario, task.law, params[a:b], seed=noise_seed, threads=threads)
            motion.ctrl[a:b] = ran.ctrl
            sd = np.empty_like(ran.sensordata)
            state0_ab = np.ascontiguousarray(np.broadcast_to(state0, (b - a, state0.size)))
            pool.rollout(
                [model] * (b - a), datas, state0_ab, np.ascontiguousarray(ran.ctrl),
                skip_checks=True, nstep=nstep, sensordata=sd,
            )  # fmt: skip
            sd_gap = max(sd_gap, float(np.max(np.abs(sd - ran.sensordata))))
            contact["controlled"][a:b] = np.sum(ran.sensordata[:, :, col] > 0, axis=1)
            touching = sd[:, :, col] > 0
            contact["replay"][a:b] = np.sum(touching, axis=1)
            whole = nstep // frame_skip * frame_skip
            framed = touching[:, :whole].reshape(b - a, -1, frame_skip).any(axis=2)
            frames[a:b] = framed.mean(axis=1)
            if a == 0:  # episode 0's joint angles, from the replay's full state
                state, _ = mujoco.rollout.rollout(model, data, state0[None], ran.ctrl[:1])
                qpos = state[0][:, 1 : 1 + model.nq]  # mjSTATE_FULLPHYSICS: time, then qpos
                qpos_gap = float(np.max(np.abs(qpos - ran.qpos_after[0])))
    motion.check = {
        "source": "envs.engine.run",
        "law": task.law.name,
        "params": f"uniform in the task's box, numpy default_rng({seed}), the first N at each N",
        "episodes": n_max,
        "steps": nstep,
        "frame_skip": frame_skip,
        "threads": threads,
        "replay_max_sensordata_gap": sd_gap,
        "replay_max_qpos_gap": qpos_gap,
        "episodes_with_other_contact": int(np.sum(contact["controlled"] != contact["replay"])),
        "_contact": contact,
        "_frames": frames,
    }
    return motion


def time_limit(motion: Motion, n: int, seconds: float, threads: int) -> float:
    """The physics limit in env steps/s: whole replays of the first ``n`` episodes, repeated
    for about ``seconds`` (at least one), nothing recorded."""
    nstep = motion.ctrl.shape[1]
    models = [motion.model] * n
    datas = [mujoco.MjData(motion.model) for _ in range(threads)]
    state0 = np.ascontiguousarray(np.broadcast_to(motion.state0, (n, motion.state0.size)))
    control = np.ascontiguousarray(motion.ctrl[:n])
    warm = np.ascontiguousarray(control[:, :20])
    with _pool(threads) as pool:
        pool.rollout(models, datas, state0, warm, skip_checks=True, nstep=warm.shape[1])
        replays, start = 0, time.perf_counter()
        while True:
            pool.rollout(models, datas, state0, control, skip_checks=True, nstep=nstep)
            replays += 1
            elapsed = time.perf_counter() - start
            if elapsed >= seconds:
                return n * nstep * replays / elapsed / motion.frame_skip


def physics_step_seconds(repeats: int, task: str, nstep: int = 20000) -> float:
    """The best time of one ``mj_step`` of the env's model with its law (the physics floor)."""
    env = gym.make(IMPEDANCE, task=task).unwrapped
    env.reset(seed=0)
    best = math.inf
    for _ in range(repeats):
        start = time.perf_counter()
        mujoco.mj_step(env.model, env.data, nstep=nstep)
        best = min(best, (time.perf_counter() - start) / nstep)
        env.reset(seed=0)
    env.close()
    return best


def configs(sizes: list[int], async_max: int) -> list[Config]:
    out = [(IMPEDANCE, "single", 1), (REACHER, "single", 1)]
    for n in sizes:
        out += [(IMPEDANCE, "native", n), (IMPEDANCE, "limit", n)]
        for env_id in (IMPEDANCE, REACHER):
            out.append((env_id, "sync", n))
            if n <= async_max:
                out.append((env_id, "async", n))
    return out


def measure(args: argparse.Namespace, command: str) -> dict:
    """The interleaved rounds; the run's record."""
    threads = default_threads()
    sizes = sorted(set(args.sizes))
    motion = limit_motion(args.task, max(sizes), threads)
    episode = motion.ctrl.shape[1] // motion.frame_skip  # env steps per episode
    todo = configs(sizes, args.async_max)
    best: dict[Config, float] = dict.fromkeys(todo, 0.0)
    shares: dict[int, float] = {}
    for _ in range(args.repeats):  # round by round, so that load changes hit every config
        for config in todo:
            env_id, kind, n = config
            if kind == "limit":
                rate, share = time_limit(motion, n, args.seconds, threads), None
            else:
                rate, share = time_config(env_id, kind, n, args.seconds, args.task, episode)
            if rate > best[config]:
                best[config] = rate
                if share is not None:
                    shares[n] = share
    pairs = []  # adjacent (limit, native) timings at TARGET_N: a ratio per pair
    if TARGET_N in sizes:
        for k in range(args.pairs):  # the order alternates, so a drift hits both sides alike
            timed = {}
            for kind in ("limit", "native") if k % 2 == 0 else ("native", "limit"):
                if kind == "limit":
                    timed[kind] = time_limit(motion, TARGET_N, args.seconds, threads)
                else:
                    timed[kind] = time_config(
                        IMPEDANCE, kind, TARGET_N, args.seconds, args.task, episode
                    )[0]
            pairs.append({**timed, "ratio": timed["native"] / timed["limit"]})
    t_step = physics_step_seconds(args.repeats, args.task)

    rows = [
        {
            "env": env_id,
            "kind": kind,
            "num_envs": n,
            "env_steps_per_s": rate,
            "physics_steps_per_s": rate * FRAME_SKIP[env_id],
        }
        for (env_id, kind, n), rate in best.items()
    ]
    rows.sort(key=lambda r: (r["env"] != IMPEDANCE, r["num_envs"], r["kind"]))
    single = best[(IMPEDANCE, "single", 1)]
    ratios: dict[str, float] = {}
    for n in sizes:
        native = best[(IMPEDANCE, "native", n)]
        ratios[f"native_over_single_N{n}"] = native / single
        if (IMPEDANCE, "async", n) in best:
            ratios[f"native_over_async_N{n}"] = native / best[(IMPEDANCE, "async", n)]
        ratios[f"native_over_sync_N{n}"] = native / best[(IMPEDANCE, "sync", n)]
        ratios[f"native_over_limit_N{n}"] = native / best[(IMPEDANCE, "limit", n)]
    cores = default_threads()
    ratios["physics_ceiling_over_single"] = cores / (FRAME_SKIP[IMPEDANCE] * t_step) / single

    check = dict(motion.check)
    contact, frames = check.pop("_contact"), check.pop("_frames")
    check["by_size"] = {
        str(n): {
            "steps_in_contact": {k: int(v[:n].sum()) for k, v in contact.items()},
            "replay_frames_in_contact_share": float(frames[:n].mean()),
            "native_env_steps_in_contact_share": shares[n],
        }
        for n in sizes
    }
    load = os.getloadavg()[0]
    return {
        "command": command,
        "header": (
            f"python {platform.python_version()}, gymnasium {gym.__version__}, "
            f"mujoco {mujoco.__version__}, numpy {np.__version__}, {platform.machine()}, "
            f"{cores} cores (load average {load:.1f} at the end), task {args.task}"
        ),
        "load_average": round(load, 2),
        "task": args.task,
        "cores": cores,
        "seconds": args.seconds,
        "repeats": args.repeats,
        "sizes": sizes,
        "physics_step_us": t_step * 1e6,
        "rows": rows,
        "pairs": pairs,
        "ratios": ratios,
        "limit": check,
    }


def _met(ok: bool) -> str:
    return "met" if ok else "MISSED"


def printed(record: dict) -> str:
    """The run's printout, from its record."""
    ratios, limit = record["ratios"], record["limit"]
    lines = [
        record["header"],
        f"{'env':16s} {'vectorization':14s} {'N':>4s} {'env steps/s':>12s} "
        f"{'physics steps/s':>16s}",
    ]
    for r in record["rows"]:
        kind = LABELS.get(r["kind"], r["kind"])
        lines.append(
            f"{r['env']:16s} {kind:14s} {r['num_envs']:4d} {r['env_steps_per_s']:12,.0f} "
            f"{r['physics_steps_per_s']:16,.0f}"
        )
    for n in record["sizes"]:
        line = f"N={n}: native / single = {ratios[f'native_over_single_N{n}']:.1f}x"
        if f"native_over_async_N{n}" in ratios:
            line += f", native / async = {ratios[f'native_over_async_N{n}']:.1f}x"
        lines.append(line + f", native / sync = {ratios[f'native_over_sync_N{n}']:.1f}x")
    cores, t_step = record["cores"], record["physics_step_us"]
    ceiling = cores / (FRAME_SKIP[IMPEDANCE] * t_step * 1e-6)
    lines.append(
        f"physics alone: one mj_step {t_step:.2f} us, so at most {ceiling:,.0f} env steps/s "
        f"on {cores} cores with no Python at all = "
        f"{ratios['physics_ceiling_over_single']:.1f}x the single env"
    )
    lines.append(
        f"physics limit: {limit['episodes']} controlled episodes of {record['task']} "
        f"({limit['law']}, {limit['params']}), {limit['steps']} steps each, replayed open loop "
        f"by mujoco.rollout on {limit['threads']} threads"
    )
    lines.append(
        f"replay vs controlled: max |sensordata gap| {limit['replay_max_sensordata_gap']:.3g} "
        f"(every episode), max |qpos gap| {limit['replay_max_qpos_gap']:.3g} rad (episode 0), "
        f"steps in contact differ in {limit['episodes_with_other_contact']} of "
        f"{limit['episodes']} episodes"
    )
    for n in record["sizes"]:
        s = limit["by_size"][str(n)]
        c = s["steps_in_contact"]
        lines.append(
            f"N={n}: steps in contact replay/controlled {c['replay']}/{c['controlled']}; "
            f"env steps in contact: native {100 * s['native_env_steps_in_contact_share']:.1f} %, "
            f"replay {100 * s['replay_frames_in_contact_share']:.1f} %"
        )
    for n in record["sizes"]:
        ratio = ratios[f"native_over_limit_N{n}"]
        line = f"N={n}: native / physics limit = {ratio:.2f}"
        if n == TARGET_N:
            line += f" (target >= {LIMIT_TARGET:.2f} {_met(ratio >= LIMIT_TARGET)})"
        lines.append(line)
    paired = _paired(record)
    if paired is not None:
        ratios_ = [p["ratio"] for p in record["pairs"]]
        lines.append(
            f"N={TARGET_N}, {len(ratios_)} adjacent (limit, native) pairs: native / physics limit "
            f"median {paired:.2f} (range {min(ratios_):.2f}-{max(ratios_):.2f}; "
            f"target >= {LIMIT_TARGET:.2f} {_met(paired >= LIMIT_TARGET)})"
        )
    if TARGET_N in record["sizes"]:
        single, ceiling = ratios[f"native_over_single_N{TARGET_N}"], _ceiling(record)
        lines.append(
            f"targets at N={TARGET_N}: "
            f">= 5x async {_met(ratios.get(f'native_over_async_N{TARGET_N}', 0.0) >= 5)}, "
            f">= {LIMIT_TARGET:.2f} of the physics limit "
            f"{_met(_target_ratio(record) >= LIMIT_TARGET)}; native / single {single:.1f}x "
            + (
                f"(an older >= 10x single is out of reach on these cores: physics alone allows "
                f"{ceiling:.1f}x the single env)"
                if ceiling < 10
                else f"(>= 10x single {_met(single >= 10)})"
            )
        )
    return "\n".join(lines)


def _ceiling(record: dict) -> float:
    """How many single envs' env steps/s the cores could step with no Python at all."""
    return record["ratios"]["physics_ceiling_over_single"]


def _paired(record: dict) -> float | None:
    """The median of the adjacent pairs' ratios at TARGET_N (None: the record has none)."""
    pairs = record.get("pairs") or []
    return float(np.median([p["ratio"] for p in pairs])) if pairs else None


def _target_ratio(record: dict) -> float:
    """The ratio the target is judged on: the paired median, else best over best."""
    paired = _paired(record)
    return record["ratios"][f"native_over_limit_N{TARGET_N}"] if paired is None else paired


def _rate(record: dict, kind: str, n: int) -> float:
    return next(
        r["env_steps_per_s"]
        for r in record["rows"]
        if (r["env"], r["kind"], r["num_envs"]) == (IMPEDANCE, kind, n)
    )


def verdict(record: dict) -> str:
    """The sentences on the physics limit, every number computed from the record."""
    ratios, limit, sizes = record["ratios"], record["limit"], record["sizes"]
    by_n = {n: ratios[f"native_over_limit_N{n}"] for n in sizes}
    text = ""
    if TARGET_N in sizes:
        r, paired = by_n[TARGET_N], _paired(record)
        text += (
            f"At N = {TARGET_N} the native env's best run steps "
            f"{_rate(record, 'native', TARGET_N):,.0f} env steps/s against the physics limit's "
            f"best, {_rate(record, 'limit', TARGET_N):,.0f}: {r:.2f} of the limit. "
        )
        if paired is not None:
            n_pairs = len(record["pairs"])
            text += (
                f"Timed in {n_pairs} adjacent pairs, so that both sides of a ratio meet the "
                f"same load, the ratio's median is {paired:.2f}. "
            )
        target = _target_ratio(record)
        text += (
            f"Target {LIMIT_TARGET:.2f} {'met' if target >= LIMIT_TARGET else 'missed'} "
            f"({target:.2f}). "
        )
    low, high = min(by_n, key=by_n.get), max(by_n, key=by_n.get)
    if len(sizes) > 1:
        text += (
            f"Over N = {', '.join(map(str, sizes))} the ratio runs from {by_n[low]:.2f} "
            f"(N = {low}) to {by_n[high]:.2f} (N = {high}). "
        )
    same = limit["replay_max_sensordata_gap"] == 0 and limit["replay_max_qpos_gap"] == 0
    follows = (
        "bit for bit (every sensor of every episode, episode 0's joint angles)"
        if same
        else f"to {limit['replay_max_sensordata_gap']:.3g} in the sensors and "
        f"{limit['replay_max_qpos_gap']:.3g} rad in episode 0's joint angles"
    )
    other = limit["episodes_with_other_contact"]
    text += (
        f"The limit's replay follows the {limit['episodes']} controlled episodes {follows}, "
        + (
            "in contact for the same steps of every episode. "
            if other == 0
            else f"with other steps in contact in {other} episodes. "
        )
    )
    native = [limit["by_size"][str(n)]["native_env_steps_in_contact_share"] for n in sizes]
    replay = [limit["by_size"][str(n)]["replay_frames_in_contact_share"] for n in sizes]
    text += (
        "Those episodes hold their parameters for a whole episode, where the timed native env "
        f"steps random actions: the replay is in contact in {_pct(replay)} of its env steps, "
        f"the native env's timed runs in {_pct(native)} of theirs."
    )
    return text


def _pct(shares: list[float]) -> str:
    lo, hi = 100 * min(shares), 100 * max(shares)
    return f"{lo:.1f} %" if f"{lo:.1f}" == f"{hi:.1f}" else f"{lo:.1f}-{hi:.1f} %"


def markdown(record: dict) -> str:
    """benchmarks/README.md's generated part of the section: command, printout, verdict."""
    return "\n".join(
        [
            f"Command ({record['cores']}-core machine, load average {record['load_average']:g} "
            "at the end; "
            f"{record['repeats']} round{'s' if record['repeats'] != 1 else ''}, each config "
            f"timed for at least {record['seconds']:g} s per round, the native env and the "
            f"limit in whole episodes, the best of each kept; task `{record['task']}`):",
            "",
            "```",
            record["command"],
            "```",
            "",
            "```",
            printed(record),
            "```",
            "",
            verdict(record),
        ]
    )


def with_section(readme: str, record: dict) -> str:
    """``readme`` with its generated block replaced by ``markdown(record)``."""
    return replace_block(readme, BEGIN, END, markdown(record))


def main(argv: list[str] | None = None) -> int:
    """Runs the comparison and prints it (``--json``: writes its record), or with
    ``--markdown`` prints (``--readme``: writes) a record's README section."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--task", default="wide", choices=envs.TASKS, help="Impedance2R-v0's task")
    p.add_argument("--seconds", type=float, default=2.0, help="length of one timed run [s]")
    p.add_argument("--repeats", type=int, default=2, help="timed runs per config (best kept)")
    p.add_argument("--sizes", type=int, nargs="+", default=[1, 16, 64, 256], help="values of N")
    p.add_argument(
        "--pairs", type=int, default=5, help=f"adjacent (limit, native) timings at N={TARGET_N}"
    )
    p.add_argument("--async-max", type=int, default=64, help="largest N for AsyncVectorEnv")
    p.add_argument("--json", type=Path, default=None, help="write the results here")
    p.add_argument("--markdown", type=Path, default=None, help="print a record's README section")
    p.add_argument("--readme", action="store_true", help="with --markdown: write it there")
    args = p.parse_args(argv)
    if args.markdown is not None:
        record = json.loads(args.markdown.read_text())
        if args.readme:
            README.write_text(with_section(README.read_text(), record))
            print(f"wrote {README}")
        else:
            print(markdown(record))
        return 0
    if not args.seconds > 0 or args.repeats < 1 or min(args.sizes) < 1 or args.pairs < 0:
        p.error("--seconds must be > 0, --repeats >= 1, --pairs >= 0 and every size >= 1")
    command = "python benchmarks/env_speed.py " + " ".join(sys.argv[1:] if argv is None else argv)
    record = measure(args, command.strip())
    print(printed(record))
    print(verdict(record))
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(record, indent=1) + "\n")
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
