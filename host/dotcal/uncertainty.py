"""The model error a calibration should expect, from its own parameter covariance.

`modeldiff.model_difference` measures how far a recovered model is from the
true one when the truth is known (renders). With real images it is not, but
the solver's covariance of the intrinsics (sigma^2 (J^T J)^-1 over the free
parameters) says how far the model is likely to be from the one the same rig
would give without noise. Propagated to the projection of rays over the
image, it gives the same two figures as `model_difference`:

- plain: the error of the projection of a fixed camera-frame ray;
- rotation-compensated: what is left after removing the best-fitting small
  rotation of all rays (the part of a principal-point error that looks like
  a rotation of the camera is taken out), as mrcal does.

Both are to first order: the projection is linearised in the intrinsics and in
the rotation. ``rms`` is sqrt(E[mean over the image of |error|^2]); ``max`` is
the largest per-pixel sqrt(E[|error|^2]) (the worst pixel's RMS over noise
draws, not the expected worst pixel of one draw, which is larger).
The figures are only as good as the noise model behind the covariance: the
residuals are taken as independent with one sigma (or the per-dot sigmas the
solver was given).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from dotcal.modeldiff import Camera, _rotation, pixel_grid, project, unproject

#: intrinsic name -> index into (fx, fy, cx, cy, skew, k1 .. k6); "f" is fx = fy (--fix aspect)
_NAMES = ("fx", "fy", "cx", "cy", "skew", "k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6")
_INDEX = {name: i for i, name in enumerate(_NAMES)}


def _vector(camera: Camera) -> np.ndarray:
    v = np.zeros(13)
    v[:5] = [camera["fx"], camera["fy"], camera["cx"], camera["cy"], camera.get("skew", 0.0)]
    dist = np.asarray(camera.get("dist", []), dtype=float)
    v[5 : 5 + dist.size] = dist
    return v


def _camera(camera: Camera, v: np.ndarray) -> Camera:
    out = dict(camera)
    out.update(fx=v[0], fy=v[1], cx=v[2], cy=v[3], skew=v[4])
    out["dist"] = list(v[5:13])
    return out


def _direction(name: str) -> np.ndarray:
    d = np.zeros(13)
    if name == "f":
        d[[0, 1]] = 1.0
    elif name in _INDEX:
        d[_INDEX[name]] = 1.0
    else:
        raise ValueError(f"unknown free parameter {name!r}")
    return d


def projection_jacobians(
    camera: Camera, free_names: Sequence[str], step: int = 32
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(pixels N x 2, d pixel / d free intrinsics 2N x k, d pixel / d ray rotation 2N x 3) at the
    rays the model gives to a grid of pixels. Central differences: the projection is smooth and the
    steps are small next to each parameter's scale."""
    pixels = pixel_grid(int(camera["width"]), int(camera["height"]), step)
    xy = unproject(camera, pixels)
    rays = np.concatenate([xy, np.ones((len(xy), 1))], axis=1)
    ok = np.isfinite(rays).all(axis=1)
    ok[ok] &= np.linalg.norm(project(camera, rays[ok]) - pixels[ok], axis=1) < 1e-6
    pixels, rays = pixels[ok], rays[ok]
    base = _vector(camera)
    # fx.. are hundreds of px, the distortion coefficients order one: one relative step each
    scale = np.where(np.arange(13) < 4, np.maximum(np.abs(base), 1.0), 1.0)
    j_theta = np.empty((2 * len(rays), len(free_names)))
    for j, name in enumerate(free_names):
        d = _direction(name)
        h = 1e-6 * float(d @ scale) / max(1.0, float(d.sum()))
        plus = project(_camera(camera, base + h * d), rays)
        minus = project(_camera(camera, base - h * d), rays)
        j_theta[:, j] = ((plus - minus) / (2 * h)).ravel()
    j_rot = np.empty((2 * len(rays), 3))
    for i in range(3):
        w = np.zeros(3)
        w[i] = 1e-6
        plus = project(camera, rays @ _rotation(w).T)
        minus = project(camera, rays @ _rotation(-w).T)
        j_rot[:, i] = ((plus - minus) / 2e-6).ravel()
    return pixels, j_theta, j_rot


def _per_pixel(jac: np.ndarray, covariance: np.ndarray) -> np.ndarray:
    """E|error|^2 at each pixel: trace of J_i C J_i^T over the pixel's two rows."""
    spread = np.einsum("ij,jk,ik->i", jac, covariance, jac)
    return spread.reshape(-1, 2).sum(axis=1)


def model_uncertainty(
    camera: Camera, free_names: Sequence[str], covariance: Any, step: int = 32
) -> dict[str, float]:
    """Expected model error over the image, px: rms / max plain and rotation-compensated."""
    cov = np.asarray(covariance, dtype=float)
    if cov.shape != (len(free_names), len(free_names)) or not np.all(np.isfinite(cov)):
        nan = float("nan")
        return {"rms": nan, "max": nan, "rms_rotation_compensated": nan, "max_rotation_compensated": nan}
    _, j_theta, j_rot = projection_jacobians(camera, free_names, step)
    plain = _per_pixel(j_theta, cov)
    # The best rotation w = -(Jw^T Jw)^-1 Jw^T J dtheta removes the rotation-like part of the error.
    q, _ = np.linalg.qr(j_rot)
    compensated = _per_pixel(j_theta - q @ (q.T @ j_theta), cov)
    return {
        "rms": float(np.sqrt(plain.mean())),
        "max": float(np.sqrt(plain.max())),
        "rms_rotation_compensated": float(np.sqrt(compensated.mean())),
        "max_rotation_compensated": float(np.sqrt(compensated.max())),
    }
