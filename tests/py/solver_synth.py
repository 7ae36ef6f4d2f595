"""Synthetic dot observations with known truth, for the solver tests and benchmark.

Independent of the solver: projection by cv2.projectPoints, rim fit by an
SVD conic fit, so the tests do not compare the solver with itself.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np

WIDE_ANGLE = {
    "model": "opencv5",
    "width": 1280,
    "height": 960,
    "fx": 640.0,
    "fy": 642.0,
    "cx": 645.3,
    "cy": 478.6,
    "skew": 0.0,
    "dist": [-0.30, 0.095, 0.0006, -0.0004, 0.0],
}
WIDE_ANGLE_TARGET = "dots:9x7:30:d15"  # 63 dots

SEED = {
    "model": "opencv5",
    "width": 2592,
    "height": 1944,
    "fx": 5246.25,
    "fy": 5200.63,
    "cx": 1247.889,
    "cy": 955.033,
    "skew": 0.0,
    "dist": [-0.08, 0.3, 0.0, 0.0, 0.0],
}
SEED_TARGET = "dots:8x6:24:d9.6"


@dataclass
class View:
    rvec: np.ndarray
    tvec: np.ndarray
    row: np.ndarray
    col: np.ndarray
    board: np.ndarray  # N x 2 mm
    centre: np.ndarray  # N x 2 projection of the dot centre
    contour: np.ndarray  # N x 2 centre of the imaged rim (what a detector sees)


def camera_matrix(cam: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    k = np.array(
        [
            [cam["fx"], cam.get("skew", 0.0), cam["cx"]],
            [0, cam["fy"], cam["cy"]],
            [0, 0, 1],
        ]
    )
    return k, np.asarray(cam["dist"], dtype=float)


def board_points(spec: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    from dotcal import _native

    t = _native.parse_target(spec)
    pts = np.array(_native.target_object_points(spec), dtype=float)
    return (
        pts[:, 0].astype(int),
        pts[:, 1].astype(int),
        pts[:, 2:4],
        (t["diameter_mm"] or 0.0) / 2,
    )


def project(cam: dict[str, Any], rvec: np.ndarray, tvec: np.ndarray, pts_xy: np.ndarray) -> np.ndarray:
    k, d = camera_matrix(cam)
    obj = np.concatenate([pts_xy, np.zeros((len(pts_xy), 1))], axis=1)
    if cam.get("skew", 0.0) != 0.0:  # cv2.projectPoints ignores K[0, 1]; the renderer's projection does not
        from dotcal import _render

        return _render.project_points(cam, np.asarray(rvec, float), np.asarray(tvec, float), obj)
    uv, _ = cv2.projectPoints(obj, rvec, tvec, k, d)
    return uv.reshape(-1, 2)


def conic_centre(pts: np.ndarray) -> np.ndarray:
    """Centre of the least-squares conic A x^2 + B xy + C y^2 + D x + E y = 1 through pts,
    in coordinates centred on the mean and scaled to unit RMS radius (the emulator's definition)."""
    m = pts.mean(axis=0)
    s = np.sqrt(((pts - m) ** 2).sum(axis=1).mean())
    x, y = ((pts - m) / s).T
    design = np.stack([x * x, x * y, y * y, x, y], axis=1)
    a, b, c, d, e = np.linalg.lstsq(design, np.ones_like(x), rcond=None)[0]
    centre = np.linalg.solve([[2 * a, b], [b, 2 * c]], [-d, -e])
    return m + s * centre


def contour_centres(cam, rvec, tvec, board, radius, samples=720) -> np.ndarray:
    t = np.linspace(0, 2 * np.pi, samples, endpoint=False)
    ring = np.stack([np.cos(t), np.sin(t)], axis=1) * radius
    out = np.empty((len(board), 2))
    for i, c in enumerate(board):
        out[i] = conic_centre(project(cam, rvec, tvec, c + ring))
    return out


def random_poses(cam, spec, n_views, max_tilt_deg, seed, fill=0.6):
    """Poses that keep the whole board (rims included) inside the image."""
    rng = np.random.default_rng(seed)
    row, col, board, radius = board_points(spec)
    span = board.max(axis=0)
    k, _ = camera_matrix(cam)
    w, h = cam["width"], cam["height"]
    views = []
    tries = 0
    while len(views) < n_views:
        tries += 1
        assert tries < 20000, "could not place the board"
        tilt = np.radians(rng.uniform(0.25, 1.0) * max_tilt_deg)
        axis_angle = rng.uniform(0, 2 * np.pi)
        spin = np.radians(rng.uniform(-20, 20))
        r_tilt, _ = cv2.Rodrigues(np.array([np.cos(axis_angle), np.sin(axis_angle), 0.0]) * tilt)
        r_spin, _ = cv2.Rodrigues(np.array([0, 0, spin]))
        rot = r_tilt @ r_spin
        # distance so the board fills about `fill` of the image width
        dist = cam["fx"] * np.linalg.norm(span) / (fill * np.hypot(w, h)) * rng.uniform(0.85, 1.2)
        target_px = np.array([rng.uniform(0.3, 0.7) * w, rng.uniform(0.3, 0.7) * h])
        ray = np.linalg.solve(k, np.array([target_px[0], target_px[1], 1.0]))
        centre_cam = ray / np.linalg.norm(ray) * dist
        tvec = centre_cam - rot @ np.array([span[0] / 2, span[1] / 2, 0.0])
        rvec = cv2.Rodrigues(rot)[0].ravel()
        t = np.linspace(0, 2 * np.pi, 8, endpoint=False)
        rim = (board[:, None, :] + radius * np.stack([np.cos(t), np.sin(t)], axis=1)[None]).reshape(-1, 2)
        corners_cam = (rot @ np.concatenate([rim, np.zeros((len(rim), 1))], axis=1).T).T + tvec
        if (corners_cam[:, 2] <= 0).any():
            continue
        uv = project(cam, rvec, tvec, rim)
        if uv.min() < 8 or uv[:, 0].max() > w - 9 or uv[:, 1].max() > h - 9:
            continue
        views.append((rvec, tvec))
    return row, col, board, radius, views


def make_views(cam, spec, n_views, max_tilt_deg, seed, samples=720) -> list[View]:
    row, col, board, radius, poses = random_poses(cam, spec, n_views, max_tilt_deg, seed)
    out = []
    for rvec, tvec in poses:
        centre = project(cam, rvec, tvec, board)
        contour = contour_centres(cam, rvec, tvec, board, radius, samples)
        out.append(View(rvec, tvec, row, col, board, centre, contour))
    return out


def as_solver_views(views: list[View], which: str = "contour", noise_px: float = 0.0, seed: int = 0):
    rng = np.random.default_rng(seed)
    out = []
    for v in views:
        uv = getattr(v, which) + rng.normal(0.0, noise_px, size=(len(v.row), 2))
        out.append(
            {
                "row": v.row.astype(float),
                "col": v.col.astype(float),
                "u": uv[:, 0],
                "v": uv[:, 1],
            }
        )
    return out


@functools.lru_cache(maxsize=4)
def rendered_detections(rig_name: str, n_views: int | None = None):
    """(rig, renders, detections) for sim's named rig; cached across the test modules."""
    import sim
    from dotcal import _native

    make = {"wide_angle": sim.wide_angle_rig, "seed": sim.seed_rig}[rig_name]
    rig = make() if n_views is None else make(n_views=n_views)
    views = sim.render_rig(rig)
    dets = [_native.detect(v.image, rig.target) for v in views]
    return rig, views, dets


@functools.lru_cache(maxsize=8)
def seed_detections(rig_name: str, seed: int):
    """(rig, detections) for sim's named rig drawn with pose seed `seed` and rendered with
    the noise seeds tests/bench/bench_solve.py gives it (1000 * seed + 1 for view 0, then
    one more per view), so the bench's seed table covers these solves. The images are
    not kept."""
    import sim
    from dotcal import _native

    make = {"wide_angle": sim.wide_angle_rig, "seed": sim.seed_rig}[rig_name]
    rig = make(seed=seed)
    dets = [_native.detect(v.image, rig.target) for v in sim.render_rig(rig, seed=1000 * seed + 1)]
    return rig, dets


def detector_error_rms(rig, detections) -> float:
    """RMS over the found dots of the distance from the renderer's contour centre, px."""
    import sim

    squares = [du**2 + dv**2 for du, dv in sim.detector_offsets(rig, detections).values()]
    return float(np.sqrt(np.mean(squares)))
