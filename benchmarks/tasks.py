"""evaluate()'s speed on every task against bare physics, side by side in one run.

For each task (a randomized one at the wall of seed 0):
  bare      mj_step(m, d, nstep) in C with fixed controls on the model that evaluate steps
            (the compiled twin, or the model of a real arm), the limit
  evaluate  per simulated step on 1 thread, a population of --batch gains from the task's box
and their ratio (the issue's target is <= 1.1 where the law compiles into MuJoCo). A real arm's
encoder-reading law cannot be an actuator: it runs in numpy, in lockstep over the batch.

    python benchmarks/tasks.py [--batch 16] [--repeat 2]
"""

from __future__ import annotations

import platform

import mujoco
import numpy as np
from rollout import batch_repeat_args, best_of  # benchmarks/rollout.py (sys.path[0])

from envs import TASKS, evaluate, get_task, make_model
from envs.batch import _twin
from envs.model import initial_state


def main() -> None:
    args = batch_repeat_args(__doc__.splitlines()[0], batch=16, repeat=2)
    print(
        f"mujoco {mujoco.__version__}, numpy {np.__version__}, python {platform.python_version()}"
        f", 1 thread, batch {args.batch}"
    )
    print(f"{'task':<12}{'path':<10}{'bare us/step':>14}{'evaluate us/step':>18}{'ratio':>8}")
    for name in TASKS:
        task = get_task(name)
        scenario = task.scenario_for(0)
        n = scenario.n_steps
        lo, hi = np.array(task.bounds).T
        gains = np.random.default_rng(0).uniform(lo, hi, size=(args.batch, 3))
        seed = task.noise_seeds[0] if task.noise_seeds else 0
        evaluate(gains[:1], scenario, threads=1, seed=seed)  # compile and cache
        if scenario.measured_arm:
            path, model = "lockstep", make_model(scenario)
            data = mujoco.MjData(model)
            initial_state(model, scenario, data)
            state0 = np.empty(mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_FULLPHYSICS))
            mujoco.mj_getState(model, data, state0, mujoco.mjtState.mjSTATE_FULLPHYSICS)
            ctrl = np.zeros(model.nu)
        else:
            path = "compiled"
            twin = _twin(scenario, task.feedforward)
            model, state0, ctrl = twin.model, twin.state0, twin.control[0, n // 2]
            data = mujoco.MjData(model)

        def bare(model=model, data=data, state0=state0, ctrl=ctrl, n=n) -> None:
            mujoco.mj_setState(model, data, state0, mujoco.mjtState.mjSTATE_FULLPHYSICS)
            data.ctrl[:] = ctrl
            mujoco.mj_step(model, data, n)

        t_bare = best_of(bare, args.repeat * 3) / n
        t_eval = best_of(
            lambda g=gains, s=scenario, sd=seed: evaluate(g, s, threads=1, seed=sd), args.repeat
        ) / (n * len(gains))
        print(
            f"{name:<12}{path:<10}{t_bare * 1e6:>14.2f}{t_eval * 1e6:>18.2f}{t_eval / t_bare:>8.2f}"
        )


if __name__ == "__main__":
    main()
