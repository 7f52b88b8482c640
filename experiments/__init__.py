"""Studies built on Impedance2R: ``python -m experiments.reproduce_paper`` and friends."""
