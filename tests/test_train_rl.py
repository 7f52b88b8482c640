"""experiments.rl.train and .evaluation: SB3 on Impedance2R-v0 (needs the `rl` extra)."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

import envs
from controllers.paper import PAPER_OPTIMUM
from envs.impedance2r_env import ACTION_MODES, gains_to_action
from experiments.rl import train as train_rl
from experiments.rl.evaluation import constant_policy, run_episodes, summary
from tests.fs_helpers import BAD_OUT_CASES, bad_out, sigint_as_a_terminal_sends_it

pytestmark = pytest.mark.slow  # SB3 and torch: training runs

# Small enough that a run takes seconds: gradient steps start after 100 env steps.
FAST_SAC = """
default:
  policy: MlpPolicy
  normalize: {norm_obs: true, norm_reward: true}
  env_kwargs: {objective_window: episode}
  learning_starts: 100
  batch_size: 32
  buffer_size: 2000
  policy_kwargs: {net_arch: [16, 16]}
"""
FAST_PPO = """
default:
  policy: MlpPolicy
  normalize: true
  env_kwargs: {objective_window: episode}
  n_steps: 128
  batch_size: 64
  n_epochs: 2
  policy_kwargs: {net_arch: [16, 16]}
"""


def _args(tmp_path, algo="sac", steps=300, resume=False, mode="gains", task="paper", **extra):
    hp = tmp_path / f"{algo}.yml"
    hp.write_text(FAST_SAC if algo == "sac" else FAST_PPO)
    argv = [
        "--task", task, "--action-mode", mode, "--algo", algo, "--timesteps", str(steps),
        "--seed", "3", "--out", str(tmp_path / "run"), "--eval-freq", "1000",
        "--eval-episodes", "1", "--hyperparams", str(hp), "--no-progress",
    ]  # fmt: skip
    if resume:
        argv.append("--resume")
    for k, v in extra.items():
        argv += [f"--{k.replace('_', '-')}", str(v)]
    return train_rl.build_parser().parse_args(argv)


def _trained(tmp_path, **kw):
    run = train_rl.Run(_args(tmp_path, **kw))
    run.setup()
    final = run.train()
    return run, final


def test_sac_trains_saves_and_loads_with_equal_deterministic_evaluation(tmp_path):
    run, final = _trained(tmp_path, algo="sac", steps=300)
    assert final["timesteps"] == 300
    assert run.model._n_updates > 0  # gradient steps were taken (learning_starts = 100)
    ckpt = tmp_path / "run" / "checkpoint"
    assert {p.name for p in ckpt.iterdir()} == {"LATEST", "step-000000000300"}  # one kept
    assert {p.name for p in (ckpt / "step-000000000300").iterdir()} == {
        "model.zip",
        "replay_buffer.pkl",
        "vecnormalize.pkl",
        "state.pkl",  # RNG, env episodes, Monitor state, history and counters
    }
    before = run.evaluate().returns
    assert np.all(np.isfinite(before))
    np.testing.assert_allclose(before, final["returns"])

    loaded = train_rl.Run(_args(tmp_path, algo="sac", steps=300, resume=True))
    loaded.setup()
    assert loaded.model.num_timesteps == 300
    assert loaded.model.replay_buffer.size() == run.model.replay_buffer.size()
    np.testing.assert_array_equal(loaded.venv.obs_rms.mean, run.venv.obs_rms.mean)
    np.testing.assert_array_equal(loaded.evaluate().returns, before)


def test_resume_continues_the_timestep_count_and_keeps_the_configuration(tmp_path):
    _trained(tmp_path, algo="ppo", steps=256)
    other = train_rl.Run(_args(tmp_path, algo="ppo", steps=512, resume=True, mode="offset"))
    with pytest.raises(ValueError, match="--action-mode"):
        other.setup()
    _, final = _trained(tmp_path, algo="ppo", steps=512, resume=True)
    assert final["timesteps"] == 512
    assert final["trained_steps"] == 512  # 256 before the resume, 256 after
    hist = np.load(tmp_path / "run" / "evaluations.npz")
    t = hist["timesteps"].tolist()
    assert t == [0, 256, 512]
    assert hist["results"].shape == (3, 1)
    assert len((tmp_path / "run" / "evaluations.csv").read_text().splitlines()) == 4
    saved = json.loads((tmp_path / "run" / "final.json").read_text())
    assert saved["env_steps_per_s"] > 0 and saved["wall_s"] >= saved["train_wall_s"] > 0
    assert saved["hyperparams"]["n_steps"] == 128
    assert len(saved["returns"]) == 1 and saved["touched"] == [True]


@pytest.mark.parametrize(
    ("flag", "value", "says"),
    [
        ("--action-mode", "force", "--action-mode"),
        ("--algo", "dqn", "--algo"),
        ("--timesteps", "0", "--timesteps"),
        ("--eval-episodes", "x", "--eval-episodes"),
        ("--task", "nope", "choose one of: " + ", ".join(envs.TASKS)),
        ("--task", "paper@admittance", "a law with a box for 'paper' tasks"),
        ("--task", "wide@nolaw", "unknown controller 'nolaw'"),
    ],
)
def test_bad_flag_exits_2_and_names_it(tmp_path, capsys, flag, value, says):
    argv = {
        "--task": "paper",
        "--action-mode": "gains",
        "--algo": "sac",
        "--timesteps": "10",
        "--out": str(tmp_path),
    }
    argv[flag] = value
    with pytest.raises(SystemExit) as exc:
        train_rl.main([x for kv in argv.items() for x in kv])
    assert exc.value.code == 2
    assert says in capsys.readouterr().err


def test_a_task_with_another_law_trains_on_that_law_s_gains(tmp_path):
    """``--task TASK@LAW``, as the env takes it (it was refused as an unknown task)."""
    args = _args(tmp_path, algo="sac", steps=200, task="wide@force_impedance")
    run = train_rl.Run(args)
    run.setup()
    law = envs.get_task("wide@force_impedance").law
    assert run.venv.action_space.shape == (law.dim,) and law.name == "force_impedance"
    final = run.train()
    assert final["task"] == "wide@force_impedance" and final["timesteps"] == 200
    assert np.all(np.isfinite(final["returns"]))


def test_hyperparams_merge_default_mode_and_task_entries(tmp_path):
    hp = tmp_path / "h.yml"
    hp.write_text(
        "default: {gamma: 0.9, env_kwargs: {objective_window: episode, max_torque: 5.0}}\n"
        "torque: {gamma: 0.95}\n"
        "paper-torque: {env_kwargs: {max_torque: 7.0}}\n"
    )
    out = train_rl.load_hyperparams("sac", "paper", "torque", hp)
    assert out == {"gamma": 0.95, "env_kwargs": {"objective_window": "episode", "max_torque": 7.0}}
    assert train_rl.load_hyperparams("sac", "paper", "gains", hp)["gamma"] == 0.9
    for algo in train_rl.ALGOS:  # the committed files train on the loophole-free window
        for mode in ACTION_MODES:
            hp = train_rl.load_hyperparams(algo, "paper", mode)
            assert hp["env_kwargs"]["objective_window"] == "episode"


def test_constant_gains_policy_scores_exactly_minus_f_obj():
    kwargs = train_rl.env_kwargs_for("paper", "test", "gains", objective_window="contact")
    action = gains_to_action(PAPER_OPTIMUM)
    scores = run_episodes(train_rl.env_factory(kwargs), constant_policy(action), [0, 1])
    f = envs.evaluate(PAPER_OPTIMUM.as_array()[None], envs.get_task("paper").scenario)[0]
    np.testing.assert_allclose(scores.returns, [-f, -f], rtol=1e-9)
    assert scores.touched.all() and not scores.diverged.any()
    t1 = envs.simulate(PAPER_OPTIMUM, envs.get_task("paper").scenario).t1
    assert abs(scores.t1[0] - t1) <= 0.01  # first contact within the same env step (10 ms)


def test_never_touching_the_wall_is_scored_minus_inf_not_zero():
    """The loophole: with the paper's window the env pays 0 (the best return) to an agent that
    stays off the wall; the score (and the episode window used for training) do not."""
    zero = constant_policy(np.zeros(2))  # torque mode: gravity feedforward only, arm stays at A
    for window, expect_env_return_zero in (("contact", True), ("episode", False)):
        kwargs = train_rl.env_kwargs_for("paper", "test", "torque", objective_window=window)
        env = train_rl.env_factory(kwargs)()
        env.reset(seed=0)
        total, done = 0.0, False
        while not done:
            _, r, term, trunc, _ = env.step(np.zeros(2))
            total += r
            done = term or trunc
        assert (total == 0.0) is expect_env_return_zero
        scores = run_episodes(train_rl.env_factory(kwargs), zero, [0])
        assert not scores.touched[0] and scores.returns[0] == -np.inf
    assert summary(np.array([-np.inf, -2.0, -4.0])) == (-3.0, 1.0, 1)


def test_env_passes_sb3_check_env_in_every_mode():
    from stable_baselines3.common.env_checker import check_env

    for mode in ACTION_MODES:
        env = gym.make(envs.ENV_ID, action_mode=mode)
        check_env(env, warn=False)
        env.close()


@pytest.mark.parametrize("vec", ["dummy", "subproc"])
def test_env_in_sb3_vec_envs_returns_minus_f_obj(vec):
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    cls = DummyVecEnv if vec == "dummy" else SubprocVecEnv
    # "envs:Impedance2R-v0" imports envs (and so registers the id) in SubprocVecEnv's workers
    venv = make_vec_env(f"envs:{envs.ENV_ID}", n_envs=2, seed=0, vec_env_cls=cls)
    venv.reset()
    action = np.tile(gains_to_action(PAPER_OPTIMUM), (2, 1))
    total, steps = np.zeros(2), 0
    while True:
        _, r, done, infos = venv.step(action)
        total += r
        steps += 1
        if done.all():
            break
    venv.close()
    f = envs.evaluate(PAPER_OPTIMUM.as_array()[None], envs.get_task("paper").scenario)[0]
    assert steps == 1200
    np.testing.assert_allclose(total, [-f, -f], rtol=1e-6)  # VecEnv rewards are float32
    assert all(info["TimeLimit.truncated"] for info in infos)


def test_randomized_task_trains_on_its_train_split_and_is_scored_on_its_test_split():
    train = train_rl.env_kwargs_for("randomized", "train", "gains")
    test = train_rl.env_kwargs_for("randomized", "test", "gains")
    assert (train["task"], train["split"], test["split"]) == ("randomized", "train", "test")
    walls = {
        split: train_rl.env_factory(kw)().unwrapped
        for split, kw in (("train", train), ("test", test))
    }
    for env in walls.values():
        env.reset(seed=train_rl.EVAL_SEED_BASE)
    assert walls["train"].scenario != walls["test"].scenario  # other stream, other wall


def test_fixed_gains_baseline_equals_evaluate_on_the_same_episode():
    """experiments.rl.baselines scores fixed gains in an offset env with zero offset: the same
    number ``envs.evaluate`` gives for that episode's wall and noise seed."""
    from experiments.rl.baselines import fixed_gains_scores

    task = envs.get_task("realistic")
    (got,) = fixed_gains_scores("realistic", PAPER_OPTIMUM, 1).returns
    seed = train_rl.EVAL_SEED_BASE
    f = envs.evaluate(
        PAPER_OPTIMUM.as_array()[None],
        task.scenario_for(seed, "test"),
        feedforward=task.feedforward,
        seed=seed,
    )[0]
    np.testing.assert_allclose(got, -f, rtol=1e-9)


def test_episodes_identical_only_where_no_seed_changes_the_episode():
    """Run.evaluate plays one episode for tasks where the seed changes nothing: check both."""
    action = constant_policy(gains_to_action(PAPER_OPTIMUM, envs.get_task("realistic").bounds))
    for task, same in (("paper", True), ("realistic", False)):
        kwargs = train_rl.env_kwargs_for(task, "test", "gains", objective_window="contact")
        assert train_rl.episodes_identical(task, kwargs) is same
        r = run_episodes(train_rl.env_factory(kwargs), action, [7, 8]).returns
        assert bool(r[0] == r[1]) is same
    assert not train_rl.episodes_identical("paper", {"reset_noise_scale": 0.01})
    assert not train_rl.episodes_identical("randomized", {})


# ---------------------------------------------------------------------------- kill and resume

# Episodes of 60 steps (a 0.6 s scenario) so that runs cross episode ends, Monitor rows and
# mid-episode checkpoints within a few hundred steps.
SHORT_EPISODES = """
  env_kwargs:
    objective_window: episode
    max_episode_steps: 60
    scenario: {t_contact: 0.3, t_push: 0.1, t_slide: 0.2}
"""
KILL_HP = {
    "ppo": "default:\n  policy: MlpPolicy\n  normalize: {norm_obs: true, norm_reward: true}\n"
    "  n_steps: 64\n  batch_size: 32\n  n_epochs: 2\n  policy_kwargs: {net_arch: [16, 16]}\n"
    + SHORT_EPISODES,
    "sac": "default:\n  policy: MlpPolicy\n  normalize: {norm_obs: true, norm_reward: true}\n"
    "  learning_starts: 50\n  batch_size: 32\n  buffer_size: 1000\n"
    "  policy_kwargs: {net_arch: [16, 16]}\n" + SHORT_EPISODES,
}
KILL_STEPS = {"ppo": 640, "sac": 320}
#: How long after the first checkpoint a kill may come [s] (about the run's length here).
KILL_WITHIN = {"ppo": 0.8, "sac": 1.5}


#: The runs killed: single envs in a DummyVecEnv, and the native vector env (--num-envs 3).
KILL_KINDS = [("ppo", None), ("sac", None), ("ppo", 3), ("sac", 3)]


def _kill_argv(tmp, algo, out, num_envs=None):
    hp = tmp / f"{algo}.yml"
    hp.write_text(KILL_HP[algo])
    vec = [] if num_envs is None else ["--num-envs", str(num_envs)]
    return [
        "--task", "paper", "--action-mode", "gains", "--algo", algo,
        "--timesteps", str(KILL_STEPS[algo]), "--seed", "0", "--out", str(out),
        "--eval-freq", "128", "--eval-episodes", "1", "--hyperparams", str(hp), "--no-progress",
        *vec,
    ]  # fmt: skip


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    """The reference runs, uninterrupted, in this process."""
    runs = {}
    for algo, num_envs in KILL_KINDS:
        tmp = tmp_path_factory.mktemp(f"full-{algo}-{num_envs}")
        assert train_rl.main(_kill_argv(tmp, algo, tmp / "run", num_envs)) == 0
        runs[algo, num_envs] = tmp / "run"
    return runs


def _monitor_rows(run):
    name = "vector" if json.loads((run / "config.json").read_text())["num_envs"] else "0"
    lines = (run / "monitor" / f"{name}.monitor.csv").read_text().splitlines()
    assert lines[1] == "r,l,t"
    return [line.split(",")[:2] for line in lines[2:]]  # return and length (t is wall time)


@pytest.mark.parametrize("sig", ["SIGINT", "SIGKILL"])
@pytest.mark.parametrize(("algo", "num_envs"), KILL_KINDS)
def test_a_kill_at_a_random_point_then_resume_equals_the_uninterrupted_run(
    algo, num_envs, sig, uninterrupted, tmp_path
):
    import random
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "run"
    argv = _kill_argv(tmp_path, algo, out, num_envs)
    cmd = [sys.executable, "-m", "experiments.train_rl", *argv]
    delay = random.Random().uniform(0.0, KILL_WITHIN[algo])
    for _ in range(4):  # a kill that came after the run ended proves nothing: kill sooner
        proc = subprocess.Popen(
            cmd,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            preexec_fn=sigint_as_a_terminal_sends_it,
        )
        deadline = time.monotonic() + 120
        while not train_rl.has_checkpoint(out) and proc.poll() is None:
            assert time.monotonic() < deadline
            time.sleep(0.02)
        time.sleep(delay)
        proc.send_signal(getattr(signal, sig))
        _, err = proc.communicate(timeout=120)
        latest = out / "checkpoint" / "LATEST"
        # Stopped before the end: neither the final record nor the last checkpoint was written.
        # (A kill between the last checkpoint and final.json leaves nothing to resume.)
        stopped_at = int(latest.read_text().strip().split("-")[1]) if latest.exists() else 0
        if not (out / "final.json").exists() and stopped_at < KILL_STEPS[algo]:
            break
        delay /= 3
        for p in sorted(out.rglob("*"), reverse=True):
            p.unlink() if p.is_file() else p.rmdir()
    assert proc.returncode == (130 if sig == "SIGINT" else -signal.SIGKILL), err[-2000:]
    if sig == "SIGINT":
        assert "Traceback" not in err
        (said,) = [line for line in err.splitlines() if "resume with" in line]
        assert said.endswith(" --resume") and str(out) in said
    assert stopped_at < KILL_STEPS[algo], f"killed at {delay:.2f} s"
    assert train_rl.main([*argv, "--resume"]) == 0  # in this process: no second start-up

    full = uninterrupted[algo, num_envs]
    why = f"{sig} {delay:.2f} s after the first checkpoint, resumed from step {stopped_at}"
    a, b = (json.loads((r / "final.json").read_text()) for r in (full, out))
    assert b["returns"] == a["returns"], why  # the same final evaluation, bit for bit
    # PPO trains whole rollouts: 3 envs x 64 steps end past 640
    assert b["timesteps"] == b["trained_steps"] == a["timesteps"] >= KILL_STEPS[algo]
    assert (out / "evaluations.csv").read_text() == (full / "evaluations.csv").read_text(), why
    np.testing.assert_array_equal(
        np.load(out / "evaluations.npz")["results"], np.load(full / "evaluations.npz")["results"]
    )
    assert _monitor_rows(out) == _monitor_rows(full), why  # appended, no row lost or twice


# ---------------------------------------------------------------------------- misuse


def _usage_error(capsys, argv) -> str:
    with pytest.raises(SystemExit) as exc:
        train_rl.main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and "usage:" in err
    return err


@pytest.mark.parametrize("case", BAD_OUT_CASES)
def test_a_bad_out_is_a_usage_error_and_leaves_nothing(case, tmp_path, capsys):
    out, guard = bad_out(case, tmp_path)
    (tmp_path / "hp").mkdir()
    before = sorted(p.name for p in tmp_path.iterdir())  # FILE or ro, and hp
    argv = _kill_argv(tmp_path / "hp", "ppo", out)
    with guard:
        assert "--out" in _usage_error(capsys, argv)
    left = sorted(p.name for p in tmp_path.iterdir())
    assert left == before
    if case == "read-only":
        assert list(out.iterdir()) == []


def test_missing_hyperparams_file_and_resume_without_a_checkpoint_leave_nothing(tmp_path, capsys):
    argv = _kill_argv(tmp_path, "ppo", tmp_path / "run")
    bad = [*argv[:-3], "--hyperparams", "/nonexistent.yml", "--no-progress"]
    assert "--hyperparams /nonexistent.yml" in _usage_error(capsys, bad)
    assert "--resume" in _usage_error(capsys, [*argv, "--resume"])
    empty = tmp_path / "empty"
    empty.mkdir()
    argv[argv.index("--out") + 1] = str(empty)
    assert "no checkpoint" in _usage_error(capsys, [*argv, "--resume"])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["empty", "ppo.yml"]
    assert list(empty.iterdir()) == []


def test_resume_with_another_seed_is_refused_naming_it(uninterrupted, tmp_path, capsys):
    argv = _kill_argv(tmp_path, "ppo", uninterrupted["ppo", None])
    argv[argv.index("--seed") + 1] = "1"
    before = sorted(p.name for p in uninterrupted["ppo", None].rglob("*"))
    err = _usage_error(capsys, [*argv, "--resume"])
    assert "--seed 1 differs from the checkpoint's 0" in err
    assert sorted(p.name for p in uninterrupted["ppo", None].rglob("*")) == before
    argv[argv.index("--seed") + 1] = "0"  # a new run over an old one: refused too
    assert "--resume" in _usage_error(capsys, argv)


@pytest.mark.parametrize(
    ("entry", "says"),
    [
        ("  n_stepz: 64\n", "unknown key 'n_stepz' for PPO"),
        ("  env_kwargs: {objective_windw: episode}\n", "env_kwargs: unknown key"),
        ("  normalize: {norm_ob: true}\n", "normalize: unknown key 'norm_ob'"),
        ("  n_steps: [64\n", "--hyperparams"),  # not YAML
    ],
)
def test_a_bad_hyperparameter_is_refused_before_anything_is_written(entry, says, tmp_path, capsys):
    hp = tmp_path / "bad.yml"
    hp.write_text("default:\n  policy: MlpPolicy\n" + entry)
    out = tmp_path / "run"
    argv = ["--task", "paper", "--action-mode", "gains", "--algo", "ppo", "--timesteps", "64",
            "--out", str(out), "--hyperparams", str(hp)]  # fmt: skip
    err = _usage_error(capsys, argv)
    assert says in err and str(hp) in err
    assert not out.exists()  # no config.json, no monitor/


def test_help_works_and_a_missing_extra_is_one_line_without_pyyaml(tmp_path):
    import subprocess
    import sys

    hide = "import sys; sys.modules['yaml'] = None\n"  # as if the rl extra were not installed
    run = "from experiments.rl.train import main; raise SystemExit(main(sys.argv[1:]))"
    cmd = [sys.executable, "-c", hide + run]
    done = subprocess.run([*cmd, "--help"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0 and "--resume" in done.stdout, done.stderr
    argv = ["--task", "paper", "--action-mode", "gains", "--algo", "ppo", "--timesteps", "64",
            "--out", str(tmp_path / "run")]  # fmt: skip
    done = subprocess.run([*cmd, *argv], capture_output=True, text=True, timeout=120)
    assert done.returncode == 1
    (line,) = done.stderr.strip().splitlines()
    assert 'pip install -e ".[rl]"' in line and "yaml" in line
    assert not (tmp_path / "run").exists()


def test_the_summary_line_of_a_run_without_a_finite_return_says_so():
    final = {
        "task": "paper", "action_mode": "torque", "algo": "ppo", "seed": 0, "timesteps": 10,
        "mean_return": None, "std_return": None, "returns": [None, None],
        "n_no_contact_or_diverged": 2, "env_steps_per_s": 5.0, "wall_s": 2.0,
    }  # fmt: skip
    line = train_rl.summary_line(final)
    assert "no finite return over 2 episodes (2 without contact or diverged)" in line
    done = {**final, "mean_return": -1.5, "std_return": 0.25, "n_no_contact_or_diverged": 0}
    assert "return (-f_obj) -1.5 ± 0.25 over 2 episodes" in train_rl.summary_line(done)
