"""Learning baselines on ``Impedance2R-v0``: ``python -m experiments.train_rl`` (``train``), the
equal-budget set against tuned fixed gains (``baselines``), the scoring of a policy
(``evaluation``), the throughput and scale measurements (``throughput``) and the agents'
hyperparameters (``hyperparams/``)."""
