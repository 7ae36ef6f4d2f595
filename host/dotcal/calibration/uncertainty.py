"""The model error a calibration should expect, from its own parameter covariance.

`camera.model_difference` measures how far a recovered model is from the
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

from dotcal.camera import CameraLike, as_camera, pixel_grid

#: intrinsic name -> column of the native projection Jacobian (fx fy cx cy skew k1 .. k6);
#: "f" is fx = fy (--fix aspect)
_NAMES = ("fx", "fy", "cx", "cy", "skew", "k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6")
_INDEX = {name: i for i, name in enumerate(_NAMES)}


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
    camera: CameraLike, free_names: Sequence[str], step: int = 32
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(pixels N x 2, d pixel / d free intrinsics 2N x k, d pixel / d ray rotation 2N x 3) at the
    rays the model gives to a grid of pixels (rows u0, v0, u1, v1, ...). Both analytic, from the
    native model: the rotation's through the point Jacobian, since rotating ray r by a small w
    moves it by w x r = -[r]x w."""
    cam = as_camera(camera)
    pixels = pixel_grid(cam.width, cam.height, step)
    rays, valid = cam.rays(pixels)
    pixels, rays = pixels[valid], rays[valid]
    _, d_intrinsics, d_point = cam.project_with_jacobians(rays)
    directions = np.stack([_direction(name) for name in free_names], axis=1)  # 13 x k
    j_theta = (d_intrinsics @ directions).reshape(-1, len(free_names))
    cross = np.zeros((len(rays), 3, 3))
    cross[:, 0, 1], cross[:, 0, 2] = -rays[:, 2], rays[:, 1]
    cross[:, 1, 0], cross[:, 1, 2] = rays[:, 2], -rays[:, 0]
    cross[:, 2, 0], cross[:, 2, 1] = -rays[:, 1], rays[:, 0]
    j_rot = -(d_point @ cross).reshape(-1, 3)
    return pixels, j_theta, j_rot


def _per_pixel(jac: np.ndarray, covariance: np.ndarray) -> np.ndarray:
    """E|error|^2 at each pixel: trace of J_i C J_i^T over the pixel's two rows."""
    spread = np.einsum("ij,jk,ik->i", jac, covariance, jac)
    return spread.reshape(-1, 2).sum(axis=1)


def model_uncertainty(
    camera: CameraLike, free_names: Sequence[str], covariance: Any, step: int = 32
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
