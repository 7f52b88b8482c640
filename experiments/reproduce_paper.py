"""``python -m experiments.reproduce_paper``: the paper reproduction's entry point, kept at this
path for the README's first command; the code lives in ``experiments.paper.reproduce``."""

from experiments.paper.reproduce import main

if __name__ == "__main__":
    raise SystemExit(main())
