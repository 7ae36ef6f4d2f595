"""What the host flashes into a camera: the calibration record with, for
measure mode, the work-plane pose and the undistortion table
(dotcal.device.flash writes it and reads it back).

The camera does no floating point: the host derives the fixed-point
undistortion table from the float model (offsets from each distorted node
to the ideal pinhole pixel, interpolated bilinearly by the camera) and the
plane pose from a reference view of the board lying on the work plane.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from dotcal.camera import Camera
from dotcal.device import protocol
from dotcal.errors import CalibrationError

TABLE_MAX_NODES = 16384
Pose = tuple[np.ndarray, np.ndarray]  # R (plane -> camera), t (mm)


def table_step(width: int, height: int) -> int:
    """Finest power-of-two node spacing whose table fits the record."""
    step = 4
    while (math.ceil((width - 1) / step) + 1) * (math.ceil((height - 1) / step) + 1) > TABLE_MAX_NODES:
        step *= 2
    return step


def undistortion_table(camera: Camera | Mapping[str, Any], step: int | None = None) -> dict[str, Any]:
    """Offsets from each node of a grid over the image (distorted pixels) to the pixel the
    pinhole camera with the same K gives its ray: what the camera adds to a detected centre."""
    cam = Camera.coerce(camera)
    w, h = cam.width, cam.height
    step = step or table_step(w, h)
    nx, ny = math.ceil((w - 1) / step) + 1, math.ceil((h - 1) / step) + 1
    jj, ii = np.mgrid[0:ny, 0:nx]
    nodes = np.stack([ii.ravel() * step, jj.ravel() * step], axis=1).astype(float)
    rays, valid = cam.rays(nodes)
    if not valid.all():
        bad = nodes[int(np.argmin(valid))]
        raise CalibrationError(
            f"the distortion model cannot be inverted over the whole image (pixel {bad[0]:.0f}, {bad[1]:.0f})"
        )
    ideal = cam.without_distortion().project(rays)
    offsets = [(float(a), float(b)) for a, b in ideal - nodes]
    return {"step_px": step, "nodes_x": nx, "nodes_y": ny, "offsets": offsets}


def plane_pose(camera: Camera | Mapping[str, Any], target: str, dots: Mapping[str, np.ndarray]) -> Pose:
    """Board-plane pose (R plane -> camera, t mm) from one view's dot centres.

    The native pose solver (Camera.board_pose): a normalised DLT on the undistorted
    centres starts Levenberg-Marquardt on the reprojection error; then each detected
    (contour) centre is corrected by the perspective shift the current pose predicts
    between a dot's contour centre and its true centre, and the pose refined again."""
    pose = Camera.coerce(camera).board_pose(target, dots)
    return pose.rotation, pose.translation


def _pose_dict(pose: Pose) -> dict[str, list[float]]:
    return {"rotation": [float(v) for v in pose[0].ravel()], "translation_mm": [float(v) for v in pose[1]]}


def calibration_record(
    camera: Camera | Mapping[str, Any],
    serial: str,
    sequence: int,
    pose: Pose | None = None,
    table: bool = True,
) -> bytes:
    cam = Camera.coerce(camera)
    # the record stores all 5 (or 8) coefficients; the 4-coefficient form has k3 = 0
    dist = [float(k) for k in (cam.coefficients()[:5] if cam.model == "opencv5" else cam.dist)]
    return protocol.encode_calib(
        {
            "sequence": sequence,
            "serial": serial,
            "width": cam.width,
            "height": cam.height,
            "model": cam.model,
            "fx": cam.fx,
            "fy": cam.fy,
            "cx": cam.cx,
            "cy": cam.cy,
            "skew": cam.skew,
            "dist": dist,
            "pose": None if pose is None else _pose_dict(pose),
            "table": undistortion_table(cam) if table else None,
        }
    )
