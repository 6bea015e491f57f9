"""The robust coverage solve: the worst single camera failure first.

The figures are those of :mod:`.failure`: for a layout S, ``U_j`` the weighted marker-frames
below N cameras when camera j fails, ``max_j U_j`` the worst single failure.  A camera that is not chosen changes nothing
(``U_j = U``), and ``U <= U_j`` for every chosen j, so the worst over the chosen cameras
is also the worst over every candidate: the programme below needs no big-M switch on
"j is chosen".

The robust coverage solve (``--robust``)
----------------------------------------
Choose K cameras minimising, lexicographically,

1. the worst single failure ``max_j U_j`` (kept cameras can fail too);
2. the ordinary coverage objective (tier 1 of :mod:`.coverage`: U, with the
   generalisation terms when asked for);
3. then as the coverage solve: its tiers 2-4 (marker-frames at exactly N and
   transitions, occlusion, spread).

Key 1 is what the MILP proves or bounds; keys 2-4 come from a local search that never
worsens key 1 (a refinement, as in :mod:`.coverage`).

The programme (cutting planes, solved with HiGHS through :func:`camplace.optimise.milp.solve_highs`)::

    minimise    t
    subject to  sum(x) == k,  separation (the coverage solve's windows or cliques)
                for each camera j in J and row r in A_j:
                    sum_{i != j} s_ri x_i + need_rj u_rj >= need_rj
                t >= c0 + sum_{r in A_j} w_r u_rj             (j in J)
                x, u binary

where ``need_rj`` is N minus the kept cameras other than j seeing row r, and ``c0`` the
weight of the rows no layout gives N cameras.  J (the cameras whose failure is
modelled) and A_j (the rows modelled for it) start from the local search's layouts and
grow lazily: the layout each model returns is scored exactly over every camera and row;
every camera whose exact U_j exceeds the model's t gets the rows it leaves short added,
and the model is solved again.  Each model drops constraints of the full programme (all
cameras, all rows), so its optimum (and its solver's dual bound) is a lower bound on the
worst single failure of every layout; when the exact worst of the returned layout equals
the model's t, that layout is optimal.  The gap is reported in weighted marker-frames.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np
from scipy import sparse

from camplace.config import schema
from camplace.errors import CamplaceError, ConfigError
from camplace.model import Layout, RobustFigures
from camplace.optimise.coverage import (
    RESTARTS,
    CoveragePlacement,
    coverage_cameras,
    coverage_info,
    coverage_set_up,
    place_coverage,
)
from camplace.optimise.failure import MIN_CAMERAS, check_min_cameras, layout_failures
from camplace.optimise.milp import resolve_solver, solve_highs
from camplace.optimise.problem import Fixed, check_request, separation_model
from camplace.optimise.search import (
    LAST_ROUND_S,
    POLISH_S,
    TOL,
    descend,
    dominated,
    merge_rows,
    random_restarts,
    score,
    set_up,
    swap_scores,
    tier1,
)

#: At most this many rows added per camera per lazy round.
_ADD_ROWS = 2000


# ----------------------------------------------------------------------------- failure rows


@dataclass(frozen=True, eq=False)
class FailureRows:
    """The marker-frames of a robust coverage problem, merged.

    ``seen`` (R, C) bool over the candidates and ``kept`` (R, F) over the kept cameras;
    ``weight`` (R,); ``constant``: the weight of the marker-frames no layout gives N
    cameras (short with or without a failure, left out of the rows); rows that every
    layout gives N + 1 cameras (never short after one failure) are dropped.
    """

    seen: np.ndarray
    kept: np.ndarray
    weight: np.ndarray
    constant: float
    min_cameras: int

    @property
    def kept_count(self) -> np.ndarray:
        return self.kept.sum(axis=1)


def failure_rows(seen, kept_seen, weight, k_free: int, min_cameras: int = MIN_CAMERAS, allowed=None) -> FailureRows:
    """Merge the marker-frames' seen sets over candidates (P, C) and kept cameras (P, F)
    with their weights (P,) into :class:`FailureRows` for ``k_free`` new cameras chosen
    among ``allowed`` (default every candidate)."""
    n_min = check_min_cameras(min_cameras)
    seen = np.asarray(seen, dtype=bool)
    P, C = seen.shape
    kept_seen = np.zeros((P, 0), dtype=bool) if kept_seen is None else np.asarray(kept_seen, dtype=bool).reshape(P, -1)
    weight = np.asarray(weight, dtype=float).reshape(P)
    mask = np.ones(C, dtype=bool) if allowed is None else np.isin(np.arange(C), allowed)
    n_allowed = int(mask.sum())
    kc = kept_seen.sum(axis=1)
    n_see = (seen & mask).sum(axis=1)
    most = kc + np.minimum(k_free, n_see)  # the most cameras any layout gives it
    least = kc + np.maximum(0, k_free - (n_allowed - n_see))  # the fewest
    never = most < n_min
    live = ~never & (least <= n_min)  # some layout leaves it at N or below: one failure can break it
    full = np.concatenate([seen[live], kept_seen[live]], axis=1)
    if len(full):
        uniq, inverse = np.unique(np.packbits(full, axis=1), axis=0, return_inverse=True)
        w = np.bincount(inverse.ravel(), weights=weight[live], minlength=len(uniq))
        cols = np.unpackbits(uniq, axis=1, count=full.shape[1]).astype(bool)
    else:
        w = np.zeros(0)
        cols = np.zeros((0, full.shape[1]), dtype=bool)
    return FailureRows(cols[:, :C], cols[:, C:], w, float(weight[never].sum()), n_min)


def worst_failure(frows: FailureRows, chosen) -> tuple[float, float, np.ndarray]:
    """(worst single failure, U with no failure, per camera U_j: the chosen ones in
    order, then the kept ones) of one layout, over the rows."""
    chosen = np.asarray(chosen, dtype=np.int64)
    cols = np.concatenate([frows.seen[:, chosen], frows.kept], axis=1)
    c = cols.sum(axis=1)
    u = frows.constant + float(frows.weight[c < frows.min_cameras].sum())
    at = np.where(c == frows.min_cameras, frows.weight, 0.0)
    per = u + at @ cols.astype(np.float64) if cols.shape[1] else np.zeros(0)
    return (float(per.max()) if len(per) else u), u, per


def _short_after(frows: FailureRows, chosen) -> list[np.ndarray]:
    """Per camera of the layout (chosen, then kept), the rows short when it fails."""
    chosen = np.asarray(chosen, dtype=np.int64)
    cols = np.concatenate([frows.seen[:, chosen], frows.kept], axis=1)
    c = cols.sum(axis=1)
    return [np.flatnonzero(c - cols[:, j] < frows.min_cameras) for j in range(cols.shape[1])]


# ----------------------------------------------------------------------------- local search


def _robust_swaps(frows: FailureRows, chosen: np.ndarray, pos: int, pool: np.ndarray) -> np.ndarray:
    """(len(pool),) worst single failure of ``chosen`` with ``chosen[pos]`` replaced by
    each candidate of ``pool`` (module docstring: only the rows the swap can move)."""
    N = frows.min_cameras
    others = np.delete(chosen, pos)
    cols = np.concatenate([frows.seen[:, others], frows.kept], axis=1)
    c = cols.sum(axis=1)
    w = frows.weight
    en, en1 = np.flatnonzero(c == N), np.flatnonzero(c == N - 1)
    base = frows.constant + float(w[c < N - 1].sum()) + float(w[en1].sum())
    s1 = frows.seen[np.ix_(en1, pool)].astype(np.float64)
    gain = w[en1] @ s1 if len(en1) else np.zeros(len(pool))  # rows the new camera lifts to N
    u = base - gain
    loss_new = gain  # and exactly those break when it fails
    worst_loss = loss_new
    if cols.shape[1]:
        sn = frows.seen[np.ix_(en, pool)].astype(np.float64)
        jn = cols[en].astype(np.float64) * w[en, None]
        j1 = cols[en1].astype(np.float64) * w[en1, None]
        a = jn.sum(axis=0)[:, None] - jn.T @ sn + j1.T @ s1  # (K - 1, pool)
        worst_loss = np.maximum(worst_loss, a.max(axis=0))
    return u + worst_loss


def _robust_search(frows, keys, problem, allowed, start, deadline=None):
    """Best-improvement swaps on (worst single failure, the coverage solve's four keys)."""

    def keys_of(ch):
        return np.concatenate([[worst_failure(frows, ch)[0]], score(keys, ch, problem)])

    def swaps(chosen, pos, pool, others):
        return np.column_stack([_robust_swaps(frows, chosen, pos, pool), swap_scores(keys, chosen, pos, pool, problem, 2)])

    return descend(start, keys_of, swaps, problem, allowed, deadline=deadline)


# ----------------------------------------------------------------------------- the programme


@dataclass
class _Model:
    """The lazily grown programme: per modelled camera (a candidate index, or -1 - f for
    kept camera f), the rows modelled for it."""

    cameras: dict = field(default_factory=dict)

    def add(self, camera: int, rows: np.ndarray) -> int:
        have = self.cameras.setdefault(camera, np.zeros(0, dtype=np.int64))
        new = np.setdiff1d(rows, have)
        self.cameras[camera] = np.union1d(have, new)
        return len(new)

    @property
    def n_rows(self) -> int:
        return int(sum(len(r) for r in self.cameras.values()))


def _solve_model(frows: FailureRows, model: np.ndarray, k: int, lazy: _Model, sep_model, time_limit, rel_gap=1e-7, t_range=(0.0, np.inf)):
    """One round (:func:`camplace.optimise.milp.solve_highs`). Returns (chosen candidates
    or None, t, dual bound, status)."""
    groups, windows, cliques = sep_model
    m = len(model)
    N = frows.min_cameras
    where = {int(c): i for i, c in enumerate(model)}
    blocks_A, blocks_lo, blocks_hi = [], [], []
    n_u = lazy.n_rows
    n_z = 0 if groups is None or windows is None or not windows.shape[0] else groups.shape[0]
    n_var = m + 1 + n_u + n_z
    it, iu, iz = m, m + 1, m + 1 + n_u
    sub = frows.seen[:, model]
    # sum(x) == k
    blocks_A.append(sparse.csr_matrix((np.ones(m), (np.zeros(m, int), np.arange(m))), shape=(1, n_var)))
    blocks_lo.append([k])
    blocks_hi.append([k])
    t_rows = []
    off = 0
    for cam, rows in lazy.cameras.items():
        if cam >= 0:
            need = N - frows.kept_count[rows]
        else:
            need = N - frows.kept_count[rows] + frows.kept[rows, -1 - cam]
        s = sub[rows].astype(np.float64)
        jcol = where.get(cam, -1) if cam >= 0 else -1
        if jcol >= 0:
            s[:, jcol] = 0.0  # the failed camera does not count
        nr = len(rows)
        # sum_{i != j} s_ri x_i + need u >= need  (a row with need <= 0 cannot fail: u free at 0)
        need_c = np.maximum(need, 0).astype(np.float64)
        xs = sparse.csr_matrix(s)
        us = sparse.csr_matrix((need_c, (np.arange(nr), iu + off + np.arange(nr))), shape=(nr, n_var))
        blocks_A.append(sparse.hstack([xs, sparse.csr_matrix((nr, n_var - m))]).tocsr() + us)
        blocks_lo.append(need_c)
        blocks_hi.append(np.full(nr, np.inf))
        # t - sum w u >= c0
        t_rows.append((off, rows))
        off += nr
    for off_j, rows in t_rows:
        nr = len(rows)
        data = np.concatenate([[1.0], -frows.weight[rows]])
        cols = np.concatenate([[it], iu + off_j + np.arange(nr)])
        blocks_A.append(sparse.csr_matrix((data, (np.zeros(nr + 1, int), cols)), shape=(1, n_var)))
        blocks_lo.append([frows.constant])
        blocks_hi.append([np.inf])
    if n_z:
        g = sparse.csr_matrix(groups)
        eq = sparse.hstack([g, sparse.csr_matrix((n_z, 1 + n_u)), -sparse.identity(n_z, format="csr")]).tocsr()
        blocks_A.append(eq)
        blocks_lo.append(np.zeros(n_z))
        blocks_hi.append(np.zeros(n_z))
        w = sparse.csr_matrix(windows)
        blocks_A.append(sparse.hstack([sparse.csr_matrix((w.shape[0], m + 1 + n_u)), w]).tocsr())
        blocks_lo.append(np.full(w.shape[0], -np.inf))
        blocks_hi.append(np.ones(w.shape[0]))
    if cliques is not None and cliques.shape[0]:
        cq = sparse.csr_matrix(cliques)
        blocks_A.append(sparse.hstack([cq, sparse.csr_matrix((cq.shape[0], n_var - m))]).tocsr())
        blocks_lo.append(np.full(cq.shape[0], -np.inf))
        blocks_hi.append(np.ones(cq.shape[0]))
    A = sparse.vstack(blocks_A).tocsr()
    c = np.zeros(n_var)
    c[it] = 1.0
    integrality = np.zeros(n_var)
    integrality[:m] = 1
    integrality[iu : iu + n_u] = 1
    lo = np.zeros(n_var)
    hi = np.ones(n_var)
    # t between the bound of the previous rounds and the incumbent's worst (a layout at
    # least as good exists, so the cut keeps the optimum and prunes the tree)
    lo[it], hi[it] = t_range
    hi[iz:] = np.inf
    res = solve_highs(
        c, integrality, lo, hi, A, np.concatenate(blocks_lo), np.concatenate(blocks_hi), rel_gap=rel_gap, time_limit=time_limit
    )
    bound = res.bound
    if res.x is None:
        return None, np.nan, bound, res.status
    x = res.x[:m] > 0.5
    if res.status == 0:
        bound = max(bound, res.objective * (1 - rel_gap) - 1e-9)
    return model[x], float(res.x[it]), bound, res.status


# ----------------------------------------------------------------------------- the averaging bound


def _averaging_bound(
    cands,
    seen,
    kept_seen,
    weight,
    cameras: int,
    fixed,
    min_cameras: int,
    measure: str,
    min_sep: float,
    time_limit,
    height_tiers=(),
    min_sight_deg: float | None = None,
) -> float:
    """A lower bound on the worst single failure of every layout: the worst is at least
    the mean over the K cameras, ``U + (N / K) E`` (E: marker-frames at exactly N; each is
    seen by exactly N of the K cameras, so the losses add up to N E).  That is a coverage
    problem with weight ``1 - N/K`` below N and ``N/K`` below N + 1, bounded by the
    coverage solve (:func:`~camplace.optimise.coverage.place_coverage`, its MILP or
    azimuth-bin bound).  -inf when K <= N or no bound comes back in time."""
    a = min_cameras / cameras
    if a >= 1.0:
        return -np.inf
    kept_count = kept_seen.sum(axis=1)
    rows = merge_rows(seen, weight * (1.0 - a), kept_count, cameras - len(fixed), min_cameras, margin=a / (1.0 - a))
    try:
        res = place_coverage(
            cands,
            rows,
            cameras,
            fixed=fixed,
            measure=measure,
            min_separation_deg=min_sep,
            time_limit=time_limit,
            restarts=2,
            tiers=1,
            height_tiers=height_tiers,
            **({} if min_sight_deg is None else {"min_sight_deg": min_sight_deg}),
        )
    except CamplaceError:
        return -np.inf
    return float(res.bound) if np.isfinite(res.bound) else -np.inf


# ----------------------------------------------------------------------------- placement


@dataclass(frozen=True)
class RobustPlacement:
    """The outcome of :func:`place_robust`: a
    :class:`~camplace.optimise.coverage.CoveragePlacement` (``placement``: its
    ``uncovered`` is the ordinary coverage objective of the layout, the second key; its
    ``bound`` and ``gap`` are NaN, the second key is not bounded) and the first key:
    ``worst`` (weighted marker-frames below N after the worst single failure),
    ``worst_camera`` (index into the layout's cameras: the chosen ones, then the kept
    ones), ``worst_bound`` (lower bound over all layouts), ``worst_gap``, ``status``
    ('optimal', 'time_limit' or 'local search'), ``rounds`` of the programme,
    ``n_modelled`` (cameras, rows) in its last round."""

    placement: object
    worst: float
    worst_camera: int
    worst_bound: float
    worst_gap: float
    status: str
    rounds: int
    n_modelled: tuple[int, int]
    local_worst: float
    time_s: float

    def __getattr__(self, name):  # the CoveragePlacement's fields (chosen, uncovered, ...)
        if name == "placement":
            raise AttributeError(name)
        return getattr(self.placement, name)


def place_robust(
    cands,
    seen: np.ndarray,
    weight: np.ndarray,
    cameras: int,
    *,
    kept_seen: np.ndarray | None = None,
    rows=None,
    min_cameras: int = MIN_CAMERAS,
    fixed=None,
    measure: str | None = None,
    min_separation_deg: float | None = None,
    linear: np.ndarray | None = None,
    transitions: np.ndarray | None = None,
    solver: str | None = None,
    time_limit: float | None = None,
    restarts: int | None = None,
    seed: int = 0,
    milp: bool = True,
    height_tiers=(),
    min_sight_deg: float | None = None,
) -> RobustPlacement:
    """Choose ``cameras - len(fixed)`` candidates minimising the worst single camera
    failure, then the ordinary coverage objective (module docstring).

    Parameters
    ----------
    cands : Candidates
        Positions, azimuths, sights and occlusion costs.
    seen : (P, C) array_like of bool
        Which candidate sees which marker-frame (:func:`camplace.optimise.coverage.seen_set`).
    weight : (P,) array_like of float
        What each marker-frame stands for.
    cameras : int
        Total number of cameras, kept ones included.
    kept_seen : (P, F) array_like of bool, optional
        Which kept camera sees which marker-frame (they can fail too).
    rows : Rows, optional
        The ordinary coverage rows (:func:`~camplace.optimise.coverage.merge_rows`, with
        any margin), for the second key; default made from ``seen`` at N.
    min_cameras : int
        N.
    fixed, measure, min_separation_deg, linear, transitions, restarts, seed, milp, height_tiers, min_sight_deg
        As for :func:`camplace.optimise.coverage.place_coverage` (``linear`` enters
        the second key; the tier rule applies as there).
    solver : str, optional
        Only HiGHS (``None`` or ``'HIGHS'``): the programme is solved through
        :func:`scipy.optimize.milp`.
    time_limit : float, optional
        Wall-time budget [s] of the whole placement.
    """
    t0 = time.perf_counter()
    n_min = check_min_cameras(min_cameras)
    if solver is not None and str(solver).upper() != "HIGHS":
        raise ConfigError(f"--solver: {solver!r} is not available with --robust; expected HIGHS (through scipy)")
    fixed = Fixed() if fixed is None else fixed
    measure = schema.default("separation.measure") if measure is None else measure
    min_sep = schema.default("separation.min_deg") if min_separation_deg is None else min_separation_deg
    min_sight_deg = schema.default("separation.min_sight_deg") if min_sight_deg is None else min_sight_deg
    restarts = RESTARTS if restarts is None else restarts
    if int(restarts) != restarts or restarts < 1:
        raise ConfigError(f"restarts must be a whole number of at least 1, got {restarts!r}")
    k_total, min_sep, measure = check_request(cameras, min_sep, measure)
    k = k_total - len(fixed)
    n = cands.n
    seen = np.asarray(seen, dtype=bool).reshape(-1, n)
    P = len(seen)
    kept_seen = np.zeros((P, 0), dtype=bool) if kept_seen is None else np.asarray(kept_seen, dtype=bool).reshape(P, -1)
    if kept_seen.shape[1] != len(fixed):
        raise ValueError(f"kept_seen has {kept_seen.shape[1]} columns for {len(fixed)} kept cameras")
    weight = np.asarray(weight, dtype=float).reshape(P)
    if rows is None:
        rows = merge_rows(seen, weight, kept_seen.sum(axis=1), k, n_min)
    deadline = None if time_limit is None else t0 + float(time_limit)
    problem, keys, allowed = set_up(
        cands,
        rows,
        cameras,
        fixed=fixed,
        measure=measure,
        min_separation_deg=min_sep,
        min_sight_deg=min_sight_deg,
        height_tiers=height_tiers,
        linear=linear,
        transitions=transitions,
    )
    lin1 = keys.lin1
    frows = failure_rows(seen, kept_seen, weight, k, n_min, allowed)
    notes = []

    def placement(chosen, status, source, local_best, times, rounds, n_used, n_model, milp_time, local_time):
        chosen = np.sort(np.asarray(chosen, dtype=np.int64))
        sc = score(keys, chosen, problem)
        return CoveragePlacement(
            chosen=tuple(int(i) for i in chosen),
            uncovered=float(tier1(rows, chosen, lin1)),
            bound=np.nan,
            gap=np.nan,
            status=status,
            source=source,
            local_best=float(local_best),
            local_times_s=tuple(times),
            tier2=float(sc[1]),
            occlusion=float(sc[2]),
            min_separation_found=problem.min_separation(chosen),
            rounds=rounds,
            n_rows=int(len(frows.weight)),
            n_rows_used=int(n_used),
            n_marker_frames=int(P),
            n_model_candidates=int(n_model),
            time_s=time.perf_counter() - t0,
            milp_time_s=milp_time,
            local_time_s=local_time,
            notes=tuple(notes),
        )

    if k == 0:
        empty = np.zeros(0, dtype=np.int64)
        worst, _, per = worst_failure(frows, empty)
        return RobustPlacement(
            placement=placement(empty, "optimal", "none", worst, (), 0, 0, 0, 0.0, 0.0),
            worst=worst,
            worst_camera=int(np.argmax(per)) if len(per) else -1,
            worst_bound=worst,
            worst_gap=0.0,
            status="optimal",
            rounds=0,
            n_modelled=(0, 0),
            local_worst=worst,
            time_s=time.perf_counter() - t0,
        )
    rng = np.random.default_rng(seed)

    # the random-restart local search: incumbent, and the first cameras and rows modelled
    tl0 = time.perf_counter()
    ls_deadline = None if deadline is None else t0 + 0.4 * float(time_limit)
    found, times = random_restarts(
        problem,
        allowed,
        k,
        rng,
        restarts,
        lambda start: _robust_search(frows, keys, problem, allowed, start, deadline=ls_deadline),
        deadline=ls_deadline,
    )
    results = [(tuple(s), tuple(sorted(got.tolist()))) for got, s in found]
    local_time = time.perf_counter() - tl0
    results.sort()
    best = np.array(results[0][1], dtype=np.int64)
    best_w = worst_failure(frows, best)[0]
    local_worst = best_w
    source, status, bound = "local search", "local search", np.nan
    rounds, n_used, milp_time = 0, (0, 0), 0.0
    model = allowed
    if best_w <= frows.constant + 1e-9 * max(1.0, frows.constant):
        bound, status, milp = frows.constant, "optimal", False  # nothing below the constant: optimal
    avg_bound = -np.inf
    if milp:
        tm0 = time.perf_counter()
        share = None if deadline is None else max(1e-3, 0.4 * (deadline - time.perf_counter()))
        avg_bound = _averaging_bound(
            cands, seen, kept_seen, weight, k_total, fixed, n_min, measure, min_sep, share, height_tiers, min_sight_deg
        )
        milp_time = time.perf_counter() - tm0
        if avg_bound >= best_w - 1e-6 * max(1.0, best_w):
            bound, status, milp = avg_bound, "optimal", False  # the mean over the cameras reaches the incumbent
    if milp:
        tm0 = time.perf_counter()
        model = dominated(frows, cands, allowed, np.zeros(n), cands.cost, "tiered" if problem.tiered else measure)
        lazy = _Model()
        for _, layout in results[:5]:
            lay = np.array(layout, dtype=np.int64)
            for j, short in enumerate(_short_after(frows, lay)):
                cam = int(lay[j]) if j < k else -1 - (j - k)
                lazy.add(cam, short)
        caps: list = []
        best_bound = avg_bound
        while True:
            remaining = None if deadline is None else deadline - time.perf_counter()
            if remaining is not None and remaining <= LAST_ROUND_S:
                break
            rounds += 1
            sep_model = separation_model(problem, model, caps)
            t_range = (max(0.0, best_bound if np.isfinite(best_bound) else 0.0), best_w + 1e-6 * max(1.0, best_w))
            got, t_model, rb, st = _solve_model(frows, model, k, lazy, sep_model, remaining, t_range=t_range)
            n_used = (len(lazy.cameras), lazy.n_rows)
            best_bound = max(best_bound, rb)
            if got is None:
                break
            got = np.sort(got)
            if (measure == "3d" or problem.tiered) and not problem.feasible(got):
                caps.extend(problem.cut_centres(got))
                continue
            w, _, per = worst_failure(frows, got)
            if w < best_w - TOL * max(1.0, best_w):
                best, best_w, source = got, w, "milp"
            tol = 1e-7 * max(1.0, abs(t_model))
            added = 0
            violated = bool(np.any(per > t_model + tol))
            for j, short in enumerate(_short_after(frows, got)):
                # every camera of a violating layout gets its rows: fewer rounds
                if violated:
                    cam = int(got[j]) if j < k else -1 - (j - k)
                    have = lazy.cameras.get(cam, np.zeros(0, dtype=np.int64))
                    new = np.setdiff1d(short, have)
                    new = new[np.argsort(-frows.weight[new], kind="stable")][:_ADD_ROWS]
                    added += lazy.add(cam, new)
            if not added:
                if st == 0:
                    best_bound = max(best_bound, min(w, t_model))
                break
        milp_time += time.perf_counter() - tm0
        # every weight is >= 0: the rows no layout covers are a bound of their own
        bound = max(best_bound, frows.constant)
        status = "optimal" if np.isfinite(bound) and bound >= best_w - 1e-6 * max(1.0, best_w) else "time_limit"
        if status != "optimal":
            notes.append("the robust programme stopped at the time limit: the layout may not be optimal (see the gap)")
    # the coverage solve's keys among layouts no worse in the first
    polished, _ = _robust_search(frows, keys, problem, allowed, best, deadline=None if deadline is None else deadline + POLISH_S)
    if worst_failure(frows, polished)[0] <= best_w + TOL * max(1.0, best_w):
        best = polished
    best = np.sort(best)
    best_w, _, per = worst_failure(frows, best)
    gap = max(0.0, best_w - bound) if np.isfinite(bound) else np.nan
    return RobustPlacement(
        placement=placement(best, status, source, local_worst, times, rounds, n_used[1], len(model), milp_time, local_time),
        worst=float(best_w),
        worst_camera=int(np.argmax(per)) if len(per) else -1,
        worst_bound=float(bound),
        worst_gap=float(gap),
        status=status,
        rounds=rounds,
        n_modelled=n_used,
        local_worst=float(local_worst),
        time_s=time.perf_counter() - t0,
    )


def robust_figures(
    result: RobustPlacement, layout, trials, lab, *, fov_deg=None, min_cameras: int = MIN_CAMERAS, segments=None
) -> RobustFigures:
    """The robust solve's own figures: the worst single failure on the rows solved, the
    programme's rounds and size, and the exact one-failure figures of the layout over
    every frame (:func:`~camplace.optimise.failure.layout_failures`)."""
    full = layout_failures(layout, trials, lab, fov_deg=fov_deg, min_cameras=min_cameras, segments=segments)
    return RobustFigures(
        worst_failure=result.worst,
        rounds=result.rounds,
        modelled_cameras=result.n_modelled[0],
        modelled_rows=result.n_modelled[1],
        failure=full,
    )


def solve_robust(
    omap,
    lab,
    trials: Sequence,
    cameras: int,
    *,
    solver: str | None = None,
    time_limit: float | None = None,
    restarts: int = RESTARTS,
    seed: int = 0,
    milp: bool = True,
    **options,
) -> Layout:
    """Recommend ``cameras`` cameras minimising the worst single camera failure, then the
    coverage objective (module docstring): parameters and result as for
    :func:`~camplace.optimise.coverage.solve_coverage`; ``info`` holds its figures
    too (:class:`~camplace.model.RobustFigures`: the worst single failure and the exact
    one-failure figures of the layout over every frame), with ``objective``, ``bound``,
    ``gap`` and ``status`` those of the worst single failure."""
    setup = coverage_set_up(omap, lab, trials, cameras, restarts=restarts, **options)
    result = place_robust(
        setup.cands,
        setup.candidate_seen,
        setup.seen.weight,
        setup.cameras,
        kept_seen=setup.kept_seen,
        rows=setup.rows,
        min_cameras=setup.min_cameras,
        solver=solver,
        restarts=restarts,
        seed=seed,
        milp=milp,
        **setup.placement_options(lab, time_limit),
    )
    layout = coverage_cameras(setup, lab, result.chosen)
    figures = robust_figures(
        result, layout, setup.trials, lab, fov_deg=setup.fov_deg, min_cameras=setup.min_cameras, segments=list(setup.segments)
    )
    info = coverage_info(
        setup,
        omap,
        lab,
        result,
        layout,
        solver_name=resolve_solver(solver, time_limit) if milp else "local search",
        robust=result,
        robust_figures=figures,
    )
    return replace(layout, info=info)
