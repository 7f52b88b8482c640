"""Impedance2R environments: the scenario, its MuJoCo model, rollouts and the objective."""

from envs.batch import CandidateRecord, evaluate
from envs.model import make_model, make_spec
from envs.objective import integrand, objective
from envs.rollout import Trajectory, simulate
from envs.scenario import Scenario

__all__ = [
    "CandidateRecord",
    "Scenario", "Trajectory",
    "evaluate",
    "integrand", "make_model", "make_spec", "objective", "simulate"]
