"""The family of force-control laws behind one interface, and their registry.

A law is one module with a ``LAW`` (``controllers.laws.base.Law``) plus one entry in
``LAWS``; ``register`` adds one at run time (a Python law: ``python_force``). Every law runs
in ``simulate``, ``evaluate``, the env (``action_mode="gains"`` sets its parameter vector),
the league (``task_objective``) and ``train_rl`` through ``envs.engine``.

    law = get_law("force_impedance")            # 4 parameters
    law = get_law("wall_impedance.phased")      # 18: one set per phase
"""

from __future__ import annotations

import numpy as np

from controllers.exceptions import UnknownNameError
from controllers.laws import (
    admittance,
    force_impedance,
    impedance,
    impedance_force_pi,
    wall_impedance,
)
from controllers.laws.base import FAMILIES, PHASES, Law, LawContext

#: Registered laws by name (``.phased`` gives any of them a per-phase schedule).
LAWS: dict[str, Law] = {
    m.LAW.name: m.LAW
    for m in (impedance, wall_impedance, force_impedance, admittance, impedance_force_pi)
}
#: The laws this package defines (``register`` adds others at run time: tests, users).
BUILTIN_LAWS: tuple[str, ...] = tuple(LAWS)
#: The paper's law, the default of every task.
DEFAULT_LAW = "impedance"


def get_law(name: str | Law) -> Law:
    """The law called ``name`` (``NAME.phased`` for its per-phase schedule).

    Raises:
        UnknownNameError: naming the registered laws.
    """
    if isinstance(name, Law):
        return name
    base, _, suffix = str(name).partition(".")
    if base not in LAWS or suffix not in ("", "phased"):
        known = (*LAWS, *(f"{n}.phased" for n in LAWS))
        raise UnknownNameError("controller", str(name), known)
    law = LAWS[base]
    return law.scheduled() if suffix else law


def validate_gain_batch(gains: np.ndarray | list) -> np.ndarray:
    """Checks a batch of gains of shape (N, 3): finite and >= 0; returns it as a float array.

    The paper's law's ``Law.check`` (one check for every law's parameters). It lives here,
    not in ``controllers.gains``: the laws import ``controllers.paper``, which imports the gains.

    Raises:
        InvalidParameterError: naming the shape problem, or the gain and row that is bad (a
            value that is not a real number, such as a string, a bool or a complex number, is
            refused, not converted).
    """
    return get_law("impedance").check(gains, "gains")


def register(law: Law) -> Law:
    """Adds ``law`` to the registry (a new law is one module plus this call)."""
    LAWS[law.name] = law
    return law


__all__ = [
    "BUILTIN_LAWS",
    "DEFAULT_LAW",
    "FAMILIES",
    "LAWS",
    "PHASES",
    "Law",
    "LawContext",
    "get_law",
    "register",
    "validate_gain_batch",
]
