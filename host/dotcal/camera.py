"""The host's camera: one typed model, computed by the solver's own C++ code.

`Camera` is OpenCV's pinhole model with its distortion (fx, fy, cx, cy, skew,
dist = k1 k2 p1 p2 k3 [k4 k5 k6]) over an image of width x height pixels. Its
methods call the native module (`dotcal._native`, host/native/bind_camera.cpp),
which runs the same model the calibration solver fits, so the tables flashed into
a camera, the drift check, the exports and the uncertainty all use the model that
was calibrated, with its analytic Jacobians.

Validation has one rule, the native module's (host/native/convert.cpp): a missing
or ill-typed field is a ValueError that names it, whether the camera comes from a
dict (`Camera.from_dict`) or is built directly.

Poses are board -> camera: p_cam = R p_board + t (mm), the board's origin at dot
(row 0, col 0), X along a row.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property
from typing import Any, NamedTuple

import numpy as np

from dotcal import _native

MODELS = ("opencv5", "rational8")

#: The camera's numbers before dist, in the order of its dict shape.
_SCALARS = ("width", "height", "fx", "fy", "cx", "cy", "skew")


class BoardPose(NamedTuple):
    """A view's board pose and how well the model explains the view."""

    rotation: np.ndarray  # 3 x 3, board -> camera
    translation: np.ndarray  # mm
    rvec: np.ndarray  # Rodrigues vector of rotation
    residuals: np.ndarray  # N x 2 px: corrected centre minus projected centre
    offsets: np.ndarray  # N x 2 px: predicted contour centre minus projected centre
    board_mm: np.ndarray  # N x 2: each corrected centre's ray met with the board plane
    rms_px: float
    iterations: int
    bias_rounds: int


@dataclass(frozen=True)
class Camera:
    """Pinhole camera with OpenCV's distortion.

    `dist` holds 0, 4, 5 or 8 coefficients in OpenCV's order (missing ones are 0);
    `model` is "opencv5" (up to 5 coefficients) or "rational8" (8), derived from
    `dist` when not given.
    """

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    skew: float = 0.0
    dist: tuple[float, ...] = ()
    model: str = ""

    def __post_init__(self) -> None:
        raw: dict[str, Any] = {k: getattr(self, k) for k in _SCALARS}
        raw["dist"] = list(self.dist) if isinstance(self.dist, tuple | list | np.ndarray) else self.dist
        if self.model:
            raw["model"] = self.model
        checked = _native.camera_check(raw)
        for key, value in checked.items():
            object.__setattr__(self, key, tuple(value) if key == "dist" else value)

    # -- construction and the dict shape ------------------------------------------------------

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Camera:
        """A camera from a dict of today's shape (extra keys such as fps are ignored)."""
        if not isinstance(d, Mapping):
            raise ValueError(f"camera: expected a dict, got {type(d).__name__}")
        checked = _native.camera_check(dict(d))
        checked["dist"] = tuple(checked["dist"])
        return cls(**checked)

    @classmethod
    def coerce(cls, camera: Camera | Mapping[str, Any]) -> Camera:
        """The camera itself, or one built from a dict."""
        return camera if isinstance(camera, Camera) else cls.from_dict(camera)

    def as_dict(self) -> dict[str, Any]:
        """model, width, height, fx, fy, cx, cy, skew, dist (a list): the result files' camera."""
        return {"model": self.model} | {k: getattr(self, k) for k in _SCALARS} | {"dist": list(self.dist)}

    def to_dict(self) -> dict[str, Any]:
        """as_dict without "model" (the simulator's older shape: callers that swap in
        another dist get the model that dist implies)."""
        d = self.as_dict()
        del d["model"]
        return d

    @cached_property
    def _native_dict(self) -> dict[str, Any]:
        # built once per camera: every native call converts it again, cheaply
        return self.as_dict()

    def matrix(self) -> np.ndarray:
        """The 3x3 intrinsic matrix K (skew at [0, 1], OpenCV's layout)."""
        return np.array([[self.fx, self.skew, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    def dist_array(self) -> np.ndarray:
        return np.array(self.dist, dtype=float)

    def coefficients(self) -> np.ndarray:
        """All eight coefficients k1 k2 p1 p2 k3 k4 k5 k6, zeros where not given."""
        out = np.zeros(8)
        out[: len(self.dist)] = self.dist
        return out

    def without_distortion(self) -> Camera:
        """The pinhole camera with the same K: maps normalised distorted points to pixels."""
        return dataclasses.replace(self, dist=(), model="opencv5")

    # -- the model ----------------------------------------------------------------------------

    def project(self, points: Any) -> np.ndarray:
        """Camera-frame points (N x 3, mm) -> pixels (N x 2); NaN for points not in front."""
        return _native.camera_project(self._native_dict, _rows(points, 3, "points"))

    def project_with_jacobians(self, points: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(pixels N x 2, d pixel / d intrinsics N x 2 x 13, d pixel / d point N x 2 x 3).

        The intrinsic columns are fx fy cx cy skew k1 k2 p1 p2 k3 k4 k5 k6 (OpenCV's order);
        analytic, from the solver's model."""
        return _native.camera_project(self._native_dict, _rows(points, 3, "points"), jacobians=True)

    def unproject(self, pixels: Any) -> tuple[np.ndarray, np.ndarray]:
        """Pixels (N x 2) -> (normalised undistorted points (x, y) of the rays (x, y, 1), N x 2;
        valid, N bools). A point is valid when the inversion of the distortion converged on the
        unfolded side of the distortion; invalid points are NaN."""
        return _native.camera_unproject(self._native_dict, _rows(pixels, 2, "pixels"))

    def rays(self, pixels: Any) -> tuple[np.ndarray, np.ndarray]:
        """Pixels (N x 2) -> (rays (x, y, 1), N x 3; valid, N bools), as unproject."""
        xy, valid = self.unproject(pixels)
        return np.column_stack([xy, np.ones(len(xy))]), valid

    def distort(self, xy: Any) -> np.ndarray:
        """Normalised undistorted points (N x 2) -> normalised distorted points (N x 2)."""
        return _native.camera_distort(self._native_dict, _rows(xy, 2, "xy"))

    def board_pose(self, target: str, dots: Mapping[str, Any], *, bias_correction: bool = True) -> BoardPose:
        """The pose of the board `target` from one view's dots (row, col, u, v; major, minor
        optional): normalised DLT on the undistorted centres, Levenberg-Marquardt on the
        reprojection error in px, and the circle-centre correction (the detected contour
        centre of a tilted dot is not the image of its centre). ValueError for too few or
        collinear dots, or dots outside the model's valid field."""
        view = {k: np.asarray(dots[k], dtype=float) for k in ("row", "col", "u", "v") if k in dots}
        for k in ("major", "minor"):
            if dots.get(k) is not None:
                view[k] = np.asarray(dots[k], dtype=float)
        r = _native.board_pose(self._native_dict, target, view, bias_correction=bias_correction)
        return BoardPose(**{k: r[k] for k in BoardPose._fields})

    def difference(self, other: Camera, step: int = 16, per_pixel: bool = False) -> dict[str, Any]:
        """How far `other` puts this camera's rays, over this camera's image (see model_difference
        below); per_pixel adds the grid (pixels) and each pixel's plain_px and
        rotation_compensated_px, for a map."""
        return _native.model_difference(
            self._native_dict, Camera.coerce(other)._native_dict, step, per_pixel=per_pixel
        )


def _rows(values: Any, cols: int, name: str) -> np.ndarray:
    a = np.asarray(values, dtype=float)
    if a.ndim == 1 and a.size == cols:
        a = a.reshape(1, cols)
    if a.ndim != 2 or a.shape[1] != cols:
        raise ValueError(f"{name}: expected an N x {cols} array, got shape {a.shape}")
    return a


# ---- how far apart two models put the same ray (mrcal's projection difference) ----
#
# For a dense grid of pixels, the ray that the reference model assigns to the
# pixel is projected by the other model; the distance to the pixel is the model
# difference there. `model_difference` reports it plain (the rays compared in
# the same camera frame) and rotation-compensated (the best small rotation of
# the camera frame removed first, since a principal-point shift of a narrow lens
# is nearly a rotation of all the views, which every pose absorbs). Both come
# from the native model (host/native/solver/model_difference.cpp). For this
# metric a dict's dist may also give the radial terms alone (k1, or k1 k2).

CameraLike = Camera | Mapping[str, Any]


def as_camera(camera: CameraLike) -> Camera:
    """A Camera from a Camera or a dict (with the radial-only shorthand of this module)."""
    if isinstance(camera, Camera):
        return camera
    dist = camera.get("dist")
    if dist is not None and len(dist) in (1, 2):
        camera = {**camera, "dist": [*dist, *([0.0] * (5 - len(dist)))]}
    return Camera.from_dict(camera)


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
