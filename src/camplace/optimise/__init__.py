"""Camera placement: occlusion map + constraints -> Layout.

The optimiser of the ray projection method (Manal & Gardinier, 2006): candidates on the
mountable surfaces, each with the occlusion of its patch of the map as its cost; a
binary programme picks K of them with the least summed cost, every two at least
``min_separation_deg`` apart as seen from the target point.

Layers, bottom up:

- :mod:`.candidates`: the candidate grid and its costs (NumPy only).
- :mod:`.separation`: angles between lines of sight, the exact angular-window clique
  cover (azimuth) and spherical-cap cliques (3-D).
- :mod:`.milp`: the solver boundary: every MILP, through cvxpy (HiGHS by default) or
  HiGHS through scipy; the only module of camplace that imports cvxpy, and only inside
  its functions.
- :mod:`.problem`: what every placement solves: candidates, kept cameras, the
  separation rule (height tiers and the line-of-sight minimum included), the time
  budget, and the checks that say why a request cannot be met.
- :mod:`.placement`: least cost, then widest spread among ties, then alternatives.
- :mod:`.evaluate`: scores, percentiles and separation tables of a layout
  (:func:`evaluate_layout`, :func:`score_position`), :func:`installer_info`.
- :mod:`.cameras`: the kept and the new cameras of a recommended layout.
- :mod:`.summed`: the summed-occlusion solve, :func:`solve_layout`.
- :mod:`.search`: the coverage and robust solves' rows, scores and local search.
- :mod:`.coverage`: the coverage objective (marker-frames seen by fewer than N
  cameras): :func:`solve_coverage`, :func:`place_coverage`.
- :mod:`.failure`: the failure of one camera, in figures; :mod:`.robust`: the solve
  that minimises the worst single failure first.
- :mod:`.dispatch`: :func:`~.dispatch.solve`, the one entry point for every objective.

A new objective is a module beside :mod:`.coverage` built on :mod:`.problem`,
:mod:`.search` and :mod:`.milp`, chosen by name in :mod:`.dispatch` (and listed in the
schema's ``separation.objective`` choices).

References
----------
Manal, K. & Gardinier, E. S. (2006).  The ray projection method: a technique for
determining ideal camera placement.
"""

from __future__ import annotations

from camplace.optimise.candidates import STATISTICS, Candidates, build_candidates, mountable_surfaces, mounting_problems
from camplace.optimise.coverage import place_coverage, solve_coverage
from camplace.optimise.evaluate import evaluate_layout, installer_info, score_position
from camplace.optimise.placement import Placement, place, spread_cap
from camplace.optimise.problem import Fixed
from camplace.optimise.separation import MEASURES
from camplace.optimise.summed import solve_layout

__all__ = [
    "Candidates",
    "Fixed",
    "MEASURES",
    "Placement",
    "STATISTICS",
    "build_candidates",
    "mounting_problems",
    "evaluate_layout",
    "installer_info",
    "mountable_surfaces",
    "place",
    "place_coverage",
    "score_position",
    "solve_coverage",
    "solve_layout",
    "spread_cap",
]
