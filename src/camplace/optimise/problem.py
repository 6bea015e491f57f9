"""The problem every placement solves: candidates, kept cameras and the separation rule.

The summed-occlusion programme (:mod:`.placement`), the coverage solve (:mod:`.coverage`)
and the robust solve (:mod:`.robust`) choose among the same candidates, beside the same
kept cameras (:class:`Fixed`), under the same separation rule: every two cameras at
least ``min_separation_deg`` apart (azimuth or 3-D), or, when the lab has height tiers
and ``K * min_separation_deg > 360``, that minimum in azimuth within a tier and
``min_sight_deg`` between any two lines of sight (:mod:`.separation`, "height tiers").
A :class:`Problem` holds that rule with the request's time budget; :func:`check_fixed`
and :func:`check_fit` say in one line why a request cannot be met before any solve.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from scipy import sparse

from camplace.errors import ConfigError, InfeasibleError
from camplace.model import CEILING
from camplace.optimise import separation as sep
from camplace.optimise.candidates import Candidates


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


def on_ceiling(cands: Candidates) -> np.ndarray:
    """(n,) bool: candidates mounted on the ceiling."""
    names = np.array([n == CEILING for n in cands.surface_names] + [False], dtype=bool)
    return names[np.asarray(cands.surface, dtype=np.int64)] if cands.n else np.zeros(0, dtype=bool)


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


def measure_words(measure: str) -> str:
    """How the separation measure reads in a message: 'azimuth' or '3-D'."""
    return "azimuth" if measure == "azimuth" else "3-D"


def check_sight(min_sight_deg) -> float:
    """Validate ``min_sight_deg``; ConfigError names the key."""
    try:
        s = float(min_sight_deg)
    except (TypeError, ValueError):
        raise ConfigError(f"separation.min_sight_deg must be an angle in degrees, got {min_sight_deg!r}") from None
    if not (0.0 <= s < 180.0):
        raise ConfigError(f"separation.min_sight_deg must be at least 0 and below 180 degrees, got {min_sight_deg!r}")
    return s


class Problem:
    """One placement request: the candidates ``c``, the kept cameras ``fixed``, the
    separation rule (``measure``, ``min_sep``; under the tier rule ``tiered``, the tier of
    each candidate and kept camera ``tier`` / ``ftier`` and ``min_sight``), the cameras
    asked for (``k_total``, ``k`` of them new) and the clock (``t0``, ``deadline``)."""

    def __init__(self, cands, fixed, measure, min_sep, time_limit=None, *, k_total=0, height_tiers=(), min_sight=0.0):
        self.c = cands
        self.fixed = fixed
        self.measure = measure
        self.min_sep = min_sep
        self.k_total = int(k_total)
        self.k = self.k_total - len(fixed)
        # The tier rule (separation.py, "height tiers"): on when the lab has tiers and
        # K * min_sep > 360.  self.tier / self.ftier: tier of each candidate / kept camera.
        self.height_tiers = tuple(height_tiers or ())
        self.tiered = sep.tiered_active(k_total, min_sep, self.height_tiers)
        self.min_sight = float(min_sight) if self.tiered else 0.0
        self.tier = self.ftier = None
        if self.tiered:
            self.tier = sep.tier_of(cands.height, on_ceiling(cands), self.height_tiers)
            self.ftier = sep.tier_of(fixed.height, fixed.on_ceiling, self.height_tiers)
        self.t0 = time.perf_counter()
        self.deadline = None if time_limit is None else self.t0 + float(time_limit)

    @classmethod
    def define(cls, cands, cameras, *, fixed=None, measure, min_separation_deg, min_sight_deg, height_tiers=(), time_limit=None, **extra):
        """The problem of placing ``cameras`` cameras (kept ones included), the request
        checked (ConfigError names a bad option; InfeasibleError when the kept cameras
        alone break the rule)."""
        fixed = Fixed() if fixed is None else fixed
        k_total, min_sep, measure = check_request(cameras, min_separation_deg, measure)
        problem = cls(
            cands,
            fixed,
            measure,
            min_sep,
            time_limit,
            k_total=k_total,
            height_tiers=height_tiers,
            min_sight=check_sight(min_sight_deg),
            **extra,
        )
        check_fixed(problem, k_total)
        return problem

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
            bad = sep.tier_conflicts(c.azimuth[idx], c.sight[idx], self.tier[idx], f.azimuth, f.sight, self.ftier, width, self.min_sight)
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

    def between(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """(len(a), len(b)) separations between candidates ``a`` and ``b``."""
        c = self.c
        if self.tiered:  # within-tier azimuth, inf across tiers
            return sep.tier_separation(c.azimuth[a], self.tier[a], c.azimuth[b], self.tier[b])
        return sep.between(c.azimuth[a], c.sight[a], c.azimuth[b], c.sight[b], self.measure)

    def conflicts(self, a: np.ndarray, b: np.ndarray, fixed: bool = False) -> np.ndarray:
        """(len(a), len(b)) bool: pairs that break the rule (``fixed``: b are the kept cameras)."""
        c = self.c
        if self.tiered:
            f = self.fixed
            az_b, s_b, t_b = (f.azimuth, f.sight, self.ftier) if fixed else (c.azimuth[b], c.sight[b], self.tier[b])
            return sep.tier_conflicts(c.azimuth[a], c.sight[a], self.tier[a], az_b, s_b, t_b, self.min_sep, self.min_sight)
        return sep.conflicts(self.to_fixed(a) if fixed else self.between(a, b), self.min_sep)

    def allowed(self) -> np.ndarray:
        """The candidates that may be chosen: clear of every kept camera (and in a tier)."""
        return self.clear_of_fixed(np.arange(self.c.n), self.min_sep)

    def feasible(self, chosen) -> bool:
        """Whether the layout ``chosen`` (with the kept cameras) keeps the rule."""
        if self.tiered:
            chosen = np.asarray(chosen, dtype=np.int64)
            bad = np.triu(self.conflicts(chosen, chosen), 1).any()
            return not (bad or (len(self.fixed) and self.conflicts(chosen, None, fixed=True).any()))
        s = self.min_separation(chosen)
        return not np.isfinite(s) or s >= self.min_sep - sep.ANGLE_TOL

    def cut_centres(self, chosen) -> list:
        """Cap centres for the lazy cuts: the midpoint of every too-close chosen pair (of
        their lines of sight under the tier rule, whose windows are exact)."""
        c = self.c
        chosen = np.asarray(chosen, dtype=np.int64)
        if self.tiered:
            d = sep.sight_angle(c.sight[chosen][:, None, :], c.sight[chosen][None, :, :])
            bi, bj = np.nonzero(np.triu(sep.conflicts(d, self.min_sight), 1))
        else:
            bi, bj = np.nonzero(np.triu(sep.conflicts(self.between(chosen, chosen), self.min_sep), 1))
        return [sep.midpoint(c.sight[a], c.sight[b]) for a, b in zip(chosen[bi], chosen[bj])]


# ----------------------------------------------------------------------------- feasibility


def check_fixed(problem: Problem, k_total: int) -> None:
    f = problem.fixed
    m = len(f)
    if k_total < m:
        raise InfeasibleError(
            f"{k_total} camera{'s' if k_total != 1 else ''} requested but {m} are kept ({', '.join(f.names)}): ask for at least {m}"
        )
    if m >= 2 and problem.tiered:
        bad = np.triu(
            sep.tier_conflicts(f.azimuth, f.sight, problem.ftier, f.azimuth, f.sight, problem.ftier, problem.min_sep, problem.min_sight), 1
        )
        if bad.any():
            i, j = (int(v[0]) for v in np.nonzero(bad))
            same = sep.tier_separation(f.azimuth[[i]], problem.ftier[[i]], f.azimuth[[j]], problem.ftier[[j]])[0, 0]
            if same < problem.min_sep - sep.ANGLE_TOL:
                raise InfeasibleError(
                    f"kept cameras {f.names[i]} and {f.names[j]} are {same:.1f}° apart in azimuth in one tier "
                    f"(mounting.tiers), below the {problem.min_sep:g}° minimum separation"
                )
            d = float(sep.sight_angle(f.sight[i], f.sight[j]))
            raise InfeasibleError(
                f"kept cameras {f.names[i]} and {f.names[j]} have lines of sight {d:.1f}° apart, below "
                f"separation.min_sight_deg ({problem.min_sight:g}°)"
            )
        return
    if m >= 2 and problem.min_sep > sep.ANGLE_TOL:
        if problem.measure == "azimuth":
            d = sep.circular_difference(f.azimuth[:, None], f.azimuth[None, :])
        else:
            d = sep.sight_angle(f.sight[:, None, :], f.sight[None, :, :])
        bad = np.triu(sep.conflicts(d, problem.min_sep), 1)
        if bad.any():
            dd = np.where(bad, d, np.inf)
            i, j = np.unravel_index(np.argmin(dd), dd.shape)
            raise InfeasibleError(
                f"kept cameras {f.names[i]} and {f.names[j]} are {d[i, j]:.1f}° apart "
                f"({measure_words(problem.measure)}), below the {problem.min_sep:g}° minimum separation"
            )


def _who(k_total: int, fixed: Fixed) -> str:
    s = f"{k_total} camera{'s' if k_total != 1 else ''}"
    if len(fixed):
        s += f" ({len(fixed)} kept: {', '.join(fixed.names)})"
    return s


def check_fit(problem: Problem, k_total: int, k: int, allowed: np.ndarray, words: str) -> None:
    c, f, s = problem.c, problem.fixed, problem.min_sep
    surfaces = ", ".join(c.surface_names) if any(c.surface_names) else "the candidates"
    if problem.tiered:
        _check_fit_tiers(problem, k_total, k, allowed)
        return
    if len(allowed) == 0:
        raise InfeasibleError(f"no candidate left: every candidate is within {s:g}° ({words}) of a kept camera ({', '.join(f.names)})")
    if problem.measure == "azimuth" and s > sep.ANGLE_TOL:
        circle = int(np.floor(360.0 / s + 1e-9))
        if k_total > circle:
            raise InfeasibleError(
                f"{k_total} cameras at {s:g}° minimum azimuth separation cannot fit: "
                f"at most {circle} fit around the target (360°/{s:g}°){_fit_hint(problem, k_total, k)}"
            )
        fit = sep.max_fit_azimuth(c.azimuth[allowed], s, f.azimuth)
        if k > fit:
            if len(f):
                raise InfeasibleError(
                    f"{_who(k_total, f)} at {s:g}° minimum azimuth separation cannot fit: "
                    f"at most {fit} more fit beside the kept cameras on {surfaces}{_fit_hint(problem, k_total, k)}"
                )
            raise InfeasibleError(
                f"{k_total} cameras at {s:g}° minimum azimuth separation cannot fit: "
                f"at most {fit} fit on {surfaces}{_fit_hint(problem, k_total, k)}"
            )
    elif k > len(allowed):
        raise InfeasibleError(
            f"{_who(k_total, f)} cannot fit: only {len(allowed)} candidate{'s are' if len(allowed) != 1 else ' is'} left on {surfaces}"
        )


def _azimuth_fits(problem: Problem):
    """width [degrees] -> how many new cameras fit in azimuth on every candidate, beside
    the kept cameras (exact: :func:`~.separation.max_fit_azimuth`)."""
    az, faz = problem.c.azimuth, problem.fixed.azimuth
    return lambda w: sep.max_fit_azimuth(az, w, faz)


def _kept_spread(problem: Problem, tiered: bool = False, tier=None) -> float:
    """Smallest separation among the kept cameras [degrees] (360 with fewer than two)."""
    f = problem.fixed
    if len(f) < 2:
        return 360.0
    if tiered:
        d = sep.tier_separation(f.azimuth, tier, f.azimuth, tier)
    else:
        d = sep.circular_difference(f.azimuth[:, None], f.azimuth[None, :])
    d = d[np.triu_indices(len(f), 1)]
    return float(min(360.0, d.min()))


def _fit_hint(problem: Problem, k_total: int, k: int) -> str:
    """What would fit, computed: the widest azimuth minimum at which the K cameras fit on
    these candidates, and, when the lab has no tiers, the fewest equal height tiers of the
    candidates' band (plus the ceiling, if it has candidates) in which they fit at the
    requested minimum (within-tier azimuth; the line-of-sight minimum is not counted)."""
    s = problem.min_sep
    hi = min(360.0 / k_total, _kept_spread(problem))
    widest = sep.widest_fit(_azimuth_fits(problem), k, hi=hi, resolution=0.1)
    parts = []
    if widest > 0:
        parts.append(f"{k_total} fit at {widest:g}° or less")
    else:
        parts.append(f"{k_total} do not fit at any separation")
    if problem.height_tiers or k_total * s <= 360.0 or s <= sep.ANGLE_TOL:
        return "; " + parts[0]
    tiers = _suggest_tiers(problem, k)
    if tiers is not None:
        parts.append(f"or at {s:g}° in {len(tiers)} height tiers (mounting.tiers: {_show_tiers(tiers)})")
    return "; " + ", ".join(parts)


def _show_tiers(tiers) -> str:
    return "[" + ", ".join(t if isinstance(t, str) else f"[{t[0]:g}, {t[1]:g}]" for t in tiers) + "]"


def _suggest_tiers(problem: Problem, k: int, most: int = 4):
    """The fewest (2 to ``most``) equal bands of the wall candidates' heights (rounded to
    5 cm), plus the ceiling as a tier when it has candidates, in which ``k`` new cameras
    fit at the minimum separation within each tier; None if none do."""
    c, f = problem.c, problem.fixed
    ceil = on_ceiling(c)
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
        if sum(sep.max_fit_tiers(c.azimuth, t, problem.min_sep, f.azimuth, ft).values()) >= k:
            return tiers
    return None


def _check_fit_tiers(problem: Problem, k_total: int, k: int, allowed: np.ndarray) -> None:
    c, f, s = problem.c, problem.fixed, problem.min_sep
    n_t = len(problem.height_tiers)
    where = f"the lab's {n_t} tier{'s' if n_t != 1 else ''} (mounting.tiers)"
    if len(allowed) == 0:
        raise InfeasibleError(
            f"{_who(k_total, f)} at {s:g}° within a tier cannot fit: no candidate is in {where}"
            + (" clear of the kept cameras" if len(f) else "")
        )
    per = sep.max_fit_tiers(c.azimuth, problem.tier, s, f.azimuth, problem.ftier)
    total = sum(per.values())
    if k > total:

        def fits(w):
            return sum(sep.max_fit_tiers(c.azimuth, problem.tier, w, f.azimuth, problem.ftier).values())

        widest = sep.widest_fit(fits, k, hi=min(360.0, _kept_spread(problem, True, problem.ftier)), resolution=0.1)
        counts = " + ".join(str(per[t]) for t in sorted(per))
        more = " more" if len(f) else ""
        tail = f"{k_total} fit at {widest:g}° or less within a tier" if widest > 0 else f"{k_total} do not fit at any separation"
        raise InfeasibleError(
            f"{_who(k_total, f)} at {s:g}° minimum azimuth separation within a tier cannot fit in {where}: "
            f"at most {total}{more} fit ({counts}, tier by tier); {tail}"
        )


def infeasible_message(problem: Problem, k_total: int, k: int, allowed: np.ndarray, words: str) -> str:
    f = problem.fixed
    if problem.tiered:
        return (
            f"{_who(k_total, f)} at {problem.min_sep:g}° within a tier and {problem.min_sight:g}° between lines of sight "
            f"cannot fit on the {len(allowed)} candidates of the lab's tiers: the within-tier rule alone fits them, "
            f"the line-of-sight minimum does not; lower separation.min_sight_deg or add a tier (mounting.tiers)"
        )
    tail = f" and from the kept cameras {', '.join(f.names)}" if len(f) else ""
    msg = (
        f"{_who(k_total, f)} at {problem.min_sep:g}° minimum {words} separation cannot fit: "
        f"no {k} of the {len(allowed)} candidates are {problem.min_sep:g}° apart from each other{tail}"
    )
    if problem.measure == "3d" and problem.min_sep > sep.ANGLE_TOL:
        # the other measure, computed: how many fit in azimuth, and at what minimum all do
        fit = sep.max_fit_azimuth(problem.c.azimuth, problem.min_sep, f.azimuth)
        msg += f"; in azimuth (--separation azimuth) at most {fit} fit"
        msg += _fit_hint(problem, k_total, k).replace(";", ",", 1)
    return msg


# ----------------------------------------------------------------------------- the rule as MILP rows


def separation_model(problem: Problem, model: np.ndarray, extra_caps: list):
    """(groups, windows, cliques) of the separation constraints over the model candidates."""
    c = problem.c
    if problem.tiered:  # exact per-tier windows; line-of-sight caps, lazily completed
        groups, windows = sep.tier_windows(c.azimuth[model], problem.tier[model], problem.min_sep)
        step = np.radians(max(problem.min_sight, 1.0)) / 2.0
        centres = sep.fibonacci_sphere(int(min(20000, max(12, np.ceil(4 * np.pi / step**2)))))
        if extra_caps:
            centres = np.vstack([centres, np.array(extra_caps)])
        cliques = sep.cap_cliques(c.sight[model], centres, problem.min_sight) if problem.min_sight > sep.ANGLE_TOL else None
        return groups, windows, cliques
    if problem.min_sep <= sep.ANGLE_TOL:
        return None, None, None
    if problem.measure == "azimuth":
        gaz, inverse = np.unique(c.azimuth[model], return_inverse=True)
        windows = sep.azimuth_windows(gaz, problem.min_sep)
        groups = sparse.csr_matrix((np.ones(len(model)), (inverse, np.arange(len(model)))), shape=(len(gaz), len(model)))
        size = np.bincount(inverse, minlength=len(gaz))
        windows = windows[windows @ size >= 2]
        return groups, windows, None
    sight = c.sight[model]
    step = np.radians(problem.min_sep) / 2.0
    n_centres = int(min(20000, max(12, np.ceil(4 * np.pi / step**2))))
    centres = sep.fibonacci_sphere(n_centres)
    if extra_caps:
        centres = np.vstack([centres, np.array(extra_caps)])
    return None, None, sep.cap_cliques(sight, centres, problem.min_sep)


def fitting(problem: Problem) -> np.ndarray:
    """The candidates that may be chosen (:meth:`Problem.allowed`); InfeasibleError, in
    one line naming the constraint, when the new cameras cannot fit among them."""
    allowed = problem.allowed()
    if problem.k:
        check_fit(problem, problem.k_total, problem.k, allowed, measure_words(problem.measure))
    return allowed
