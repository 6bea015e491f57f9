"""The numba kernel of :mod:`camplace.visibility` (arrays and scalars in, states out).

Imported only by :func:`camplace.visibility.predict_states`, on first use, so that
``import camplace`` does not load numba.  The numba flags (``cache=True`` ...) come from
the one decorator module, :mod:`camplace._jit`; the state flags it writes are arguments
(defined once, in :mod:`camplace.visibility.states`).

How a pair is decided without a transcendental function per pair: with ``alpha`` the
angular radius of a marker's disc and ``beta = alpha / 2 + margin / 4`` per marker, two
directions ``u_i``, ``u_j`` are closer than ``alpha_i + alpha_j + margin = 2 (beta_i +
beta_j)`` exactly when the chord ``|u_i - u_j| = 2 sin(angle / 2)`` is shorter than
``2 sin(beta_i + beta_j)`` (for ``beta_i + beta_j < 90°``; beyond, always), and
``sin(beta_i + beta_j)`` expands into per-marker sines and cosines computed once per frame.
The chord of two unit vectors is accurate at the small angles that matter here, where a
dot product is not.
"""

from __future__ import annotations

import math

import numpy as np
from numba import prange

from camplace._jit import ngjit_parallel

_HALF_PI = 0.5 * math.pi


@ngjit_parallel
def visibility_states(
    cams, aims, cos_fov, margin, pos, radius, far_only, merged_bit, hidden_bit, outside_bit, missing_bit, out
):
    """Fill ``out`` (C, F, M) uint8 with the state flags of every camera, frame, marker.

    cams (C, 3) camera centres [m]; aims (C, 3) unit optical axes (ignored where
    ``cos_fov < -1``); cos_fov (C,) cosine of half the field of view, -2 for none;
    margin (C,) merge margin [rad]; pos (F, M, 3) marker centres [m], NaN = missing;
    radius (M,) [m]; far_only: a merged pair loses only its farther marker (else both);
    merged_bit ... missing_bit: the flags to set (:mod:`camplace.visibility.states`).
    Pairs whose spheres overlap are skipped (they have no cone in the
    map either).  Each (camera, frame) is one independent task writing its own row.
    """
    n_cams = cams.shape[0]
    n_frames = pos.shape[0]
    n_markers = pos.shape[1]
    for task in prange(n_cams * n_frames):
        c = task // n_frames
        f = task - c * n_frames
        u = np.empty((n_markers, 3))
        dist = np.empty(n_markers)
        alpha = np.empty(n_markers)
        s_m = np.empty(n_markers)  # sin, cos of alpha / 2 + margin / 4
        c_m = np.empty(n_markers)
        s_h = np.empty(n_markers)  # sin, cos of alpha / 2
        c_h = np.empty(n_markers)
        beta = np.empty(n_markers)
        ok = np.zeros(n_markers, dtype=np.bool_)
        quarter = 0.25 * margin[c]
        for i in range(n_markers):
            x = pos[f, i, 0]
            y = pos[f, i, 1]
            z = pos[f, i, 2]
            if not (np.isfinite(x) and np.isfinite(y) and np.isfinite(z)):
                out[c, f, i] = missing_bit
                continue
            dx = x - cams[c, 0]
            dy = y - cams[c, 1]
            dz = z - cams[c, 2]
            d = math.sqrt(dx * dx + dy * dy + dz * dz)
            r = radius[i]
            if d <= r:
                a = _HALF_PI  # the camera is inside the marker: it fills the view
            else:
                a = math.asin(r / d)
            if d > 0.0:
                u[i, 0] = dx / d
                u[i, 1] = dy / d
                u[i, 2] = dz / d
            else:
                u[i, 0] = 0.0
                u[i, 1] = 0.0
                u[i, 2] = 0.0
            dist[i] = d
            alpha[i] = a
            if cos_fov[c] >= -1.0:
                dot = u[i, 0] * aims[c, 0] + u[i, 1] * aims[c, 1] + u[i, 2] * aims[c, 2]
                if dot < cos_fov[c]:
                    out[c, f, i] = outside_bit  # not imaged, so it hides nothing either
                    continue
            out[c, f, i] = 0
            b = 0.5 * a + quarter
            beta[i] = b
            s_m[i] = math.sin(b)
            c_m[i] = math.cos(b)
            s_h[i] = math.sin(0.5 * a)
            c_h[i] = math.cos(0.5 * a)
            ok[i] = True
        for i in range(n_markers):
            if not ok[i]:
                continue
            for j in range(i + 1, n_markers):
                if not ok[j]:
                    continue
                px = pos[f, i, 0] - pos[f, j, 0]
                py = pos[f, i, 1] - pos[f, j, 1]
                pz = pos[f, i, 2] - pos[f, j, 2]
                rs = radius[i] + radius[j]
                if px * px + py * py + pz * pz < rs * rs:
                    continue
                ex = u[i, 0] - u[j, 0]
                ey = u[i, 1] - u[j, 1]
                ez = u[i, 2] - u[j, 2]
                chord2 = ex * ex + ey * ey + ez * ez
                if beta[i] + beta[j] >= _HALF_PI:
                    conflict = True
                else:
                    s = s_m[i] * c_m[j] + c_m[i] * s_m[j]
                    conflict = chord2 < 4.0 * s * s
                if not conflict:
                    continue
                if dist[i] <= dist[j]:
                    near = i
                    far = j
                else:
                    near = j
                    far = i
                hidden = False
                if alpha[near] > alpha[far]:
                    # the far disc lies inside the near one: angle + alpha_far <= alpha_near
                    t = s_h[near] * c_h[far] - c_h[near] * s_h[far]
                    hidden = chord2 <= 4.0 * t * t
                if hidden:
                    out[c, f, far] |= hidden_bit
                elif far_only:
                    out[c, f, far] |= merged_bit
                else:
                    out[c, f, i] |= merged_bit
                    out[c, f, j] |= merged_bit
