"""Choosing K candidates: least occlusion, then widest spread, then alternatives.

This layer sees only :class:`~camplace.optimise.candidates.Candidates` (arrays) and the
kept cameras as a :class:`Fixed` set of directions; it knows nothing of maps or labs, so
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

import time
from dataclasses import dataclass, field

import numpy as np
from scipy import sparse

from camplace.config import schema
from camplace.errors import CamplaceError, ConfigError, InfeasibleError
from camplace.optimise import separation as sep
from camplace.optimise.candidates import Candidates
from camplace.optimise.milp import resolve_solver, solve_binary
from camplace.model import CEILING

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
class Fixed:
    """Cameras that stay: names, azimuth (m,) [degrees], sight (m, 3) unit vectors from the
    target, and their cost (m,) (NaN if not evaluated)."""

    names: tuple[str, ...] = ()
    azimuth: np.ndarray = field(default_factory=lambda: np.zeros(0))
    sight: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    cost: np.ndarray = field(default_factory=lambda: np.zeros(0))
    #: (m,) mounting height above the floor [m] (NaN: unknown) and (m,) bool: on the
    #: ceiling; they place a kept camera in its height tier (``mounting.tiers``).
    height: np.ndarray = field(default_factory=lambda: np.zeros(0))
    on_ceiling: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))

    def __post_init__(self):
        m = len(self.names)
        object.__setattr__(self, "names", tuple(self.names))
        object.__setattr__(self, "azimuth", np.asarray(self.azimuth, dtype=float).reshape(m))
        object.__setattr__(self, "sight", np.asarray(self.sight, dtype=float).reshape(m, 3))
        cost = np.asarray(self.cost, dtype=float).reshape(-1)
        object.__setattr__(self, "cost", cost if len(cost) == m else np.full(m, np.nan))
        height = np.asarray(self.height, dtype=float).reshape(-1)
        object.__setattr__(self, "height", height if len(height) == m else np.full(m, np.nan))
        ceil = np.asarray(self.on_ceiling, dtype=bool).reshape(-1)
        object.__setattr__(self, "on_ceiling", ceil if len(ceil) == m else np.zeros(m, dtype=bool))

    def __len__(self) -> int:
        return len(self.names)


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


def _on_ceiling(cands: Candidates) -> np.ndarray:
    """(n,) bool: candidates mounted on the ceiling."""
    names = np.array([n == CEILING for n in cands.surface_names] + [False], dtype=bool)
    return names[np.asarray(cands.surface, dtype=np.int64)] if cands.n else np.zeros(0, dtype=bool)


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


def check_request(cameras, min_separation_deg, measure) -> tuple[int, float, str]:
    """Validate the request's numbers; ConfigError names the option."""
    try:
        k = int(cameras)
    except (TypeError, ValueError):
        raise ConfigError(f"cameras must be a whole number, got {cameras!r}") from None
    if k != cameras or k < 1:
        raise ConfigError(f"cameras must be a whole number of at least 1, got {cameras!r}")
    try:
        s = float(min_separation_deg)
    except (TypeError, ValueError):
        raise ConfigError(f"min_separation_deg must be an angle in degrees, got {min_separation_deg!r}") from None
    if not (0.0 <= s <= 180.0):
        raise ConfigError(f"min_separation_deg must be between 0 and 180 degrees, got {min_separation_deg!r}")
    if measure not in sep.MEASURES:
        raise ConfigError(f"separation must be one of {', '.join(sep.MEASURES)}, got {measure!r}")
    return k, s, measure


def _measure_words(measure: str) -> str:
    return "azimuth" if measure == "azimuth" else "3-D"


class _Context:
    """What every stage needs: the data, the options, the clock and the counters."""

    def __init__(self, cands, fixed, measure, min_sep, solver, time_limit, *, k_total=0, height_tiers=(), min_sight=0.0):
        self.c = cands
        self.fixed = fixed
        self.measure = measure
        self.min_sep = min_sep
        # The tier rule (separation.py, "height tiers"): on when the lab has tiers and
        # K * min_sep > 360.  self.tier / self.ftier: tier of each candidate / kept camera.
        self.height_tiers = tuple(height_tiers or ())
        self.tiered = sep.tiered_active(k_total, min_sep, self.height_tiers)
        self.min_sight = float(min_sight) if self.tiered else 0.0
        self.tier = self.ftier = None
        # HiGHS's MIP presolve takes most of the time on the dense window models and
        # removes little (as for the azimuth models): off under the tier rule
        self.presolve = not self.tiered
        if self.tiered:
            self.tier = sep.tier_of(cands.height, _on_ceiling(cands), self.height_tiers)
            self.ftier = sep.tier_of(fixed.height, fixed.on_ceiling, self.height_tiers)
        self.solver = solver
        self.t0 = time.perf_counter()
        self.deadline = None if time_limit is None else self.t0 + float(time_limit)
        positive = cands.cost[np.isfinite(cands.cost)]
        top = float(np.abs(positive).max()) if len(positive) else 0.0
        self.scale = top if top > 0 else 1.0
        self.n_solves = 0
        self.unsettled = 0  # spread probes given up after _MAX_PROBE_ROUNDS
        # Cap centres found by the lazy 3-D cuts, kept for later solves: a cap of radius
        # w/2 is a clique at width w wherever it is centred, so they stay valid.
        self.cap_centres = {False: [], True: [], "sight": []}

    def remaining(self) -> float | None:
        if self.deadline is None:
            return None
        return self.deadline - time.perf_counter()

    def out_of_time(self) -> bool:
        r = self.remaining()
        return r is not None and r <= 0

    # ------------------------------------------------------------------ geometry

    def separations(self, idx: np.ndarray, line: bool = False) -> np.ndarray:
        """(n, n) separations between candidates ``idx`` under the active measure (the
        tier rule: within-tier azimuth, ``inf`` across tiers)."""
        c = self.c
        if self.tiered:
            return sep.tier_separation(c.azimuth[idx], self.tier[idx], c.azimuth[idx], self.tier[idx])
        if self.measure == "azimuth":
            return sep.circular_difference(c.azimuth[idx][:, None], c.azimuth[idx][None, :], 180.0 if line else 360.0)
        a = sep.sight_angle(c.sight[idx][:, None, :], c.sight[idx][None, :, :])
        return sep.line_angle(a) if line else a

    def to_fixed(self, idx: np.ndarray, line: bool = False) -> np.ndarray:
        """(n, m) separations between candidates ``idx`` and the kept cameras."""
        c, f = self.c, self.fixed
        if self.tiered:
            return sep.tier_separation(c.azimuth[idx], self.tier[idx], f.azimuth, self.ftier)
        if self.measure == "azimuth":
            return sep.circular_difference(c.azimuth[idx][:, None], f.azimuth[None, :], 180.0 if line else 360.0)
        a = sep.sight_angle(c.sight[idx][:, None, :], f.sight[None, :, :])
        return sep.line_angle(a) if line else a

    def clear_of_fixed(self, idx: np.ndarray, width: float, line: bool = False) -> np.ndarray:
        """The candidates of ``idx`` at least ``width`` from every kept camera."""
        if self.tiered:
            idx = idx[self.tier[idx] != sep.NO_TIER]
            if not len(self.fixed):
                return idx
            c, f = self.c, self.fixed
            bad = sep.tier_conflicts(c.azimuth[idx], c.sight[idx], self.tier[idx], f.azimuth, f.sight, self.ftier,
                                     width, self.min_sight)
            return idx[~np.any(bad, axis=1)]
        if not len(self.fixed) or width <= sep.ANGLE_TOL:
            return idx
        d = self.to_fixed(idx, line)
        return idx[~np.any(sep.conflicts(d, width), axis=1)]

    def min_separation(self, chosen, line: bool = False) -> float:
        """Smallest separation over pairs involving at least one placed camera."""
        chosen = np.asarray(chosen, dtype=np.int64)
        vals = []
        if len(chosen) >= 2:
            d = self.separations(chosen, line)
            vals.append(d[np.triu_indices(len(chosen), 1)])
        if len(chosen) and len(self.fixed):
            vals.append(self.to_fixed(chosen, line).ravel())
        vals = [v for v in vals if len(v)]
        if not vals:
            return float("nan")
        low = float(np.concatenate(vals).min())
        return low if np.isfinite(low) else float("nan")

    def min_sight_found(self, chosen) -> float:
        """Smallest 3-D angle between lines of sight over pairs involving a placed camera."""
        c, f = self.c, self.fixed
        chosen = np.asarray(chosen, dtype=np.int64)
        s = np.vstack([c.sight[chosen], f.sight])
        if len(s) < 2 or not len(chosen):
            return float("nan")
        d = sep.sight_angle(s[:, None, :], s[None, :, :])
        d = d[: len(chosen)]
        mask = np.ones_like(d, dtype=bool)
        mask[:, : len(chosen)] = np.triu(np.ones((len(chosen), len(chosen)), dtype=bool), 1)
        return float(d[mask].min()) if mask.any() else float("nan")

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
            bad = sep.tier_conflicts(c.azimuth[chosen], c.sight[chosen], t, c.azimuth[chosen], c.sight[chosen], t,
                                     width, self.min_sight)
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
                groups = sparse.csr_matrix(
                    (np.ones(len(idx)), (inverse, np.arange(len(idx)))), shape=(len(gaz), len(idx))
                )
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
            res = self._run(c.cost[idx] / self.scale, k, rows + cap_rows, rhs + [1.0] * n_caps, groups=groups,
                            windows=windows, presolve=self.presolve)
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
            f"the line-of-sight cuts did not settle in {_MAX_LAZY_ROUNDS} rounds: set a time limit, or lower "
            f"separation.min_sight_deg"
        )

    def _repair(self, idx, chosen, k, width, res):
        """Out of time in the lazy rounds: make the last (too close) layout feasible, by
        dropping the camera in most conflicts until none is left, then adding the cheapest
        candidates of ``idx`` that fit.  The relaxation's optimum bounds the cost below,
        so the layout comes with a proven gap (status 'time_limit')."""
        import dataclasses

        c = self.c
        chosen = [int(i) for i in chosen]
        while True:
            ch = np.array(chosen, dtype=np.int64)
            t = self.tier[ch]
            bad = np.triu(sep.tier_conflicts(c.azimuth[ch], c.sight[ch], t, c.azimuth[ch], c.sight[ch], t,
                                             width, self.min_sight), 1)
            bad = bad | bad.T
            if not bad.any():
                break
            n_bad = bad.sum(axis=1)
            worst = np.flatnonzero(n_bad == n_bad.max())
            chosen.pop(int(worst[np.argmax(c.cost[ch[worst]])]))
        for i in idx[np.argsort(c.cost[idx], kind="stable")]:
            if len(chosen) >= k:
                break
            if int(i) in chosen:
                continue
            ch = np.array(chosen, dtype=np.int64)
            if not len(ch) or not sep.tier_conflicts(c.azimuth[[i]], c.sight[[i]], self.tier[[i]], c.azimuth[ch],
                                                      c.sight[ch], self.tier[ch], width, self.min_sight).any():
                chosen.append(int(i))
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
    fixed = Fixed() if fixed is None else fixed
    k_total, min_sep, measure = check_request(cameras, min_separation_deg, measure)
    solver = resolve_solver(solver, time_limit)
    if not (tie_tolerance >= 0):
        raise ConfigError(f"tie_tolerance must be at least 0, got {tie_tolerance!r}")
    if int(alternatives) != alternatives or alternatives < 0:
        raise ConfigError(f"alternatives must be a whole number of at least 0, got {alternatives!r}")
    if not (alternative_radius >= 0):
        raise ConfigError(f"alternative_radius must be at least 0 m, got {alternative_radius!r}")
    min_sight = check_sight(min_sight_deg)
    ctx = _Context(cands, fixed, measure, min_sep, solver, time_limit, k_total=k_total, height_tiers=height_tiers,
                   min_sight=min_sight)
    m = len(fixed)
    k = k_total - m
    words = _measure_words(measure)
    _check_fixed(ctx, k_total)
    if k == 0:
        return Placement((), 0.0, "optimal", 0.0, 0.0, 0, 0, 0, ctx.min_separation([]), {"stage": "none"}, ())

    allowed = ctx.clear_of_fixed(np.arange(cands.n), min_sep)
    _check_fit(ctx, k_total, k, allowed, words)

    # Stage 1: least occlusion.
    chosen, res = ctx.solve(allowed, k, min_sep)
    if chosen is None:
        if ctx.out_of_time() or (res is not None and res.status == "time_limit"):
            raise InfeasibleError(
                f"no layout found within the time limit of {time_limit:g} s: "
                f"allow more time or use a coarser candidate spacing"
            )
        raise InfeasibleError(_infeasible_message(ctx, k_total, k, allowed, words))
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


def check_sight(min_sight_deg) -> float:
    """Validate ``min_sight_deg``; ConfigError names the key."""
    try:
        s = float(min_sight_deg)
    except (TypeError, ValueError):
        raise ConfigError(f"separation.min_sight_deg must be an angle in degrees, got {min_sight_deg!r}") from None
    if not (0.0 <= s < 180.0):
        raise ConfigError(f"separation.min_sight_deg must be at least 0 and below 180 degrees, got {min_sight_deg!r}")
    return s


def _tier_info(ctx: _Context, chosen) -> dict:
    if not ctx.tiered:
        return {}
    chosen = np.asarray(chosen, dtype=np.int64)
    return {
        "tiers": ctx.height_tiers,
        "tier": tuple(int(t) for t in ctx.tier[chosen]),
        "min_sight_deg": ctx.min_sight,
        "min_sight_found": ctx.min_sight_found(chosen),
    }


def _check_fixed(ctx: _Context, k_total: int) -> None:
    f = ctx.fixed
    m = len(f)
    if k_total < m:
        raise InfeasibleError(
            f"{k_total} camera{'s' if k_total != 1 else ''} requested but {m} are kept "
            f"({', '.join(f.names)}): ask for at least {m}"
        )
    if m >= 2 and ctx.tiered:
        bad = np.triu(sep.tier_conflicts(f.azimuth, f.sight, ctx.ftier, f.azimuth, f.sight, ctx.ftier,
                                         ctx.min_sep, ctx.min_sight), 1)
        if bad.any():
            i, j = (int(v[0]) for v in np.nonzero(bad))
            same = sep.tier_separation(f.azimuth[[i]], ctx.ftier[[i]], f.azimuth[[j]], ctx.ftier[[j]])[0, 0]
            if same < ctx.min_sep - sep.ANGLE_TOL:
                raise InfeasibleError(
                    f"kept cameras {f.names[i]} and {f.names[j]} are {same:.1f}° apart in azimuth in one tier "
                    f"(mounting.tiers), below the {ctx.min_sep:g}° minimum separation"
                )
            d = float(sep.sight_angle(f.sight[i], f.sight[j]))
            raise InfeasibleError(
                f"kept cameras {f.names[i]} and {f.names[j]} have lines of sight {d:.1f}° apart, below "
                f"separation.min_sight_deg ({ctx.min_sight:g}°)"
            )
        return
    if m >= 2 and ctx.min_sep > sep.ANGLE_TOL:
        if ctx.measure == "azimuth":
            d = sep.circular_difference(f.azimuth[:, None], f.azimuth[None, :])
        else:
            d = sep.sight_angle(f.sight[:, None, :], f.sight[None, :, :])
        bad = np.triu(sep.conflicts(d, ctx.min_sep), 1)
        if bad.any():
            dd = np.where(bad, d, np.inf)
            i, j = np.unravel_index(np.argmin(dd), dd.shape)
            raise InfeasibleError(
                f"kept cameras {f.names[i]} and {f.names[j]} are {d[i, j]:.1f}° apart "
                f"({_measure_words(ctx.measure)}), below the {ctx.min_sep:g}° minimum separation"
            )


def _who(k_total: int, fixed: Fixed) -> str:
    s = f"{k_total} camera{'s' if k_total != 1 else ''}"
    if len(fixed):
        s += f" ({len(fixed)} kept: {', '.join(fixed.names)})"
    return s


def _check_fit(ctx: _Context, k_total: int, k: int, allowed: np.ndarray, words: str) -> None:
    c, f, s = ctx.c, ctx.fixed, ctx.min_sep
    surfaces = ", ".join(c.surface_names) if any(c.surface_names) else "the candidates"
    if ctx.tiered:
        _check_fit_tiers(ctx, k_total, k, allowed)
        return
    if len(allowed) == 0:
        raise InfeasibleError(
            f"no candidate left: every candidate is within {s:g}° ({words}) of a kept camera "
            f"({', '.join(f.names)})"
        )
    if ctx.measure == "azimuth" and s > sep.ANGLE_TOL:
        circle = int(np.floor(360.0 / s + 1e-9))
        if k_total > circle:
            raise InfeasibleError(
                f"{k_total} cameras at {s:g}° minimum azimuth separation cannot fit: "
                f"at most {circle} fit around the target (360°/{s:g}°){_fit_hint(ctx, k_total, k)}"
            )
        fit = sep.max_fit_azimuth(c.azimuth[allowed], s, f.azimuth)
        if k > fit:
            if len(f):
                raise InfeasibleError(
                    f"{_who(k_total, f)} at {s:g}° minimum azimuth separation cannot fit: "
                    f"at most {fit} more fit beside the kept cameras on {surfaces}{_fit_hint(ctx, k_total, k)}"
                )
            raise InfeasibleError(
                f"{k_total} cameras at {s:g}° minimum azimuth separation cannot fit: "
                f"at most {fit} fit on {surfaces}{_fit_hint(ctx, k_total, k)}"
            )
    elif k > len(allowed):
        raise InfeasibleError(
            f"{_who(k_total, f)} cannot fit: only {len(allowed)} candidate"
            f"{'s are' if len(allowed) != 1 else ' is'} left on {surfaces}"
        )


def _azimuth_fits(ctx: _Context):
    """width [degrees] -> how many new cameras fit in azimuth on every candidate, beside
    the kept cameras (exact: :func:`~.separation.max_fit_azimuth`)."""
    az, faz = ctx.c.azimuth, ctx.fixed.azimuth
    return lambda w: sep.max_fit_azimuth(az, w, faz)


def _kept_spread(ctx: _Context, tiered: bool = False, tier=None) -> float:
    """Smallest separation among the kept cameras [degrees] (360 with fewer than two)."""
    f = ctx.fixed
    if len(f) < 2:
        return 360.0
    if tiered:
        d = sep.tier_separation(f.azimuth, tier, f.azimuth, tier)
    else:
        d = sep.circular_difference(f.azimuth[:, None], f.azimuth[None, :])
    d = d[np.triu_indices(len(f), 1)]
    return float(min(360.0, d.min()))


def _fit_hint(ctx: _Context, k_total: int, k: int) -> str:
    """What would fit, computed: the widest azimuth minimum at which the K cameras fit on
    these candidates, and, when the lab has no tiers, the fewest equal height tiers of the
    candidates' band (plus the ceiling, if it has candidates) in which they fit at the
    requested minimum (within-tier azimuth; the line-of-sight minimum is not counted)."""
    s = ctx.min_sep
    hi = min(360.0 / k_total, _kept_spread(ctx))
    widest = sep.widest_fit(_azimuth_fits(ctx), k, hi=hi, resolution=0.1)
    parts = []
    if widest > 0:
        parts.append(f"{k_total} fit at {widest:g}° or less")
    else:
        parts.append(f"{k_total} do not fit at any separation")
    if ctx.height_tiers or k_total * s <= 360.0 or s <= sep.ANGLE_TOL:
        return "; " + parts[0]
    tiers = _suggest_tiers(ctx, k)
    if tiers is not None:
        parts.append(f"or at {s:g}° in {len(tiers)} height tiers (mounting.tiers: {_show_tiers(tiers)})")
    return "; " + ", ".join(parts)


def _show_tiers(tiers) -> str:
    return "[" + ", ".join(t if isinstance(t, str) else f"[{t[0]:g}, {t[1]:g}]" for t in tiers) + "]"


def _suggest_tiers(ctx: _Context, k: int, most: int = 4):
    """The fewest (2 to ``most``) equal bands of the wall candidates' heights (rounded to
    5 cm), plus the ceiling as a tier when it has candidates, in which ``k`` new cameras
    fit at the minimum separation within each tier; None if none do."""
    c, f = ctx.c, ctx.fixed
    ceil = _on_ceiling(c)
    h = c.height[~ceil]
    extra = [sep.CEILING_TIER] if ceil.any() else []
    if not len(h):
        return None
    lo, hi = float(np.floor(h.min() * 20) / 20), float(np.ceil(h.max() * 20) / 20)
    for n in range(1 if extra else 2, most + 1):
        edges = np.round(np.linspace(lo, hi, n + 1), 2)
        tiers = [(float(a), float(b)) for a, b in zip(edges[:-1], edges[1:]) if b > a] + extra
        if len(tiers) < 2:
            continue
        t = sep.tier_of(c.height, ceil, tiers)
        ft = sep.tier_of(f.height, f.on_ceiling, tiers)
        if sum(sep.max_fit_tiers(c.azimuth, t, ctx.min_sep, f.azimuth, ft).values()) >= k:
            return tiers
    return None


def _check_fit_tiers(ctx: _Context, k_total: int, k: int, allowed: np.ndarray) -> None:
    c, f, s = ctx.c, ctx.fixed, ctx.min_sep
    n_t = len(ctx.height_tiers)
    where = f"the lab's {n_t} tier{'s' if n_t != 1 else ''} (mounting.tiers)"
    if len(allowed) == 0:
        raise InfeasibleError(
            f"{_who(k_total, f)} at {s:g}° within a tier cannot fit: no candidate is in {where}"
            + (" clear of the kept cameras" if len(f) else "")
        )
    per = sep.max_fit_tiers(c.azimuth, ctx.tier, s, f.azimuth, ctx.ftier)
    total = sum(per.values())
    if k > total:
        fits = lambda w: sum(sep.max_fit_tiers(c.azimuth, ctx.tier, w, f.azimuth, ctx.ftier).values())
        widest = sep.widest_fit(fits, k, hi=min(360.0, _kept_spread(ctx, True, ctx.ftier)), resolution=0.1)
        counts = " + ".join(str(per[t]) for t in sorted(per))
        more = " more" if len(f) else ""
        tail = f"{k_total} fit at {widest:g}° or less within a tier" if widest > 0 else f"{k_total} do not fit at any separation"
        raise InfeasibleError(
            f"{_who(k_total, f)} at {s:g}° minimum azimuth separation within a tier cannot fit in {where}: "
            f"at most {total}{more} fit ({counts}, tier by tier); {tail}"
        )


def _infeasible_message(ctx: _Context, k_total: int, k: int, allowed: np.ndarray, words: str) -> str:
    f = ctx.fixed
    if ctx.tiered:
        return (
            f"{_who(k_total, f)} at {ctx.min_sep:g}° within a tier and {ctx.min_sight:g}° between lines of sight "
            f"cannot fit on the {len(allowed)} candidates of the lab's tiers: the within-tier rule alone fits them, "
            f"the line-of-sight minimum does not; lower separation.min_sight_deg or add a tier (mounting.tiers)"
        )
    tail = f" and from the kept cameras {', '.join(f.names)}" if len(f) else ""
    msg = (
        f"{_who(k_total, f)} at {ctx.min_sep:g}° minimum {words} separation cannot fit: "
        f"no {k} of the {len(allowed)} candidates are {ctx.min_sep:g}° apart from each other{tail}"
    )
    if ctx.measure == "3d" and ctx.min_sep > sep.ANGLE_TOL:
        # the other measure, computed: how many fit in azimuth, and at what minimum all do
        fit = sep.max_fit_azimuth(ctx.c.azimuth, ctx.min_sep, f.azimuth)
        msg += f"; in azimuth (--separation azimuth) at most {fit} fit"
        msg += _fit_hint(ctx, k_total, k).replace(";", ",", 1)
    return msg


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
