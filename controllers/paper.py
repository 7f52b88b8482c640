"""Every number this project takes from Erdemir & Kalyoncu (``../shared/paper.md``), in one place.

Table 1 is the Bees Algorithm's colony and the gain box; Table 2 the initial and optimal gains
with their f_obj; Fig. 7 the normal-force band on B -> C.
"""

from __future__ import annotations

from controllers.gains import ImpedanceGains

#: The paper's search box (Table 1): k in [0, 30] N/m, b in [0, 5] N s/m, i in [0, 5] N/(m s).
GAIN_BOUNDS: tuple[tuple[float, float], ...] = ((0.0, 30.0), (0.0, 5.0), (0.0, 5.0))
#: Table 1's colony: scouts n, selected sites m, elite sites e, recruits per elite nep and per
#: other site nsp, patch size ngh.
TABLE1: dict[str, float] = {"n": 10, "m": 7, "e": 4, "nep": 5, "nsp": 3, "ngh": 0.1}
#: Table 2: the initial gains, the Bees optimum and their f_obj; the budget it ran.
PAPER_INITIAL = ImpedanceGains(25.0, 3.0, 0.0)
PAPER_OPTIMUM = ImpedanceGains(25.10477514, 2.416703157, 0.541278214)
F_OBJ_INITIAL = 11.09625654
F_OBJ_OPTIMUM = 4.771782226
EVALUATIONS = 18243
#: Fig. 7: Fn on B -> C with the optimal gains stays within this band [N].
FORCE_BAND: tuple[float, float] = (49.5, 50.8)
