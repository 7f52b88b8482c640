"""``python -m experiments.train_rl``: the RL training entry point, kept at this path for the
published commands and resume lines; the code lives in ``experiments.rl.train``."""

from experiments.rl.train import main

if __name__ == "__main__":
    raise SystemExit(main())
