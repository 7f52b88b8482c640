"""Impedance controllers: the Python controller through mjData, its gains and feedforward modes."""

from controllers import paper
from controllers.exceptions import (
    Impedance2RError,
    InvalidParameterError,
    SimulationDivergedError,
    UnknownNameError,
)
from controllers.feedforward import FEEDFORWARD_MODES, check_feedforward
from controllers.gains import GAIN_NAMES, ImpedanceGains, validate_gain_batch
from controllers.impedance import ImpedanceController
from controllers.paper import GAIN_BOUNDS, PAPER_INITIAL, PAPER_OPTIMUM
from controllers.reference import Reference

__all__ = [
    "FEEDFORWARD_MODES",
    "GAIN_BOUNDS",
    "GAIN_NAMES",
    "PAPER_INITIAL",
    "PAPER_OPTIMUM",
    "Impedance2RError",
    "ImpedanceController",
    "ImpedanceGains",
    "InvalidParameterError",
    "Reference",
    "SimulationDivergedError",
    "UnknownNameError",
    "check_feedforward",
    "paper",
    "validate_gain_batch",
]
