#!/usr/bin/env bash
# The published BBOB run of docs/bbob.md, cell groups in priority order (each resumable:
# rerunning skips finished cells). Instances 1-5, all 24 functions; see docs/bbob.md.
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${OUT:-results/bbob}
run() { python benchmarks/bbob.py --out "$OUT" --instances 1-5 "$@"; }
run --factors 1000 --dims 2,3,5,10                                      # every solver
run --factors 10000 --dims 2,3,5,10 --solvers bees,bees-pypi            # the two Bees leaders
# Diagnostic, not Table 1: our bees with bees-algorithm's default colony (see docs/bbob.md).
run --factors 1000,10000 --dims 2,3,5,10 --solvers bees-pypi-colony --workers 1
run --factors 10000 --dims 2,3 --solvers niapy-bees,mealpy-bees,random,cmaes,de
run --factors 10000 --dims 5 --solvers niapy-bees,mealpy-bees,random,cmaes,de
