"""What the host flashes into a camera: the calibration record with, for
measure mode, the work-plane pose and the undistortion table, and the
read-back check after WRITE_CALIB.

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

from dotcal import _native, protocol, station_key
from dotcal.geometry import rotation_matrix, rotation_vector
from dotcal.link import LinkError, Session

TABLE_MAX_NODES = 16384
Pose = tuple[np.ndarray, np.ndarray]  # R (plane -> camera), t (mm)


def table_step(width: int, height: int) -> int:
    """Finest power-of-two node spacing whose table fits the record."""
    step = 4
    while (math.ceil((width - 1) / step) + 1) * (math.ceil((height - 1) / step) + 1) > TABLE_MAX_NODES:
        step *= 2
    return step


def undistortion_table(camera: Mapping[str, Any], step: int | None = None) -> dict[str, Any]:
    w, h = int(camera["width"]), int(camera["height"])
    step = step or table_step(w, h)
    nx, ny = math.ceil((w - 1) / step) + 1, math.ceil((h - 1) / step) + 1
    jj, ii = np.mgrid[0:ny, 0:nx]
    nodes = np.stack([ii.ravel() * step, jj.ravel() * step], axis=1).astype(float)
    xy = _native.undistort_points(dict(camera), nodes)
    if not np.all(np.isfinite(xy)):
        raise ValueError("the distortion model cannot be inverted over the whole image")
    u = camera["fx"] * xy[:, 0] + camera.get("skew", 0.0) * xy[:, 1] + camera["cx"]
    v = camera["fy"] * xy[:, 1] + camera["cy"]
    offsets = [(float(a), float(b)) for a, b in zip(u - nodes[:, 0], v - nodes[:, 1], strict=True)]
    return {"step_px": step, "nodes_x": nx, "nodes_y": ny, "offsets": offsets}


def _refine_pose(obj3: np.ndarray, xy: np.ndarray, rot: np.ndarray, t: np.ndarray) -> Pose:
    """Gauss-Newton on the reprojection error in normalised coordinates."""
    for _ in range(15):
        p = obj3 @ rot.T + t
        res = (p[:, :2] / p[:, 2:3] - xy).ravel()
        jac = np.empty((res.size, 6))
        eps = 1e-7
        for i in range(6):
            d = np.zeros(6)
            d[i] = eps
            p_i = obj3 @ (rotation_matrix(d[:3]) @ rot).T + t + d[3:]
            jac[:, i] = ((p_i[:, :2] / p_i[:, 2:3] - xy).ravel() - res) / eps
        step = np.linalg.lstsq(jac, -res, rcond=None)[0]
        rot = rotation_matrix(step[:3]) @ rot
        t = t + step[3:]
        if np.linalg.norm(step) < 1e-12:
            break
    return rot, t


def plane_pose(camera: Mapping[str, Any], target: str, dots: Mapping[str, np.ndarray]) -> Pose:
    """Board-plane pose (R plane -> camera, t mm) from one view's dot centres.

    A homography on the undistorted centres starts Gauss-Newton on the
    reprojection error; then each detected (contour) centre is corrected by
    the perspective shift the current pose predicts between a dot's contour
    centre and its true centre, and the pose is refined again."""
    spec = _native.parse_target(target)
    radius = (spec["diameter_mm"] or spec["pitch_mm"] / 2.0) / 2.0
    pts = {(int(r), int(c)): (x, y) for r, c, x, y in _native.target_object_points(target)}
    rc = zip(dots["row"], dots["col"], strict=True)
    obj = np.array([pts[(int(r), int(c))] for r, c in rc], dtype=float)
    uv = np.stack([dots["u"], dots["v"]], axis=1).astype(float)
    cam = dict(camera)
    xy = _native.undistort_points(cam, uv)
    a = []
    for (x, y), (u, v) in zip(obj, xy, strict=True):
        a.append([x, y, 1, 0, 0, 0, -u * x, -u * y, -u])
        a.append([0, 0, 0, x, y, 1, -v * x, -v * y, -v])
    hmat = np.linalg.svd(np.array(a))[2][-1].reshape(3, 3)
    scale = 1.0 / np.linalg.norm(hmat[:, 0])
    if hmat[2, 2] * scale < 0:
        scale = -scale
    r1, r2, t = hmat[:, 0] * scale, hmat[:, 1] * scale, hmat[:, 2] * scale
    u_, _, vt = np.linalg.svd(np.stack([r1, r2, np.cross(r1, r2)], axis=1))
    rot = u_ @ vt
    if np.linalg.det(rot) < 0:
        rot = u_ @ np.diag([1, 1, -1]) @ vt
    obj3 = np.concatenate([obj, np.zeros((len(obj), 1))], axis=1)
    rot, t = _refine_pose(obj3, xy, rot, t)
    for _ in range(2):
        shift = _native.contour_centre_offsets(cam, rotation_vector(rot), t, obj, radius)
        rot, t = _refine_pose(obj3, _native.undistort_points(cam, uv - shift), rot, t)
    return rot, t


def _pose_dict(pose: Pose) -> dict[str, list[float]]:
    return {"rotation": [float(v) for v in pose[0].ravel()], "translation_mm": [float(v) for v in pose[1]]}


def calibration_record(
    camera: Mapping[str, Any],
    serial: str,
    sequence: int,
    pose: Pose | None = None,
    table: bool = True,
) -> bytes:
    dist = [float(k) for k in camera["dist"]]
    model = "rational8" if len(dist) == 8 else "opencv5"
    dist = (dist + [0.0] * 5)[:5] if model == "opencv5" else dist
    return protocol.encode_calib(
        {
            "sequence": sequence,
            "serial": serial,
            "width": int(camera["width"]),
            "height": int(camera["height"]),
            "model": model,
            "fx": float(camera["fx"]),
            "fy": float(camera["fy"]),
            "cx": float(camera["cx"]),
            "cy": float(camera["cy"]),
            "skew": float(camera.get("skew", 0.0)),
            "dist": dist,
            "pose": None if pose is None else _pose_dict(pose),
            "table": undistortion_table(camera) if table else None,
        }
    )


def flash_and_verify(session: Session, record: bytes, key: bytes | None = None) -> dict[str, Any]:
    """WRITE_CALIB, then READ_CALIB: the CRC the camera acknowledged and the
    record it returns must both be the ones sent. Returns the decoded record.
    The write is signed with `key`, or with the key file named by
    DOTCAL_STATION_KEY_FILE, when either is given (station_key.py)."""
    key = key if key is not None else station_key.key_from_env()
    tag = station_key.sign_record(key, record) if key else b""
    crc = session.write_calib(record, auth_tag=tag)
    expected = int.from_bytes(record[-4:], "little")
    if crc != expected:
        raise LinkError(f"{session.port}: the camera stored CRC {crc:08x}, expected {expected:08x}")
    back = bytes(session.read_calib()["record"])
    if back != record:
        raise LinkError(f"{session.port}: the calibration read back differs from the one written")
    return protocol.decode_calib(back)
