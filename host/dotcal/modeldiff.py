"""How far apart two camera models put the same ray, in pixels.

For a dense grid of pixels, the ray that the reference model assigns to the
pixel (unprojected with iterative undistortion) is projected by the other
model; the distance to the pixel is the model difference there.

`model_difference` reports two variants:

- ``plain``: the rays are compared in the same camera frame. This is the
  figure the acceptance criteria use.
- ``rotation_compensated``: the best-fitting small rotation between the two
  camera frames is removed first, as mrcal does, because a principal-point
  shift of a narrow lens is nearly indistinguishable from a rotation of all
  the views.

Camera dicts use OpenCV's meaning: fx, fy, cx, cy, skew, dist = k1 k2 p1 p2
k3 [k4 k5 k6].
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

Camera = dict[str, Any]


def _coefficients(camera: Camera) -> np.ndarray:
    dist = np.zeros(8)
    given = np.asarray(camera.get("dist", []), dtype=float)
    dist[: given.size] = given
    return dist


def distort(camera: Camera, xy: np.ndarray) -> np.ndarray:
    """Normalised undistorted points (N x 2) -> normalised distorted points."""
    k1, k2, p1, p2, k3, k4, k5, k6 = _coefficients(camera)
    x, y = xy[:, 0], xy[:, 1]
    r2 = x * x + y * y
    radial = (1 + r2 * (k1 + r2 * (k2 + r2 * k3))) / (1 + r2 * (k4 + r2 * (k5 + r2 * k6)))
    xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
    yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
    return np.stack([xd, yd], axis=1)


def project(camera: Camera, points: np.ndarray) -> np.ndarray:
    """Camera-frame points (N x 3) -> pixels (N x 2)."""
    points = np.asarray(points, dtype=float)
    d = distort(camera, points[:, :2] / points[:, 2:3])
    u = camera["fx"] * d[:, 0] + camera.get("skew", 0.0) * d[:, 1] + camera["cx"]
    v = camera["fy"] * d[:, 1] + camera["cy"]
    return np.stack([u, v], axis=1)


def unproject(camera: Camera, pixels: np.ndarray, iterations: int = 30) -> np.ndarray:
    """Pixels (N x 2) -> normalised undistorted points (x, y) of the rays (x, y, 1).

    Newton's method on distort(xy) = distorted, with a central-difference
    Jacobian; converges to ~1e-14 for any model that is invertible there.
    """
    pixels = np.asarray(pixels, dtype=float)
    yd = (pixels[:, 1] - camera["cy"]) / camera["fy"]
    xd = (pixels[:, 0] - camera["cx"] - camera.get("skew", 0.0) * yd) / camera["fx"]
    target = np.stack([xd, yd], axis=1)
    xy = target.copy()
    h = 1e-7
    for _ in range(iterations):
        err = distort(camera, xy) - target
        jx = (distort(camera, xy + [h, 0]) - distort(camera, xy - [h, 0])) / (2 * h)
        jy = (distort(camera, xy + [0, h]) - distort(camera, xy - [0, h])) / (2 * h)
        det = jx[:, 0] * jy[:, 1] - jy[:, 0] * jx[:, 1]
        step_x = (jy[:, 1] * err[:, 0] - jy[:, 0] * err[:, 1]) / det
        step_y = (-jx[:, 1] * err[:, 0] + jx[:, 0] * err[:, 1]) / det
        xy = xy - np.stack([step_x, step_y], axis=1)
        if np.nanmax(np.abs(err)) < 1e-15:
            break
    return xy


@dataclass
class ModelDifference:
    rms_px: float
    max_px: float
    rms_rotation_compensated_px: float
    max_rotation_compensated_px: float
    rotation_deg: float  # size of the removed rotation
    samples: int  # pixels compared (those where the reference model is invertible)

    def as_dict(self) -> dict[str, float]:
        return {
            "rms_px": self.rms_px,
            "max_px": self.max_px,
            "rms_rotation_compensated_px": self.rms_rotation_compensated_px,
            "max_rotation_compensated_px": self.max_rotation_compensated_px,
            "rotation_deg": self.rotation_deg,
            "samples": self.samples,
        }


def _rotation(w: np.ndarray) -> np.ndarray:
    angle = float(np.linalg.norm(w))
    if angle == 0.0:
        return np.eye(3)
    k = w / angle
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * kx + (1 - np.cos(angle)) * kx @ kx


def pixel_grid(width: int, height: int, step: int = 16) -> np.ndarray:
    """Pixels covering the whole image, corners included."""
    us = np.unique(np.append(np.arange(0, width, step, dtype=float), width - 1))
    vs = np.unique(np.append(np.arange(0, height, step, dtype=float), height - 1))
    uu, vv = np.meshgrid(us, vs)
    return np.stack([uu.ravel(), vv.ravel()], axis=1)


def model_difference(reference: Camera, estimate: Camera, step: int = 16) -> ModelDifference:
    """Distance between where the two models put the same ray, over the reference's image."""
    pixels = pixel_grid(int(reference["width"]), int(reference["height"]), step)
    xy = unproject(reference, pixels)
    rays = np.concatenate([xy, np.ones((len(xy), 1))], axis=1)
    ok = np.isfinite(rays).all(axis=1)
    pixels, rays = pixels[ok], rays[ok]
    # Keep the pixels whose ray the reference model maps back onto them: where
    # its distortion folds over (beyond its valid field), no ray is defined.
    roundtrip = np.linalg.norm(project(reference, rays) - pixels, axis=1)
    pixels, rays = pixels[roundtrip < 1e-6], rays[roundtrip < 1e-6]
    if len(pixels) == 0:
        raise ValueError("the reference model maps no pixel of its image back onto itself")
    plain = np.linalg.norm(project(estimate, rays) - pixels, axis=1)

    # Gauss-Newton over a rotation of the rays (numeric Jacobian; 3 unknowns).
    w = np.zeros(3)
    for _ in range(10):
        base = (project(estimate, rays @ _rotation(w).T) - pixels).ravel()
        jac = np.empty((base.size, 3))
        for i in range(3):
            dw = np.zeros(3)
            dw[i] = 1e-7
            jac[:, i] = ((project(estimate, rays @ _rotation(w + dw).T) - pixels).ravel() - base) / 1e-7
        step_w = np.linalg.lstsq(jac, -base, rcond=None)[0]
        w = w + step_w
        if np.linalg.norm(step_w) < 1e-13:
            break
    compensated = np.linalg.norm(project(estimate, rays @ _rotation(w).T) - pixels, axis=1)
    return ModelDifference(
        rms_px=float(np.sqrt(np.mean(plain**2))),
        max_px=float(plain.max()),
        rms_rotation_compensated_px=float(np.sqrt(np.mean(compensated**2))),
        max_rotation_compensated_px=float(compensated.max()),
        rotation_deg=float(np.degrees(np.linalg.norm(w))),
        samples=int(len(pixels)),
    )
