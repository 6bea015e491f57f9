"""The local search of the coverage and robust solves: rows, scores, swaps, random starts.

Both solves compare layouts by a vector of keys, lexicographically: the coverage solve
by (tier 1: weighted marker-frames below N with the generalisation terms; tier 2:
marker-frames at exactly N and transitions; the occlusion; minus the smallest
separation), the robust solve by the worst single failure and then those four.  The
keys come from the merged :class:`Rows` (:func:`merge_rows`) and the per-candidate
linear terms (:class:`Keys`); :func:`descend` runs best-improvement swaps from a start,
:func:`random_restarts` from random feasible layouts (:func:`random_start`), every
layout within the separation rule of a :class:`~camplace.optimise.problem.Problem`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from camplace.errors import InfeasibleError
from camplace.optimise import separation as sep
from camplace.optimise.candidates import Candidates
from camplace.optimise.problem import Problem, fitting, measure_words

#: Swap gains by counting bits (one pass per distinct coefficient) up to this many
#: distinct coefficients, else by scattering the rows' candidate sets.
BIT_CLASSES = 12

#: Relative tolerance of the lexicographic comparisons of the local search.
TOL = 1e-9

#: Seconds the polish of the lower keys (a local search that never worsens the first)
#: may run past the time limit: none, as one of its swap steps can take a second on a
#: big model; out of time, the layout keeps the keys it has.
POLISH_S = 0.0

#: Seconds a lazy round of a MILP needs at least to start: with less left, the model's
#: build alone (a second or two on a big one) would overrun the time limit.
LAST_ROUND_S = 0.3


# ----------------------------------------------------------------------------- rows


@dataclass(frozen=True, eq=False)
class Rows:
    """The merged rows of a coverage problem over C candidates.

    ``seen`` (R, C) bool; ``need`` (R,) cameras still needed (>= 1); ``weight`` (R,)
    what failing the row costs (tier 1); ``tier2`` (R,) what the row counts in the
    second tier when exactly ``need`` cameras see it; ``can_fail`` (R,) some layout
    leaves it short (the others are kept for the second tier only); ``constant``: the
    weight of rows no layout covers (left out of the rows); ``n_marker_frames``:
    marker-frames behind them.
    """

    seen: np.ndarray
    need: np.ndarray
    weight: np.ndarray
    tier2: np.ndarray
    can_fail: np.ndarray
    constant: float
    n_marker_frames: int


def merge_rows(
    seen: np.ndarray,
    weight: np.ndarray,
    kept_count: np.ndarray,
    k_free: int,
    min_cameras: int,
    margin: float = 0.0,
    allowed: np.ndarray | None = None,
) -> Rows:
    """Rows of the problem from the marker-frames' seen sets (P, C), weights (P,), and
    the kept cameras seeing each (P,): one row per level (N, and N + 1 with ``margin``),
    identical rows merged, rows that cannot fail dropped, rows that cannot be covered
    counted once in ``constant``.  ``allowed``: the candidates that may be chosen."""
    seen = np.asarray(seen, dtype=bool)
    P, C = seen.shape
    allowed_mask = np.ones(C, dtype=bool) if allowed is None else np.isin(np.arange(C), allowed)
    kept_count = np.asarray(kept_count, dtype=np.int64).reshape(P)
    weight = np.asarray(weight, dtype=float).reshape(P)
    levels = [(min_cameras, 1.0, 1.0)]
    if margin > 0:
        levels.append((min_cameras + 1, float(margin), 0.0))
    packed = np.packbits(seen, axis=1)
    n_see = (seen & allowed_mask).sum(axis=1)
    n_lose = int(allowed_mask.sum()) - n_see
    keys, need_all, w_all, t2_all = [], [], [], []
    constant = 0.0
    for threshold, factor, t2 in levels:
        need = threshold - kept_count
        live = need >= 1
        never = live & (n_see < need)  # no layout gives it enough cameras
        constant += float((weight[never] * factor).sum())
        # fails only with at least k_free - need + 1 chosen cameras losing it; with
        # k_free - need losing it, it can still be at exactly N (the second tier)
        keep = live & ~never & (n_lose >= k_free - need + (1 if t2 == 0 else 0))
        idx = np.flatnonzero(keep)
        keys.append(np.concatenate([packed[idx], need[idx, None].astype(np.uint8)], axis=1))
        need_all.append(need[idx])
        w_all.append(weight[idx] * factor)
        t2_all.append(weight[idx] * t2)
    key = np.concatenate(keys) if keys else np.zeros((0, packed.shape[1] + 1), np.uint8)
    # the tier-2 weight rides on the level-N rows; a level-N+1 row with the same set and
    # need as a level-N row is the same row (same failure), so their weights add
    uniq, inverse = np.unique(key, axis=0, return_inverse=True)
    inverse = inverse.ravel()
    wsum = np.bincount(inverse, weights=np.concatenate(w_all), minlength=len(uniq))
    t2sum = np.bincount(inverse, weights=np.concatenate(t2_all), minlength=len(uniq))
    need_u = uniq[:, -1].astype(np.int64)
    seen_u = np.unpackbits(uniq[:, :-1], axis=1, count=C).astype(bool)
    n_lose_u = (~seen_u[:, allowed_mask]).sum(axis=1)
    can_fail = n_lose_u >= k_free - need_u + 1
    return Rows(seen_u, need_u, wsum, t2sum, can_fail, constant, int(P))


# ----------------------------------------------------------------------------- scoring


def row_counts(rows: Rows, chosen: np.ndarray) -> np.ndarray:
    """(R,) chosen cameras seeing each row."""
    chosen = np.asarray(chosen, dtype=np.int64)
    if not len(chosen):
        return np.zeros(len(rows.need), dtype=np.int64)
    return rows.seen[:, chosen].sum(axis=1)


def tier1(rows: Rows, chosen, linear: np.ndarray | None = None) -> float:
    """Weighted rows left short (plus the constant and the linear terms)."""
    c = row_counts(rows, chosen)
    value = rows.constant + float(rows.weight[c < rows.need].sum())
    if linear is not None and len(chosen):
        value += float(np.asarray(linear)[np.asarray(chosen, dtype=np.int64)].sum())
    return value


# ----------------------------------------------------------------------------- local search


@dataclass
class Keys:
    """The lexicographic keys of the local search, as row gains and linear terms."""

    rows: Rows
    lin1: np.ndarray  # tier-1 linear (expected cameras)
    lin2: np.ndarray  # tier-2 linear (transitions)
    lin3: np.ndarray  # occlusion
    index: tuple | None = None  # each row by its smaller set (:func:`_cover_kernel.row_index`)
    bits: np.ndarray | None = None  # each candidate's seen rows as bits (:func:`_cover_kernel.packed_columns`)

    small: np.ndarray | None = None  # (R,) size of each row's smaller candidate set

    def sums(self, coef: np.ndarray, where: np.ndarray) -> np.ndarray:
        """(C,) ``sum over the rows r in where of coef[r] * seen[r, j]`` for every candidate j.

        Two ways, the cheaper one taken: scattering each row's smaller candidate set costs
        what those rows hold (little with many cameras, where few rows are near their
        threshold); counting bits over the packed columns costs candidates x rows / 64
        words per class of coefficient, whatever the rows (cheaper with few cameras,
        where many rows are one camera short).  The classes are the bit planes of
        whole-number coefficients (merged rows weigh whole numbers of marker-frames),
        else the distinct values."""
        from camplace.optimise import _cover_kernel as kern

        where = np.asarray(where, dtype=np.int64)
        coef = np.asarray(coef, dtype=np.float64)
        n_rows, n = self.rows.seen.shape
        if self.small is None:
            n_see = self.rows.seen.sum(axis=1)
            self.small = np.minimum(n_see, n - n_see)
        classes = coefficient_classes(coef[where])
        words = None if classes is None else len(classes) * n * ((n_rows + 63) // 64)
        if words is not None and len(classes) <= BIT_CLASSES and words < int(self.small[where].sum()):
            if self.bits is None:
                self.bits = kern.packed_columns(self.rows.seen)
            masks = kern.row_masks([where[sel] for _, sel in classes], n_rows)
            return kern.class_sums(self.bits, masks, np.array([v for v, _ in classes], dtype=np.float64))
        if self.index is None:
            self.index = kern.row_index(self.rows.seen)
        ptr, idx, lost = self.index
        return kern.seen_sums(where, coef, ptr, idx, lost, n)


def coefficient_classes(values: np.ndarray):
    """[(value, bool mask over ``values``)] such that ``values == sum of value * mask``:
    the bit planes of each sign of whole-number values, else the distinct values (None
    when there are more than :data:`BIT_CLASSES`)."""
    values = np.asarray(values, dtype=np.float64)
    if np.all(np.mod(values, 1.0) == 0) and (not len(values) or np.abs(values).max() < 2**30):
        out = []
        for sign in (1, -1):
            mag = np.where(sign * values > 0, np.abs(values), 0).astype(np.int64)
            p = 0
            while (mag >> p).any():
                sel = ((mag >> p) & 1) == 1
                if sel.any():
                    out.append((float(sign * 2**p), sel))
                p += 1
        return out
    distinct, cls = np.unique(values, return_inverse=True)
    if len(distinct) > BIT_CLASSES:
        return None
    cls = cls.ravel()
    return [(float(v), cls == i) for i, v in enumerate(distinct) if v != 0]


def score(keys: Keys, chosen: np.ndarray, problem: Problem) -> np.ndarray:
    r = keys.rows
    c = row_counts(r, chosen)
    k1 = r.constant + r.weight[c < r.need].sum() + keys.lin1[chosen].sum()
    k2 = r.tier2[c == r.need].sum() + keys.lin2[chosen].sum()
    k3 = keys.lin3[chosen].sum()
    s = problem.min_separation(chosen)
    return np.array([k1, k2, k3, -(s if np.isfinite(s) else 0.0)])


def better(a: np.ndarray, b: np.ndarray, scale: np.ndarray) -> bool:
    """Lexicographically a < b, each key with a tolerance relative to its scale."""
    for x, y, s in zip(a, b, scale):
        tol = TOL * s
        if x < y - tol:
            return True
        if x > y + tol:
            return False
    return False


def swap_scores(keys: Keys, chosen: np.ndarray, pos: int, pool: np.ndarray, problem: Problem, tiers: int):
    """(len(pool), 4) keys of the layouts ``chosen`` with ``chosen[pos]`` replaced by each
    candidate of ``pool``."""
    r = keys.rows
    others = np.delete(chosen, pos)
    c = row_counts(r, others)
    out = np.zeros((len(pool), 4))
    short = c < r.need
    edge = c == r.need - 1  # one more camera covers it
    base1 = r.constant + r.weight[short].sum() + keys.lin1[others].sum()
    # the swap's gains are weighted counts of the rows each candidate sees, over the rows
    # near their threshold only (one kernel pass over each row's smaller candidate set)
    g = np.flatnonzero(edge)
    gain1 = keys.sums(r.weight, g)[pool] if len(g) else np.zeros(len(pool))
    out[:, 0] = base1 - gain1 + keys.lin1[pool]
    if tiers >= 2:
        at = c == r.need
        base2 = r.tier2[at].sum() + keys.lin2[others].sum()
        # a candidate seeing a row at exactly N lifts it out of the tier (-), one seeing a
        # row one short brings it to exactly N (+)
        h = np.flatnonzero((at | edge) & (r.tier2 > 0))
        coef = np.where(edge, r.tier2, -r.tier2)
        delta2 = keys.sums(coef, h)[pool] if len(h) else 0.0
        out[:, 1] = base2 + delta2 + keys.lin2[pool]
        out[:, 2] = keys.lin3[others].sum() + keys.lin3[pool]
        inner = problem.min_separation(others)
        d = []
        if len(others):
            d.append(problem.between(pool, others).min(axis=1))
        if len(problem.fixed):
            d.append(problem.to_fixed(pool).min(axis=1))
        near = np.min(np.stack(d), axis=0) if d else np.full(len(pool), np.inf)
        smallest = np.minimum(near, inner if np.isfinite(inner) else np.inf)
        out[:, 3] = -np.where(np.isfinite(smallest), smallest, 0.0)
    return out


def compatible(problem: Problem, pool: np.ndarray, others: np.ndarray) -> np.ndarray:
    if not len(others) or (problem.min_sep <= sep.ANGLE_TOL and not problem.tiered):
        return pool
    return pool[~np.any(problem.conflicts(pool, others), axis=1)]


def random_start(problem: Problem, allowed: np.ndarray, k: int, rng, tries: int = 50) -> np.ndarray | None:
    c = problem.c
    for attempt in range(tries):
        chosen = []
        if problem.tiered and attempt % 2 == 0:
            # deal the cameras round the tiers, evenly spaced in azimuth within each,
            # each tier's ring turned at random (a greedy random order rarely fits them)
            tiers = np.unique(problem.tier[allowed])
            share = np.bincount(np.arange(k) % len(tiers), minlength=len(tiers))
            for t, n_t in zip(rng.permutation(tiers), share):
                members = allowed[problem.tier[allowed] == t]
                step = 360.0 / max(1, n_t)
                start = rng.uniform(0, 360)
                for j in range(n_t):
                    centre = (start + j * step) % 360.0
                    near = members[sep.circular_difference(c.azimuth[members], centre) <= max(0.0, (step - problem.min_sep) / 2.0) + 1e-9]
                    near = compatible(problem, near, np.array(chosen, dtype=np.int64))
                    if len(near):
                        chosen.append(int(rng.choice(near)))
        elif problem.measure == "azimuth" and not len(problem.fixed) and attempt % 2 == 0:
            # cameras near evenly spaced azimuths from a random start (greedy random
            # orders rarely fit K cameras near the most that fit)
            step = 360.0 / k
            slack = max(0.0, (step - problem.min_sep) / 2.0)
            start = rng.uniform(0, 360)
            for j in range(k):
                centre = (start + j * step) % 360.0
                near = allowed[sep.circular_difference(c.azimuth[allowed], centre) <= slack + 1e-9]
                near = compatible(problem, near, np.array(chosen, dtype=np.int64))
                if not len(near):
                    break
                chosen.append(int(rng.choice(near)))
        else:
            for i in rng.permutation(allowed):
                if len(chosen) == k:
                    break
                if len(compatible(problem, np.array([i]), np.array(chosen, dtype=np.int64))):
                    chosen.append(int(i))
        if len(chosen) == k:
            return np.array(chosen, dtype=np.int64)
    return None


def descend(
    chosen, score, swaps, problem: Problem, allowed: np.ndarray, *, use=None, deadline: float | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Best-improvement swaps from ``chosen`` until none improves the lexicographic keys.

    ``score(layout)`` gives a layout's keys (a vector, compared lexicographically on the
    entries ``use``, default all); ``swaps(chosen, pos, pool, others)`` gives, row by
    row, the keys of ``chosen`` with ``chosen[pos]`` replaced by each candidate of
    ``pool`` (those compatible with ``others``, the rest of the layout).  Returns the
    layout and its keys (stops early, as it stands, past ``deadline``)."""
    chosen = np.array(chosen, dtype=np.int64)
    current = score(chosen)
    use = list(range(len(current))) if use is None else list(use)
    scale = np.maximum(1.0, np.abs(current))
    improved = True
    while improved:
        improved = False
        for pos in range(len(chosen)):
            if deadline is not None and time.perf_counter() > deadline:
                return chosen, current
            others = np.delete(chosen, pos)
            pool = compatible(problem, allowed, others)
            pool = pool[~np.isin(pool, others)]
            if not len(pool):
                continue
            s = swaps(chosen, pos, pool, others)
            best = np.lexsort(tuple(s[:, u] for u in reversed(use)))[0]
            if pool[best] != chosen[pos] and better(s[best][use], current[use], scale[use]):
                chosen = chosen.copy()
                chosen[pos] = pool[best]
                current = score(chosen)
                improved = True
    return chosen, current


def local_search(
    keys: Keys,
    problem: Problem,
    allowed: np.ndarray,
    start: np.ndarray,
    *,
    tiers: int = 1,
    deadline: float | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Best-improvement swaps from ``start`` until none improves the lexicographic keys
    (the first key only, with ``tiers=1``: tier 1, then the occlusion)."""

    def swaps(chosen, pos, pool, others):
        s = swap_scores(keys, chosen, pos, pool, problem, 2 if tiers >= 2 else 1)
        if tiers < 2:
            s[:, 2] = keys.lin3[others].sum() + keys.lin3[pool]
        return s

    return descend(
        start, lambda ch: score(keys, ch, problem), swaps, problem, allowed, use=[0, 1, 2, 3] if tiers >= 2 else [0, 2], deadline=deadline
    )


def dominated(rows: Rows, cands: Candidates, allowed: np.ndarray, lin1: np.ndarray, cost: np.ndarray, measure: str) -> np.ndarray:
    """Candidates of ``allowed`` kept for the MILP: with the azimuth measure, a candidate
    whose seen rows are a subset of another's at the same azimuth (and no cheaper in the
    tier-1 linear term) is left out; an exact copy keeps the cheaper (occlusion), then
    the first."""
    if measure != "azimuth" or not len(allowed):
        return allowed
    keep = np.ones(len(allowed), dtype=bool)
    az = cands.azimuth[allowed]
    groups = np.unique(az, return_inverse=True)[1]
    seen = rows.seen
    for g in np.unique(groups):
        members = np.flatnonzero(groups == g)
        if len(members) < 2:
            continue
        cols = seen[:, allowed[members]]
        for a_i, a in enumerate(members):
            if not keep[a]:
                continue
            for b_i, b in enumerate(members):
                if a == b or not keep[b]:
                    continue
                # b dominated by a: a sees every row b sees
                if lin1[allowed[a]] <= lin1[allowed[b]] and not np.any(cols[:, b_i] & ~cols[:, a_i]):
                    same = not np.any(cols[:, a_i] & ~cols[:, b_i])
                    if same and (cost[allowed[b]], b) < (cost[allowed[a]], a):
                        continue  # b is the copy to keep
                    keep[b] = False
    return allowed[keep]


def random_restarts(problem: Problem, allowed: np.ndarray, k: int, rng, restarts: int, search, deadline=None):
    """``search(start)`` -> (layout, keys) from up to ``restarts`` random feasible starts
    (stopping after the first past ``deadline``).  Returns the [(layout, keys)] found and
    the time of each [s]; InfeasibleError when no start fitted the cameras."""
    found, times = [], []
    for _ in range(int(restarts)):
        ts = time.perf_counter()
        start = random_start(problem, allowed, k, rng)
        if start is None:
            continue
        found.append(search(start))
        times.append(time.perf_counter() - ts)
        if deadline is not None and time.perf_counter() > deadline:
            break
    if not found:
        raise InfeasibleError(
            f"{problem.k_total} cameras at {problem.min_sep:g}° minimum {measure_words(problem.measure)} separation: "
            f"no random start fitted them; ask for fewer cameras or a smaller minimum separation"
        )
    return found, times


def set_up(
    cands: Candidates,
    rows: Rows,
    cameras: int,
    *,
    fixed,
    measure: str,
    min_separation_deg: float,
    min_sight_deg: float,
    height_tiers=(),
    linear: np.ndarray | None = None,
    transitions: np.ndarray | None = None,
) -> tuple[Problem, Keys, np.ndarray]:
    """What the coverage and the robust placements start from: the :class:`Problem` (the
    request checked), the :class:`Keys` over ``rows`` with the tier-1 ``linear`` and
    tier-2 ``transitions`` terms per candidate, and the candidates allowed
    (:func:`~camplace.optimise.problem.fitting`: InfeasibleError when the cameras cannot fit)."""
    problem = Problem.define(
        cands,
        cameras,
        fixed=fixed,
        measure=measure,
        min_separation_deg=min_separation_deg,
        min_sight_deg=min_sight_deg,
        height_tiers=height_tiers,
    )
    n = cands.n
    lin1 = np.zeros(n) if linear is None else np.asarray(linear, dtype=float).reshape(n)
    lin2 = np.zeros(n) if transitions is None else np.asarray(transitions, dtype=float).reshape(n)
    keys = Keys(rows, lin1, lin2, np.asarray(cands.cost, dtype=float))
    return problem, keys, fitting(problem)
