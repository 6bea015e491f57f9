"""Predicted visibility against a C3D camera mask: does the model explain the lab's own drop-out?

A C3D file may record, per sample, which cameras contributed to the marker's
reconstruction (the camera mask, bit 0 = camera 1, decoded by :mod:`camplace.io.c3d`).
A sample is *observed lost* by camera c when the marker was reconstructed in that frame
(valid position) but c's bit is 0; it is *predicted lost* when the visibility test
(:func:`camplace.visibility.visibility`: merged, hidden, body, obstacle, outside the
view) says c loses it.  Per camera:

* recall: observed lost samples that are predicted lost;
* precision: predicted lost samples that are observed lost;

and the same against the observations rolled by half of each trial along the frames (the
chance control of ``benchmarks/validate_masks.py``: same marginals and run lengths, wrong
times), so that a model earns credit only where it beats it.

Which camera of a layout is which camera of the mask is not in either file.  The rule
used (:func:`mask_agreement`'s ``order``): the k-th camera of a calibration file (its
active marker cameras, in file order) is mask camera k, for k = 1 ... 7.
``benchmarks/validate_masks.py`` and ``camplace masks`` read masks with the same
functions (:func:`cameras_in_mask`, :func:`observed_lost`, :func:`shifted`).
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from camplace.body import segments_for
from camplace.errors import C3DError
from camplace.io.c3d import load_trial, trial_info
from camplace.model import Lab, Layout, json_number
from camplace.visibility import MIN_CAMERAS, label_index, visibility
from camplace.visibility.states import LOST

__all__ = ["cameras_in_mask", "observed_lost", "shifted", "CameraAgreement", "MaskAgreement", "mask_agreement", "MASK_CAMERAS"]

#: Camera bits in a C3D camera mask (the fourth word's high byte; its top bit is unused).
MASK_CAMERAS = 7


def cameras_in_mask(mask: np.ndarray, valid: np.ndarray) -> tuple[int, ...]:
    """1-based numbers of the cameras whose bit is set in at least one valid sample."""
    union = int(np.bitwise_or.reduce(mask[valid].ravel())) if valid.any() else 0
    return tuple(b + 1 for b in range(8) if union >> b & 1)


def observed_lost(mask: np.ndarray, valid: np.ndarray, camera: int) -> np.ndarray:
    """(F, M) bool: the marker is reconstructed but ``camera`` (1-based) did not contribute."""
    return valid & ((mask >> (camera - 1)) & 1 == 0)


def shifted(observed: np.ndarray, valid: np.ndarray, shift: int | None = None, axis: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """A chance control: observations rolled by ``shift`` (default half the trial) along
    ``axis`` (0: frames, the wrong times; 1: markers, the wrong markers), and the samples
    where the comparison is defined (valid here and where the rolled observation came
    from).  Returns (observed, evaluated), both (F, M) bool."""
    n = observed.shape[axis]
    s = n // 2 if shift is None else shift
    evaluated = valid & np.roll(valid, s, axis=axis)
    return np.roll(observed, s, axis=axis) & evaluated, evaluated


def _ratio(a: int, b: int) -> float:
    return a / b if b else float("nan")


@dataclass(frozen=True)
class CameraAgreement:
    """One layout camera against one mask camera, summed over the trials with a mask.

    Counts are (frame, marker) samples where the marker is reconstructed: ``observed``
    lost (bit 0), ``predicted`` lost, ``hits`` both; ``samples`` evaluated.  The
    ``chance_*`` counts are the same against the observations rolled by half of each
    trial.  ``in_mask`` False: the camera's bit is never set (it did not record, or the
    match is wrong); its recall and precision are still given.
    """

    camera: str
    mask_camera: int
    samples: int
    observed: int
    predicted: int
    hits: int
    chance_samples: int
    chance_observed: int
    chance_predicted: int
    chance_hits: int
    in_mask: bool = True

    @property
    def recall(self) -> float:
        """Observed lost samples predicted lost [0-1] (NaN when none is observed lost)."""
        return _ratio(self.hits, self.observed)

    @property
    def precision(self) -> float:
        """Predicted lost samples observed lost [0-1] (NaN when none is predicted lost)."""
        return _ratio(self.hits, self.predicted)

    @property
    def f1(self) -> float:
        return _ratio(2 * self.hits, self.observed + self.predicted)

    @property
    def chance_recall(self) -> float:
        return _ratio(self.chance_hits, self.chance_observed)

    @property
    def chance_precision(self) -> float:
        return _ratio(self.chance_hits, self.chance_predicted)

    @property
    def chance_f1(self) -> float:
        return _ratio(2 * self.chance_hits, self.chance_observed + self.chance_predicted)

    def summary(self) -> dict:
        def r(x):
            return None if not math.isfinite(x) else round(x, 4)

        return {
            "camera": self.camera,
            "mask_camera": self.mask_camera,
            "in_mask": self.in_mask,
            "samples": self.samples,
            "observed_lost": self.observed,
            "predicted_lost": self.predicted,
            "both_lost": self.hits,
            "recall": r(self.recall),
            "precision": r(self.precision),
            "f1": r(self.f1),
            "chance_recall": r(self.chance_recall),
            "chance_precision": r(self.chance_precision),
            "chance_f1": r(self.chance_f1),
        }


@dataclass(frozen=True)
class MaskAgreement:
    """Per matched camera, how well predicted lost samples agree with the mask's drop-out.

    ``trials`` the trials with a usable camera mask (the others are named in ``notes``);
    ``rule`` how layout cameras were matched to mask cameras; ``unmatched`` the layout's
    cameras with no mask camera.
    """

    cameras: tuple[CameraAgreement, ...]
    trials: tuple[str, ...]
    rule: str
    unmatched: tuple[str, ...] = ()
    notes: tuple[str, ...] = field(default_factory=tuple)

    def summary(self) -> dict:
        return {
            "rule": self.rule,
            "trials": list(self.trials),
            "cameras": [c.summary() for c in self.cameras],
            "unmatched": list(self.unmatched),
            "notes": list(self.notes),
        }


ORDER_RULE = f"by order in the calibration file: its k-th active marker camera is the mask's camera k (bit k-1), k = 1 to {MASK_CAMERAS}"


def mask_agreement(
    layout, trials: Sequence, order: Sequence[str], *, rule: str = ORDER_RULE, lab=None, **visibility_kwargs
) -> MaskAgreement | None:
    """Recall and precision, per camera, of the predicted lost samples against the observed
    drop-out in the trials' camera masks.

    Parameters
    ----------
    layout : Layout
        The cameras (with their camera models, when the visibility test uses them).
    trials : sequence of Trial
        The recordings; those without a camera mask (``Trial.camera_mask`` None) are left
        out with a note.
    order : sequence of str
        Camera names matched to mask cameras 1, 2, ... (at most :data:`MASK_CAMERAS`): e.g.
        :attr:`camplace.io.calibration.LayoutInput.mask_order`.
    rule : str
        How ``order`` was made, for reports.
    lab : Lab, optional
        Passed to the visibility test (the target for a field of view); its body and
        obstacles are used unless ``segments`` / ``obstacles`` are given.
    **visibility_kwargs
        As for :func:`camplace.visibility.visibility` (``fov_deg``, ``merge_margin_deg``,
        ``lost``, ``segments``, ``obstacles`` ...).

    Returns
    -------
    MaskAgreement or None
        None when no trial has a camera mask or no camera is matched.
    """
    masked = [t for t in trials if getattr(t, "camera_mask", None) is not None]
    notes = [f"{t.name}: no usable camera mask; left out of the agreement" for t in trials if t not in masked]
    names = [c.name for c in layout.cameras]
    order = [n for n in list(order)[:MASK_CAMERAS] if n in names]
    if not masked or not order:
        return None
    chosen = Layout(cameras=tuple(c for c in layout.cameras if c.name in order), target=layout.target, name=layout.name)
    index = {c.name: k for k, c in enumerate(chosen.cameras)}
    counts = {n: np.zeros(8, dtype=np.int64) for n in order}
    present: set[int] = set()
    kwargs = dict(visibility_kwargs)
    if lab is not None:
        kwargs.setdefault("obstacles", lab.obstacles)
    body = kwargs.pop("segments", None)
    for trial in masked:
        seg = body
        if seg is None and lab is not None:
            seg = segments_for(trial, lab.body)
        vis = visibility(chosen, trial, lab=lab, segments=seg, warn=False, **kwargs)
        valid = trial.valid
        present |= set(cameras_in_mask(trial.camera_mask, valid))
        for k, cam in enumerate(order, start=1):
            predicted = ((vis.state[index[cam]] & LOST) != 0) & valid
            obs = observed_lost(trial.camera_mask, valid, k)
            ctrl, evaluated = shifted(obs, valid)
            counts[cam] += [
                int(valid.sum()),
                int(obs.sum()),
                int(predicted.sum()),
                int((predicted & obs).sum()),
                int(evaluated.sum()),
                int(ctrl.sum()),
                int((predicted & evaluated).sum()),
                int((predicted & ctrl).sum()),
            ]
    cams = tuple(CameraAgreement(cam, k, *map(int, counts[cam]), in_mask=k in present) for k, cam in enumerate(order, start=1))
    absent = [f"{c.camera} (mask camera {c.mask_camera})" for c in cams if not c.in_mask]
    if absent:
        notes.append(
            f"mask camera{'s' if len(absent) > 1 else ''} never set in the trials: {', '.join(absent)}: did not record, or matched wrongly"
        )
    extra = sorted(present - set(range(1, len(order) + 1)))
    if extra:
        notes.append(
            f"the mask also names camera{'s' if len(extra) > 1 else ''} {', '.join(map(str, extra))}, beyond the {len(order)} matched"
        )
    unmatched = tuple(n for n in names if n not in order)
    return MaskAgreement(cams, tuple(t.name for t in masked), rule, unmatched, tuple(notes))


@dataclass(frozen=True)
class Contributions:
    """Cameras that contributed to one marker's reconstruction, from a C3D camera mask.

    ``cameras`` are the camera numbers (1-7) the file's mask names anywhere;
    ``contributed`` (n_cameras, n_frames) bool; ``valid`` (n_frames,) the marker is in
    the data; ``times`` [s] from the start of the file.
    """

    trial: str
    source: str
    marker: str
    cameras: tuple[int, ...]
    contributed: np.ndarray
    valid: np.ndarray
    times: np.ndarray

    @property
    def n_contributing(self) -> np.ndarray:
        return self.contributed.sum(axis=0)

    def summary(self) -> dict:
        valid = self.valid
        nv = int(valid.sum())
        both = valid[1:] & valid[:-1]
        per_cam = []
        for k, cam in enumerate(self.cameras):
            c = self.contributed[k]
            per_cam.append(
                {
                    "camera": cam,
                    "contributed_pct": json_number(100.0 * c[valid].sum() / nv) if nv else None,
                    "transitions": int(((c[1:] != c[:-1]) & both).sum()),
                }
            )
        n = self.n_contributing
        return {
            "trial": self.trial,
            "marker": self.marker,
            "frames": nv,
            "cameras": per_cam,
            "frames_below_2": int((valid & (n < MIN_CAMERAS)).sum()),
            "count_changes": int(((n[1:] != n[:-1]) & both).sum()),
        }


#: What each mask kind of :func:`camplace.io.c3d.trial_info` means, for the message.
_MASK_WHY = {
    "none (all zero)": "the camera-mask byte is 0 in every sample (Vicon Nexus, Cortex and Codamotion files carry no mask)",
    "none (non-standard fourth word)": "its fourth words are not C3D residual/mask words (e.g. Biogesta's 1.7e38)",
    "none (fourth words not read)": "its fourth words could not be read in step with the coordinates",
}


def observed_contributions(
    path, marker: str | None = None, lab: Lab | None = None, *, frames=None, include=(), exclude=()
) -> Contributions:
    """The camera contributions to ``marker`` recorded in a C3D file's camera mask.

    The mask is the high byte of each sample's fourth word, decoded by
    :mod:`camplace.io.c3d` itself (ezc3d 1.7.2 swaps it with the residual byte).
    ``marker`` None picks the marker whose number of contributing cameras changes most
    often (where its trajectory can jump, the paper's Figure 3).

    Raises
    ------
    C3DError
        The file carries no usable mask (all zero, a constant placeholder such as the
        0x7F that modern QTM files write, or no fourth words): one line saying which.
    ConfigError
        No such marker (the message lists close matches).
    """
    trial = load_trial(path, lab, frames=frames, include=include, exclude=exclude)
    name = Path(os.fspath(path)).name
    if trial.camera_mask is None:
        kind = trial_info(path, lab, frames=frames).mask_kind
        if kind.startswith("constant placeholder"):
            value = kind.rsplit(" ", 1)[-1]
            why = (
                f"every valid sample has the same mask {value} ({'all seven cameras' if value == '0x7F' else 'one constant value'}), "
                "a placeholder such as modern QTM files write, not which cameras saw the marker"
            )
        else:
            why = _MASK_WHY.get(kind, kind)
        raise C3DError(f"{name}: no usable camera mask: {why}")
    if marker is None:
        bits = np.unpackbits(trial.camera_mask[..., None], axis=-1)[..., 1:]  # the 7 camera bits
        n = bits.sum(axis=-1)
        valid = trial.valid
        changes = ((n[1:] != n[:-1]) & valid[1:] & valid[:-1]).sum(axis=0)
        marker = trial.labels[int(np.argmax(changes))]
    m = label_index(trial.labels, marker, name)
    mask = trial.camera_mask
    union = int(np.bitwise_or.reduce(mask.ravel())) if mask.size else 0
    cams = tuple(b + 1 for b in range(7) if union >> b & 1)
    col = mask[:, m]
    valid = trial.valid[:, m]
    contributed = np.array([((col >> (c - 1)) & 1).astype(bool) & valid for c in cams]).reshape(len(cams), -1)
    return Contributions(
        trial=trial.name,
        source=trial.source,
        marker=trial.labels[m],
        cameras=cams,
        contributed=contributed,
        valid=valid,
        times=trial.frames / trial.rate,
    )
