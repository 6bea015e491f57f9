"""The coverage objective: layouts that keep every marker reconstructable.

A marker is reconstructed while at least two cameras see it.  The paper's objective (the
default, :mod:`.placement`) sums each camera's occlusion on its own, so two cameras blind
at the same moments cost the same as two that cover for each other.  This objective
counts what a lab loses: the **marker-frames seen by fewer than N cameras**
(``min_cameras``, default 2), with the exact visibility test of
:mod:`camplace.visibility` (merges, hidden markers, body segments, obstacles and, given
one, the field of view, every candidate aimed at the target), under the same separation
constraints as the summed-occlusion solve.

The order of preference (lexicographic)
---------------------------------------
1. the weighted marker-frames seen by fewer than N cameras (U), plus the generalisation
   terms when asked for (below);
2. the second tier: marker-frames seen by exactly N cameras (one more drop-out would
   break them) plus camera drop-in/out transitions (each camera that starts or stops
   seeing a marker between consecutive frames), one unit each;
3. the paper's summed occlusion of the cameras;
4. the spread: the widest smallest separation.

Tier 1 is what the MILP proves (or bounds); tiers 2-4 are applied by a local search that
never worsens tier 1 (swap moves compared lexicographically), started from the best
tier-1 layout: a refinement, not a proof.  (The occlusion tie-break also enters the MILP
as a cost scaled below the smallest row weight, so among tier-1 ties it already prefers
the cleaner cameras.)

Generalisation terms (tier 1, all off by default)
-------------------------------------------------
``margin``
    marker-frames seen by fewer than N + 1 cameras also count, times ``margin``.
``expected``
    each chosen camera pays ``expected`` times the share of marker-frames it loses:
    the expected number of cameras per marker-frame enters (linearly).
``perturb``
    the solve also runs on copies of each trial moved by small horizontal shifts
    (:data:`PERTURB_SHIFTS`, metres, along and across the walkway), each copy weighted
    so that a trial and its copies weigh one trial: the subject never walks the same
    line twice.
Pooling several trials is giving several trials.

The binary programme (:func:`camplace.optimise.milp.solve_cover`)
----------------------------------------------------------------
One binary per candidate, one per *row*.  A row is a set of marker-frames that the same
candidates see and that need the same number of further cameras (``need`` = N minus the
kept cameras that see it): identical rows are merged into one, weighted by how many
marker-frames it stands for.  Rows that cannot fail (fewer candidates lose them than
``K - need``) are dropped; rows no layout can cover are counted once as a constant.
Rows are written with whichever set is smaller, the candidates that see them or those
that lose them (each row is dense: most candidates see most markers).  With the azimuth
measure, a candidate whose seen set contains another's in the same wall column (same
azimuth) dominates it and the other is left out of the MILP (exact for tier 1).

Rows are added lazily: the MILP starts on the rows the local search's layouts leave
short and the rows most candidates lose; the layout it returns is checked against every
row; rows it leaves short are added and it is solved again, until the check passes (then
the layout is optimal over all rows) or the time runs out.  Every model solved is a
relaxation of the full one (fewer rows), so its lower bound is a lower bound of the full
problem: the gap is reported in (weighted) uncovered marker-frames, never as a share.

A random-restart local search (best-improvement swaps from ``restarts`` random feasible
layouts) gives the incumbent and the comparison; the layout returned is the better of
the MILP's and the local search's.

Frames may be taken with a ``stride`` (every s-th frame, each standing for s): the
layout's coverage on all frames is then computed exactly afterwards and reported beside
the strided figures (the bound holds for the strided rows only).
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np
from scipy import sparse

from camplace.body import segments_for
from camplace.config import schema
from camplace.errors import ConfigError
from camplace.mapping.occlusion import trial_weights
from camplace.model import AXES, Camera, CoverageFigures, CoverageInfo, Layout, RobustFigures, horizontal_axes
from camplace.optimise import separation as sep
from camplace.optimise.cameras import by_azimuth, candidate_camera, fresh_names, kept_cameras, kept_fixed
from camplace.optimise.candidates import Candidates, build_candidates
from camplace.optimise.evaluate import layout_tiers, scored_camera, separation_table, within_tier_separation
from camplace.optimise.milp import resolve_solver, solve_cover
from camplace.optimise.problem import Fixed, Problem, check_request, separation_model
from camplace.optimise.search import (
    LAST_ROUND_S,
    POLISH_S,
    TOL,
    Rows,
    compatible,
    dominated,
    local_search,
    merge_rows,
    random_restarts,
    row_counts,
    score,
    set_up,
    tier1,
)
from camplace.visibility import camera_views, predict_states, visibility
from camplace.visibility.states import MISSING

#: Default number of cameras that must see a marker for it to count as reconstructed.
MIN_CAMERAS = 2

#: Default number of random restarts of the local search.
RESTARTS = 20

#: Horizontal shifts [m] (along the first horizontal axis, along the second) of the
#: perturbed copies of each trial.
PERTURB_SHIFTS = ((0.1, 0.0), (-0.1, 0.0), (0.0, 0.1), (0.0, -0.1))

#: Candidates per block of the visibility test (bounds memory: block x frames x markers).
_BLOCK = 128

#: At most this many rows in the first MILP round (then the lazy rows).
_FIRST_ROWS = 1000

#: At most this many violated rows added per lazy round.
_ADD_ROWS = 1000

#: Above this many candidates (azimuth measure) the bound comes from azimuth bins.
_FINE_MILP_CANDIDATES = 1200

#: Widths [degrees] the azimuth bins of the coarse bound may take (:func:`_bin_width`;
#: 0, each wall column its own group, when none fits the slack of the layout).
_BIN_DEGS = (2.0, 4.0, 8.0)

# ----------------------------------------------------------------------------- visibility


@dataclass(frozen=True, eq=False)
class SeenSet:
    """Which candidate sees which marker-frame (the valid samples of the trials).

    ``seen`` (P, C) bool over marker-frames x cameras; ``weight`` (P,) what each
    marker-frame stands for (trial weight x stride); ``transitions`` (C,) weighted
    drop-in/out transitions of each camera over the frames used; ``lost_share`` (C,)
    share of the weighted marker-frames each camera loses; ``trial`` (P,) index of the
    trial each marker-frame comes from.
    """

    seen: np.ndarray
    weight: np.ndarray
    transitions: np.ndarray
    lost_share: np.ndarray
    trial: np.ndarray


def _stride_segments(seg, stride: int):
    if seg is None or stride == 1:
        return seg
    return seg.frames(slice(None, None, stride))


def seen_set(
    positions: np.ndarray,
    trials: Sequence,
    lab,
    *,
    target: np.ndarray,
    fov_deg: float | None = None,
    segments: Sequence | None = None,
    weights: Sequence[float] | None = None,
    stride: int = 1,
) -> SeenSet:
    """Visibility of every valid marker-frame of ``trials`` from cameras at ``positions``
    (C, 3) [m] aimed at ``target`` [m], with the lab's obstacles and the trials' body
    segments (``segments``: one :class:`~camplace.model.Segments` or None per trial;
    default from ``lab.body``), every ``stride``-th frame."""
    positions = np.asarray(positions, dtype=float).reshape(-1, 3)
    n = len(positions)
    if segments is None:
        segments = [segments_for(t, lab.body) for t in trials]
    w = np.ones(len(trials)) if weights is None else np.asarray(weights, dtype=float)
    # each candidate sees through the lab's camera model (its lens and range) aimed at
    # the target, as the layout's cameras will (camplace.visibility.camera_views)
    cands = Layout(cameras=tuple(Camera(f"c{i}", p) for i, p in enumerate(positions)), target=np.asarray(target, dtype=float))
    views = camera_views(cands, lab, target=target, fov_deg=fov_deg)
    aims = views.aims
    seen_parts, weight_parts, trial_parts = [], [], []
    trans = np.zeros(n)
    lost = np.zeros(n)
    for ti, (trial, seg, wt) in enumerate(zip(trials, segments, w)):
        pos = trial.positions[::stride]
        seg = _stride_segments(seg, stride)
        valid = np.all(np.isfinite(pos), axis=-1)  # (F, M)
        flat = valid.ravel()
        part = np.zeros((int(flat.sum()), n), dtype=bool)
        cont = valid[1:] & valid[:-1]
        for s in range(0, n, _BLOCK):
            e = min(n, s + _BLOCK)
            st = predict_states(
                positions[s:e],
                pos,
                trial.radius,
                aims=None if aims is None else aims[s:e],
                fov_deg=fov_deg,
                segments=seg,
                obstacles=lab.obstacles,
                rotations=None if views.rotations is None else views.rotations[s:e],
                fov_rect_deg=None if views.rotations is None else views.fov_rect_deg[s:e],
                max_range=views.max_range[s:e],
            )
            ok = st == 0
            part[:, s:e] = ok.reshape(e - s, -1)[:, flat].T
            trans[s:e] += wt * stride * ((ok[:, 1:] != ok[:, :-1]) & cont[None]).sum(axis=(1, 2))
            lost[s:e] += wt * stride * ((st & ~np.uint8(MISSING)) != 0).sum(axis=(1, 2))
        seen_parts.append(part)
        weight_parts.append(np.full(len(part), float(wt) * stride))
        trial_parts.append(np.full(len(part), ti, dtype=np.int64))
    seen = np.concatenate(seen_parts) if seen_parts else np.zeros((0, n), dtype=bool)
    weight = np.concatenate(weight_parts) if weight_parts else np.zeros(0)
    total = float(weight.sum())
    return SeenSet(
        seen=seen,
        weight=weight,
        transitions=trans,
        lost_share=lost / total if total > 0 else lost,
        trial=np.concatenate(trial_parts) if trial_parts else np.zeros(0, dtype=np.int64),
    )


def perturbed(trials: Sequence, segments: Sequence, up: str, shifts=PERTURB_SHIFTS) -> tuple[list, list, list]:
    """Each trial with copies moved horizontally by ``shifts`` [m]; returns (trials,
    segments, weight factors: each trial and its copies sum to 1)."""
    h = [AXES.index(a) if isinstance(a, str) else int(a) for a in horizontal_axes(up)]
    out_t, out_s, out_w = [], [], []
    f = 1.0 / (1 + len(shifts))
    for trial, seg in zip(trials, segments):
        out_t.append(trial)
        out_s.append(seg)
        out_w.append(f)
        for a, b in shifts:
            d = np.zeros(3)
            d[h[0]], d[h[1]] = a, b
            out_t.append(replace(trial, positions=trial.positions + d, name=f"{trial.name} shifted {a:+g},{b:+g} m"))
            out_s.append(None if seg is None else replace(seg, start=seg.start + d, end=seg.end + d))
            out_w.append(f)
    return out_t, out_s, out_w


# ----------------------------------------------------------------------------- placement


@dataclass(frozen=True)
class CoveragePlacement:
    """The outcome of :func:`place_coverage`.

    ``chosen``: sorted candidate indices of the placed cameras; ``uncovered``: tier 1 of
    the layout (weighted marker-frames below N, with the generalisation terms);
    ``bound``: lower bound on tier 1 over all layouts (NaN without a MILP); ``gap``:
    ``uncovered - bound`` in the same units; ``status``: 'optimal' (proven over every
    row), 'time_limit', 'bounded' (the coarse programme was solved to the end without
    closing the gap: stopped before the time limit, the gap stands) or 'local search' (no
    MILP run); ``source``: which method found
    the layout ('milp' or 'local search'); ``local_best``: tier 1 of the best of the
    random-restart local searches, ``local_times_s`` their times; ``tier2``; ``occlusion``;
    ``min_separation_found``; ``rounds`` lazy MILP rounds; ``n_rows`` merged rows
    (``n_rows_used`` in the last MILP), ``n_marker_frames``; ``n_model_candidates``
    after dominance; ``time_s`` (``milp_time_s``, ``local_time_s``).
    """

    chosen: tuple[int, ...]
    uncovered: float
    bound: float
    gap: float
    status: str
    source: str
    local_best: float
    local_times_s: tuple[float, ...]
    tier2: float
    occlusion: float
    min_separation_found: float
    rounds: int
    n_rows: int
    n_rows_used: int
    n_marker_frames: int
    n_model_candidates: int
    time_s: float
    milp_time_s: float
    local_time_s: float
    notes: tuple[str, ...] = field(default_factory=tuple)


def _model_rows(rows: Rows, active: np.ndarray, model: np.ndarray):
    """Sparse seen / lost forms of the active rows over the model candidates."""
    sub = rows.seen[np.ix_(active, model)]
    n_see = sub.sum(axis=1)
    by_seen = n_see <= sub.shape[1] - n_see
    a1, a2 = active[by_seen], active[~by_seen]
    s1 = sparse.csr_matrix(sub[by_seen].astype(np.float64))
    s2 = sparse.csr_matrix((~sub[~by_seen]).astype(np.float64))
    need = np.concatenate([rows.need[a1], rows.need[a2]])
    weight = np.concatenate([rows.weight[a1], rows.weight[a2]])
    return s1, s2, need, weight


def _integral(rows: Rows, lin1: np.ndarray) -> bool:
    """Every layout's tier 1 is a whole number (whole row weights, no linear term)."""
    return bool(np.all(lin1 == 0) and float(rows.constant).is_integer() and np.all(np.mod(rows.weight, 1.0) == 0))


def _bin_width(k_total: int, min_sep: float) -> float:
    """Width [degrees] of the azimuth bins of the coarse bound: 0 (each wall column its own
    group, the separation exact) unless the layout has room to spare.

    Bins relax the separation by their width for every camera; that costs little where
    K cameras at the minimum leave much of the circle free (K = 3 at 45 degrees: 225
    degrees), and most of the slack where they do not (K = 8 at 40 degrees: 40 degrees
    left, 16 of them lost to 2-degree bins).  Coarser bins make a smaller programme, so
    the widest of :data:`_BIN_DEGS` whose total relaxation (K x width) stays within an
    eighth of the slack is taken.
    """
    slack = 360.0 - k_total * float(min_sep)
    for width in sorted(_BIN_DEGS, reverse=True):
        if k_total * width <= slack / 8.0:
            return float(width)
    return 0.0


def _bin_bound(
    rows: Rows,
    cands: Candidates,
    allowed: np.ndarray,
    k: int,
    problem: Problem,
    lin1: np.ndarray,
    bin_deg: float,
    solver: str,
    time_limit: float | None,
    seed_rows: np.ndarray | None = None,
    first_rows: int = 300,
):
    """A lower bound on tier 1 from a coarser programme (azimuth measure only), refined
    where its layouts land.

    The candidates are grouped by azimuth: each distinct azimuth (a wall column, every
    height of it) its own group with ``bin_deg`` 0, else bins ``bin_deg`` wide.  Each
    group starts as one item that "sees" a row when any of its candidates does and costs
    the least linear term of its candidates; a group holds at most one camera, and two
    groups conflict when their azimuths (bin centres) are closer than ``min_sep``
    (``min_sep - bin_deg`` for bins: two cameras ``min_sep`` apart have centres at least
    that far apart).  Any layout maps to one item per camera, allowed by these windows
    and seeing each row at least as often, so this programme's optimum (and its solver's
    bound) is a lower bound of the full one.

    Rows are added lazily, as in the fine programme: the first model holds the rows the
    local searches' layouts leave short (``seed_rows``, over ``rows``) and the
    ``first_rows`` that most groups lose; each solution is checked on every row and the
    rows it leaves short are added.  And each group item the solution chooses is split
    into its candidates (those that no other candidate of the group dominates on the
    model's rows: dominated ones never do better there), so the programme tightens where
    it is optimistic (with wall columns only).  Every model is still a relaxation, so the best bound of any round
    holds.  When a solution chooses only single candidates and leaves no row short, the
    coarse programme is solved; with wall columns its layout is then a real one, as good
    as any (the caller checks it).  Returns (bound, the chosen items' candidates of the
    last solution or None, rounds, whether the coarse programme was solved).
    """
    t0 = time.perf_counter()
    width = problem.min_sep - bin_deg
    if problem.measure != "azimuth" or width <= sep.ANGLE_TOL or not len(allowed):
        return -np.inf, None, 0, False
    az = cands.azimuth[allowed]
    if bin_deg > 0:
        b = np.floor(az / bin_deg).astype(np.int64)
        bins, ginv = np.unique(b, return_inverse=True)
        centres = (bins + 0.5) * bin_deg
    else:
        centres, ginv = np.unique(az, return_inverse=True)
    ginv = ginv.ravel()
    n_groups = len(centres)
    live = np.flatnonzero(rows.can_fail)
    seen = rows.seen[np.ix_(live, allowed)]  # (live rows, allowed)
    need, w = rows.need[live], rows.weight[live]
    members_of = [np.flatnonzero(ginv == g) for g in range(n_groups)]  # candidates (into allowed) of each group
    split_groups: set = set()

    def undominated(members, on):
        # a candidate seeing every model row another sees (no dearer in the linear term)
        # stands for it on these rows; exact copies keep the first
        cols = seen[np.ix_(on, members)]
        keep = np.ones(len(members), dtype=bool)
        for a in range(len(members)):
            if not keep[a]:
                continue
            for b in range(len(members)):
                if a != b and keep[b] and lin1[allowed[members[a]]] <= lin1[allowed[members[b]]] and not np.any(cols[:, b] & ~cols[:, a]):
                    keep[b] = False
        return members[keep]

    def build_items(on):
        # the split groups' undominated candidates on the model rows (recomputed each
        # round: a row added later can make a dropped candidate count again), one item
        # for each other group
        out, grp = [], []
        for g, members in enumerate(members_of):
            if g in split_groups and len(members) > 1:
                for m in undominated(members, on):
                    out.append(np.array([m]))
                    grp.append(g)
            else:
                out.append(members)
                grp.append(g)
        return out, np.array(grp, dtype=np.int64)

    items, item_group = list(members_of), np.arange(n_groups)

    def item_seen(which):
        order = np.concatenate(items)
        starts = np.cumsum([0] + [len(v) for v in items[:-1]])
        return np.logical_or.reduceat(seen[np.ix_(which, order)], starts, axis=1)

    gs = item_seen(np.arange(len(live)))
    ok = gs.sum(axis=1) >= need  # the others no layout covers
    constant = rows.constant + float(w[~ok].sum())
    active = np.zeros(len(live), dtype=bool)
    if seed_rows is not None:
        active |= np.asarray(seed_rows, dtype=bool)[live]
    hard = (n_groups - gs.sum(axis=1)) * w
    ranked = np.argsort(-hard, kind="stable")
    ranked = ranked[ok[ranked]]
    active[ranked[~active[ranked]][: max(0, first_rows - int(active.sum()))]] = True
    active &= ok
    windows = sep.azimuth_windows(centres, width)
    windows = windows[np.diff(windows.indptr) >= 2]
    bound, picked, rounds, solved = -np.inf, None, 0, False
    if not ok.any():
        return constant, None, 0, True
    while True:
        remaining = None if time_limit is None else float(time_limit) - (time.perf_counter() - t0)
        if remaining is not None and remaining <= LAST_ROUND_S:
            break
        rounds += 1
        which = np.flatnonzero(active)
        items, item_group = build_items(which)
        n_items = len(items)
        vs = item_seen(which)
        key = np.concatenate([np.packbits(vs, axis=1), need[which, None].astype(np.uint8)], axis=1)
        uniq, inv = np.unique(key, axis=0, return_inverse=True)
        wu = np.bincount(inv.ravel(), weights=w[which], minlength=len(uniq))
        nu = uniq[:, -1].astype(np.int64)
        sb = np.unpackbits(uniq[:, :-1], axis=1, count=n_items).astype(bool)
        by_seen = sb.sum(axis=1) <= n_items - sb.sum(axis=1)
        lin_items = np.array([lin1[allowed[v]].min() for v in items])
        groups = sparse.csr_matrix((np.ones(n_items), (item_group, np.arange(n_items))), shape=(n_groups, n_items))
        res = solve_cover(
            sparse.csr_matrix(sb[by_seen].astype(float)),
            sparse.csr_matrix((~sb[~by_seen]).astype(float)),
            np.concatenate([nu[by_seen], nu[~by_seen]]),
            np.concatenate([wu[by_seen], wu[~by_seen]]),
            k,
            linear=lin_items,
            groups=groups,
            windows=windows,
            solver=solver,
            time_limit=remaining,
        )
        if np.isfinite(res.bound):
            bound = max(bound, res.bound + constant)
        if res.chosen is None:
            break
        chosen = [int(j) for j in res.chosen]
        picked = [allowed[items[j]] for j in chosen]
        if res.status != "optimal":
            break
        counts = np.stack([seen[:, items[j]].any(axis=1) for j in chosen], axis=1).sum(axis=1)
        new = (counts < need) & ~active & ok
        # split with wall columns only: a bin's candidates keep the bin's relaxed windows,
        # so splitting them cannot prove anything, and it slows each round (measured:
        # K = 3 at 8-degree bins bounded lower in the same time)
        split = {int(item_group[j]) for j in chosen if len(items[j]) > 1} if bin_deg == 0 else set()
        if not new.any() and not split:
            solved = True
            break
        active |= new
        split_groups |= split
    return bound, picked, rounds, solved


def place_coverage(
    cands: Candidates,
    rows: Rows,
    cameras: int,
    *,
    fixed=None,
    measure: str = schema.default("separation.measure"),
    min_separation_deg: float = schema.default("separation.min_deg"),
    linear: np.ndarray | None = None,
    transitions: np.ndarray | None = None,
    solver: str | None = None,
    time_limit: float | None = None,
    restarts: int = RESTARTS,
    seed: int = 0,
    milp: bool = True,
    tiers: int = 2,
    height_tiers=(),
    min_sight_deg: float = schema.default("separation.min_sight_deg"),
) -> CoveragePlacement:
    """Choose ``cameras - len(fixed)`` candidates minimising the rows left short.

    Parameters
    ----------
    cands : Candidates
        Positions, azimuths, sights and occlusion costs (the third key).
    rows : Rows
        The merged coverage rows over the candidates (:func:`merge_rows`).
    cameras : int
        Total number of cameras, kept ones included.
    fixed : Fixed, optional
        Kept cameras (their coverage is already in ``rows.need``).
    measure, min_separation_deg
        The separation constraint, as for :func:`camplace.optimise.place`.
    linear : (C,) array, optional
        Tier-1 cost per candidate (the expected-cameras term).
    transitions : (C,) array, optional
        Tier-2 cost per candidate (its drop-in/out transitions).
    solver, time_limit
        The MILP solver (HiGHS) and the wall-time budget [s] of the whole placement.
    restarts, seed
        Random restarts of the local search and its seed.
    milp : bool
        Run the MILP (False: local search only).
    tiers : int
        2 (default): refine tiers 2-4 after tier 1; 1: tier 1 and occlusion only.
    height_tiers, min_sight_deg
        The lab's height tiers and line-of-sight minimum, as for :func:`camplace.optimise.place`.
    """
    t0 = time.perf_counter()
    k_total, min_sep, measure = check_request(cameras, min_separation_deg, measure)
    solver_name = resolve_solver(solver, time_limit) if milp else None
    if int(restarts) != restarts or restarts < 1:
        raise ConfigError(f"restarts must be a whole number of at least 1, got {restarts!r}")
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
    k = problem.k
    lin1 = keys.lin1
    if k == 0:
        empty = np.zeros(0, dtype=np.int64)
        return CoveragePlacement(
            chosen=(),
            uncovered=tier1(rows, empty),
            bound=tier1(rows, empty),
            gap=0.0,
            status="optimal",
            source="none",
            local_best=np.nan,
            local_times_s=(),
            tier2=0.0,
            occlusion=0.0,
            min_separation_found=problem.min_separation(empty),
            rounds=0,
            n_rows=len(rows.need),
            n_rows_used=0,
            n_marker_frames=rows.n_marker_frames,
            n_model_candidates=0,
            time_s=0.0,
            milp_time_s=0.0,
            local_time_s=0.0,
        )
    rng = np.random.default_rng(seed)

    # the random-restart local search: incumbent and comparison
    tl0 = time.perf_counter()
    ls_deadline = None if deadline is None else t0 + 0.5 * float(time_limit)
    found, times = random_restarts(
        problem,
        allowed,
        k,
        rng,
        restarts,
        lambda start: local_search(keys, problem, allowed, start, tiers=1, deadline=ls_deadline),
        deadline=ls_deadline,
    )
    results, short_rows = [], np.zeros(len(rows.need), dtype=bool)
    for got, got_keys in found:
        results.append((got_keys[0], got_keys[2], tuple(sorted(got.tolist()))))
        short_rows |= row_counts(rows, got) < rows.need
    local_time = time.perf_counter() - tl0
    notes = []
    results.sort()
    best = np.array(results[0][2], dtype=np.int64)
    best_u = tier1(rows, best, lin1)
    local_best = best_u
    source = "local search"
    status = "local search"
    bound = np.nan
    rounds = 0
    n_used = 0
    milp_time = 0.0
    model = allowed
    # every weight and linear term is >= 0: the constant is a lower bound, reached means optimal
    trivial = rows.constant + (float(np.sort(lin1[allowed])[:k].sum()) if len(allowed) >= k else 0.0)
    if best_u <= trivial + 1e-9 * max(1.0, trivial):
        bound, status = trivial, "optimal"
        milp = False
    milp_bound = -np.inf
    tm0 = time.perf_counter()
    if milp and measure == "azimuth" and not problem.tiered and len(allowed) > _FINE_MILP_CANDIDATES:
        # too many candidates for the fine programme to bound in time: bound on azimuth
        # bins, and start one more local search from the best bin layout
        # the model's build and the tier-2 refinement need time of their own
        share = None if deadline is None else max(1e-3, 0.7 * (deadline - time.perf_counter()) - 2.0)
        width = _bin_width(k_total, min_sep)
        milp_bound, picked, bin_rounds, solved = _bin_bound(
            rows,
            cands,
            allowed,
            k,
            problem,
            lin1,
            width,
            solver_name,
            share,
            seed_rows=short_rows,
        )
        rounds += bin_rounds
        if picked is not None:
            start = []
            for members in picked:
                members = compatible(problem, members, np.array(start, dtype=np.int64))
                if len(members):
                    start.append(int(members[np.argmax(rows.seen[:, members].sum(axis=0))]))
            if len(start) == k:
                got, _ = local_search(keys, problem, allowed, np.array(start), tiers=1)
                u = tier1(rows, got, lin1)
                if u < best_u - TOL * max(1.0, best_u):
                    best, best_u, source = got, u, "bin milp + local search"
        bound = milp_bound if np.isfinite(milp_bound) else np.nan
        if np.isfinite(bound) and _integral(rows, lin1):
            # every layout's tier 1 is a whole number: so is the best one
            bound = float(np.ceil(bound - 1e-3)) + 0.0  # a solver's bound is exact to its tolerances; not -0.0
        status = "optimal" if np.isfinite(bound) and bound >= best_u - 1e-6 * max(1.0, best_u) else ("bounded" if solved else "time_limit")
        if status != "optimal":
            groups = "wall columns" if width == 0 else f"{width:g}° azimuth bins"
            reach = "solved to the end: the gap is what that programme can prove" if solved else "stopped at the time limit"
            notes.append(f"not proven optimal: the bound comes from the coarser programme over {groups} ({reach}; see the gap)")
        milp = False
        milp_time = time.perf_counter() - tm0
    if milp:
        tm0 = time.perf_counter()
        model = dominated(rows, cands, allowed, lin1, cands.cost, "tiered" if problem.tiered else measure)
        # the occlusion tie-break, scaled below the smallest row weight
        wpos = rows.weight[rows.weight > 0]
        wmin = float(wpos.min()) if len(wpos) else 1.0
        top = float(np.sort(cands.cost[model])[-k:].sum()) if len(model) else 0.0
        eps = 1e-3 * wmin / top if top > 0 else 0.0
        eps_max = eps * top
        lin_model = lin1[model] + eps * cands.cost[model]
        hard = (~rows.seen[:, model]).sum(axis=1)
        order = np.argsort(-hard / max(1, len(model)) * rows.weight, kind="stable")
        order = order[rows.can_fail[order]]
        active = short_rows & rows.can_fail
        room = max(0, _FIRST_ROWS - int(active.sum()))
        active[order[~active[order]][:room]] = True
        caps: list = []
        best_bound = -np.inf
        proven = False
        while True:
            rounds += 1
            idx = np.flatnonzero(active)
            s1, s2, need, weight = _model_rows(rows, idx, model)
            groups, windows, cliques = separation_model(problem, model, caps)
            remaining = None if deadline is None else deadline - time.perf_counter()
            if remaining is not None and remaining <= LAST_ROUND_S:
                break
            res = solve_cover(
                s1,
                s2,
                need,
                weight,
                k,
                linear=lin_model,
                groups=groups,
                windows=windows,
                cliques=cliques,
                solver=solver_name,
                time_limit=remaining,
            )
            n_used = len(idx)
            if res.status == "infeasible":
                break
            if np.isfinite(res.bound):
                best_bound = max(best_bound, res.bound + rows.constant - eps_max)
            if res.chosen is None:
                break
            got = np.sort(model[res.chosen])
            if (measure == "3d" or problem.tiered) and not problem.feasible(got):
                caps.extend(problem.cut_centres(got))  # lazily add the cap centred on each too-close pair
                continue
            short = row_counts(rows, got) < rows.need
            new = short & ~active
            u = tier1(rows, got, lin1)
            if u < best_u - TOL * max(1.0, best_u):
                best, best_u, source = got, u, "milp"
            if not new.any():
                proven = res.status == "optimal"
                if proven:
                    best_bound = max(best_bound, u - 0.0)
                break
            add = np.flatnonzero(new)
            add = add[np.argsort(-rows.weight[add], kind="stable")][:_ADD_ROWS]
            active[add] = True
        milp_time = time.perf_counter() - tm0
        bound = best_bound if np.isfinite(best_bound) else np.nan
        if np.isfinite(bound) and _integral(rows, lin1):
            bound = float(np.ceil(bound - 1e-3)) + 0.0  # a solver's bound is exact to its tolerances; not -0.0
        if proven:
            status = "optimal"
        else:
            status = "time_limit"
            notes.append("the MILP stopped at the time limit: the layout may not be optimal (see the gap)")
        if np.isfinite(bound) and bound >= best_u - 1e-6 * max(1.0, best_u):
            status = "optimal"

    # tiers 2-4: a local search that never worsens tier 1
    if tiers >= 2:
        polished, _ = local_search(keys, problem, allowed, best, tiers=2, deadline=None if deadline is None else deadline + POLISH_S)
        if tier1(rows, polished, lin1) <= best_u + TOL * max(1.0, best_u):
            best = polished
            best_u = min(best_u, tier1(rows, polished, lin1))
    best = np.sort(best)
    final = score(keys, best, problem)
    gap = best_u - bound if np.isfinite(bound) else np.nan
    if np.isfinite(gap):
        gap = max(0.0, gap)
    return CoveragePlacement(
        chosen=tuple(int(i) for i in best),
        uncovered=float(best_u),
        bound=float(bound),
        gap=float(gap),
        status=status,
        source=source,
        local_best=float(local_best),
        local_times_s=tuple(times),
        tier2=float(final[1]),
        occlusion=float(final[2]),
        min_separation_found=problem.min_separation(best),
        rounds=rounds,
        n_rows=int(len(rows.need)),
        n_rows_used=int(n_used),
        n_marker_frames=rows.n_marker_frames,
        n_model_candidates=int(len(model)),
        time_s=time.perf_counter() - t0,
        milp_time_s=milp_time,
        local_time_s=local_time,
        notes=tuple(notes),
    )


# ----------------------------------------------------------------------------- figures


def widest_angles(cameras: np.ndarray, positions: np.ndarray, seen: np.ndarray) -> np.ndarray:
    """(F, M) widest angle [degrees] between two cameras that see each marker-frame (the
    triangulation angle): the largest angle at the marker between the lines to two of
    the cameras seeing it; NaN where fewer than two see it.

    ``cameras`` (C, 3) [m], ``positions`` (F, M, 3) [m], ``seen`` (C, F, M) bool.
    """
    cams = np.asarray(cameras, dtype=float).reshape(-1, 3)
    pos = np.asarray(positions, dtype=float)
    seen = np.asarray(seen, dtype=bool)
    C = len(cams)
    F, M = pos.shape[:2]
    out = np.full((F, M), np.nan)
    if C < 2:
        return out
    with np.errstate(invalid="ignore"):
        d = cams[:, None, None, :] - pos[None]  # (C, F, M, 3)
        d /= np.linalg.norm(d, axis=-1, keepdims=True)
        best = np.full((F, M), -np.inf)
        for a in range(C):
            for b in range(a + 1, C):
                both = seen[a] & seen[b]
                cross = np.linalg.norm(np.cross(d[a], d[b]), axis=-1)
                dot = np.sum(d[a] * d[b], axis=-1)
                ang = np.degrees(np.arctan2(cross, dot))
                best = np.where(both & (ang > best), ang, best)
    out[np.isfinite(best)] = best[np.isfinite(best)]
    return out


# ----------------------------------------------------------------------------- layouts


def check_coverage_options(min_cameras=MIN_CAMERAS, margin=0.0, expected=0.0, perturb=False, stride=1, restarts=RESTARTS):
    """Validate the coverage options; ConfigError names the option."""
    ok = isinstance(min_cameras, (int, np.integer)) and not isinstance(min_cameras, bool) and min_cameras >= 1
    if not ok:
        raise ConfigError(f"min_cameras: {min_cameras!r} is not allowed; expected a whole number >= 1")
    for name, value in (("margin", margin), ("expected", expected)):
        try:
            v = float(value)
        except (TypeError, ValueError):
            raise ConfigError(f"{name}: {value!r} is not a number; expected a weight >= 0") from None
        if isinstance(value, bool) or not (np.isfinite(v) and v >= 0):
            raise ConfigError(f"{name}: {value!r} is not allowed; expected a weight >= 0")
    if not isinstance(perturb, (bool, np.bool_)):
        raise ConfigError(f"perturb: {perturb!r} is not allowed; expected true or false")
    ok = isinstance(stride, (int, np.integer)) and not isinstance(stride, bool) and stride >= 1
    if not ok:
        raise ConfigError(f"stride: {stride!r} is not allowed; expected a whole number of frames >= 1")
    ok = isinstance(restarts, (int, np.integer)) and not isinstance(restarts, bool) and restarts >= 1
    if not ok:
        raise ConfigError(f"restarts: {restarts!r} is not allowed; expected a whole number >= 1")


def layout_coverage(layout, trials: Sequence, lab, *, fov_deg=None, min_cameras: int = MIN_CAMERAS, segments=None) -> CoverageFigures:
    """Exact coverage figures of ``layout`` over every frame of ``trials``: marker-frames
    below ``min_cameras``, exactly at it and below it + 1, transitions, and the
    widest-angle distribution (median, share below 30 degrees)."""
    if segments is None:
        segments = [segments_for(t, lab.body) for t in trials]
    target = layout.target if layout.target is not None else lab.aim_point()
    vis = visibility(layout, list(trials), lab=lab, target=target, fov_deg=fov_deg, segments=segments, obstacles=lab.obstacles, warn=False)
    n, v = vis.n_seeing(), np.asarray(vis.valid, dtype=bool)
    ang = np.concatenate(
        [widest_angles(layout.positions, t.positions, vis.seen[:, vis.segment == i]).ravel() for i, t in enumerate(trials)]
    )
    ang = ang[np.isfinite(ang)]
    return CoverageFigures(
        min_cameras=int(min_cameras),
        marker_frames=int(v.sum()),
        below=int((v & (n < min_cameras)).sum()),
        exactly=int((v & (n == min_cameras)).sum()),
        below_next=int((v & (n < min_cameras + 1)).sum()),
        transitions=int(vis.transitions().sum()),
        widest_angle_median_deg=float(np.median(ang)) if len(ang) else float("nan"),
        widest_angle_below_30_pct=float(100.0 * np.mean(ang < 30.0)) if len(ang) else float("nan"),
    )


@dataclass(frozen=True, eq=False)
class CoverageSetUp:
    """A coverage solve of a lab's trials worked out up to the placement.

    ``trials`` and ``segments`` as given (the figures are computed on them); ``cands``;
    ``kept`` the kept cameras scored; ``fixed`` them as directions; ``seen`` the
    visibility of every candidate, then every kept camera, over the marker-frames solved
    on (perturbed copies and stride included); ``rows`` merged from it; ``linear`` the
    expected-cameras term per candidate (None without it); the options echoed; ``t0``
    the start [s, perf_counter] and ``visibility_time_s``.
    """

    t0: float
    trials: tuple
    segments: tuple
    cands: Candidates
    kept: tuple
    fixed: Fixed
    cameras: int
    measure: str
    min_separation_deg: float
    seen: SeenSet
    rows: Rows
    linear: np.ndarray | None
    visibility_time_s: float
    min_cameras: int
    margin: float
    expected: float
    perturb: bool
    stride: int
    fov_deg: float | None
    statistic: str

    @property
    def candidate_seen(self) -> np.ndarray:
        """(P, C) which candidate sees which marker-frame."""
        return self.seen.seen[:, : self.cands.n]

    @property
    def kept_seen(self) -> np.ndarray:
        """(P, F) which kept camera sees which marker-frame."""
        return self.seen.seen[:, self.cands.n :]

    def placement_options(self, lab, time_limit: float | None) -> dict:
        """The keywords of :func:`place_coverage` (and of the robust placement) for this
        set-up, with what is left of ``time_limit`` [s]."""
        remaining = None if time_limit is None else max(1e-3, float(time_limit) - (time.perf_counter() - self.t0))
        return dict(
            fixed=self.fixed,
            measure=self.measure,
            min_separation_deg=self.min_separation_deg,
            linear=self.linear,
            transitions=self.seen.transitions[: self.cands.n],
            time_limit=remaining,
            height_tiers=lab.mounting.tiers,
            min_sight_deg=lab.min_sight_deg,
        )


def _check_fov(fov_deg) -> None:
    # the visibility test's own rule and words (camplace.visibility), checked before the
    # candidates and the visibility of every one are worked out
    if not (isinstance(fov_deg, (int, float)) and math.isfinite(fov_deg) and 0 < fov_deg <= 360):
        raise ConfigError(f"field of view: {fov_deg!r} is not allowed; expected an angle > 0 and <= 360 degrees")


def coverage_set_up(
    omap,
    lab,
    trials: Sequence,
    cameras: int,
    *,
    keep: Iterable = (),
    min_cameras: int = MIN_CAMERAS,
    margin: float = 0.0,
    expected: float = 0.0,
    perturb: bool = False,
    stride: int = 1,
    fov_deg: float | None = None,
    min_separation_deg: float | None = None,
    separation: str | None = None,
    spacing: float | None = None,
    statistic: str = schema.default("--statistic"),
    restarts: int = RESTARTS,
    weights=None,
    segments: Sequence | None = None,
) -> CoverageSetUp:
    """The options checked, the candidates, the kept cameras, the visibility of every
    candidate and the merged rows of a coverage solve (parameters as for
    :func:`solve_coverage`)."""
    t0 = time.perf_counter()
    trials = list(trials)
    if not trials:
        raise ConfigError("coverage objective: needs the trials (a map file holds no marker positions); give the C3D files")
    check_coverage_options(min_cameras, margin, expected, perturb, stride, restarts)
    if fov_deg is not None:
        _check_fov(fov_deg)
    measure = lab.separation if separation is None else separation
    min_sep = lab.min_separation_deg if min_separation_deg is None else min_separation_deg
    k_total, min_sep, measure = check_request(cameras, min_sep, measure)
    cands = build_candidates(omap, lab, spacing, statistic=statistic)
    target = cands.target
    kept = kept_cameras(lab, keep)
    kept_scored = [scored_camera(cam, omap, lab, cands, statistic, kept=True) for cam in kept]
    kpos = np.array([c.position for c in kept_scored]).reshape(-1, 3)
    fixed = kept_fixed(kept_scored, target, lab)
    if segments is None:
        segments = [segments_for(t, lab.body) for t in trials]
    segments = list(segments)
    w = trial_weights(trials, lab, weights)
    solve_trials, solve_segments, factors = trials, segments, [1.0] * len(trials)
    if perturb:
        solve_trials, solve_segments, factors = perturbed(trials, segments, lab.up)
        w = np.repeat(w, 1 + len(PERTURB_SHIFTS))
    w = w * np.asarray(factors)
    tv = time.perf_counter()
    everything = np.vstack([cands.position, kpos])
    seen_all = seen_set(everything, solve_trials, lab, target=target, fov_deg=fov_deg, segments=solve_segments, weights=w, stride=stride)
    visibility_time = time.perf_counter() - tv
    n = cands.n
    seen = seen_all.seen[:, :n]
    kept_count = seen_all.seen[:, n:].sum(axis=1)
    k_free = k_total - len(fixed)
    rows = merge_rows(seen, seen_all.weight, kept_count, k_free, min_cameras, margin)
    # the expected-cameras term: each camera pays ``expected`` times the weighted
    # marker-frames it loses, divided by K (so the sum is ``expected`` times the expected
    # number of cameras losing each marker-frame, times the marker-frames, over K)
    linear = None
    if expected:
        linear = expected * seen_all.lost_share[:n] * float(seen_all.weight.sum()) / max(1, k_free)
    return CoverageSetUp(
        t0=t0,
        trials=tuple(trials),
        segments=tuple(segments),
        cands=cands,
        kept=tuple(kept_scored),
        fixed=fixed,
        cameras=k_total,
        measure=measure,
        min_separation_deg=min_sep,
        seen=seen_all,
        rows=rows,
        linear=linear,
        visibility_time_s=visibility_time,
        min_cameras=int(min_cameras),
        margin=float(margin),
        expected=float(expected),
        perturb=bool(perturb),
        stride=int(stride),
        fov_deg=fov_deg,
        statistic=statistic,
    )


def coverage_cameras(setup: CoverageSetUp, lab, chosen) -> Layout:
    """The recommended layout of a coverage solve: the kept cameras and new ones on the
    ``chosen`` candidates, in azimuth order."""
    cands = setup.cands
    taken = set(setup.fixed.names) | {c.name for c in lab.cameras}
    new_names = fresh_names(len(chosen), taken, cands, chosen)
    placed = [candidate_camera(cands, i, nm) for i, nm in zip(chosen, new_names)]
    everyone = by_azimuth(list(setup.kept) + placed, cands.target, lab.up)
    return Layout(cameras=tuple(everyone), target=cands.target, name="recommended")


def coverage_info(
    setup: CoverageSetUp, omap, lab, result, layout: Layout, *, solver_name: str, robust=None, robust_figures: RobustFigures | None = None
) -> CoverageInfo:
    """How a coverage solve found its ``layout``, from its placement ``result``
    (:class:`CoveragePlacement`), with the exact figures on every frame; for the robust
    solve, its placement ``robust`` (:class:`~camplace.optimise.robust.RobustPlacement`,
    whose worst single failure is the objective, bound, gap and status) and its
    ``robust_figures``."""
    fixed = setup.fixed
    stride = setup.stride
    full = layout_coverage(layout, setup.trials, lab, fov_deg=setup.fov_deg, min_cameras=setup.min_cameras, segments=list(setup.segments))
    everyone = list(layout.cameras)
    target = layout.target
    tiers = layout_tiers(everyone, target, lab, setup.cameras, setup.min_separation_deg)
    worst = robust is not None  # the robust solve: its first key is the objective
    return CoverageInfo(
        status=robust.status if worst else result.status,
        objective=robust.worst if worst else result.uncovered,
        uncovered=result.uncovered,
        bound=robust.worst_bound if worst else result.bound,
        gap=robust.worst_gap if worst else result.gap,
        gap_units="weighted marker-frames" + (f" (every {stride}th frame, each standing for {stride})" if stride > 1 else ""),
        source=result.source,
        local_search_best=robust.local_worst if worst else result.local_best,
        local_search_restarts=len(result.local_times_s),
        local_search_median_s=float(np.median(result.local_times_s)) if result.local_times_s else float("nan"),
        min_cameras=setup.min_cameras,
        margin=setup.margin,
        expected=setup.expected,
        perturb=setup.perturb,
        stride=stride,
        tier2=result.tier2,
        occlusion=result.occlusion + float(np.nansum(fixed.cost)) if len(fixed) else result.occlusion,
        full=full,
        solved_on=tuple(t.name for t in setup.trials),
        time_s=result.time_s,
        time_visibility_s=setup.visibility_time_s,
        time_milp_s=result.milp_time_s,
        time_local_search_s=result.local_time_s,
        time_total_s=time.perf_counter() - setup.t0,
        solver=solver_name,
        n_candidates=setup.cands.n,
        n_model_candidates=result.n_model_candidates,
        n_marker_frames=result.n_marker_frames,
        n_rows=result.n_rows,
        n_rows_used=result.n_rows_used,
        lazy_rounds=result.rounds,
        separation=setup.measure,
        min_separation_deg=setup.min_separation_deg,
        min_separation_found=within_tier_separation(tiers) if tiers else result.min_separation_found,
        statistic=setup.statistic,
        spacing=setup.cands.spacing,
        fov_deg=setup.fov_deg,
        layers=tuple(omap.layers),
        notes=tuple(result.notes),
        cameras=separation_table(everyone, target, lab.up, setup.measure),
        robust=robust_figures,
        tiers=tiers,
    )


def solve_coverage(
    omap,
    lab,
    trials: Sequence,
    cameras: int,
    *,
    keep: Iterable = (),
    min_cameras: int = MIN_CAMERAS,
    margin: float = 0.0,
    expected: float = 0.0,
    perturb: bool = False,
    stride: int = 1,
    fov_deg: float | None = None,
    min_separation_deg: float | None = None,
    separation: str | None = None,
    spacing: float | None = None,
    statistic: str = schema.default("--statistic"),
    solver: str | None = None,
    time_limit: float | None = None,
    restarts: int = RESTARTS,
    seed: int = 0,
    weights=None,
    segments: Sequence | None = None,
    milp: bool = True,
) -> Layout:
    """Recommend ``cameras`` cameras that keep the most marker-frames seen by at least
    ``min_cameras`` cameras (the coverage objective; see the module docstring).

    Parameters
    ----------
    omap : OcclusionMap
        The map the candidates are laid out on (and their occlusion, the third key).
    lab : Lab
        Mounting rules, kept cameras, separation, body and obstacles.
    trials : sequence of Trial
        The recordings solved on.
    cameras : int
        Total number of cameras, kept ones included.
    keep : iterable of str or Camera
        Cameras that stay (as for :func:`camplace.optimise.solve_layout`).
    min_cameras : int
        Cameras a marker needs to be reconstructed (N, default 2).
    margin, expected, perturb
        Generalisation terms (module docstring): weight of marker-frames below N + 1;
        weight of each camera's share of lost marker-frames; shifted copies of the trials.
    stride : int
        Solve on every ``stride``-th frame (figures on all frames are computed after).
    fov_deg : float, optional
        Field of view [degrees], every camera aimed at the target; None = unlimited.
    min_separation_deg, separation, spacing, statistic, solver, time_limit
        As for :func:`camplace.optimise.solve_layout`.
    restarts, seed
        Random restarts of the local search, and the seed.
    weights
        Per-trial weights (default the lab's ``trials.weights``).
    segments : sequence of Segments or None, optional
        Body segments per trial (default from ``lab.body``).
    milp : bool
        Run the MILP (False: the local search alone).

    The worst single camera failure first is :func:`camplace.optimise.robust.solve_robust`.

    Returns
    -------
    Layout
        ``info`` (a :class:`~camplace.model.CoverageInfo`) holds status, uncovered (weighted marker-frames
        below N on the rows solved), bound, gap (both in the same units), the local
        search's best, ``full`` (exact figures on every frame), ``solved_on`` (trial
        names), times and sizes.
    """
    setup = coverage_set_up(
        omap,
        lab,
        trials,
        cameras,
        keep=keep,
        min_cameras=min_cameras,
        margin=margin,
        expected=expected,
        perturb=perturb,
        stride=stride,
        fov_deg=fov_deg,
        min_separation_deg=min_separation_deg,
        separation=separation,
        spacing=spacing,
        statistic=statistic,
        restarts=restarts,
        weights=weights,
        segments=segments,
    )
    result = place_coverage(
        setup.cands,
        setup.rows,
        setup.cameras,
        solver=solver,
        restarts=restarts,
        seed=seed,
        milp=milp,
        **setup.placement_options(lab, time_limit),
    )
    layout = coverage_cameras(setup, lab, result.chosen)
    info = coverage_info(setup, omap, lab, result, layout, solver_name=resolve_solver(solver, time_limit) if milp else "local search")
    return replace(layout, info=info)
