"""Named tasks: a scenario, the gain box an optimizer searches, and how f_obj is scored.

``paper`` is the paper's benchmark as printed (its box and Eq. 12). ``wide`` keeps the paper's
scenario but searches a box of physically typical Cartesian impedance, with the position weight
chosen so that the optimum tracks the path (the evidence is in ``docs/landscape.md``).

    import envs
    task = envs.get_task("wide")
    f = envs.evaluate(gains, task.scenario, feedforward=task.feedforward)

Sources of the ``wide`` box:

- k in [10, 3000] N/m: libfranka ``Robot::setCartesianImpedance`` accepts translational
  stiffness in [10, 3000] N/m (Franka Emika Panda; KUKA LBR iiwa's Cartesian impedance mode
  allows 0-5000 N/m, robosuite's OSC ``kp_limits`` are (0, 300));
- b in [0, 200] N s/m: critical damping 2 sqrt(k m) at k = 3000 N/m for the arm's Cartesian
  inertia on the path (1.6-7.8 kg, measured from MuJoCo's mass matrix; 2 sqrt(3000 * 3.3) = 199),
  the rule of Franka's ``cartesian_impedance_example_controller`` (damping = 2 sqrt(stiffness));
- i in [0, 500] N/(m s): the paper's i/k box ratio (5 / 30) at k = 3000 N/m (no arm above
  documents an integral gain; the optimum has i = 0).

Position weight of ``wide``: 1e4 N^2/m^2 (1 cm of path error costs as much as 1 N of force
error). At weight 1 the degenerate soft corner wins (k at its bound, the tip centimetres behind
the path); at 1e4 the optimum is interior in k and b; from 3e5 on, b runs to its upper bound.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from controllers.exceptions import UnknownNameError
from controllers.feedforward import check_feedforward
from controllers.gains import ImpedanceGains
from controllers.paper import GAIN_BOUNDS, PAPER_INITIAL
from envs.scenario import Scenario

Bounds = tuple[tuple[float, float], tuple[float, float], tuple[float, float]]

#: The ``wide`` box (sources in the module docstring).
WIDE_BOUNDS: Bounds = ((10.0, 3000.0), (0.0, 200.0), (0.0, 500.0))
#: The position weight of ``wide`` [N^2/m^2] (evidence: docs/landscape.md).
WIDE_POSITION_WEIGHT = 1e4


@dataclass(frozen=True)
class Task:
    """One benchmark task.

    Attributes:
        name: its name in ``TASKS``.
        scenario: the physics and the objective (``Scenario``).
        bounds: ((lo, hi) of k [N/m], of b [N s/m], of i [N/(m s)]): the search box.
        description: one paragraph for reports and ``--help``.
        feedforward: the feedforward mode of the controller (``controllers.FEEDFORWARD_MODES``).
        x0: the initial gains an optimizer starts from (the paper's initial gains).
        noise_seeds: seeds whose f_obj are averaged to score gains on a noisy task (empty: the
            task is noise-free and f_obj is one rollout).
        randomized: whether env resets draw a new scenario (see ``envs.randomization``).
    """

    name: str
    scenario: Scenario
    bounds: Bounds
    description: str
    feedforward: str = "gravity"
    x0: ImpedanceGains = PAPER_INITIAL
    noise_seeds: tuple[int, ...] = field(default=())
    randomized: bool = False

    def __post_init__(self) -> None:
        check_feedforward(self.feedforward)
        bounds = tuple((float(lo), float(hi)) for lo, hi in self.bounds)
        object.__setattr__(self, "bounds", bounds)

    @property
    def lower(self) -> tuple[float, float, float]:
        """Lower bounds of (k, b, i)."""
        return tuple(lo for lo, _ in self.bounds)

    @property
    def upper(self) -> tuple[float, float, float]:
        """Upper bounds of (k, b, i)."""
        return tuple(hi for _, hi in self.bounds)


def _build() -> dict[str, Task]:
    paper = Scenario()
    wide = paper.replace(position_weight=WIDE_POSITION_WEIGHT)
    tasks = [
        Task(
            "paper",
            paper,
            GAIN_BOUNDS,
            "The paper's benchmark as printed: its scenario, its box k in [0, 30] N/m, "
            "b, i in [0, 5] and Eq. 12 with metres and newtons added as they are.",
        ),
        Task(
            "wide",
            wide,
            WIDE_BOUNDS,
            "The paper's scenario in a box of physically typical Cartesian impedance "
            "(k in [10, 3000] N/m as a Franka Panda accepts, b up to critical damping), "
            "position term weighted 1e4 (1 cm of path error ~ 1 N of force error).",
        ),
    ]
    return {t.name: t for t in tasks}


_TASKS = _build()
#: The names of the tasks, in order.
TASKS: tuple[str, ...] = tuple(_TASKS)


def get_task(name: str) -> Task:
    """The task called ``name``.

    Raises:
        UnknownNameError: naming the known tasks.
    """
    try:
        return _TASKS[name]
    except (KeyError, TypeError):
        raise UnknownNameError("task", str(name), TASKS) from None
