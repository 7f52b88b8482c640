"""What a force-control law is to the benchmark: a name, an ordered parameter vector, boxes.

A ``Law`` describes one law of ``controllers/native/laws.c`` (``native_id``) or a law written
in Python (``python_force``), its parameters (names and units, in the order an optimizer or
the env's ``gains`` action sees them), a default search box per task family with the source of
each bound, and the initial parameters. ``scheduled()`` gives the same law with one parameter
set per phase (approach, push, slide): three times the dimension.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from controllers.exceptions import InvalidParameterError
from controllers.validation import real_array

Bounds = tuple[tuple[float, float], ...]
#: The phases a schedule switches on (``Scenario.phase``).
PHASES: tuple[str, ...] = ("approach", "push", "slide")
#: How a bound was set (``Law.bound_kinds``).
BOUND_KINDS: tuple[str, ...] = ("sourced", "derived", "assumed")
#: Box families: ``paper`` is the paper's Table 1 box, ``wide`` the physically typical one
#: that ``wide``, ``realistic`` and ``randomized`` search.
FAMILIES: tuple[str, ...] = ("paper", "wide")


@dataclass(frozen=True)
class LawContext:
    """What a Python law sees at one control update, for a batch of nsim arms (arrays (nsim, .)).

    Attributes:
        t: time of the update [s]; phase: (nsim,) phase index; tc: control period [s].
        q, qdot: joint readings and velocity estimate; x, xdot: tip position and velocity of
            the controller's arm model at the reading; jac: (nsim, 2, 2) its Jacobian.
        x_d, xdot_d: desired tip position and velocity; f_d: (nsim,) target normal force.
        f_meas: (nsim,) the force channel the law may read [N]; normal: (2,) wall normal.
        params: (nsim, nparam) the law's parameters of the current phase.
        state: (nsim, 8) scratch state the law may keep between updates (zero at reset).
    """

    t: float
    phase: np.ndarray
    tc: float
    q: np.ndarray
    qdot: np.ndarray
    x: np.ndarray
    xdot: np.ndarray
    jac: np.ndarray
    x_d: np.ndarray
    xdot_d: np.ndarray
    f_d: np.ndarray
    f_meas: np.ndarray
    normal: np.ndarray
    params: np.ndarray
    state: np.ndarray


@dataclass(frozen=True)
class Law:
    """One force-control law.

    Attributes:
        name: its registry name.
        param_names, param_units: the parameter vector, in order.
        boxes: family (``FAMILIES``) -> ((lo, hi), ...) per parameter.
        box_sources: one line per parameter saying where its bounds come from.
        x0: the initial parameters an optimizer starts from.
        citation: the paper and equations implemented.
        native_id: the law's number in ``laws.c`` (None: ``python_force`` runs it).
        python_force: for a Python law, ``LawContext -> (nsim, 2)`` Cartesian force F
            (tau = J^T F + the gravity model is added by the engine).
        phases: 1, or 3 for a per-phase schedule (``scheduled``).
        bound_kinds: per parameter, how its bounds were set: ``"sourced"`` (a reference gives
            them; ``box_sources`` names it), ``"derived"`` (a formula from sourced bounds or
            the arm; ``box_sources`` gives it) or ``"assumed"`` (a modelling choice, said so).
        equation: the law as implemented, one line, with its source's equation number where
            that number was checked (else ``citation`` says what is unverified).
        native_extra: for a native law that needs per-phase quantities precomputed from its
            parameters (``admittance``: the zero-order-hold matrices of its filter),
            ``(params (N, base_dim), control_period) -> (N, extra)``; ``laws.c`` reads them
            after the parameters (``native_block``).
        revision: bumped when the law's physics changes, so records of an earlier revision
            are recognisable as stale.
    """

    name: str
    param_names: tuple[str, ...]
    param_units: tuple[str, ...]
    boxes: dict[str, Bounds]
    box_sources: tuple[str, ...]
    x0: tuple[float, ...]
    citation: str
    native_id: int | None = None
    python_force: Callable[[LawContext], np.ndarray] | None = field(default=None, compare=False)
    phases: int = 1
    bound_kinds: tuple[str, ...] = ()
    equation: str = ""
    native_extra: Callable[[np.ndarray, float], np.ndarray] | None = field(
        default=None, compare=False
    )
    revision: int = 1

    def __post_init__(self) -> None:
        n = len(self.param_names)
        if not (len(self.param_units) == len(self.x0) == n) or n == 0:
            raise ValueError(f"law {self.name}: names, units and x0 must have one entry each")
        if (self.native_id is None) == (self.python_force is None):
            raise ValueError(f"law {self.name}: exactly one of native_id, python_force")
        for family, box in self.boxes.items():
            if len(box) != self.dim:
                raise ValueError(f"law {self.name}: box {family} has {len(box)} bounds, not {n}")
        kinds = self.bound_kinds
        if kinds and (len(kinds) != len(self.box_sources) or not set(kinds) <= set(BOUND_KINDS)):
            raise ValueError(f"law {self.name}: one bound kind of {BOUND_KINDS} per box source")

    @property
    def base_dim(self) -> int:
        """Parameters of one phase."""
        return len(self.param_names) // self.phases

    @property
    def dim(self) -> int:
        """Length of the parameter vector."""
        return len(self.param_names)

    @property
    def full_name(self) -> str:
        """``name``, with ``.phased`` for a schedule."""
        return self.name + (".phased" if self.phases > 1 else "")

    def box(self, family: str) -> Bounds:
        """The default search box of a task family.

        Raises:
            InvalidParameterError: when the law has no box for that family.
        """
        if family not in self.boxes:
            raise InvalidParameterError(
                "controller", self.full_name, f"a law with a box for {family!r} tasks"
            )
        return self.boxes[family]

    def scheduled(self) -> Law:
        """The law with one parameter set per phase (approach, push, slide)."""
        if self.phases > 1:
            return self
        names = tuple(f"{p}_{phase}" for phase in PHASES for p in self.param_names)
        return replace(
            self,
            param_names=names,
            param_units=self.param_units * len(PHASES),
            boxes={k: tuple(v) * len(PHASES) for k, v in self.boxes.items()},
            box_sources=self.box_sources,
            x0=self.x0 * len(PHASES),
            phases=len(PHASES),
        )

    def native_block(self, params: np.ndarray, control_period: float) -> np.ndarray:
        """What ``laws.c`` reads from ``P_BASE`` on: (N, dim [+ phases * extra]).

        The parameter vectors as they are (the env reads them back as its gains), then, for a
        law with ``native_extra``, each phase's precomputed quantities in phase order.
        """
        params = np.atleast_2d(np.asarray(params, dtype=float))
        if self.native_extra is None:
            return params
        per_phase = [
            self.native_extra(
                params[:, j * self.base_dim : (j + 1) * self.base_dim], control_period
            )
            for j in range(self.phases)
        ]
        return np.concatenate([params, *per_phase], axis=1)

    def check(self, params: np.ndarray | list | tuple, field_name: str = "params") -> np.ndarray:
        """A batch (N, dim) of finite parameters >= 0, as float64.

        Raises:
            InvalidParameterError: naming the row and the parameter that is bad.
        """
        allowed = f"an array of shape (N, {self.dim}) of finite numbers >= 0 {self.param_names}"
        arr = real_array(params, field_name, allowed, self.param_names)
        if arr.ndim == 1 and arr.shape == (self.dim,):
            arr = arr[None, :]
        if arr.ndim != 2 or arr.shape[1] != self.dim or arr.shape[0] == 0:
            raise InvalidParameterError(
                field_name,
                f"array of shape {arr.shape}",
                f"shape (N, {self.dim}) {self.param_names}",
            )
        bad = ~np.isfinite(arr) | (arr < 0.0)
        if bad.any():
            row, col = map(int, np.argwhere(bad)[0])
            raise InvalidParameterError(
                f"{field_name}[{row}].{self.param_names[col]}",
                float(arr[row, col]),
                "a finite number >= 0",
            )
        return arr

    def describe(self) -> list[dict]:
        """One row per parameter: name, unit, box per family (for docs and reports)."""
        return [
            {
                "name": name,
                "unit": unit,
                **{fam: list(box[j]) for fam, box in self.boxes.items()},
                "x0": self.x0[j],
            }
            for j, (name, unit) in enumerate(zip(self.param_names, self.param_units, strict=True))
        ]


def critical_damping(stiffness: float, inertia: float) -> float:
    """2 sqrt(k m): the damping that makes a mass-spring critically damped."""
    return 2.0 * math.sqrt(stiffness * inertia)
