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

Both are computed by the native model (host/native/solver/model_difference.cpp:
the product's camera model, the rotation fitted by Gauss-Newton on its analytic
Jacobian). Cameras are `dotcal.camera.Camera` or dicts of its shape (OpenCV's
meaning: fx, fy, cx, cy, skew, dist = k1 k2 p1 p2 k3 [k4 k5 k6]); for this metric
a dict's dist may also give the radial terms alone (k1, or k1 k2), the rest 0.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from dotcal.camera import Camera

CameraLike = Camera | Mapping[str, Any]


def as_camera(camera: CameraLike) -> Camera:
    """A Camera from a Camera or a dict (with the radial-only shorthand of this module)."""
    if isinstance(camera, Camera):
        return camera
    dist = camera.get("dist")
    if dist is not None and len(dist) in (1, 2):
        camera = {**camera, "dist": [*dist, *([0.0] * (5 - len(dist)))]}
    return Camera.from_dict(camera)


def distort(camera: CameraLike, xy: np.ndarray) -> np.ndarray:
    """Normalised undistorted points (N x 2) -> normalised distorted points."""
    return as_camera(camera).distort(xy)


def project(camera: CameraLike, points: np.ndarray) -> np.ndarray:
    """Camera-frame points (N x 3) -> pixels (N x 2)."""
    return as_camera(camera).project(points)


def unproject(camera: CameraLike, pixels: np.ndarray) -> np.ndarray:
    """Pixels (N x 2) -> normalised undistorted points (x, y) of the rays (x, y, 1);
    NaN where the model cannot be inverted (Camera.unproject also says where)."""
    return as_camera(camera).unproject(pixels)[0]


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


def pixel_grid(width: int, height: int, step: int = 16) -> np.ndarray:
    """Pixels covering the whole image, corners included (the grid model_difference compares on)."""
    us = np.unique(np.append(np.arange(0, width, step, dtype=float), width - 1))
    vs = np.unique(np.append(np.arange(0, height, step, dtype=float), height - 1))
    uu, vv = np.meshgrid(us, vs)
    return np.stack([uu.ravel(), vv.ravel()], axis=1)


def model_difference(reference: CameraLike, estimate: CameraLike, step: int = 16) -> ModelDifference:
    """Distance between where the two models put the same ray, over the reference's image."""
    d = as_camera(reference).difference(as_camera(estimate), step)
    return ModelDifference(
        rms_px=float(d["rms_px"]),
        max_px=float(d["max_px"]),
        rms_rotation_compensated_px=float(d["rms_rotation_compensated_px"]),
        max_rotation_compensated_px=float(d["max_rotation_compensated_px"]),
        rotation_deg=float(d["rotation_deg"]),
        samples=int(d["samples"]),
    )
