"""Evidence: do the trajectory jumps camplace predicts show in real recordings?

    python benchmarks/jumps_observed.py [--data DIR] [--spacing 0.25] [--shuffles 1000] [--ray-error-px 0.2]

On the four trials with camera masks (those of ``validate_masks.py``) a marker's camera
set is the mask's camera bits (``Trial.camera_mask``); it *changes* at frame f when the
marker is reconstructed in f - 1 and f and the bits differ.  The observed jump is each
sample's **residual**: its distance [mm] from a quadratic in time fitted to its three
neighbours on each side (the sample itself left out; defined where all seven samples are
reconstructed).

1. The residual at a change against the residual where the set is the previous frame's.
2. For every change, the RMS jump the model predicts
   (:func:`camplace.visibility.jumps.predicted_jumps`) from the observed sets before and
   after, the camera positions searched as ``validate_masks.py`` searches them (its
   :func:`search_trial`, the facing model at the default ``body.facing_deg`` with the
   60° view) and the default ray error (``camera.ray_error_px`` 0.2 px); and the
   Spearman rank correlation between predicted and observed, against a control with the
   predicted values shuffled among the changes of each marker (per trial, then by how
   many cameras remain and whether cameras left or joined).  Beside it: how well the
   number of cameras that remain ranks the observed jumps alone, and a second control,
   the marker's *nearby* residual (within 0.2 s, from samples whose fit window holds no
   change): how much of the correlation is the marker's noise at that time rather than
   the jump (the partial rank correlation with it partialled out).
3. The scale: with one ray error for every camera the predicted jumps scale with it, so
   the rank correlations do not depend on it; the magnitudes do.  The factor on the
   predicted jumps that accounts for the residuals at the changes (a step J adds J / 2
   to the residual, on top of the nearby noise) is found per trial, and fitted on every
   two trials and reported on the other two.  Exits 0 with a message when the data
folder is absent.  See docs/validation.md for the results.
"""

from __future__ import annotations

import sys
import time
import warnings
from dataclasses import dataclass, replace
from pathlib import Path

import harness
import numpy as np
import validate_masks as vm

#: Neighbours on each side of the local quadratic fit.
HALF = 3
#: The window [s] on each side of a change from which its nearby residual comes.
NEARBY_S = 0.2
#: Groups by how many cameras the two sets share (those that remain).
REMAIN = ((2, 2, "2"), (3, 3, "3"), (4, 99, "4+"))


# ----------------------------------------------------------------------------- observed


def fit_weights(half: int = HALF) -> tuple[np.ndarray, np.ndarray]:
    """(offsets, weights): the value at 0 of the least-squares quadratic through samples at
    ``offsets`` (-half..-1, 1..half) is ``weights @ samples``."""
    offsets = np.array([k for k in range(-half, half + 1) if k != 0])
    design = np.stack([np.ones(len(offsets)), offsets, offsets**2], axis=1).astype(float)
    return offsets, np.linalg.pinv(design)[0]


def residuals(positions: np.ndarray, valid: np.ndarray, half: int = HALF) -> np.ndarray:
    """(F, M) each sample's distance [mm] from the quadratic fitted to its ``half``
    neighbours on each side (positions [m], (F, M, 3)); NaN unless all are valid."""
    n = positions.shape[0]
    out = np.full(valid.shape, np.nan)
    if n < 2 * half + 1:
        return out
    offsets, w = fit_weights(half)
    inner = slice(half, n - half)
    ok = valid[inner].copy()
    fit = np.zeros((n - 2 * half,) + positions.shape[1:])
    for k, wk in zip(offsets, w):
        ok &= valid[half + k : n - half + k]
        fit += wk * np.nan_to_num(positions[half + k : n - half + k])
    r = np.linalg.norm(np.nan_to_num(positions[inner]) - fit, axis=-1) * 1000.0
    out[inner] = np.where(ok, r, np.nan)
    return out


def mask_changes(mask: np.ndarray, valid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(changed, same), (F, M) bool: the marker is reconstructed in this frame and the
    previous one and its camera bits differ (changed) or do not (same)."""
    from camplace.assess.masks import MASK_CAMERAS

    bits = mask & ((1 << MASK_CAMERAS) - 1)
    changed = np.zeros(valid.shape, dtype=bool)
    same = np.zeros(valid.shape, dtype=bool)
    both = valid[1:] & valid[:-1]
    changed[1:] = both & (bits[1:] != bits[:-1])
    same[1:] = both & (bits[1:] == bits[:-1])
    return changed, same


@dataclass
class Contrast:
    trial: str
    n_change: int
    median_change: float
    n_same: int
    median_same: float

    @property
    def ratio(self) -> float:
        return harness.ratio(self.median_change, self.median_same)


def contrast(trial) -> Contrast:
    """The residuals at changes of the camera set against those without."""
    res = residuals(trial.positions, trial.valid)
    changed, same = mask_changes(trial.camera_mask, trial.valid)
    at, off = res[changed & np.isfinite(res)], res[same & np.isfinite(res)]
    return Contrast(trial.name, len(at), harness.median(at), len(off), harness.median(off))


# ----------------------------------------------------------------------------- predicted


def observed_visibility(trial, cameras: tuple[int, ...]):
    """A :class:`~camplace.visibility.Visibility` whose seen sets are the mask's: camera c
    (1-based mask number) sees a reconstructed marker where its bit is set."""
    from camplace.visibility import Visibility
    from camplace.visibility.states import MISSING, OUTSIDE

    valid = trial.valid
    state = np.empty((len(cameras), *valid.shape), dtype=np.uint8)
    for k, c in enumerate(cameras):
        bit = ((trial.camera_mask >> (c - 1)) & 1).astype(bool)
        state[k] = np.where(valid, np.where(bit, 0, OUTSIDE), MISSING)
    return Visibility(
        layout="mask",
        cameras=tuple(f"mask {c}" for c in cameras),
        labels=trial.labels,
        state=state,
        frames=np.arange(valid.shape[0]),
        segment=np.zeros(valid.shape[0], dtype=np.int64),
        trials=(trial.name,),
        rates=(trial.rate,),
    )


@dataclass
class Transitions:
    """Every observed change with a residual: ``marker``, the ``observed`` residual [mm],
    the ``predicted`` RMS jump [mm] (NaN where a set cannot reconstruct), the cameras
    that ``remain`` (in both sets), the ``kind``: 'left', 'joined' or 'both', and the
    ``nearby`` residual [mm]: the median of the marker's residuals within
    :data:`NEARBY_S` of the change whose fit window holds no change (NaN if none), and
    ``nearby_ms`` their mean square [mm^2]."""

    trial: str
    marker: np.ndarray
    observed: np.ndarray
    predicted: np.ndarray
    remain: np.ndarray
    kind: np.ndarray
    nearby: np.ndarray
    nearby_ms: np.ndarray


def transitions(trial, positions: np.ndarray, cameras: tuple[int, ...], lab, ray_error_px: float | None = None) -> Transitions:
    """The predicted jump of each observed change, from cameras at ``positions``
    ((len(cameras), 3) [m], mask cameras ``cameras``) with the lab's ray error."""
    from camplace.model import Camera, Layout
    from camplace.visibility.jumps import predicted_jumps, ray_error_rad

    if ray_error_px is not None:
        lab = replace(lab, camera=replace(lab.camera, ray_error_px=float(ray_error_px)))
    vis = observed_visibility(trial, cameras)
    res = residuals(trial.positions, trial.valid)
    changed, _ = mask_changes(trial.camera_mask, trial.valid)
    frame, marker = np.nonzero(changed & np.isfinite(res))
    layout = Layout(tuple(Camera(n, p) for n, p in zip(vis.cameras, positions)))
    jumps = predicted_jumps(vis, trial.positions[frame, marker], layout.positions, ray_error_rad(layout, lab), frame, marker)
    seen = vis.seen
    after, before = seen[:, frame, marker], seen[:, frame - 1, marker]
    gone, came = (before & ~after).any(axis=0), (after & ~before).any(axis=0)
    kind = np.where(gone & came, "both", np.where(gone, "left", "joined"))
    clean = quiet(changed) & np.isfinite(res)
    reach = max(HALF + 1, round(NEARBY_S * trial.rate))
    nearby = np.full(len(frame), np.nan)
    nearby_ms = np.full(len(frame), np.nan)
    for i, (f, m) in enumerate(zip(frame, marker)):
        lo, hi = max(0, f - reach), f + reach + 1
        near = res[lo:hi, m][clean[lo:hi, m]]
        if len(near):
            nearby[i] = np.median(near)
            nearby_ms[i] = np.mean(near**2)
    remain = (after & before).sum(axis=0)
    return Transitions(trial.name, marker, res[frame, marker], jumps.rms_mm, remain, kind, nearby, nearby_ms)


def quiet(changed: np.ndarray, half: int = HALF) -> np.ndarray:
    """(F, M) bool: no change of the camera set at any frame of the sample's fit window
    (its ``half`` neighbours on each side and itself), so no jump is in its residual."""
    c = np.concatenate([np.zeros((half,) + changed.shape[1:], bool), changed, np.zeros((half,) + changed.shape[1:], bool)])
    n = changed.shape[0]
    out = np.ones(changed.shape, dtype=bool)
    for k in range(-half + 1, half + 1):
        out &= ~c[half + k : half + k + n]
    return out


# ----------------------------------------------------------------------------- correlation


def ranks(x: np.ndarray) -> np.ndarray:
    """Average ranks (ties share their mean rank), as Spearman's correlation uses."""
    from scipy.stats import rankdata

    return rankdata(x)


def pearson(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Pearson correlation of ``a`` (..., n) with ``b`` (n,), along the last axis."""
    a = a - a.mean(axis=-1, keepdims=True)
    b = b - b.mean()
    with np.errstate(invalid="ignore", divide="ignore"):
        return (a @ b) / np.sqrt((a * a).sum(axis=-1) * (b @ b))


@dataclass
class Correlation:
    """Predicted against observed over the ``n`` changes where both are defined:
    Spearman's ``rho``, and its control (the predicted values shuffled among each
    group's, i.e. marker's, changes: mean, 2.5-97.5 % range, ``p`` the share of shuffles
    at or above ``rho`` counting the real order as one); ``rho_count`` the rho of the
    observed with the number of cameras that remain alone (fewer: larger).

    Over the ``n_nearby`` of them with a nearby residual: ``rho_nearby`` predicted
    against it (no jump in it: what the predicted value shares with the marker's noise
    at that time), and ``partial`` the rank correlation of predicted and observed with
    the nearby residual partialled out, with the same shuffle's 95 % range and ``p``."""

    n: int
    rho: float
    control_mean: float
    control_lo: float
    control_hi: float
    p: float
    rho_count: float
    median_predicted: float
    median_observed: float
    n_nearby: int
    median_nearby: float
    rho_nearby: float
    partial: float
    partial_lo: float
    partial_hi: float
    partial_p: float


def partial(r_xy, r_xz, r_yz):
    """The correlation of x and y with z partialled out."""
    with np.errstate(invalid="ignore", divide="ignore"):
        return (r_xy - r_xz * r_yz) / np.sqrt((1 - r_xz**2) * (1 - r_yz**2))


def shuffles_within(values: np.ndarray, groups: np.ndarray, shuffles: int, rng) -> np.ndarray:
    """(shuffles, n): ``values`` permuted at random among the entries of each group."""
    order = np.argsort(groups, kind="stable")
    pieces = np.split(np.arange(len(values)), np.flatnonzero(np.diff(groups[order])) + 1)
    out = np.empty((shuffles, len(values)))
    for s in range(shuffles):
        perm = order.copy()
        for piece in pieces:
            perm[piece] = rng.permutation(order[piece])
        out[s, order] = values[perm]
    return out


def _control(rho, ctrl):
    lo, hi = np.nanpercentile(ctrl, [2.5, 97.5])
    return float(np.nanmean(ctrl)), float(lo), float(hi), (1 + int((ctrl >= rho).sum())) / (1 + len(ctrl))


def correlation(predicted, observed, nearby, groups, remain, *, shuffles: int, rng) -> Correlation:
    """:class:`Correlation` of one set of changes."""
    nan = float("nan")
    ok = np.isfinite(predicted) & np.isfinite(observed)
    pred, obs, near, grp, rem = (np.asarray(a)[ok] for a in (predicted, observed, nearby, groups, remain))
    n = len(pred)
    if n < 4:
        return Correlation(n, *[nan] * 6, harness.median(pred), harness.median(obs), 0, *[nan] * 6)
    rp, ro = ranks(pred), ranks(obs)
    rho = float(pearson(rp, ro))
    rho_count = float(pearson(ranks(-rem), ro)) if np.ptp(rem) else nan
    main_ctrl = _control(rho, pearson(shuffles_within(rp, grp, shuffles, rng), ro))
    has = np.isfinite(near)
    n_near = int(has.sum())
    if n_near < 4:
        near_figs = (harness.median(near[has]), nan, nan, nan, nan, nan)
    else:
        rp2, ro2, rn = ranks(pred[has]), ranks(obs[has]), ranks(near[has])
        rho2, rho_n, r_on = float(pearson(rp2, ro2)), float(pearson(rp2, rn)), float(pearson(ro2, rn))
        part = float(partial(rho2, rho_n, r_on))
        sh = shuffles_within(rp2, grp[has], shuffles, rng)
        _, plo, phi, pp = _control(part, partial(pearson(sh, ro2), pearson(sh, rn), r_on))
        near_figs = (float(np.median(near[has])), rho_n, part, plo, phi, pp)
    return Correlation(n, rho, *main_ctrl, rho_count, float(np.median(pred)), float(np.median(obs)), n_near, *near_figs)


# ----------------------------------------------------------------------------- scale


def sums(t: Transitions) -> np.ndarray:
    """(n, sum observed^2, sum nearby mean square, sum predicted^2) over the changes where
    all are defined [mm^2]."""
    ok = np.isfinite(t.predicted) & np.isfinite(t.observed) & np.isfinite(t.nearby_ms)
    return np.array([ok.sum(), (t.observed[ok] ** 2).sum(), t.nearby_ms[ok].sum(), (t.predicted[ok] ** 2).sum()])


def scale(s: np.ndarray) -> float:
    """The factor on the predicted jumps that accounts for the observed residuals at the
    changes: a step J in the middle of the fit window adds J / 2 to the sample's
    residual, on top of the noise the nearby residuals show, so in mean squares
    ``observed^2 = nearby^2 + (k predicted)^2 / 4``.  NaN when the changes' residuals
    are no larger than the nearby ones."""
    excess = s[1] - s[2]
    return float(2.0 * np.sqrt(excess / s[3])) if excess > 0 and s[3] > 0 else float("nan")


@dataclass
class ScaleSplit:
    fitted_on: tuple[str, ...]
    k: float
    held: list[tuple[str, float, float, float]]  # (trial, observed RMS, predicted RMS with k, with k = 1)


def scale_splits(found: list[Transitions]) -> list[ScaleSplit]:
    """The scale fitted on every two trials (pooled sums), reported on the other two:
    the RMS residual at their changes, observed and predicted from their nearby noise
    and the scaled predicted jumps (and unscaled, the default ray error)."""
    import itertools

    per = {t.trial: sums(t) for t in found}
    out = []
    for fit in itertools.combinations(per, 2):
        k = scale(sum(per[n] for n in fit))
        held = []
        for name, s in per.items():
            if name in fit or not s[0]:
                continue
            held.append(
                (
                    name,
                    float(np.sqrt(s[1] / s[0])),
                    float(np.sqrt((s[2] + k**2 * s[3] / 4) / s[0])),
                    float(np.sqrt((s[2] + s[3] / 4) / s[0])),
                )
            )
        out.append(ScaleSplit(fit, k, held))
    return out


# ----------------------------------------------------------------------------- output


def contrast_table(rows: list[Contrast]) -> str:
    head = ["trial", "samples at a change", "median residual there", "samples without", "median there", "ratio"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        lines.append(f"| {r.trial} | {r.n_change:,} | {r.median_change:.2f} mm | {r.n_same:,} | {r.median_same:.2f} mm | {r.ratio:.2f} |")
    return "\n".join(lines)


def correlation_table(rows: list[tuple[str, str, Correlation]]) -> str:
    head = [
        "trial",
        "changes",
        "n",
        "median predicted",
        "median observed",
        "rho",
        "shuffled: mean",
        "95 % range",
        "p",
        "rho, count only",
        "n nearby",
        "median nearby",
        "rho with nearby",
        "partial rho",
        "shuffled 95 %",
        "p",
    ]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]

    def f(x):
        return "" if not np.isfinite(x) else f"{x:+.2f}"

    for trial, what, c in rows:
        lines.append(
            f"| {trial} | {what} | {c.n:,} | {c.median_predicted:.2f} mm | {c.median_observed:.2f} mm "
            f"| {f(c.rho)} | {f(c.control_mean)} | {f(c.control_lo)} to {f(c.control_hi)} | {c.p:.3f} | {f(c.rho_count)} "
            f"| {c.n_nearby:,} | {c.median_nearby:.2f} mm | {f(c.rho_nearby)} | {f(c.partial)} | {f(c.partial_lo)} to {f(c.partial_hi)} | {c.partial_p:.3f} |"
        )
    return "\n".join(lines)


def groups(t: Transitions) -> list[tuple[str, np.ndarray]]:
    """(name, selection) of every reported subset of a trial's changes."""
    out = [("all", np.ones(len(t.marker), dtype=bool))]
    for lo, hi, name in REMAIN:
        out.append((f"{name} remain", (t.remain >= lo) & (t.remain <= hi)))
    for kind in ("left", "joined", "both"):
        out.append((f"{'cameras ' + kind if kind != 'both' else 'one left, one joined'}", t.kind == kind))
    return out


def _default_px() -> float:
    from camplace.model import CameraModel

    return CameraModel().ray_error_px


def main(argv=None) -> int:
    ap = harness.parser(__doc__.splitlines()[0])
    ap.add_argument("--data", default=str(vm.DEFAULT_DATA), help="folder of the real C3D files (default ../shared/data/c3d)")
    ap.add_argument("--spacing", type=float, default=0.25, help="candidate grid spacing [m] of the camera search (default 0.25)")
    ap.add_argument("--fov", type=float, default=60.0, help="full field of view [degrees] of the search's model (default 60)")
    ap.add_argument("--shuffles", type=int, default=1000, help="shuffles of the control (default 1000)")
    ap.add_argument("--seed", type=int, default=0, help="random seed of the control (default 0)")
    ap.add_argument("--ray-error-px", type=float, default=None, help="ray error [px] (default the lab's camera.ray_error_px)")
    args = harness.parse(ap, argv)

    data = Path(args.data)
    if not data.is_dir():
        print(f"jumps_observed: no data folder {data}; nothing to measure (the real C3D files are not on this machine)")
        return 0
    if not (args.spacing > 0 and args.shuffles >= 1 and 0 < args.fov <= 360):
        print("jumps_observed: expected --spacing > 0, --shuffles >= 1 and 0 < --fov <= 360", file=sys.stderr)
        return 2
    why = vm.body_support()
    if why:
        print(f"jumps_observed: {why}: the camera search needs the body model", file=sys.stderr)
        return 2

    from camplace.errors import CamplaceError
    from camplace.io.c3d import load_trial
    from camplace.mapping.room import default_lab
    from camplace.model import Body

    model = vm.facing_model(Body().facing_deg, True)
    rng = np.random.default_rng(args.seed)
    t0 = time.perf_counter()
    contrasts: list[Contrast] = []
    found: list[Transitions] = []
    for rel in vm.TRIALS:
        path = data / rel
        if not path.is_file():
            print(f"jumps_observed: {path} is missing: skipped", file=sys.stderr)
            continue
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                trial = load_trial(path)
        except CamplaceError as e:
            print(f"jumps_observed: {e}", file=sys.stderr)
            continue
        if trial.camera_mask is None:
            print(f"jumps_observed: {path.name}: no usable camera mask: skipped", file=sys.stderr)
            continue
        contrasts.append(contrast(trial))
        lab = default_lab([trial])
        grid = vm.room_candidates(lab.room.lo, lab.room.hi, args.spacing)
        t1 = time.perf_counter()
        rows = vm.search_trial(trial, grid, models=(model,), fov_deg=args.fov, target=lab.aim_point())
        cams = tuple(r.camera for r in rows)
        positions = np.array([r.position for r in rows])
        found.append(transitions(trial, positions, cams, lab, args.ray_error_px))
        print(
            f"{trial.name}: cameras {list(cams)} found ({model}, median F1 {np.median([r.f1 for r in rows]):.2f}): "
            f"{time.perf_counter() - t1:.1f} s",
            file=sys.stderr,
        )
    if not contrasts:
        print("jumps_observed: none of the four masked trials could be read; nothing to report")
        return 0

    print(contrast_table(contrasts))
    for c in contrasts:
        harness.emit(
            f"{c.trial} residuals", n_change=c.n_change, median_change_mm=c.median_change, n_same=c.n_same, median_same_mm=c.median_same
        )

    rows = []
    for t in found:
        for what, sel in groups(t):
            c = correlation(t.predicted[sel], t.observed[sel], t.nearby[sel], t.marker[sel], t.remain[sel], shuffles=args.shuffles, rng=rng)
            rows.append((t.trial, what, c))
            harness.emit(f"{t.trial} {what}", **vars(c))
        undefined = int((~np.isfinite(t.predicted)).sum())
        if undefined:
            print(f"{t.trial}: {undefined} changes to or from a set that cannot reconstruct: left out", file=sys.stderr)
    if len(found) > 1:
        pooled = Transitions(
            "all four",
            np.concatenate([t.marker + 1000 * k for k, t in enumerate(found)]),
            np.concatenate([t.observed for t in found]),
            np.concatenate([t.predicted for t in found]),
            np.concatenate([t.remain for t in found]),
            np.concatenate([t.kind for t in found]),
            np.concatenate([t.nearby for t in found]),
            np.concatenate([t.nearby_ms for t in found]),
        )
        for what, sel in groups(pooled):
            c = correlation(
                pooled.predicted[sel],
                pooled.observed[sel],
                pooled.nearby[sel],
                pooled.marker[sel],
                pooled.remain[sel],
                shuffles=args.shuffles,
                rng=rng,
            )
            rows.append((pooled.trial, what, c))
            harness.emit(f"pooled {what}", **vars(c))
    print()
    print(correlation_table(rows))
    if len(found) > 1:
        px = args.ray_error_px if args.ray_error_px is not None else _default_px()
        print()
        print("| trial | implied scale k | implied ray error [px] |")
        print("|---|---|---|")
        for t in found:
            k = scale(sums(t))
            print(f"| {t.trial} | {k:.1f} | {k * px:.2f} |")
            harness.emit(f"{t.trial} scale", k=k, ray_error_px=k * px)
        splits = scale_splits(found)
        if splits:
            print()
            print("| fitted on | k | ray error [px] | reported on | observed RMS residual | predicted, scaled | predicted, k = 1 |")
            print("|---|---|---|---|---|---|---|")
            for sp in splits:
                for name, o, p, p1 in sp.held:
                    print(f"| {', '.join(sp.fitted_on)} | {sp.k:.1f} | {sp.k * px:.2f} | {name} | {o:.2f} mm | {p:.2f} mm | {p1:.2f} mm |")
                    harness.emit(
                        f"scale fitted on {'+'.join(sp.fitted_on)} reported on {name}",
                        k=sp.k,
                        observed_mm=o,
                        predicted_mm=p,
                        unscaled_mm=p1,
                    )
    print(
        f"\nresidual: distance from the quadratic through {HALF} neighbours on each side; predicted: RMS jump between the "
        f"observed sets, cameras at the positions found ({model}, grid {args.spacing:g} m); control: predicted values "
        f"shuffled within each marker, {args.shuffles} times; total {time.perf_counter() - t0:.1f} s"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
