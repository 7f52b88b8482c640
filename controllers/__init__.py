"""Force-control laws, their parameters, and what every other package imports from here.

The package holds:

- ``controllers.laws``: the family of laws behind one interface (``Law``: a name, an ordered
  parameter vector with units, a box per task family with sources, ``x0``) and its registry
  ``LAWS`` (``get_law``, ``register``): the paper's impedance, wall-frame impedance, impedance
  with a force PI loop, admittance, and ``.phased`` schedules of any of them;
- ``controllers.native``: ``laws.c``, the one implementation of every law the benchmark runs,
  with its sensing (encoders, velocity estimate, F/T sensor, torque noise) and the control
  rate, compiled at install as the MuJoCo engine plugin ``impedance2r.laws`` (``envs.engine``
  drives it);
- ``controllers.impedance.ImpedanceController``: the paper's law in Python through ``mjData``,
  step by step, kept as the independent implementation the engine is pinned to;
- ``controllers.gains`` (``ImpedanceGains``, (k, b, i) and their checks; a batch of them:
  ``validate_gain_batch``, the paper's law's check, in ``controllers.laws``),
  ``controllers.feedforward`` (the tau_ff modes), ``controllers.kinematics`` (Eq. 8, 9 and
  the arm's gravity), ``controllers.reference`` (the desired trajectory a law tracks);
- ``controllers.paper``: every number taken from the paper (Tables 1 and 2, Fig. 7);
- ``controllers.exceptions``: the root error ``Impedance2RError`` every package raises from.

The implementations of the paper's law, and the tests that pin them to each other:

- the engine plugin for one arm, ``envs.simulate`` (``envs.engine.run``): equals the
  Python controller to 1e-12 in f_obj, q, Fn and tau (``tests/test_engine.py``, every
  feedforward mode to 1e-9);
- the engine plugin for a batch, ``envs.evaluate`` (a persistent ``mujoco.batch``): equals
  ``simulate`` exactly at any batch position or thread count (``tests/test_engine.py``,
  ``tests/test_batch.py``);
- the engine plugin in the env, ``Impedance2R-v0``: a constant-gains episode returns -f_obj
  (``tests/test_env.py``);
- Python, step by step: ``ImpedanceController`` (``simulate(..., python_controller=True)``;
  the law's terms in ``tests/test_controller.py``);
- analytic, the corrected Eq. 6 on ``solve_ivp``: ``experiments.studies.analytic_twin``
  (``tests/test_model.py`` checks MuJoCo's inverse dynamics against it,
  ``tests/test_analytic_twin.py`` the trajectories).
"""

from controllers import paper
from controllers.exceptions import (
    Impedance2RError,
    InvalidParameterError,
    SimulationDivergedError,
    UnknownNameError,
)
from controllers.feedforward import FEEDFORWARD_MODES, check_feedforward
from controllers.gains import GAIN_NAMES, ImpedanceGains
from controllers.impedance import ImpedanceController
from controllers.laws import LAWS, Law, get_law, register, validate_gain_batch
from controllers.paper import GAIN_BOUNDS, PAPER_INITIAL, PAPER_OPTIMUM
from controllers.reference import Reference

__all__ = [
    "FEEDFORWARD_MODES",
    "GAIN_BOUNDS",
    "GAIN_NAMES",
    "LAWS",
    "PAPER_INITIAL",
    "PAPER_OPTIMUM",
    "Impedance2RError",
    "ImpedanceController",
    "ImpedanceGains",
    "InvalidParameterError",
    "Law",
    "Reference",
    "SimulationDivergedError",
    "UnknownNameError",
    "check_feedforward",
    "get_law",
    "paper",
    "register",
    "validate_gain_batch",
]
