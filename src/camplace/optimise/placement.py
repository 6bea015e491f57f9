"""Choosing K candidates: least occlusion, then widest spread, then alternatives.

This layer sees only :class:`~camplace.optimise.candidates.Candidates` (arrays) and the
kept cameras as a :class:`~.problem.Fixed` set of directions; it knows nothing of maps or labs, so
the brute-force twin in the tests can drive it with random azimuths and costs.

The programme (stage 1)
-----------------------
Binary ``x_i`` per candidate, ``sum x = K - (number kept)``, minimise ``sum cost_i x_i``,
no two chosen cameras closer than ``min_separation_deg`` (and none that close to a kept
camera: those candidates are removed before the solve).  Separation constraints are
never listed pair by pair:

- *azimuth*: candidates at the same azimuth (a wall's column) are interchangeable for
  separation, so only the cheapest of each column can be in an optimal layout (ties: the
  highest, then the first).  The model keeps one binary per distinct azimuth and one
  constraint per maximal angular window (:func:`~.separation.azimuth_windows`, exact,
  at most one row per distinct azimuth): a few hundred binaries and rows for thousands
  of candidates.  (With ``min_separation_deg = 0`` nothing conflicts and every
  candidate stays.)
- *3d*: clique cuts ``sum x <= 1`` over spherical caps of diameter ``min_separation_deg``:
  a fixed lattice of caps to start with, then lazily, for every pair of chosen cameras
  that is too close, the cap centred on their midpoint (which contains the pair), and
  solve again until the chosen cameras are all far enough apart.  The final solution is
  optimal for a relaxation and feasible for the full problem, so it is optimal; and a
  relaxation with no solution proves the request infeasible.  Cap centres found once
  are kept for the later solves (the spread probes, the alternatives), and with many
  candidates the cuts are first sought among the cheapest quarter.  Near the most
  cameras that fit (K = 8 at 45 degrees on four walls) the rounds multiply: give such
  requests a time limit.

Ties (stage 2)
--------------
Layouts whose cost is within ``tie_tolerance`` (relative) of the optimum are ties; among
them the one with the widest smallest separation is returned (the paper: 90 degrees
ideal, 45 the minimum; white regions "that also maximise the distance between adjacent
cameras should be given preference").  It is a lexicographic second stage: the cost is
bounded by ``C* (1 + tie_tolerance)``, candidates that cannot appear in such a layout are
pruned, and the separation width is searched with the same exact formulation at the
wider width, each probe still minimising cost: first just above the optimum's own
spread (one probe proves a unique optimum), then the most that can help, then bisection
to ``SPREAD_RESOLUTION``.  Wider is better
up to 360/K degrees around the target (cameras evenly spread; for ``'3d'`` the simplex
bound ``arccos(-1/(K-1))``).  With two cameras the angle that is maximised is the one
between their lines, ``min(a, 180 - a)``, up to 90 degrees: two cameras facing each
other (180 degrees) see along the same line and give no depth.

Alternatives (stage 3)
----------------------
The next best layouts, each by adding a cut to the stage-1 programme (all candidates,
no column reduction) that forbids every layout found so far *and its near copies*:
``sum of x_i over U(S) <= |S| - 1``, where ``U(S)`` is the union over the layout's
cameras ``j`` of ``N(j)``, every candidate within ``alternative_radius`` (default
0.25 m) of ``j``.  So an alternative must move at least one camera out of those
neighbourhoods: sliding a camera one grid step (10 cm) is not an alternative.  Alternatives minimise cost only (no spread
stage); their costs are non-decreasing, as each one adds a cut.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

import numpy as np
from scipy import sparse

from camplace.config import schema
from camplace.errors import CamplaceError, ConfigError, InfeasibleError
from camplace.optimise import separation as sep
from camplace.optimise.candidates import Candidates
from camplace.optimise.milp import resolve_solver, solve_binary
from camplace.optimise.problem import Fixed, Problem, check_fit, check_request, infeasible_message, measure_words

#: Degrees: the spread stage stops bisecting when the interval is this narrow.
SPREAD_RESOLUTION = 0.25

#: Metres: default radius of the neighbourhood an alternative must leave.
ALTERNATIVE_RADIUS = 0.25

_MAX_LAZY_ROUNDS = 150

# A spread probe is a refinement: one that needs more rounds than this counts as failed.
_MAX_PROBE_ROUNDS = 30

# Above this many candidates, the 3-D lazy cuts are first sought on the cheapest ones.
_WARM_UP_SIZE = 1500


@dataclass(frozen=True)
class Alternative:
    """Another layout: the candidate indices placed, and their summed cost."""

    chosen: tuple[int, ...]
    cost: float


@dataclass(frozen=True)
class Placement:
    """The outcome of :func:`place`.

    ``chosen``: sorted candidate indices of the placed (new) cameras; ``cost``: their
    summed cost; ``status``: 'optimal' or 'time_limit' (stage 1); ``gap``: stage 1's
    relative optimality gap; ``time_s``: wall time of all stages; ``n_constraints``,
    ``n_variables``: size of the stage-1 model as solved last; ``n_solves``: MILP solves
    over all stages; ``min_separation_found``: smallest separation over the pairs that
    involve a placed camera [degrees] (NaN for a single camera); ``spread``: what the
    tie-break did; ``alternatives``: the next best distinct layouts.
    """

    chosen: tuple[int, ...]
    cost: float
    status: str
    gap: float
    time_s: float
    n_constraints: int
    n_variables: int
    n_solves: int
    min_separation_found: float
    spread: dict
    alternatives: tuple[Alternative, ...]
    notes: tuple[str, ...] = ()
    #: The tier rule, when it applied: {"tiers": the bands, "tier": (len(chosen),) tier
    #: of each placed camera, "min_sight_deg", "min_sight_found"}; {} otherwise.
    tiers: dict = field(default_factory=dict)


def _nontrivial(rows: sparse.spmatrix) -> sparse.csr_matrix:
    """The rows with at least two members (``x_i <= 1`` is already a bound)."""
    rows = sparse.csr_matrix(rows)
    return rows[np.diff(rows.indptr) >= 2]


def spread_cap(n_cameras: int, measure: str) -> float:
    """Separation beyond which a wider spread is no better [degrees] (see the module
    docstring): 90 for two cameras (their line angle), else 360/K (azimuth) or the simplex
    angle arccos(-1/(K-1)) (3-D)."""
    if n_cameras <= 1:
        return 0.0
    if n_cameras == 2:
        return 90.0
    if measure == "azimuth":
        return 360.0 / n_cameras
    return float(np.degrees(np.arccos(-1.0 / (n_cameras - 1))))


class Stages(Problem):
    """The summed-occlusion programme's stages on a :class:`~.problem.Problem`: the
    MILP solves (the lazy 3-D and line-of-sight cuts, the azimuth windows), the solver,
    the counters, and the cap centres found so far."""

    def __init__(self, cands, fixed, measure, min_sep, time_limit=None, *, solver, k_total=0, height_tiers=(), min_sight=0.0):
        super().__init__(cands, fixed, measure, min_sep, time_limit, k_total=k_total, height_tiers=height_tiers, min_sight=min_sight)
        # HiGHS's MIP presolve takes most of the time on the dense window models and
        # removes little (as for the azimuth models): off under the tier rule
        self.presolve = not self.tiered
        self.solver = solver
        positive = cands.cost[np.isfinite(cands.cost)]
        top = float(np.abs(positive).max()) if len(positive) else 0.0
        self.scale = top if top > 0 else 1.0
        self.n_solves = 0
        self.unsettled = 0  # spread probes given up after _MAX_PROBE_ROUNDS
        # Cap centres found by the lazy 3-D cuts, kept for later solves: a cap of radius
        # w/2 is a clique at width w wherever it is centred, so they stay valid.
        self.cap_centres = {False: [], True: [], "sight": []}

    # ------------------------------------------------------------------ one solve

    def solve(self, idx, k, width, *, line_width=None, bound=None, cuts=(), reduce=True, max_rounds=None):
        """Cheapest ``k`` of candidates ``idx`` pairwise at least ``width`` apart and, if
        ``line_width`` is given, with line angles at least that; with an optional cost
        ``bound`` and no-good ``cuts`` (lists of (member indices, rhs)).  Returns (chosen
        global indices or None, MilpResult of the last solve or None)."""
        idx = np.asarray(idx, dtype=np.int64)
        if self.tiered:
            return self._solve_tiered(idx, k, width, bound, cuts, max_rounds=max_rounds)
        if self.measure == "azimuth":
            return self._solve_azimuth(idx, k, width, line_width, bound, cuts, reduce)
        return self._solve_3d(idx, k, width, line_width, bound, cuts, max_rounds=max_rounds)

    def _extra_rows(self, idx, bound, cuts):
        rows, rhs = [], []
        pos = {int(g): i for i, g in enumerate(idx)}
        if bound is not None:
            rows.append(sparse.csr_matrix(self.c.cost[idx][None, :] / self.scale))
            rhs.append(bound / self.scale)
        for members, r in cuts:
            cols = sorted({pos[int(m)] for m in members if int(m) in pos})
            if cols:
                rows.append(sparse.csr_matrix((np.ones(len(cols)), (np.zeros(len(cols), int), cols)), shape=(1, len(idx))))
                rhs.append(r)
        return rows, rhs

    def _run(self, cost, k, rows, rhs, **kw):
        self.n_solves += 1
        a = sparse.vstack(rows).tocsr() if rows else None
        b = np.array(rhs, dtype=float) if rows else None
        return solve_binary(cost, k, rows=a, rhs=b, solver=self.solver, time_limit=self.remaining_for_solver(), **kw)

    def remaining_for_solver(self):
        r = self.remaining()
        return None if r is None else max(r, 1e-3)

    def _violations(self, chosen, width, line_width):
        """Pairs (i, j) of positions in ``chosen`` that break either separation."""
        k = len(chosen)
        if self.tiered:
            c, t = self.c, self.tier[chosen]
            bad = sep.tier_conflicts(c.azimuth[chosen], c.sight[chosen], t, c.azimuth[chosen], c.sight[chosen], t, width, self.min_sight)
            return np.nonzero(np.triu(bad, 1))
        bad = np.zeros((k, k), dtype=bool)
        if width > sep.ANGLE_TOL:
            bad |= sep.conflicts(self.separations(chosen), width)
        if line_width is not None and line_width > sep.ANGLE_TOL:
            bad |= sep.conflicts(self.separations(chosen, line=True), line_width)
        return np.nonzero(np.triu(bad, 1))

    def _solve_azimuth(self, idx, k, width, line_width, bound, cuts, reduce):
        c = self.c
        active = width > sep.ANGLE_TOL
        use_line = line_width is not None and line_width > sep.ANGLE_TOL
        reduced = reduce and (active or use_line) and not cuts
        if reduced:
            # One candidate per distinct azimuth: the cheapest, then the highest, then the first.
            group = np.unique(c.azimuth[idx], return_inverse=True)[1]
            order = np.lexsort((idx, -c.height[idx], c.cost[idx], group))
            first = np.ones(len(order), dtype=bool)
            first[1:] = group[order][1:] != group[order][:-1]
            idx = idx[order[first]]  # sorted by azimuth
        if len(idx) < k:
            return None, None
        rows, rhs = self._extra_rows(idx, bound, cuts)
        groups = windows = None
        if active:
            gaz, inverse = np.unique(c.azimuth[idx], return_inverse=True)
            windows = sep.azimuth_windows(gaz, width)
            if len(gaz) < len(idx):
                groups = sparse.csr_matrix((np.ones(len(idx)), (inverse, np.arange(len(idx)))), shape=(len(gaz), len(idx)))
                size = np.bincount(inverse, minlength=len(gaz))
                windows = windows[windows @ size >= 2]  # a window of one candidate says nothing
            else:
                windows = _nontrivial(windows[:, inverse])  # one item per azimuth: on the items
        if use_line:
            gal, inverse = np.unique(c.azimuth[idx] % 180.0, return_inverse=True)
            wl = _nontrivial(sep.azimuth_windows(gal, line_width, period=180.0)[:, inverse])
            if wl.shape[0]:
                rows.append(wl)
                rhs.extend([1.0] * wl.shape[0])
        res = self._run(c.cost[idx] / self.scale, k, rows, rhs, groups=groups, windows=windows, presolve=not reduced)
        if res.chosen is None:
            return None, res
        chosen = np.sort(idx[res.chosen])
        if len(self._violations(chosen, width, line_width)[0]):
            raise AssertionError("azimuth windows let a conflicting pair through")  # pragma: no cover
        return chosen, res

    def _solve_tiered(self, idx, k, width, bound, cuts, warm=True, max_rounds=None):
        """The tier rule: exact per-tier azimuth windows over (tier, azimuth) groups, and
        lazy 3-D cap cuts of diameter ``min_sight`` for the lines of sight, as in
        :meth:`_solve_3d` (a lattice first, then a cap on every too-close chosen pair)."""
        c = self.c
        idx = idx[self.tier[idx] != sep.NO_TIER]
        if len(idx) < k:
            return None, None
        w_sight = self.min_sight
        if warm and bound is None and not cuts and len(idx) > _WARM_UP_SIZE and w_sight > sep.ANGLE_TOL:
            # find the sight cuts where the cheap candidates are first (small models)
            cheap = idx[np.argsort(c.cost[idx], kind="stable")[: max(_WARM_UP_SIZE, len(idx) // 4)]]
            self._solve_tiered(np.sort(cheap), k, width, None, (), warm=False, max_rounds=max_rounds)
        rows, rhs = self._extra_rows(idx, bound, cuts)
        groups = windows = None
        if width > sep.ANGLE_TOL:
            groups, windows = sep.tier_windows(c.azimuth[idx], self.tier[idx], width)
        sight = c.sight[idx]
        caps = []
        if w_sight > sep.ANGLE_TOL and self.cap_centres["sight"]:
            # No lattice: the sight rule is a small one (15 degrees), rarely binding, and a
            # lattice of ~700 dense caps made every solve ten times slower than the lazy
            # rounds it saves.  Caps found before (warm-up, earlier solves) are kept.
            caps.append(sep.cap_cliques(sight, np.array(self.cap_centres["sight"]), w_sight))
        res = last = None
        for _ in range(_MAX_LAZY_ROUNDS if max_rounds is None else max_rounds):
            cap_rows = [m for m in caps if m.shape[0]]
            n_caps = sum(m.shape[0] for m in cap_rows)
            res = self._run(
                c.cost[idx] / self.scale, k, rows + cap_rows, rhs + [1.0] * n_caps, groups=groups, windows=windows, presolve=self.presolve
            )
            if res.chosen is None:
                if last is not None and (res.status == "time_limit" or self.out_of_time()):
                    # the time ran out inside this round's MILP: repair the last round's
                    # layout, whose relaxation still bounds the cost below
                    return self._repair(idx, idx[last.chosen], k, width, last)
                return None, res
            last = res
            bad_i, bad_j = self._violations(idx[res.chosen], width, None)
            if not len(bad_i):
                return np.sort(idx[res.chosen]), res
            ch = res.chosen
            d = sep.sight_angle(sight[ch][:, None, :], sight[ch][None, :, :])
            if np.any(d[bad_i, bad_j] >= w_sight - sep.ANGLE_TOL):  # pragma: no cover - the windows are exact
                raise AssertionError("tier windows let a conflicting pair through")
            # a cap on every too-close pair
            centres = np.array([sep.midpoint(sight[ch[a]], sight[ch[b]]) for a, b in zip(bad_i, bad_j)])
            self.cap_centres["sight"].extend(list(centres))
            caps.append(sep.cap_cliques(sight, centres, w_sight))
            if self.out_of_time():
                return self._repair(idx, idx[res.chosen], k, width, res)
        if max_rounds is not None:
            self.unsettled += 1
            return None, res
        raise CamplaceError(  # pragma: no cover - a safety net
            f"the line-of-sight cuts did not settle in {_MAX_LAZY_ROUNDS} rounds: set a time limit, or lower separation.min_sight_deg"
        )

    def _repair(self, idx, chosen, k, width, res):
        """Out of time in the lazy rounds: make the last (too close) layout feasible, by
        dropping the camera in most conflicts until none is left, then adding the cheapest
        candidates of ``idx`` that fit.  The relaxation's optimum bounds the cost below,
        so the layout comes with a proven gap (status 'time_limit')."""
        c = self.c
        chosen = [int(i) for i in chosen]
        while True:
            ch = np.array(chosen, dtype=np.int64)
            t = self.tier[ch]
            bad = np.triu(sep.tier_conflicts(c.azimuth[ch], c.sight[ch], t, c.azimuth[ch], c.sight[ch], t, width, self.min_sight), 1)
            bad = bad | bad.T
            if not bad.any():
                break
            n_bad = bad.sum(axis=1)
            worst = np.flatnonzero(n_bad == n_bad.max())
            chosen.pop(int(worst[np.argmax(c.cost[ch[worst]])]))
        # the cheapest candidates that fit, in cost order: one conflict test of every
        # candidate per camera added (a test per candidate took 6 s on 40,000)
        order = idx[np.argsort(c.cost[idx], kind="stable")]
        free = ~np.isin(order, chosen)

        def clear(cams):
            cams = np.asarray(cams, dtype=np.int64)
            bad = sep.tier_conflicts(
                c.azimuth[order], c.sight[order], self.tier[order], c.azimuth[cams], c.sight[cams], self.tier[cams], width, self.min_sight
            )
            return ~bad.any(axis=1)

        if chosen:
            free &= clear(chosen)
        while len(chosen) < k and free.any():
            i = int(order[np.argmax(free)])
            chosen.append(i)
            free &= clear([i])
            free[order == i] = False
        if len(chosen) < k:
            return None, res
        chosen = np.sort(np.array(chosen, dtype=np.int64))
        cost = float(c.cost[chosen].sum()) / self.scale
        lower = res.objective if res.status == "optimal" and np.isfinite(res.objective) else np.nan
        gap = (cost - lower) / abs(cost) if np.isfinite(lower) and cost != 0 else np.nan
        return chosen, dataclasses.replace(res, status="time_limit", gap=float(max(0.0, gap)) if np.isfinite(gap) else np.nan)

    def _solve_3d(self, idx, k, width, line_width, bound, cuts, warm=True, max_rounds=None):
        c = self.c
        if len(idx) < k:
            return None, None
        if warm and bound is None and not cuts and len(idx) > _WARM_UP_SIZE and width > sep.ANGLE_TOL:
            # Most lazy rounds are spent where the cheap candidates are: find those cuts
            # on the cheapest quarter first (small, fast models), then solve them all.
            cheap = idx[np.argsort(c.cost[idx], kind="stable")[: max(_WARM_UP_SIZE, len(idx) // 4)]]
            self._solve_3d(np.sort(cheap), k, width, line_width, None, (), warm=False)
        base_rows, base_rhs = self._extra_rows(idx, bound, cuts)
        sight = c.sight[idx]
        widths = [(w, line) for w, line in ((width, False), (line_width, True)) if w is not None and w > sep.ANGLE_TOL]
        caps = []
        for w, line in widths:
            # A lattice of cap centres half the width apart covers the closest pairs; the
            # lazy cuts take the rest.  (Denser lattices cover more pairs but make every
            # solve slower, and save few rounds: the rounds are spent on pairs just under
            # the width, which no lattice covers.)
            step = np.radians(w) / 2.0
            n_centres = int(min(20000, max(12, np.ceil(4 * np.pi / step**2))))
            centres = sep.fibonacci_sphere(n_centres)
            if self.cap_centres[line]:
                centres = np.vstack([centres, np.array(self.cap_centres[line])])
            caps.append(sep.cap_cliques(sight, centres, w, line))
        res = None
        for _ in range(_MAX_LAZY_ROUNDS if max_rounds is None else max_rounds):
            cap_rows = [m for m in caps if m.shape[0]]
            n_caps = sum(m.shape[0] for m in cap_rows)
            res = self._run(c.cost[idx] / self.scale, k, base_rows + cap_rows, base_rhs + [1.0] * n_caps)
            if res.chosen is None:
                return None, res
            bad_i, bad_j = self._violations(idx[res.chosen], width, line_width)
            if not len(bad_i):
                return np.sort(idx[res.chosen]), res
            for a, b in zip(res.chosen[bad_i], res.chosen[bad_j]):
                s1, s2 = sight[a], sight[b]
                for w, line in widths:
                    if line:
                        d = sep.line_angle(sep.sight_angle(s1, s2))
                        centre = sep.midpoint(s1, -s2 if float(s1 @ s2) < 0 else s2)
                    else:
                        d = sep.sight_angle(s1, s2)
                        centre = sep.midpoint(s1, s2)
                    if d < w - sep.ANGLE_TOL:
                        self.cap_centres[line].append(centre)
                        caps.append(sep.cap_cliques(sight, centre[None, :], w, line))
            if self.out_of_time():
                return None, res
        if max_rounds is not None:
            self.unsettled += 1
            return None, res
        raise CamplaceError(  # pragma: no cover - a safety net
            f"the 3-D separation cuts did not settle in {_MAX_LAZY_ROUNDS} rounds (the request is at or near "
            f"the most cameras that fit): set a time limit, or ask for fewer cameras, a smaller minimum "
            f"separation or 'azimuth' separation"
        )


def place(
    cands: Candidates,
    cameras: int,
    *,
    fixed: Fixed | None = None,
    measure: str = schema.default("separation.measure"),
    min_separation_deg: float = schema.default("separation.min_deg"),
    solver: str | None = None,
    time_limit: float | None = None,
    tie_tolerance: float = 1e-6,
    spread: bool = True,
    alternatives: int = 0,
    alternative_radius: float = ALTERNATIVE_RADIUS,
    height_tiers=(),
    min_sight_deg: float = schema.default("separation.min_sight_deg"),
) -> Placement:
    """Choose ``cameras - len(fixed)`` candidates: least summed cost, every pair (and every
    candidate to every kept camera) at least ``min_separation_deg`` apart.

    Parameters
    ----------
    cands : Candidates
    cameras : int
        Total number of cameras, kept ones included.
    fixed : Fixed, optional
        Kept cameras.
    measure : {'azimuth', '3d'}
    min_separation_deg : float
        Minimum separation [degrees].
    solver : str, optional
        cvxpy MILP solver name; default HiGHS.
    time_limit : float, optional
        Wall-time budget [s] for all stages together.
    tie_tolerance : float
        Relative cost tolerance of the spread stage (0 = exact ties only).
    spread : bool
        Run the spread stage.
    alternatives : int
        Number of alternative layouts wanted.
    alternative_radius : float
        Radius [m] an alternative must move at least one camera beyond.
    height_tiers : sequence of (low, high) or 'ceiling'
        The lab's ``mounting.tiers``.  When ``cameras * min_separation_deg > 360`` the
        tier rule replaces the pairwise rule: ``min_separation_deg`` in azimuth between
        cameras of one tier, ``min_sight_deg`` between any two lines of sight
        (:mod:`camplace.optimise.separation`, "height tiers"); candidates in no tier are
        not used.
    min_sight_deg : float
        Least 3-D angle between any two cameras' lines of sight under the tier rule
        [degrees].

    Raises
    ------
    InfeasibleError
        With one line naming the constraint that cannot be met.
    """
    k_total, min_sep, measure = check_request(cameras, min_separation_deg, measure)
    solver = resolve_solver(solver, time_limit)
    if not (tie_tolerance >= 0):
        raise ConfigError(f"tie_tolerance must be at least 0, got {tie_tolerance!r}")
    if int(alternatives) != alternatives or alternatives < 0:
        raise ConfigError(f"alternatives must be a whole number of at least 0, got {alternatives!r}")
    if not (alternative_radius >= 0):
        raise ConfigError(f"alternative_radius must be at least 0 m, got {alternative_radius!r}")
    ctx = Stages.define(
        cands,
        cameras,
        fixed=fixed,
        measure=measure,
        min_separation_deg=min_sep,
        min_sight_deg=min_sight_deg,
        height_tiers=height_tiers,
        time_limit=time_limit,
        solver=solver,
    )
    k = ctx.k
    words = measure_words(measure)
    if k == 0:
        return Placement((), 0.0, "optimal", 0.0, 0.0, 0, 0, 0, ctx.min_separation([]), {"stage": "none"}, ())

    allowed = ctx.clear_of_fixed(np.arange(cands.n), min_sep)
    check_fit(ctx, k_total, k, allowed, words)

    # Stage 1: least occlusion.
    chosen, res = ctx.solve(allowed, k, min_sep)
    if chosen is None:
        if ctx.out_of_time() or (res is not None and res.status == "time_limit"):
            raise InfeasibleError(
                f"no layout found within the time limit of {time_limit:g} s: allow more time or use a coarser candidate spacing"
            )
        raise InfeasibleError(infeasible_message(ctx, k_total, k, allowed, words))
    stage1 = res
    cost = float(cands.cost[chosen].sum())
    notes = []
    if stage1.status == "time_limit":
        notes.append("stage 1 stopped at the time limit: the layout may not be optimal")

    # Stage 2: widest spread among ties.
    spread_info = {"stage": "skipped"}
    if spread and stage1.status == "optimal" and k_total >= 2:
        chosen, spread_info = _spread(ctx, chosen, cost, k, k_total, allowed, tie_tolerance)
        cost = float(cands.cost[chosen].sum())

    # Stage 3: alternatives.
    alts = []
    if alternatives and not ctx.out_of_time():
        alts = _alternatives(ctx, chosen, k, allowed, int(alternatives), float(alternative_radius), notes)

    return Placement(
        chosen=tuple(int(i) for i in chosen),
        cost=cost,
        status=stage1.status,
        gap=stage1.gap,
        time_s=time.perf_counter() - ctx.t0,
        n_constraints=stage1.n_rows,
        n_variables=stage1.n_vars,
        n_solves=ctx.n_solves,
        min_separation_found=ctx.min_separation(chosen),
        spread=spread_info,
        alternatives=tuple(alts),
        notes=tuple(notes),
        tiers=_tier_info(ctx, chosen),
    )


def _tier_info(ctx: Stages, chosen) -> dict:
    if not ctx.tiered:
        return {}
    chosen = np.asarray(chosen, dtype=np.int64)
    return {
        "tiers": ctx.height_tiers,
        "tier": tuple(int(t) for t in ctx.tier[chosen]),
        "min_sight_deg": ctx.min_sight,
        "min_sight_found": ctx.min_sight_found(chosen),
    }


def _spread(ctx, chosen, cost, k, k_total, allowed, tie_tolerance):
    """Stage 2: among layouts within the tie tolerance, the widest smallest separation."""
    c = ctx.c
    line = k_total == 2
    cap = spread_cap(k_total, ctx.measure)
    if ctx.tiered:
        # some tier holds at least ceil(K / T) cameras, so its smallest gap is at most
        # 360 / ceil(K / T): no layout is more spread than that
        n_t = max(1, len((set(ctx.tier[allowed].tolist()) | set(ctx.ftier.tolist())) - {sep.NO_TIER}))
        cap = 360.0 / int(np.ceil(k_total / n_t))
    bound = cost * (1.0 + tie_tolerance) + 1e-9 * ctx.scale
    current = ctx.min_separation(chosen, line)
    info = {"stage": "tie-break", "cap_deg": cap, "measure": "line angle" if line else "separation", "probes": 0}
    if not np.isfinite(current) or current >= cap - 1e-9:
        info.update(stage="already widest", min_separation_deg=current)
        return chosen, info
    # Candidates that can be in a layout within the bound, whatever the separation.
    a_cost = c.cost[allowed]
    order = np.sort(a_cost)
    s_k, s_k1 = order[:k].sum(), order[: k - 1].sum()
    rank = np.empty(len(allowed), dtype=np.int64)
    rank[np.lexsort((allowed, a_cost))] = np.arange(len(allowed))
    others = np.where(rank < k - 1, s_k - a_cost, s_k1)
    ties = allowed[a_cost + others <= bound]
    info["tie_candidates"] = int(len(ties))
    if len(ties) <= k:
        info.update(stage="unique optimum", min_separation_deg=current)
        return chosen, info
    # Probe just above the current spread first (a unique optimum is proven in one
    # probe), then the cap (evenly spread ties in one more), then bisect between.
    best, lo, hi = chosen, current, cap
    probe = min(cap, lo + SPREAD_RESOLUTION)
    first = True
    while True:
        if ctx.out_of_time():
            info["stopped"] = "time limit"
            break
        pool = ctx.clear_of_fixed(ties, probe, line)
        got = None
        if len(pool) >= k:
            if line:
                got, _ = ctx.solve(pool, k, ctx.min_sep, line_width=probe, bound=bound, max_rounds=_MAX_PROBE_ROUNDS)
            else:
                got, _ = ctx.solve(pool, k, max(probe, ctx.min_sep), bound=bound, max_rounds=_MAX_PROBE_ROUNDS)
        info["probes"] += 1
        if got is not None and float(c.cost[got].sum()) <= bound + 1e-7 * ctx.scale:
            best = got
            lo = max(probe, ctx.min_separation(got, line))
        else:
            hi = probe
        if hi - lo <= SPREAD_RESOLUTION or lo >= cap - 1e-9:
            break
        probe = cap if first else 0.5 * (lo + hi)
        first = False
    info["min_separation_deg"] = ctx.min_separation(best, line)
    if ctx.unsettled:
        info["unsettled_probes"] = ctx.unsettled  # counted as failed: the spread may be a little short
    return best, info


def _neighbourhoods(ctx, layout, allowed, radius):
    pos = ctx.c.position
    out = []
    for j in layout:
        d = np.linalg.norm(pos[allowed] - pos[j], axis=1)
        members = allowed[d <= radius + 1e-9]
        if j not in set(members.tolist()):
            members = np.append(members, j)
        out.append(members)
    return out


def _alternatives(ctx, chosen, k, allowed, count, radius, notes):
    cuts = []
    found = []
    layouts = [np.asarray(chosen)]
    for _ in range(count):
        if ctx.out_of_time():
            notes.append("alternatives stopped at the time limit")
            break
        hoods = _neighbourhoods(ctx, layouts[-1], allowed, radius)
        cuts.append((np.concatenate(hoods), len(layouts[-1]) - 1))
        try:
            got, res = ctx.solve(allowed, k, ctx.min_sep, cuts=cuts, reduce=False)
        except CamplaceError:  # the 3-D cuts did not settle: keep what was found
            notes.append("alternatives stopped: the 3-D separation cuts did not settle")
            break
        if got is None:
            if res is not None and res.status == "time_limit":
                notes.append("alternatives stopped at the time limit")
            else:
                notes.append(f"only {len(found)} alternative layout{'s' if len(found) != 1 else ''} exist")
            break
        found.append(Alternative(tuple(int(i) for i in got), float(ctx.c.cost[got].sum())))
        layouts.append(got)
    return found
