"""Write the bundled example trials (examples/trials/*.c3d) from a scripted walker.

Usage::

    python examples/make_trials.py [--out DIR]

The walker
----------
A kinematic cartoon of a person about 1.75 m tall: rigid sticks for the pelvis, thighs,
shanks, feet, trunk, upper arms, forearms and head, posed frame by frame, with the 39
markers of the Plug-in Gait full-body set fixed at typical offsets in each segment.

- Walking: the thigh angle, knee flexion and foot angle in the sagittal plane are smooth
  periodic curves of the gait cycle, hand-drawn after textbook normal gait; the right leg
  is half a cycle behind the left.  A foot lands where the curves put its heel, then stays
  on the floor, rolling over the heel, lying flat and rolling over the forefoot; the swing
  leg follows the curves.  The pelvis moves at nearly constant speed, rotates, tilts, drops
  on the swing side and sways over the standing foot; its height is what gives the
  standing knee the flexion of the curve, which makes it bob about 4 cm.  The arms swing
  opposite the legs and the thorax counter-rotates against the pelvis.
- Stairs: the feet are placed on the treads of a four-step staircase one after the other
  (heel rise, swing up and over the nosing, flat landing) and the pelvis rises as high as
  the legs reach.
- In both, the knees are placed between hip and ankle by two-link inverse kinematics.

What it is not: a musculoskeletal or dynamic model.  There are no masses, forces, muscles
or balance, no soft-tissue artefact, the joints are hinges with a few prescribed
out-of-plane angles, and the curves are not fitted to any recording.  Its only job is to
put markers where a person's markers would be, moving roughly the way they would, so that
occlusion maps computed from these files look like those of a real gait lab.

The lab
-------
Z up, X along the walkway (0 to 4.5 m), the walk about 0.5 m from the X axis.  Coordinates
are written in millimetres; internally everything is in metres and radians.

The files
---------
POINT:RATE 100 Hz, POINT:UNITS 'mm', the 39 markers followed by one model output,
``LKneeAngles`` (flexion, adduction, internal rotation of the left knee [deg]), which is
listed in POINT:ANGLES so that readers must leave it out.  A few markers have gaps (written
as invalid samples: fourth word -1, coordinates 0).  Valid samples have a zero fourth word
(no camera mask, no residual), the C3D convention for generated points.  Everything is
deterministic: the same script and the same numpy give the same files.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

SCRIPT = "examples/make_trials.py"
RATE = 100.0  # [Hz]
DEFAULT_OUT = Path(__file__).resolve().parent / "trials"

# ------------------------------------------------------------------ body [m]

HIP_HALF_WIDTH = 0.09  # hip joint centre from the pelvis midline
THIGH = 0.43  # hip to knee joint centre
SHANK = 0.43  # knee to ankle joint centre
ANKLE_HEIGHT = 0.08  # ankle joint centre above the sole
HEEL_CONTACT = np.array([-0.055, 0.0, -ANKLE_HEIGHT])  # foot frame
MTP_CONTACT = np.array([0.145, 0.0, -ANKLE_HEIGHT])  # metatarsal heads, foot frame
TRUNK = np.array([0.0, 0.0, 0.50])  # thorax origin from the mid hip joint centres
SHOULDER = np.array([-0.005, 0.175, -0.05])  # shoulder joint centre, thorax frame
UPPER_ARM = 0.29
FOREARM = 0.26
HEAD = np.array([0.045, 0.0, 0.20])  # head centre, thorax frame
TOE_OUT = np.radians(6.0)

# Markers: (label, segment, offset in the segment frame [m]).  Segment frames have x
# forward, y to the left, z up along the segment (proximal).  Offsets on the limbs are
# written with y lateral and mirrored (y -> -y) on the right side ("R." segments);
# offsets on the pelvis, thorax and head are as they stand.  Left and right wand markers
# sit at different heights, as Plug-in Gait asks, so that an auto-labeller can tell them
# apart.
MARKERS = [
    ("LFHD", "head", (0.085, 0.065, 0.045)),
    ("RFHD", "head", (0.085, -0.065, 0.045)),
    ("LBHD", "head", (-0.095, 0.06, 0.03)),
    ("RBHD", "head", (-0.095, -0.06, 0.03)),
    ("C7", "thorax", (-0.075, 0.0, 0.02)),
    ("T10", "thorax", (-0.115, 0.0, -0.22)),
    ("CLAV", "thorax", (0.075, 0.0, -0.035)),
    ("STRN", "thorax", (0.105, 0.0, -0.20)),
    ("RBAK", "thorax", (-0.10, -0.085, -0.11)),
    ("LSHO", "thorax", (-0.005, 0.185, -0.005)),
    ("LUPA", "L.upper_arm", (0.0, 0.05, -0.13)),
    ("LELB", "L.upper_arm", (0.0, 0.035, -UPPER_ARM)),
    ("LFRM", "L.forearm", (0.0, 0.045, -0.13)),
    ("LWRA", "L.forearm", (0.027, 0.0, -FOREARM)),
    ("LWRB", "L.forearm", (-0.027, 0.0, -FOREARM)),
    ("LFIN", "L.forearm", (0.0, 0.015, -FOREARM - 0.075)),
    ("RSHO", "thorax", (-0.005, -0.185, -0.005)),
    ("RUPA", "R.upper_arm", (0.0, 0.05, -0.17)),
    ("RELB", "R.upper_arm", (0.0, 0.035, -UPPER_ARM)),
    ("RFRM", "R.forearm", (0.0, 0.045, -0.10)),
    ("RWRA", "R.forearm", (0.027, 0.0, -FOREARM)),
    ("RWRB", "R.forearm", (-0.027, 0.0, -FOREARM)),
    ("RFIN", "R.forearm", (0.0, 0.015, -FOREARM - 0.075)),
    ("LASI", "pelvis", (0.055, 0.125, 0.075)),
    ("RASI", "pelvis", (0.055, -0.125, 0.075)),
    ("LPSI", "pelvis", (-0.115, 0.045, 0.075)),
    ("RPSI", "pelvis", (-0.115, -0.045, 0.075)),
    ("LTHI", "L.thigh", (0.0, 0.08, -0.26)),
    ("LKNE", "L.thigh", (0.0, 0.05, -THIGH)),
    ("LTIB", "L.shank", (0.0, 0.065, -0.26)),
    ("LANK", "L.shank", (-0.005, 0.037, -SHANK)),
    ("LHEE", "L.foot", (-0.075, 0.0, -0.045)),
    ("LTOE", "L.foot", (0.145, 0.0, -0.045)),
    ("RTHI", "R.thigh", (0.0, 0.08, -0.21)),
    ("RKNE", "R.thigh", (0.0, 0.05, -THIGH)),
    ("RTIB", "R.shank", (0.0, 0.065, -0.21)),
    ("RANK", "R.shank", (-0.005, 0.037, -SHANK)),
    ("RHEE", "R.foot", (-0.075, 0.0, -0.045)),
    ("RTOE", "R.foot", (0.145, 0.0, -0.045)),
]
MARKER_LABELS = [m[0] for m in MARKERS]
MODEL_OUTPUT = "LKneeAngles"

# ------------------------------------------------------------------ the trials


@dataclass(frozen=True)
class Walk:
    """A steady walk along +X."""

    speed: float  # mean walking speed [m/s]
    x_start: float  # pelvis x at the first frame [m]
    y_line: float  # walking line [m]
    phase0: float  # gait phase of the left leg at the first frame (0 = left heel strike)
    step_scale: float = 1.0  # scales the thigh swing: shorter steps below 1


@dataclass(frozen=True)
class Stairs:
    """Climb a staircase along +X from standing at its foot to standing on its top."""

    first_riser: float = 2.0  # x of the first riser [m]
    rise: float = 0.17  # [m]
    tread: float = 0.28  # [m]
    n_rises: int = 4  # the last one is the landing
    y_line: float = 0.5  # [m]
    step_time: float = 0.66  # from one foot's toe-off to the other's [s]
    swing_time: float = 0.48  # [s]


@dataclass(frozen=True)
class Trial:
    name: str
    movement: Walk | Stairs
    n_frames: int
    seed: int
    gaps: tuple[tuple[str, int, int], ...]  # (label, first frame (0-based), length)
    noise: float = 0.0003  # marker jitter, standard deviation [m]


TRIALS = (
    Trial(
        "walk01",
        Walk(speed=1.30, x_start=0.45, y_line=0.50, phase0=0.15),
        280,
        seed=101,
        gaps=(("LHEE", 141, 5), ("RWRB", 88, 9), ("RFIN", 0, 4), ("LTOE", 212, 3)),
    ),
    Trial(
        "walk02",
        Walk(speed=1.18, x_start=0.45, y_line=0.42, phase0=0.62, step_scale=0.93),
        300,
        seed=202,
        gaps=(("RHEE", 176, 6), ("LWRA", 57, 11), ("T10", 240, 4)),
    ),
    Trial("stairs01", Stairs(), 370, seed=303, gaps=(("RTOE", 118, 7), ("LASI", 201, 5), ("LFIN", 260, 10))),
)


# ------------------------------------------------------------------ small geometry


def _rot(axis: str, angle) -> np.ndarray:
    """Rotation matrices (..., 3, 3) about a lab axis by ``angle`` [rad] (right hand)."""
    a = np.asarray(angle, dtype=float)
    c, s, o, z = np.cos(a), np.sin(a), np.ones_like(a), np.zeros_like(a)
    m = {
        "x": [[o, z, z], [z, c, -s], [z, s, c]],
        "y": [[c, z, s], [z, o, z], [-s, z, c]],
        "z": [[c, -s, z], [s, c, z], [z, z, o]],
    }[axis]
    return np.moveaxis(np.array(m), (0, 1), (-2, -1))


def _apply(r, v) -> np.ndarray:
    return np.einsum("...ij,...j->...i", r, v)


def _unit(v) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _frame_from_axis(long_axis, lateral_ref) -> np.ndarray:
    """Segment frame whose z is ``long_axis`` and whose y is as close to ``lateral_ref``."""
    z = _unit(long_axis)
    x = _unit(np.cross(lateral_ref, z))
    return np.stack([x, np.cross(z, x), z], axis=-1)


def _smoothstep(u) -> np.ndarray:
    """0 before 0, 1 after 1, C2 in between."""
    u = np.clip(u, 0.0, 1.0)
    return u * u * u * (u * (6 * u - 15) + 10)


def _pchip(t, tk, yk) -> np.ndarray:
    """Shape-preserving piecewise cubic through (tk, yk) (Fritsch-Carlson), flat at the ends."""
    tk, yk = np.asarray(tk, float), np.asarray(yk, float)
    h = np.diff(tk)
    delta = np.diff(yk) / h
    m = np.zeros_like(yk)
    for k in range(1, len(yk) - 1):
        if delta[k - 1] * delta[k] > 0:
            w1, w2 = 2 * h[k] + h[k - 1], h[k] + 2 * h[k - 1]
            m[k] = (w1 + w2) / (w1 / delta[k - 1] + w2 / delta[k])
    i = np.clip(np.searchsorted(tk, t, side="right") - 1, 0, len(tk) - 2)
    s = np.clip((t - tk[i]) / h[i], 0.0, 1.0)
    h00, h10, h01, h11 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, -2 * s**3 + 3 * s**2, s**3 - s**2
    return h00 * yk[i] + h10 * h[i] * m[i] + h01 * yk[i + 1] + h11 * h[i] * m[i + 1]


class PeriodicCurve:
    """A smooth function of the gait phase through hand-drawn (percent, value) points.

    With ``harmonics`` the points are joined linearly around the cycle and low-passed to
    that many Fourier harmonics (smooth, not through the points); without, a
    shape-preserving cubic goes through them (flat where two points are equal).  Either
    way the curve is exactly periodic.
    """

    def __init__(self, points, harmonics: int | None = None, n: int = 512):
        pct, val = np.array(sorted(points), dtype=float).T
        self.harmonics = harmonics
        if harmonics is None:
            self.pct = np.concatenate([pct - 100, pct, pct + 100])
            self.val = np.tile(val, 3)
        else:
            grid = np.arange(n) / n
            coef = np.fft.rfft(np.interp(grid, pct / 100.0, val, period=1.0))[: harmonics + 1] / n
            coef[1:] *= 2.0
            self.coef = coef

    def __call__(self, phase) -> np.ndarray:
        phase = np.asarray(phase, float)
        if self.harmonics is None:
            return _pchip(100.0 * (phase % 1.0), self.pct, self.val)
        k = np.arange(len(self.coef))
        return np.real(np.exp(2j * np.pi * np.multiply.outer(phase, k)) @ self.coef)


def _gaussian_smooth(y, sigma: float, periodic: bool) -> np.ndarray:
    """Gaussian smoothing of a sampled curve (sigma in samples); ends held if not periodic."""
    if periodic:
        f = np.fft.rfftfreq(len(y))
        return np.fft.irfft(np.fft.rfft(y) * np.exp(-2 * (np.pi * f * sigma) ** 2), len(y))
    radius = int(4 * sigma) + 1
    kernel = np.exp(-0.5 * (np.arange(-radius, radius + 1) / sigma) ** 2)
    return np.convolve(np.pad(y, radius, mode="edge"), kernel / kernel.sum(), mode="valid")


def _smooth_ceiling(ceiling, slope: float, sigma: float, periodic: bool) -> np.ndarray:
    """A smooth curve that never exceeds ``ceiling`` and changes by at most about ``slope``
    per sample: the largest curve below it with that slope, rounded, then pushed back
    under it where the rounding lifted it."""
    i = np.arange(len(ceiling))
    apart = np.abs(i[:, None] - i[None, :])
    if periodic:
        apart = np.minimum(apart, len(ceiling) - apart)
    y = _gaussian_smooth(np.min(ceiling[None, :] + slope * apart, axis=1), sigma, periodic)
    for _ in range(30):
        y -= 1.5 * _gaussian_smooth(np.maximum(y - ceiling, 0.0), sigma, periodic)
    return np.minimum(y, ceiling)


# ------------------------------------------------------------------ poses


@dataclass
class Pose:
    """Positions (n, 3) [m] and rotations (n, 3, 3) of every segment, frame by frame;
    for walking also the left leg's gait phase (n,), the stride [m] and its time [s]."""

    origin: dict
    rotation: dict
    phase: np.ndarray | None = None
    stride: float | None = None
    cycle_time: float | None = None


def _legs_from_positions(pose: Pose, side: str, hjc, knee, ankle, foot_r) -> None:
    lateral = np.array([0.0, 1.0, 0.0])
    pose.origin[f"{side}.thigh"], pose.rotation[f"{side}.thigh"] = hjc, _frame_from_axis(hjc - knee, lateral)
    pose.origin[f"{side}.shank"], pose.rotation[f"{side}.shank"] = knee, _frame_from_axis(knee - ankle, lateral)
    pose.origin[f"{side}.foot"], pose.rotation[f"{side}.foot"] = ankle, foot_r


def _upper_body(pose: Pose, pelvis_o, thorax_r, head_r, shoulder_flex, elbow_flex, abduction) -> None:
    """Thorax, head and arms; angles are dicts side -> (n,) [rad]."""
    thorax_o = pelvis_o + _apply(thorax_r, TRUNK)
    pose.origin["thorax"], pose.rotation["thorax"] = thorax_o, thorax_r
    pose.origin["head"], pose.rotation["head"] = thorax_o + _apply(thorax_r, HEAD), head_r
    for side, s in (("L", 1.0), ("R", -1.0)):
        sjc = thorax_o + _apply(thorax_r, SHOULDER * [1.0, s, 1.0])
        ua_r = thorax_r @ _rot("x", s * abduction[side]) @ _rot("y", -shoulder_flex[side])
        fa_r = ua_r @ _rot("y", -elbow_flex[side])
        elbow = sjc + _apply(ua_r, [0.0, 0.0, -UPPER_ARM])
        pose.origin[f"{side}.upper_arm"], pose.rotation[f"{side}.upper_arm"] = sjc, ua_r
        pose.origin[f"{side}.forearm"], pose.rotation[f"{side}.forearm"] = elbow, fa_r


# Sagittal angles of walking [deg] against the gait cycle [%], 0 = heel strike.
# Thigh: segment angle from the vertical, positive with the knee forward.  Knee: flexion.
# Foot: segment angle, positive toes up; flat from foot-flat to heel-off.  The ankle angle
# (dorsiflexion) is what joins the shank to that foot.
THIGH_ANGLE = PeriodicCurve([(0, 25), (10, 22), (30, 5), (50, -14), (56, -15), (62, -10), (75, 10), (87, 27), (93, 27)], harmonics=6)
KNEE_FLEXION = PeriodicCurve(
    [(0, 5), (5, 10), (14, 18), (25, 13), (38, 5), (45, 8), (52, 20), (62, 40), (72, 62), (80, 52), (90, 22), (97, 6)], harmonics=8
)
FOOT_ANGLE = PeriodicCurve(
    [
        (0, 22),
        (4, 11),
        (9, 0),
        (30, 0),
        (40, -6),
        (48, -14),
        (55, -28),
        (62, -48),
        (67, -58),
        (72, -45),
        (78, -22),
        (85, -4),
        (92, 10),
        (97, 20),
    ]
)
FOOT_HALF_WIDTH = 0.065  # ankle centre from the walking line in stance [m]


TOE_OFF = 0.60  # [cycle]: the forefoot leaves the floor
LIFT_OFF = 0.08  # [cycle]: from toe-off into the swing of the curves
LANDING = 0.06  # [cycle]: from the swing of the curves to heel strike
VERTICAL_RATE = 0.4  # fastest rise or fall of the pelvis [m per cycle]
STAIR_VERTICAL_RATE = 0.5  # [m/s]
# Stair swing: the foot rises over the first SWING_UP of the swing, starts forward after
# SWING_WAIT, and clears the nosings by SWING_LIFT more at mid-swing.
SWING_UP, SWING_WAIT, SWING_LIFT = 0.55, 0.15, 0.04


def _walk_pelvis(phase, x, z, y_line):
    """Pelvis origin (n, 3) and rotation (n, 3, 3) at left-leg phases ``phase``."""
    two_pi = 2 * np.pi
    tilt = np.radians(10.0 + 1.5 * np.cos(2 * two_pi * phase))
    obliquity = np.radians(4.0 * np.sin(two_pi * (phase + 0.07)))  # left side up
    yaw = np.radians(-4.5 * np.cos(two_pi * phase))  # left side forward at left heel strike
    sway = 0.02 * np.cos(two_pi * (phase - 0.3))  # over the stance foot
    origin = np.stack(np.broadcast_arrays(x, y_line + sway, z), axis=-1)
    return origin, _rot("z", yaw) @ _rot("x", obliquity) @ _rot("y", tilt), yaw, obliquity


def _hjc(pelvis_o, pelvis_r, s):
    return pelvis_o + _apply(pelvis_r, [0.0, s * HIP_HALF_WIDTH, 0.0])


def _foot_rotation(pitch, s):
    """Foot frame: toed out by TOE_OUT, pitched ``pitch`` [rad] toes up."""
    return _rot("z", np.full_like(pitch, s * TOE_OUT)) @ _rot("y", -pitch)


def _curve_angles(leg_phase, step_scale):
    """Thigh segment angle and knee flexion [rad] from the curves at a leg's own phase."""
    leg_phase = leg_phase % 1.0
    thigh = np.radians(5.0 + step_scale * (THIGH_ANGLE(leg_phase) - 5.0))  # about its mean
    return thigh, np.radians(KNEE_FLEXION(leg_phase))


def _leg_fk(leg_phase, thigh, knee, hjc, y_line, s, y_shift=0.0):
    """Ankle (n, 3) of a leg with the given thigh angle and knee flexion [rad].

    Thigh and shank are posed in the sagittal plane; a hip ab/adduction then puts the
    ankle on its line (moved by ``y_shift``), a little closer in during swing.
    """
    shank = thigh - knee
    zero = np.zeros_like(thigh)
    to_ankle = THIGH * np.stack([np.sin(thigh), zero, -np.cos(thigh)], axis=-1) + SHANK * np.stack(
        [np.sin(shank), zero, -np.cos(shank)], axis=-1
    )
    cycle = leg_phase % 1.0
    swing = np.where(cycle > 0.6, np.sin(np.pi * (cycle - 0.6) / 0.4) ** 2, 0.0)
    ankle_y = y_line + s * (FOOT_HALF_WIDTH - 0.012 * swing) + y_shift
    beta = np.arcsin((ankle_y - hjc[:, 1]) / -to_ankle[:, 2])
    return hjc + _apply(_rot("x", beta), to_ankle)


def _ik_knee(hjc, ankle) -> np.ndarray:
    """Knee joint centre between ``hjc`` and ``ankle`` (n, 3), bending forward (+X)."""
    d = np.linalg.norm(ankle - hjc, axis=-1)
    if np.any(d > THIGH + SHANK - 1e-4):
        worst = float(d.max())
        raise ValueError(f"pose out of reach: hip to ankle {worst:.3f} m > {THIGH + SHANK} m")
    u = (ankle - hjc) / d[:, None]
    a = (THIGH**2 - SHANK**2 + d**2) / (2 * d)
    h = np.sqrt(THIGH**2 - a**2)
    fwd = np.array([1.0, 0.0, 0.0])
    n = _unit(fwd - (u @ fwd)[:, None] * u)
    return hjc + a[:, None] * u + h[:, None] * n


def _ik_angles(hjc, ankle):
    """Thigh angle and knee flexion [rad] of the leg between ``hjc`` and ``ankle``, the
    inverse of :func:`_leg_fk` (both bend in the plane through the leg and the X axis)."""
    knee = _ik_knee(hjc, ankle)
    thigh_v, shank_v = knee - hjc, ankle - knee
    thigh = np.arctan2(thigh_v[:, 0], np.hypot(thigh_v[:, 1], -thigh_v[:, 2]))
    shank = np.arctan2(shank_v[:, 0], np.hypot(shank_v[:, 1], -shank_v[:, 2]))
    return thigh, thigh - shank


def _leg_from_curves(leg_phase, hjc, y_line, s, step_scale):
    """Ankle (n, 3) and foot pitch (n,) [rad] of a leg posed by the curves alone."""
    thigh, knee = _curve_angles(leg_phase, step_scale)
    return _leg_fk(leg_phase, thigh, knee, hjc, y_line, s), np.radians(FOOT_ANGLE(leg_phase % 1.0))


def _hermite(u, p0, v0, p1, v1, span):
    """Cubic from p0 (velocity v0) at u = 0 to p1 (velocity v1) at u = 1; velocities per
    unit of the parameter that ``span`` is the length of."""
    u = u.reshape(u.shape + (1,) * (np.ndim(p0) - 1))
    return (2 * u**3 - 3 * u**2 + 1) * p0 + (u**3 - 2 * u**2 + u) * span * v0 + (3 * u**2 - 2 * u**3) * p1 + (u**3 - u**2) * span * v1


def walk(movement: Walk, n_frames: int) -> Pose:
    """Steady walking along +X.

    - The feet land where the curves put the heel at heel strike, one stride apart, and
      stay on the floor until toe-off, rolling over the heel, lying flat, then rolling over
      the metatarsal heads as FOOT_ANGLE says.  Nothing slides.
    - The pelvis moves at nearly constant speed (7 % faster in double support).  Its
      height is what gives the standing leg the knee flexion of KNEE_FLEXION (in double
      support, the lower of the two legs' heights), which makes it bob.
    - In swing the leg follows the thigh and knee curves, joined to the standing phases by
      cubics at lift-off and landing.  The knees are placed between hip and ankle (two-link
      inverse kinematics).
    """
    mv = movement
    # At left heel strike (pelvis at x = z = 0): the left heel ahead of the pelvis, and the
    # right forefoot behind it, where the curves put them; the stride follows.
    o, r, _, _ = _walk_pelvis(np.zeros(1), 0.0, 0.0, 0.0)
    ankle_l, pitch_l = _leg_from_curves(np.zeros(1), _hjc(o, r, 1.0), 0.0, 1.0, mv.step_scale)
    ankle_r, pitch_r = _leg_from_curves(np.full(1, 0.5), _hjc(o, r, -1.0), 0.0, -1.0, mv.step_scale)
    heel_l = ankle_l[0] + _foot_rotation(pitch_l, 1.0)[0] @ HEEL_CONTACT
    mtp_r = ankle_r[0] + _foot_rotation(pitch_r, -1.0)[0] @ MTP_CONTACT
    heel_to_mtp = _rot("z", TOE_OUT) @ (MTP_CONTACT - HEEL_CONTACT)
    stride = 2.0 * (heel_l[0] - (mtp_r[0] - heel_to_mtp[0]))
    cycle_time = stride / mv.speed
    surge = 0.07 * stride / (4 * np.pi)

    def pelvis_x(phase):
        return mv.x_start + stride * (phase - mv.phase0) + surge * (np.sin(4 * np.pi * phase) - np.sin(4 * np.pi * mv.phase0))

    def planted(cycle, strike, s):
        """Ankle (n, 3) of a standing foot, ``cycle`` into the stride that began at the
        heel strike at left-leg phase ``strike``."""
        heel = np.stack(np.broadcast_arrays(pelvis_x(strike) + heel_l[0], mv.y_line + s * heel_l[1], 0.0), axis=-1)
        mtp = heel + _rot("z", s * TOE_OUT) @ (MTP_CONTACT - HEEL_CONTACT)
        roll = np.radians(FOOT_ANGLE(cycle))
        fr = _foot_rotation(roll, s)
        return np.where((roll > 0)[:, None], heel - _apply(fr, HEEL_CONTACT), mtp - _apply(fr, MTP_CONTACT))

    # Pelvis height over one cycle: the height that gives the leading standing leg the
    # knee flexion of the curve; the trailing leg (after 50 %) only limits it, by its reach
    # with the knee nearly straight.  The lower of the two, smoothly, in double support.
    grid = np.arange(1000) / 1000
    o, r, _, _ = _walk_pelvis(grid, pelvis_x(grid), 0.0, mv.y_line)
    heights = []
    for s, offset in ((1.0, 0.0), (-1.0, 0.5)):
        leg = grid + offset
        cycle = leg % 1.0
        ankle = planted(np.minimum(cycle, TOE_OFF), np.floor(leg) - offset, s)
        hjc = _hjc(o, r, s)  # pelvis at z = 0
        knee = np.where(cycle < 0.5, KNEE_FLEXION(cycle), 8.0)
        reach = (THIGH + SHANK) * np.cos(np.radians(knee) / 2)  # equal segments
        flat = np.sum((ankle - hjc)[:, :2] ** 2, axis=1)
        z = ankle[:, 2] - hjc[:, 2] + np.sqrt(np.maximum(reach**2 - flat, 0.0))
        heights.append(np.where(cycle < TOE_OFF, z, np.inf))
    low = np.minimum(*heights)
    low = low - 0.004 * np.log(np.exp(-(heights[0] - low) / 0.004) + np.exp(-(heights[1] - low) / 0.004))  # soft min
    # Before heel strike the swinging leg does not hold the pelvis up yet, but the pelvis
    # must come down to where that leg will land: limit its vertical speed.
    height = _smooth_ceiling(low, VERTICAL_RATE / len(grid), sigma=15.0, periodic=True)

    phase = mv.phase0 + np.arange(n_frames) / RATE / cycle_time

    def pelvis_at(phase):
        return _walk_pelvis(phase, pelvis_x(phase), np.interp(phase, grid, height, period=1.0), mv.y_line)

    pelvis_o, pelvis_r, yaw, obliquity = pelvis_at(phase)
    pose = Pose({"pelvis": pelvis_o}, {"pelvis": pelvis_r})
    eps = 1e-4
    for side, s, offset in (("L", 1.0, 0.0), ("R", -1.0, 0.5)):

        def hip(leg_phase, s=s, offset=offset):
            o, r, _, _ = pelvis_at(leg_phase - offset)
            return _hjc(o, r, s)

        def standing_angles(leg_phase, strike, s=s):
            """IK angles and their rates (per cycle) of the planted leg at ``leg_phase``."""
            cycle = leg_phase - np.floor(leg_phase + 1e-9)
            a0 = _ik_angles(hip(leg_phase), planted(cycle, strike, s))
            a1 = _ik_angles(hip(leg_phase + eps), planted(cycle + eps, strike, s))
            return a0, [(y - x) / eps for x, y in zip(a0, a1)]

        def free(leg_phase, s=s):  # the ankle where the curves put it
            thigh, knee = _curve_angles(leg_phase, mv.step_scale)
            return _leg_fk(leg_phase, thigh, knee, hip(leg_phase), mv.y_line, s)

        def curve_angles(leg_phase):
            a0 = _curve_angles(leg_phase, mv.step_scale)
            a1 = _curve_angles(leg_phase + eps, mv.step_scale)
            return a0, [(y - x) / eps for x, y in zip(a0, a1)]

        leg_phase = phase + offset
        start = np.floor(leg_phase)  # this foot's last heel strike
        cycle = leg_phase - start
        hjc = _hjc(pelvis_o, pelvis_r, s)
        ankle = planted(np.minimum(cycle, TOE_OFF), start - offset, s)
        # Swing: the curves.  At lift-off, cubics in joint angles from the standing leg
        # into them, meeting both with their angular velocities, and a blend from the
        # standing foot's line (toe-out and heel rise move the ankle sideways a little).
        thigh, knee = _curve_angles(leg_phase, mv.step_scale)
        y_shift = np.zeros(len(cycle))
        lift = (cycle >= TOE_OFF) & (cycle < TOE_OFF + LIFT_OFF)
        if lift.any():
            st = start[lift]
            (t0, k0), (dt0, dk0) = standing_angles(st + TOE_OFF - eps, st - offset)
            (t1, k1), (dt1, dk1) = curve_angles(st + TOE_OFF + LIFT_OFF)
            u = (cycle[lift] - TOE_OFF) / LIFT_OFF
            thigh[lift] = _hermite(u, t0, dt0, t1, dt1, LIFT_OFF)
            knee[lift] = _hermite(u, k0, dk0, k1, dk1, LIFT_OFF)
            y_off = planted(np.full(len(cycle), TOE_OFF), start - offset, s)[lift, 1] - (mv.y_line + s * FOOT_HALF_WIDTH)
            y_shift[lift] = y_off * (1.0 - _smoothstep(u))
        swing = cycle >= TOE_OFF
        ankle[swing] = _leg_fk(leg_phase[swing], thigh[swing], knee[swing], hjc[swing], mv.y_line, s, y_shift[swing])
        # Landing: a cubic in space from the swing into the heel strike and the roll over
        # the heel that follows (in joint angles it would inherit the straight knee's
        # singularity).
        land = cycle >= 1.0 - LANDING
        if land.any():
            st, nxt = start[land], start + 1.0 - offset
            p0 = free(st + 1.0 - LANDING)
            v0 = (free(st + 1.0 - LANDING + eps) - p0) / eps
            p1 = planted(np.zeros(len(cycle)), nxt, s)[land]
            v1 = (planted(np.full(len(cycle), eps), nxt, s)[land] - p1) / eps
            path = _hermite((cycle[land] - 1.0 + LANDING) / LANDING, p0, v0, p1, v1, LANDING)
            # the leg is nearly straight here: keep the path within its reach
            reach = (THIGH + SHANK) * np.cos(np.radians(4.0) / 2)
            out = path - hjc[land]
            ankle[land] = hjc[land] + out * np.minimum(1.0, reach / np.linalg.norm(out, axis=1))[:, None]
        pitch = np.radians(FOOT_ANGLE(cycle))
        _legs_from_positions(pose, side, hjc, _ik_knee(hjc, ankle), ankle, _foot_rotation(pitch, s))

    # Arms swing against the legs: the left arm is forward at right heel strike.
    arm = np.cos(2 * np.pi * (phase - 0.5))
    bend = np.cos(2 * np.pi * (phase - 0.55))
    shoulder = {"L": np.radians(3.0 + 16.0 * arm), "R": np.radians(3.0 - 16.0 * arm)}
    elbow = {"L": np.radians(22.0 + 10.0 * bend), "R": np.radians(22.0 - 10.0 * bend)}
    abduction = {"L": np.full_like(phase, np.radians(8.0)), "R": np.full_like(phase, np.radians(8.0))}
    lean = np.full_like(phase, np.radians(4.0))
    thorax_r = _rot("z", -0.6 * yaw) @ _rot("x", -0.5 * obliquity) @ _rot("y", lean)
    head_r = _rot("z", -0.2 * yaw)
    _upper_body(pose, pelvis_o, thorax_r, head_r, shoulder, elbow, abduction)
    pose.phase, pose.stride, pose.cycle_time = phase, stride, cycle_time
    return pose


def stairs(st: Stairs, n_frames: int) -> Pose:
    """Step-over-step stair ascent: foot placements first, then the pelvis, then the knees.

    The walker stands at the foot of the stairs, puts the right foot on the first step,
    climbs two steps at a time and brings the right foot up beside the left on the landing.
    """
    t = np.arange(n_frames) / RATE
    top = st.n_rises

    def ankle_x(step):  # ankle over the tread of ``step`` (0 = floor in front of the stairs)
        return st.first_riser + st.tread * (step - 1) + 0.06 - (0.10 if step == 0 else 0.0)

    # (foot, from step, to step): first foot onto step 1, then two steps at a time, the
    # last foot up beside the other on the landing.
    plan = [("R", 0, 1), ("L", 0, 2), ("R", 1, 3), ("L", 2, 4), ("R", 3, top)]
    t0 = 0.40
    swings = [(foot, a, b, t0 + i * st.step_time) for i, (foot, a, b) in enumerate(plan)]
    heel_rise, toe_off_pitch = 0.22, np.radians(28.0)  # [s], [rad]

    feet = {}
    for side, s in (("L", 1.0), ("R", -1.0)):
        y = st.y_line + s * 0.075
        yaw_r = _rot("z", s * TOE_OUT)

        def flat_ankle(step, y=y, yaw_r=yaw_r):  # metatarsal heads and ankle, foot flat
            ankle = np.array([ankle_x(step), y, st.rise * step + ANKLE_HEIGHT])
            return ankle + yaw_r @ MTP_CONTACT, ankle

        ankle = np.zeros((n_frames, 3))
        pitch = np.zeros(n_frames)
        mine = [(a, b, ts) for foot, a, b, ts in swings if foot == side]
        mtp, ankle[:] = flat_ankle(mine[0][0])
        for a, b, ts in mine:
            mtp, _ = flat_ankle(a)
            _, flat_b = flat_ankle(b)
            off = _rot("z", s * TOE_OUT) @ _rot("y", toe_off_pitch)
            takeoff = mtp - off @ MTP_CONTACT
            # heel rise: roll about the metatarsal heads
            rising = (t >= ts - heel_rise) & (t < ts)
            p = -toe_off_pitch * _smoothstep((t[rising] - ts + heel_rise) / heel_rise)
            r = yaw_r @ _rot("y", -p)
            ankle[rising], pitch[rising] = mtp - _apply(r, MTP_CONTACT), p
            # swing: up first, then forward over the nosing, then down onto the tread
            swinging = (t >= ts) & (t < ts + st.swing_time)
            tau = (t[swinging] - ts) / st.swing_time
            up = _smoothstep(tau / SWING_UP)
            wait = SWING_WAIT * (2.0 if b - a == 1 else 1.0)  # one step up: the nosing is near
            along = _smoothstep((tau - wait) / (1.0 - wait))
            ankle[swinging] = (
                takeoff + np.multiply.outer(along, flat_b - takeoff) * [1, 1, 0] + np.multiply.outer(up, flat_b - takeoff) * [0, 0, 1]
            )
            ankle[swinging, 2] += SWING_LIFT * np.sin(np.pi * tau) ** 2
            # toes kept down until the foot is up, so that they do not swing into the riser
            pitch[swinging] = -toe_off_pitch * (1 - _smoothstep((tau - 0.1) / SWING_UP)) + np.radians(12.0) * np.sin(np.pi * tau) ** 2
            landed = t >= ts + st.swing_time
            ankle[landed], pitch[landed] = flat_b, 0.0
        foot_r = yaw_r @ _rot("y", -pitch)
        feet[side] = (ankle, foot_r, pitch)

    # Pelvis, forward: standing, at each foot contact a little behind the new foot, then
    # standing on the landing.
    keys = [(0.0, ankle_x(0) + 0.02), (t0 - 0.15, ankle_x(0) + 0.02)]
    for i, (foot, a, b, ts) in enumerate(swings[:-1]):
        keys.append((ts + st.swing_time, ankle_x(b) - (0.16 if i == 0 else 0.10)))
    t_end = swings[-1][3] + st.swing_time
    keys += [(t_end + 0.25, ankle_x(top) + 0.02), (t[-1] + 1.0, ankle_x(top) + 0.02)]
    tk, xk = np.array(keys).T
    # It leans over the stance foot, drops on the swing side and turns with the feet.
    swing_of = {side: np.zeros(n_frames) for side in "LR"}
    for foot, a, b, ts in swings:
        swing_of[foot] += _smoothstep((t - ts + 0.15) / 0.2) - _smoothstep((t - ts - st.swing_time + 0.05) / 0.2)
    side_to_side = swing_of["R"] - swing_of["L"]
    fore_aft = feet["L"][0][:, 0] - feet["R"][0][:, 0]
    yaw = -0.12 * fore_aft
    obliquity = np.radians(2.5) * side_to_side
    pelvis_r = _rot("z", yaw) @ _rot("x", obliquity) @ _rot("y", np.full_like(t, np.radians(12.0)))
    # Upward: as high as both legs reach with the knees a little bent, rising or falling
    # at most STAIR_VERTICAL_RATE, so the body climbs as the leading leg straightens.
    pelvis_o = np.stack([_pchip(t, tk, xk), st.y_line + 0.025 * side_to_side, np.zeros_like(t)], axis=-1)
    reach = (THIGH + SHANK) * np.cos(np.radians(8.0) / 2)
    ceiling = np.full_like(t, np.inf)
    for side, s in (("L", 1.0), ("R", -1.0)):
        to_ankle = feet[side][0] - _hjc(pelvis_o, pelvis_r, s)
        flat = np.sum(to_ankle[:, :2] ** 2, axis=1)
        ceiling = np.minimum(ceiling, to_ankle[:, 2] + np.sqrt(np.maximum(reach**2 - flat, 0.0)))
    pelvis_o[:, 2] = _smooth_ceiling(ceiling, STAIR_VERTICAL_RATE / RATE, sigma=4.0, periodic=False)
    pose = Pose({"pelvis": pelvis_o}, {"pelvis": pelvis_r})
    for side, s in (("L", 1.0), ("R", -1.0)):
        ankle, foot_r, _ = feet[side]
        hjc = _hjc(pelvis_o, pelvis_r, s)
        _legs_from_positions(pose, side, hjc, _ik_knee(hjc, ankle), ankle, foot_r)
    arm = np.clip(fore_aft / 0.56, -1, 1)
    shoulder = {"L": np.radians(6.0 - 10.0 * arm), "R": np.radians(6.0 + 10.0 * arm)}
    elbow = {"L": np.radians(30.0 - 8.0 * arm), "R": np.radians(30.0 + 8.0 * arm)}
    abduction = {"L": np.full_like(t, np.radians(10.0)), "R": np.full_like(t, np.radians(10.0))}
    thorax_r = _rot("z", -0.5 * yaw) @ _rot("x", -0.5 * obliquity) @ _rot("y", np.full_like(t, np.radians(10.0)))
    head_r = _rot("z", -0.2 * yaw) @ _rot("y", np.full_like(t, np.radians(12.0)))  # looking at the steps
    _upper_body(pose, pelvis_o, thorax_r, head_r, shoulder, elbow, abduction)
    return pose


def stair_height(st: Stairs, x) -> np.ndarray:
    """Height of the tread under ``x`` [m] (0 on the floor before the first riser)."""
    step = np.clip(np.floor((np.asarray(x) - st.first_riser) / st.tread) + 1, 0, st.n_rises)
    return st.rise * step


# ------------------------------------------------------------------ markers and angles


def markers(pose: Pose) -> np.ndarray:
    """Marker positions (n_frames, n_markers, 3) [m] in the order of ``MARKERS``."""
    out = []
    for label, segment, offset in MARKERS:
        offset = np.multiply(offset, [1.0, -1.0, 1.0]) if segment.startswith("R.") else np.asarray(offset)
        out.append(pose.origin[segment] + _apply(pose.rotation[segment], offset))
    return np.stack(out, axis=1)


def knee_angles(pose: Pose, side: str = "L") -> np.ndarray:
    """Knee flexion, adduction and internal rotation (n, 3) [deg], shank against thigh.

    Cardan angles in the order flexion (about y), adduction (x), rotation (z) of the
    shank frame in the thigh frame, signs as in Plug-in Gait for the left side.
    """
    rel = np.swapaxes(pose.rotation[f"{side}.thigh"], -1, -2) @ pose.rotation[f"{side}.shank"]
    # rel = Ry(flex) Rx(a) Rz(r): flexion tips the shank's long axis forward in the thigh frame.
    flex = np.arctan2(rel[:, 0, 2], rel[:, 2, 2])
    add = np.arcsin(np.clip(-rel[:, 1, 2], -1, 1))
    rot = np.arctan2(rel[:, 1, 0], rel[:, 1, 1])
    s = 1.0 if side == "L" else -1.0
    return np.degrees(np.stack([flex, -s * add, -s * rot], axis=-1))


# ------------------------------------------------------------------ writing


def build(trial: Trial) -> tuple[list[str], np.ndarray]:
    """Labels and points (n_frames, n_points, 3), markers in mm (NaN at gaps), the
    model output last in degrees."""
    if isinstance(trial.movement, Walk):
        pose = walk(trial.movement, trial.n_frames)
    else:
        pose = stairs(trial.movement, trial.n_frames)
    rng = np.random.default_rng(trial.seed)
    xyz = markers(pose)
    xyz = xyz + rng.standard_normal(xyz.shape) * trial.noise
    xyz = xyz * 1000.0
    for label, first, length in trial.gaps:
        xyz[first : first + length, MARKER_LABELS.index(label)] = np.nan
    angles = knee_angles(pose, "L")[:, None, :]
    return MARKER_LABELS + [MODEL_OUTPUT], np.concatenate([xyz, angles], axis=1)


def write_c3d(path: Path, trial: Trial) -> Path:
    """Write one trial with ezc3d, atomically (temporary file beside it, then rename)."""
    import ezc3d

    labels, points = build(trial)
    n_frames, n_points, _ = points.shape
    c = ezc3d.c3d()
    point = c["parameters"]["POINT"]
    point["RATE"]["value"] = [RATE]
    point["LABELS"]["value"] = labels
    c.add_parameter("POINT", "UNITS", ["mm"])
    c.add_parameter("POINT", "ANGLES", [MODEL_OUTPUT])
    c.add_parameter("POINT", "ANGLE_UNITS", ["deg"])
    c.add_parameter("POINT", "X_SCREEN", ["+X"])
    c.add_parameter("POINT", "Y_SCREEN", ["+Z"])
    c.add_parameter("MANUFACTURER", "COMPANY", ["camplace"])
    c.add_parameter("MANUFACTURER", "SOFTWARE", [SCRIPT])
    c.add_parameter("MANUFACTURER", "VERSION_LABEL", ["1"])
    c.add_parameter("SUBJECTS", "NAMES", ["walker"])
    data = np.ones((4, n_points, n_frames))
    data[:3] = np.transpose(points, (2, 1, 0))
    c["data"]["points"] = data
    # Gaps must be written as invalid samples (fourth word -1, coordinates 0): ezc3d does
    # that only when told through the residuals; left alone it writes NaN with a zero word,
    # which other readers take as a valid sample.  Valid samples: residual 0, no camera.
    gap = np.isnan(data[0])
    c["data"]["meta_points"] = {
        "residuals": np.where(gap, -1.0, 0.0)[None],
        "camera_masks": np.zeros((7, n_points, n_frames), dtype=bool),
    }

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".c3d", dir=path.parent)
    os.close(fd)
    try:
        c.write(tmp)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes it private; the result is an ordinary file
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    return path


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help="output folder (default: trials/ beside this script)")
    args = parser.parse_args(argv)
    for trial in TRIALS:
        path = write_c3d(args.out / f"{trial.name}.c3d", trial)
        print(f"{path}: {trial.n_frames} frames, {len(MARKERS)} markers + {MODEL_OUTPUT}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
