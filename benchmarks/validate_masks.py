"""Evidence: does the visibility model explain the drop-out that real cameras recorded?

    python benchmarks/validate_masks.py [--data DIR] [--spacing 0.25] [--fov 60] [--step 1]

Four real trials carry the true per-sample camera masks (``Trial.camera_mask``, bit 0 =
camera 1): gait-raw, Eb015pi, TYPE-3 and Walking_Hybrid_1_1.  A sample is *observed
lost* by camera c when the marker was reconstructed in that frame (valid position) but
c's bit is 0.  Nobody knows where the cameras were, so for each camera the script
searches candidate positions on the four walls and the ceiling of the default room
around the movement (:func:`camplace.pipeline.default_lab`, a grid every ``--spacing``
metres) for the one whose *predicted lost* samples (exact visibility test,
:func:`camplace.visibility.predict_states`: lost = any modelled cause) agree best with
the observed ones, best = highest F1.  At that position it reports

* recall: observed lost samples that are predicted lost,
* precision: predicted lost samples that are observed lost,

for each model: (a) merges only (today's test: merged or hidden behind a marker),
(b) merges + body segments, (c) merges + body + a circular field of view aimed at the
lab's target.  Each is run against the same search with the observations rolled by half
the trial along the frames (chance control: same marginals, same run lengths, wrong
times), so a model earns credit only where it beats the control.

The body needs ``camplace.body.segments_for`` and ``predict_states(..., segments=)``;
without them the body rows say "n/a" and the script still runs.  Exits 0 with a message
when the data folder is absent.  See docs/validation.md for the results.
"""

from __future__ import annotations

import argparse
import inspect
import sys
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_DATA = ROOT.parent / "shared" / "data" / "c3d"
SAMPLES = "c3dio/tests/c3d_org_samples"
TRIALS = (
    f"{SAMPLES}/sample_03/gait-raw.c3d",
    f"{SAMPLES}/sample_01/Eb015pi.c3d",
    f"{SAMPLES}/sample_10/TYPE-3.c3d",
    f"{SAMPLES}/sample_26/Walking_Hybrid_1_1.c3d",
)

#: Models compared: name -> (body segments, field of view).
MODELS = {"merges": (False, False), "merges+body": (True, False), "merges+body+fov": (True, True)}
#: Candidates per kernel call: bounds the (K, F, M) state array to ~100 MB.
CHUNK_SAMPLES = 100_000_000


# ----------------------------------------------------------------------------- candidates


@dataclass(frozen=True)
class Grid:
    """Candidate camera positions [m], (K, 3), and the surface each lies on."""

    points: np.ndarray
    surface: tuple[str, ...]


def room_candidates(lo, hi, spacing: float, *, inset: float = 0.05, min_height: float = 0.25) -> Grid:
    """Candidate positions on the four walls and the ceiling of the box ``lo``..``hi`` [m]
    (z up), every ``spacing`` [m], ``inset`` [m] inside the room (a camera hangs in front of
    its wall); walls from ``min_height`` [m] above the floor to the ceiling.

    Each wall and the ceiling is gridded on its own, centred, so every surface gets
    candidates right up to ``inset`` of its edges but no two coincide."""
    lo = np.asarray(lo, dtype=float)
    hi = np.asarray(hi, dtype=float)
    if not spacing > 0:
        raise ValueError(f"spacing: {spacing!r}; expected > 0 m")

    def axis(a, b):
        n = max(1, int(np.floor((b - a) / spacing + 1e-9)) + 1)
        return a + (b - a - (n - 1) * spacing) / 2 + spacing * np.arange(n)

    xs = axis(lo[0] + inset, hi[0] - inset)
    ys = axis(lo[1] + inset, hi[1] - inset)
    zs = axis(lo[2] + min_height, hi[2] - inset)
    pts, names = [], []
    for name, fixed, k in (("x-min wall", lo[0] + inset, 0), ("x-max wall", hi[0] - inset, 0), ("y-min wall", lo[1] + inset, 1), ("y-max wall", hi[1] - inset, 1)):
        along = ys if k == 0 else xs
        a, z = np.meshgrid(along, zs, indexing="ij")
        p = np.empty(a.shape + (3,))
        p[..., k] = fixed
        p[..., 1 - k] = a
        p[..., 2] = z
        pts.append(p.reshape(-1, 3))
        names += [name] * p[..., 0].size
    x, y = np.meshgrid(xs, ys, indexing="ij")
    pts.append(np.stack([x.ravel(), y.ravel(), np.full(x.size, hi[2] - inset)], axis=1))
    names += ["ceiling"] * x.size
    return Grid(np.concatenate(pts), tuple(names))


# ----------------------------------------------------------------------------- observations


def cameras_in_mask(mask: np.ndarray, valid: np.ndarray) -> tuple[int, ...]:
    """1-based numbers of the cameras whose bit is set in at least one valid sample."""
    union = int(np.bitwise_or.reduce(mask[valid].ravel())) if valid.any() else 0
    return tuple(b + 1 for b in range(8) if union >> b & 1)


def observed_lost(mask: np.ndarray, valid: np.ndarray, camera: int) -> np.ndarray:
    """(F, M) bool: the marker is reconstructed but ``camera`` (1-based) did not contribute."""
    return valid & ((mask >> (camera - 1)) & 1 == 0)


def shifted(observed: np.ndarray, valid: np.ndarray, shift: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The chance control: observations rolled by ``shift`` frames (default half the
    trial), and the samples where the comparison is defined (valid now and where the
    rolled observation came from).  Returns (observed, evaluated), both (F, M) bool."""
    n = observed.shape[0]
    s = n // 2 if shift is None else shift
    evaluated = valid & np.roll(valid, s, axis=0)
    return np.roll(observed, s, axis=0) & evaluated, evaluated


# ----------------------------------------------------------------------------- scores


@dataclass
class Tally:
    """Per candidate counts of one (camera, observation set): ``hit`` predicted and
    observed lost, ``predicted`` predicted lost (within the evaluated samples); ``observed``
    is one number (the candidates share it)."""

    hit: np.ndarray
    predicted: np.ndarray
    observed: int


def tally(lost: np.ndarray, targets: list[tuple[np.ndarray, np.ndarray]]) -> list[tuple[np.ndarray, np.ndarray]]:
    """Counts for a chunk of candidates at once.

    lost : (K, F, M) bool, predicted lost; targets: [(observed, evaluated)] (F, M) bool.
    Returns per target (hit (K,), predicted (K,)) int64.  One matrix product does every
    target: the counts are exact in float32 below 2**24 samples per trial."""
    k = lost.shape[0]
    flat = lost.reshape(k, -1).astype(np.float32)
    if flat.shape[1] >= 2**24:
        raise ValueError("too many samples for exact float32 counts; use fewer frames (--step)")
    cols = []
    for obs, ev in targets:
        cols.append(obs.ravel())
        cols.append(ev.ravel())
    counts = flat @ np.stack(cols, axis=1).astype(np.float32)
    counts = np.rint(counts).astype(np.int64)
    return [(counts[:, 2 * i], counts[:, 2 * i + 1]) for i in range(len(targets))]


def scores(t: Tally) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(recall, precision, F1) per candidate; 0 where undefined."""
    hit = t.hit.astype(float)
    with np.errstate(divide="ignore", invalid="ignore"):
        recall = np.where(t.observed > 0, hit / max(t.observed, 1), 0.0)
        precision = np.where(t.predicted > 0, hit / np.maximum(t.predicted, 1), 0.0)
        f1 = np.where(t.predicted + t.observed > 0, 2 * hit / np.maximum(t.predicted + t.observed, 1), 0.0)
    return recall, precision, f1


def best(t: Tally) -> tuple[int, float, float, float]:
    """(candidate index, recall, precision, F1) of the candidate with the highest F1 (the
    first of ties)."""
    r, p, f = scores(t)
    i = int(np.argmax(f))
    return i, float(r[i]), float(p[i]), float(f[i])


# ----------------------------------------------------------------------------- models


def body_support() -> str | None:
    """None when the body model is available, else why not (one line)."""
    try:
        from camplace.body import segments_for  # noqa: F401
        from camplace.visibility import predict_states
    except ImportError as e:
        return f"body model not in this build ({e})"
    if "segments" not in inspect.signature(predict_states).parameters:
        return "predict_states() has no segments= keyword in this build"
    return None


def trial_segments(trial):
    """Body segments of ``trial`` from the auto template, with the template's name and the
    segments it could not form."""
    from camplace.body import segments_for
    from camplace.model import Body

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        seg = segments_for(trial, Body())
    return seg


def predicted_lost(cams, trial, *, segments=None, aims=None, fov_deg=None, causes=None) -> np.ndarray:
    """(K, F, M) bool: candidate k predicts it loses the sample (any of ``causes``; default
    every modelled cause); missing samples are never lost."""
    from camplace.visibility import predict_states
    from camplace.visibility.states import LOST

    kw = {}
    if segments is not None:
        kw["segments"] = segments
    state = predict_states(cams, trial.positions, trial.radius, aims=aims, fov_deg=fov_deg, **kw)
    bits = LOST if causes is None else causes
    return (state & bits) != 0


# ----------------------------------------------------------------------------- search


@dataclass
class Row:
    trial: str
    camera: int
    observed_fraction: float
    model: str
    position: np.ndarray
    surface: str
    recall: float
    precision: float
    f1: float
    chance_recall: float
    chance_precision: float
    chance_f1: float


def search_trial(trial, grid: Grid, *, models, fov_deg: float, target) -> list[Row]:
    """Every (camera, model) row of one trial: the best candidate by F1, and the same search
    against the rolled observations."""
    valid = trial.valid
    mask = trial.camera_mask
    cams_present = cameras_in_mask(mask, valid)
    targets, obs_fraction = [], []
    for c in cams_present:
        obs = observed_lost(mask, valid, c)
        targets.append((obs, valid))
        targets.append(shifted(obs, valid))
        obs_fraction.append(obs.sum() / max(valid.sum(), 1))
    segments = trial_segments(trial) if any(MODELS[m][0] for m in models) else None
    aims_all = np.asarray(target, dtype=float)[None, :] - grid.points
    rows = []
    per = max(1, CHUNK_SAMPLES // max(1, trial.n_frames * trial.n_markers))
    for model in models:
        with_body, with_fov = MODELS[model]
        hits = [[] for _ in targets]
        preds = [[] for _ in targets]
        for s in range(0, len(grid.points), per):
            cams = grid.points[s : s + per]
            lost = predicted_lost(
                cams,
                trial,
                segments=segments if with_body else None,
                aims=aims_all[s : s + per] if with_fov else None,
                fov_deg=fov_deg if with_fov else None,
            )
            for i, (h, p) in enumerate(tally(lost, targets)):
                hits[i].append(h)
                preds[i].append(p)
        for j, c in enumerate(cams_present):
            real = Tally(np.concatenate(hits[2 * j]), np.concatenate(preds[2 * j]), int(targets[2 * j][0].sum()))
            ctrl = Tally(np.concatenate(hits[2 * j + 1]), np.concatenate(preds[2 * j + 1]), int(targets[2 * j + 1][0].sum()))
            k, r, p, f = best(real)
            _, cr, cp, cf = best(ctrl)
            rows.append(Row(trial.name, c, float(obs_fraction[j]), model, grid.points[k], grid.surface[k], r, p, f, cr, cp, cf))
    return rows


# ----------------------------------------------------------------------------- output


def table(rows: list[Row], models) -> str:
    """Markdown table: one line per (trial, camera), per model recall / precision and the
    chance control's, then the median row."""
    head = ["trial", "cam", "obs. lost"]
    for m in models:
        head += [f"{m} R", "P", "F1", "chance R", "P", "F1", "at"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    keys = []
    for r in rows:
        if (r.trial, r.camera) not in keys:
            keys.append((r.trial, r.camera))
    by = {(r.trial, r.camera, r.model): r for r in rows}
    for t, c in keys:
        first = next(r for r in rows if r.trial == t and r.camera == c)
        cells = [t, str(c), f"{first.observed_fraction:.2f}"]
        for m in models:
            r = by.get((t, c, m))
            if r is None:
                cells += ["n/a"] * 7
                continue
            pos = ",".join(f"{v:.1f}" for v in r.position)
            cells += [f"{r.recall:.2f}", f"{r.precision:.2f}", f"{r.f1:.2f}", f"{r.chance_recall:.2f}", f"{r.chance_precision:.2f}", f"{r.chance_f1:.2f}", f"{r.surface.split()[0]} ({pos})"]
        lines.append("| " + " | ".join(cells) + " |")
    med = ["**median**", "", f"{np.median([by[(t, c, models[0])].observed_fraction for t, c in keys]) if keys else 0:.2f}"]
    for m in models:
        rs = [by[(t, c, m)] for t, c in keys if (t, c, m) in by]
        if not rs:
            med += ["n/a"] * 7
            continue
        med += [f"**{np.median([getattr(r, a) for r in rs]):.2f}**" for a in ("recall", "precision", "f1", "chance_recall", "chance_precision", "chance_f1")] + [""]
    lines.append("| " + " | ".join(med) + " |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=str(DEFAULT_DATA), help="folder of the real C3D files (default ../shared/data/c3d)")
    ap.add_argument("--spacing", type=float, default=0.25, help="candidate grid spacing [m] (default 0.25)")
    ap.add_argument("--fov", type=float, default=60.0, help="full field of view [degrees] of model (c) (default 60)")
    ap.add_argument("--step", type=int, default=1, help="use every STEP-th frame (default 1: all)")
    ap.add_argument("--models", default=",".join(MODELS), help=f"comma-separated, of {', '.join(MODELS)}")
    args = ap.parse_args(argv)

    data = Path(args.data)
    if not data.is_dir():
        print(f"validate_masks: no data folder {data}; nothing to validate (the real C3D files are not on this machine)")
        return 0
    models = tuple(m.strip() for m in args.models.split(",") if m.strip())
    bad = [m for m in models if m not in MODELS]
    if bad:
        print(f"validate_masks: --models: {bad[0]!r} is not a model; expected some of {', '.join(MODELS)}", file=sys.stderr)
        return 2
    if not (args.spacing > 0 and args.step >= 1 and 0 < args.fov <= 360):
        print("validate_masks: expected --spacing > 0, --step >= 1 and 0 < --fov <= 360", file=sys.stderr)
        return 2
    why = body_support()
    if why:
        print(f"validate_masks: {why}: body models skipped", file=sys.stderr)
        models = tuple(m for m in models if not MODELS[m][0])
        if not models:
            return 2

    from camplace.errors import CamplaceError
    from camplace.io.c3d import load_trial
    from camplace.pipeline import default_lab

    t0 = time.perf_counter()
    rows: list[Row] = []
    for rel in TRIALS:
        path = data / rel
        if not path.is_file():
            print(f"validate_masks: {path} is missing: skipped", file=sys.stderr)
            continue
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                trial = load_trial(path, frames=slice(None, None, args.step))
        except CamplaceError as e:
            print(f"validate_masks: {e}", file=sys.stderr)
            continue
        if trial.camera_mask is None:
            print(f"validate_masks: {path.name}: no usable camera mask: skipped", file=sys.stderr)
            continue
        lab = default_lab([trial])
        grid = room_candidates(lab.room.lo, lab.room.hi, args.spacing)
        t1 = time.perf_counter()
        part = search_trial(trial, grid, models=models, fov_deg=args.fov, target=lab.aim_point())
        rows += part
        info = ""
        if any(MODELS[m][0] for m in models):
            seg = trial_segments(trial)
            info = f", body template {seg.template!r} ({len(seg.names)} segments)"
        print(
            f"{trial.name}: {trial.n_frames} frames, {trial.n_markers} markers, cameras {list(cameras_in_mask(trial.camera_mask, trial.valid))}, "
            f"{len(grid.points)} candidates{info}: {time.perf_counter() - t1:.1f} s",
            file=sys.stderr,
        )
    if not rows:
        print("validate_masks: none of the four masked trials could be read; nothing to report")
        return 0
    print(table(rows, models))
    print(
        f"\nposition chosen by F1 per (trial, camera, model); R = recall, P = precision; chance = same search with the "
        f"observations rolled by half the trial; grid {args.spacing:g} m, fov {args.fov:g}° aimed at the lab target; "
        f"total {time.perf_counter() - t0:.1f} s"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
