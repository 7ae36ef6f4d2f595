"""Exports of a calibration result to the formats other tools read.

- `opencv`: OpenCV FileStorage YAML (camera_matrix, distortion_coefficients,
  image_width, image_height), for cv2.FileStorage / cv::FileStorage;
- `ros`: a ROS camera_info YAML as camera_calibration_parsers reads it; its
  projection matrix is the rectified camera in which every pixel has a source
  pixel (as ROS camera_calibration writes for a single camera);
- `mrcal`: a mrcal `.cameramodel` (a Python dict literal, LENSMODEL_OPENCV5/8);
- `json`: the camera alone (no per-dot data), in dotcal's own field names.

Every writer prints floats with repr(), the shortest text that reads back to
the same double, so an export loses nothing.

The YAML is written by hand, not by a YAML library: FileStorage needs its
`%YAML:1.0` header and `!!opencv-matrix` tags, and the product then needs no
YAML dependency at all.
"""

from __future__ import annotations

import json
import re
from collections.abc import Sequence
from typing import Any

import numpy as np

from dotcal.camera import Camera
from dotcal.errors import DotcalError

FORMATS = ("opencv", "ros", "mrcal", "json")

_ROS_MODELS = {"opencv5": "plumb_bob", "rational8": "rational_polynomial"}
_MRCAL_MODELS = {"opencv5": "LENSMODEL_OPENCV5", "rational8": "LENSMODEL_OPENCV8"}


class ExportError(DotcalError, ValueError):
    """The result cannot be written in the chosen format."""


def _f(x: float) -> str:
    return repr(float(x))


def _list(values: Sequence[float]) -> str:
    return "[" + ", ".join(_f(v) for v in values) + "]"


def camera_matrix(cam: dict[str, Any]) -> list[float]:
    """K row-major, OpenCV's layout (skew at [0][1])."""
    return [cam["fx"], cam.get("skew", 0.0), cam["cx"], 0.0, cam["fy"], cam["cy"], 0.0, 0.0, 1.0]


def camera_name(result: dict[str, Any], name: str | None = None) -> str:
    """A ROS-valid camera name (letters, digits, underscores): the given one, the serial, or 'dotcal'."""
    raw = name or result.get("serial") or "dotcal"
    clean = re.sub(r"[^A-Za-z0-9_]", "_", str(raw))
    if not clean[0].isalpha():
        clean = "camera_" + clean
    return clean


def to_opencv(result: dict[str, Any]) -> str:
    cam = result["camera"]

    def matrix(name: str, rows: int, cols: int, data: Sequence[float]) -> str:
        return (
            f"{name}: !!opencv-matrix\n   rows: {rows}\n   cols: {cols}\n   dt: d\n   data: {_list(data)}\n"
        )

    lines = [
        "%YAML:1.0",
        "---",
        f"# dotcal calibration, model {cam['model']}; distortion order k1 k2 p1 p2 k3"
        + (" k4 k5 k6" if len(cam["dist"]) == 8 else ""),
        f"image_width: {int(cam['width'])}",
        f"image_height: {int(cam['height'])}",
    ]
    text = "\n".join(lines) + "\n"
    text += matrix("camera_matrix", 3, 3, camera_matrix(cam))
    text += matrix("distortion_coefficients", 1, len(cam["dist"]), cam["dist"])
    if isinstance(result.get("rms_px"), int | float):
        text += f"avg_reprojection_error: {_f(result['rms_px'])}\n"
    return text


def rectified_camera_matrix(cam: dict[str, Any], samples_per_side: int = 64) -> list[float]:
    """The 3x3 camera matrix (row-major) of the undistorted image that shows
    no invalid pixels: the largest axis-aligned rectangle inside the image
    border's undistorted outline, scaled to the image size (OpenCV's
    getOptimalNewCameraMatrix with alpha 0, from a denser border sampling)."""
    w, h = int(cam["width"]), int(cam["height"])
    t = np.linspace(0.0, 1.0, samples_per_side)
    sides = [
        np.stack([np.zeros_like(t), t * (h - 1)], axis=1),  # left
        np.stack([np.full_like(t, w - 1.0), t * (h - 1)], axis=1),  # right
        np.stack([t * (w - 1), np.zeros_like(t)], axis=1),  # top
        np.stack([t * (w - 1), np.full_like(t, h - 1.0)], axis=1),  # bottom
    ]
    left, right, top, bottom = (_border_rays(cam, px) for px in sides)
    x0, x1 = float(np.max(left[:, 0])), float(np.min(right[:, 0]))
    y0, y1 = float(np.max(top[:, 1])), float(np.min(bottom[:, 1]))
    if not (x1 > x0 and y1 > y0):
        raise ExportError("the distortion folds the image border over: no rectified camera exists")
    fx, fy = (w - 1) / (x1 - x0), (h - 1) / (y1 - y0)
    return [fx, 0.0, -fx * x0, 0.0, fy, -fy * y0, 0.0, 0.0, 1.0]


def _border_rays(cam: dict[str, Any], pixels: np.ndarray) -> np.ndarray:
    """The undistorted rays (x, y) of image border pixels, checked: each must come from an
    inversion of the distortion that converged on its unfolded side (Camera.unproject)."""
    xy, valid = Camera.from_dict(cam).unproject(pixels)
    if not valid.all():
        bad = pixels[int(np.argmin(valid))]
        raise ExportError(
            f"the distortion cannot be undone at the image border (pixel {bad[0]:.0f}, {bad[1]:.0f}):"
            " it folds there, or is too strong to invert; no rectified camera for the ROS export"
        )
    return xy


def to_ros(result: dict[str, Any], name: str | None = None) -> str:
    """camera_info YAML. A single camera: R = I, and P = [K' | 0] with K' the
    rectified camera (rectified_camera_matrix), which image_proc's rectify
    uses for its output image."""
    cam = result["camera"]
    k = camera_matrix(cam)
    r = rectified_camera_matrix(cam)
    p = [r[0], r[1], r[2], 0.0, r[3], r[4], r[5], 0.0, 0.0, 0.0, 1.0, 0.0]

    def block(key: str, rows: int, cols: int, data: Sequence[float]) -> str:
        return f"{key}:\n  rows: {rows}\n  cols: {cols}\n  data: {_list(data)}\n"

    text = f"image_width: {int(cam['width'])}\nimage_height: {int(cam['height'])}\n"
    text += f'camera_name: "{camera_name(result, name)}"\n'
    text += block("camera_matrix", 3, 3, k)
    text += f"distortion_model: {_ROS_MODELS[cam['model']]}\n"
    text += block("distortion_coefficients", 1, len(cam["dist"]), cam["dist"])
    text += block("rectification_matrix", 3, 3, [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0])
    text += block("projection_matrix", 3, 4, p)
    return text


def to_mrcal(result: dict[str, Any]) -> str:
    """A .cameramodel: mrcal reads it with ast.literal_eval, so comments are allowed and kept."""
    cam = result["camera"]
    skew = float(cam.get("skew", 0.0))
    if skew != 0.0:
        raise ExportError(
            f"mrcal's {_MRCAL_MODELS[cam['model']]} has no skew term but this result has skew {skew!r} px; "
            "calibrate with --fix skew (the default) to export to mrcal"
        )
    intrinsics = [cam["fx"], cam["fy"], cam["cx"], cam["cy"], *cam["dist"]]
    return (
        "# mrcal camera model written by dotcal\n"
        "{\n"
        f"    'lensmodel': '{_MRCAL_MODELS[cam['model']]}',\n"
        "    # intrinsics are fx, fy, cx, cy, then the distortion in OpenCV's order\n"
        f"    'intrinsics': {_list(intrinsics)},\n"
        "    # extrinsics are rt_fromref; a single camera is its own reference\n"
        "    'extrinsics': [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],\n"
        f"    'imagersize': [{int(cam['width'])}, {int(cam['height'])}],\n"
        "}\n"
    )


def to_json(result: dict[str, Any]) -> str:
    cam = result["camera"]
    out: dict[str, Any] = {
        "format": "dotcal-camera",
        "version": 1,
        "camera": {k: cam[k] for k in ("model", "width", "height", "fx", "fy", "cx", "cy") if k in cam}
        | {"skew": cam.get("skew", 0.0), "dist": list(cam["dist"])},
        "camera_matrix": [camera_matrix(cam)[i : i + 3] for i in (0, 3, 6)],
    }
    if "std" in result:
        out["std"] = result["std"]
    for key in ("rms_px", "rms_raw_px", "serial", "firmware", "target"):
        if key in result:
            out[key] = result[key]
    return json.dumps(out, indent=2) + "\n"


def export_text(result: dict[str, Any], fmt: str, name: str | None = None) -> str:
    """The result (already validated) as text in one of FORMATS."""
    if fmt == "opencv":
        return to_opencv(result)
    if fmt == "ros":
        return to_ros(result, name)
    if fmt == "mrcal":
        return to_mrcal(result)
    if fmt == "json":
        return to_json(result)
    raise ExportError(f"unknown format {fmt!r} (choose from {', '.join(FORMATS)})")
