"""A twin of the predicted trajectory jumps that does not trust the formula: it simulates.

Cameras sit at the layout's positions; each camera's ray to a marker is turned by a small
random rotation (a rotation vector with independent normal components of standard
deviation ``sigma`` [rad]: a ray error of ``sigma`` on each image axis), either drawn once
per camera and held over the whole trial (a camera whose calibration is off) or drawn
afresh for every frame.  Each marker-frame is reconstructed from the noisy rays of
exactly the cameras that see it, as the point minimising the summed squared
perpendicular distances to those rays, each divided by ``sigma_i d_i``: written here as
two residual rows per ray (the offsets along two unit vectors perpendicular to the noisy
ray) and solved as an ordinary least-squares problem of those rows, not from the
production code's projection matrices and covariances.  The jump at a change of the camera set is then measured:

- held errors: the change in the reconstruction's error from the frame before to the
  frame of the change, ``(X^_t - X_t) - (X^_{t-1} - X_{t-1})`` (the marker's motion taken
  out), each frame with its own geometry;
- errors per frame: the two sets' reconstructions from the same frame's rays,
  ``X^_{S_t}(t) - X^_{S_{t-1}}(t)`` (from one frame to the next, the errors of the
  cameras that stay would be new too, and that noise is not the change's).

Only numpy and the visibility's seen arrays are used, nothing of camplace's jumps.
"""

from __future__ import annotations

import numpy as np


def rotate(u: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """Unit vectors ``u`` (..., 3) turned by rotation vectors ``omega`` (..., 3)
    (Rodrigues' formula)."""
    theta = np.linalg.norm(omega, axis=-1, keepdims=True)
    k = np.divide(omega, theta, out=np.zeros_like(omega), where=theta > 0)
    cos, sin = np.cos(theta), np.sin(theta)
    return u * cos + np.cross(k, u) * sin + k * np.sum(k * u, axis=-1, keepdims=True) * (1 - cos)


def reconstruct(cams: np.ndarray, x: np.ndarray, omega: np.ndarray, sigma: np.ndarray, use: np.ndarray) -> np.ndarray:
    """Least-squares points (N, 3) of the noisy rays from ``cams`` (C, 3) towards the
    true points ``x`` (N, 3), turned by ``omega`` (N, C, 3), of the cameras ``use``
    (N, C) bool; NaN rows where fewer than two cameras are used."""
    v = x[:, None, :] - cams[None]
    d = np.linalg.norm(v, axis=-1)
    u = rotate(v / d[..., None], omega)
    # two unit vectors perpendicular to each noisy ray
    helper = np.where(np.abs(u[..., :1]) < 0.9, np.array([1.0, 0, 0]), np.array([0, 1.0, 0]))
    e1 = np.cross(u, helper)
    e1 /= np.linalg.norm(e1, axis=-1, keepdims=True)
    e2 = np.cross(u, e1)
    scale = np.where(use, 1.0 / (sigma[None] * d), 0.0)  # rows of unused cameras are zero
    rows = np.concatenate([e1 * scale[..., None], e2 * scale[..., None]], axis=1)  # (N, 2C, 3)
    rhs = np.concatenate([np.sum(e1 * cams[None], -1) * scale, np.sum(e2 * cams[None], -1) * scale], axis=1)
    out = np.full(x.shape, np.nan)
    ok = use.sum(axis=1) >= 2
    # the ordinary least-squares solution of rows @ y = rhs, batched
    jt = np.swapaxes(rows[ok], 1, 2)
    out[ok] = np.linalg.solve(jt @ rows[ok], (jt @ rhs[ok][..., None]))[..., 0]
    return out


def simulated_jumps(cams, sigma, x_before, x_after, use_before, use_after, *, held: bool, draws: int, rng) -> np.ndarray:
    """(draws, T) squared jumps [m^2] at T changes of camera set (``use_before`` (T, C)
    in the frame before, ``use_after`` in the frame of the change; ``x_before`` and
    ``x_after`` (T, 3) the true positions then) over ``draws`` simulated trials."""
    cams = np.asarray(cams, dtype=float)
    sigma = np.asarray(sigma, dtype=float)
    t, c = use_after.shape
    out = np.empty((draws, t))
    for r in range(draws):
        if held:  # one error per camera for the whole trial
            omega = np.broadcast_to(rng.normal(size=(1, c, 3)) * sigma[None, :, None], (t, c, 3))
            jump = (reconstruct(cams, x_after, omega, sigma, use_after) - x_after) - (
                reconstruct(cams, x_before, omega, sigma, use_before) - x_before
            )
        else:  # fresh errors in the frame of the change; both sets from its rays
            omega = rng.normal(size=(t, c, 3)) * sigma[None, :, None]
            jump = reconstruct(cams, x_after, omega, sigma, use_after) - reconstruct(cams, x_after, omega, sigma, use_before)
        out[r] = np.sum(jump**2, axis=1)
    return out
