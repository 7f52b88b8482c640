"""Studies built on Impedance2R, one subpackage per study.

- ``experiments.paper``: the paper reproduction (``python -m experiments.reproduce_paper``),
  its report, figures, video and the Bees tuning step;
- ``experiments.league``: the optimizer league (``python -m experiments.league``);
- ``experiments.rl``: the learning baselines (``python -m experiments.train_rl``);
- ``experiments.studies``: the studies behind the docs pages (``python -m
  experiments.studies.friction`` and friends);
- ``experiments.io``: the file helpers they share.
"""
