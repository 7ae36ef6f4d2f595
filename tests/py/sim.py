"""Simulated cameras, board poses and named test rigs, rendered by the native renderer.

Everything here is ground truth for tests and benchmarks: a `Camera`
(dotcal.camera.Camera) is an exact OpenCV-style model, poses are exact, and
`render_view` returns the image together with the renderer's per-dot truth (see
firmware/hal/emu/render/truth.h). The renderer and its own copy of the camera
model live in `dotcal._render`, which only this module of the package imports: it
is the oracle the product's model is checked against, and the wheel leaves it out.

Poses are board -> camera: p_cam = R(rvec) p_board + tvec, millimetres. The board
frame has its origin at dot (row 0, col 0), X along a row, Y down the rows.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from dotcal import _native, _render
from dotcal.camera import Camera
from dotcal.geometry import rotation_matrix, rotation_vector

#: Render settings of the accuracy tests.
DEFAULT_NOISE = 2.0
DEFAULT_BLUR = 0.8
DEFAULT_LIGHT = 0.3


class Pose(NamedTuple):
    """Board -> camera motion: Rodrigues vector (rad) and translation (mm)."""

    rvec: np.ndarray
    tvec: np.ndarray


class Rig(NamedTuple):
    camera: Camera
    target: str
    poses: list[Pose]


class View(NamedTuple):
    image: np.ndarray
    truth: dict[str, np.ndarray]


def board_geometry(target: str) -> tuple[np.ndarray, float]:
    """Dot centres (N x 2, mm, row-major) and the largest dot radius (mm), as the renderer draws them."""
    spec = _native.parse_target(target)
    pts = np.array([(x, y) for _, _, x, y in _native.target_object_points(target)], dtype=float)
    diameter = spec["diameter_mm"] or spec["pitch_mm"] / 2.0
    radius = diameter / 2.0
    if spec["marker"]:
        radius = max(radius, min(1.6 * diameter, 0.9 * spec["pitch_mm"]) / 2.0)
    return pts, radius


def _outline_points(target: str, per_dot: int = 16) -> np.ndarray:
    centres, radius = board_geometry(target)
    a = np.linspace(0.0, 2.0 * math.pi, per_dot, endpoint=False)
    ring = np.stack([np.cos(a), np.sin(a)], axis=1) * radius
    pts = (centres[:, None, :] + ring[None, :, :]).reshape(-1, 2)
    return np.column_stack([pts, np.zeros(len(pts))])


def board_in_view(camera: Camera, target: str, pose: Pose, margin_px: float = 10.0) -> bool:
    """True when every dot's whole outline projects at least margin_px inside the image."""
    uv = _render.project_points(camera.to_dict(), pose.rvec, pose.tvec, _outline_points(target))
    if not np.all(np.isfinite(uv)):
        return False
    lo = -0.5 + margin_px
    return bool(
        np.all(uv[:, 0] >= lo)
        and np.all(uv[:, 0] <= camera.width - 0.5 - margin_px)
        and np.all(uv[:, 1] >= lo)
        and np.all(uv[:, 1] <= camera.height - 0.5 - margin_px)
    )


def _normalised_ray(camera: Camera, u: float, v: float) -> np.ndarray:
    xy = _render.undistort_points(camera.to_dict(), np.array([[u, v]], dtype=float))[0]
    return np.array([xy[0], xy[1], 1.0])


def random_board_poses(
    camera: Camera,
    target: str,
    n: int,
    *,
    distance_mm: tuple[float, float],
    max_tilt_deg: float,
    rng: np.random.Generator,
    margin_px: float = 10.0,
    max_roll_deg: float = 20.0,
    max_tries: int = 2000,
) -> list[Pose]:
    """n poses with the whole board in view, for a well-conditioned calibration.

    Tilts are spread evenly over [0, max_tilt_deg] (stratified, so every set has
    both near-frontal and strongly tilted views) about axes at random directions
    in the board plane, with an in-plane roll of up to max_roll_deg. The board's
    centre is aimed at a random image point (stratified over a 3x3 grid of image
    regions, so some boards sit near corners) at a depth stratified over
    distance_mm. A pose that cannot hold the whole board is redrawn, easing
    towards the image centre, a smaller tilt and a larger distance.
    """
    if n < 1:
        raise ValueError("n must be at least 1")
    lo, hi = distance_mm
    if not (0 < lo <= hi):
        raise ValueError("distance_mm must be (lo, hi) with 0 < lo <= hi")
    centres, _ = board_geometry(target)
    middle = np.array([*(centres.min(0) + centres.max(0)) / 2.0, 0.0])
    poses: list[Pose] = []
    depth_order = rng.permutation(n)
    for k in range(n):
        tilt_target = max_tilt_deg * (k + rng.uniform(0.0, 1.0)) / n
        depth_target = lo + (hi - lo) * (depth_order[k] + rng.uniform(0.0, 1.0)) / n
        cell = (k * 4) % 9  # walk the 3x3 image regions in a spread order
        for attempt in range(max_tries):
            # Back off towards the middle of the image and the frontal view
            # when a region or tilt cannot hold the whole board.
            ease = min(1.0, attempt / (0.5 * max_tries))
            tilt = math.radians(tilt_target * (1.0 - 0.5 * ease))
            axis_angle = rng.uniform(0.0, 2.0 * math.pi)
            axis = np.array([math.cos(axis_angle), math.sin(axis_angle), 0.0])
            roll = math.radians(rng.uniform(-max_roll_deg, max_roll_deg))
            rot = rotation_matrix(axis * tilt) @ rotation_matrix(np.array([0.0, 0.0, roll]))
            gx, gy = cell % 3, cell // 3
            fu = (gx + rng.uniform(0.0, 1.0)) / 3.0
            fv = (gy + rng.uniform(0.0, 1.0)) / 3.0
            fu = 0.5 + (fu - 0.5) * (1.0 - ease)
            fv = 0.5 + (fv - 0.5) * (1.0 - ease)
            u = -0.5 + fu * camera.width
            v = -0.5 + fv * camera.height
            depth = depth_target + (hi - depth_target) * ease * rng.uniform(0.0, 1.0)
            ray = _normalised_ray(camera, u, v)
            if not np.all(np.isfinite(ray)):
                continue
            tvec = depth * ray - rot @ middle
            pose = Pose(rotation_vector(rot), tvec)
            if tvec[2] > 0 and board_in_view(camera, target, pose, margin_px):
                poses.append(pose)
                break
        else:
            raise ValueError(f"could not place the board in view for pose {k} (distance {distance_mm})")
    return poses


def _rig(
    camera: Camera,
    target: str,
    n_views: int,
    seed: int,
    *,
    distance_mm: tuple[float, float],
    max_tilt_deg: float,
) -> Rig:
    """A named rig: n_views poses drawn by random_board_poses from a generator seeded with seed."""
    poses = random_board_poses(
        camera,
        target,
        n_views,
        distance_mm=distance_mm,
        max_tilt_deg=max_tilt_deg,
        rng=np.random.default_rng(seed),
    )
    return Rig(camera, target, poses)


def wide_angle_rig(n_views: int = 20, seed: int = 7) -> Rig:
    """1280x960 camera with strong barrel distortion, board dots:9x7:30:d16, tilts up to 50 deg."""
    camera = Camera(
        width=1280,
        height=960,
        fx=1050.0,
        fy=1048.0,
        cx=652.3,
        cy=487.9,
        dist=(-0.30, 0.12, 0.0008, -0.0005, -0.025),
    )
    return _rig(camera, "dots:9x7:30:d16", n_views, seed, distance_mm=(200.0, 1000.0), max_tilt_deg=50.0)


def seed_rig(
    n_views: int = 12,
    seed: int = 11,
    max_tilt_deg: float = 50.0,
    distance_mm: tuple[float, float] = (400.0, 700.0),
) -> Rig:
    """Replica of the seed paper's camera (2.2 um pixels, f = 11.49 mm) and 8x6 board, 24 mm pitch.

    Radial k1 gives about 0.1 % distortion in the image corners, as the paper reports;
    at 650 mm a dot's radius is about 38 px, as in the paper's table 5-1.

    The poses are what an operator told "fill the frame, tilt the board up to about
    45-50 degrees about varied axes, vary the distance" would hold: at 400 mm the
    frontal board spans ~90 % of the image width, at 700 mm about half. This narrow
    lens (28 deg field) pins its principal point only through perspective, so boards
    far away (the former 560-950 mm, tilts to 40 deg) left the model ~2x less
    certain. Over 12 pose/noise seeds, bias-corrected, model error RMS plain /
    rotation-compensated: 0.089 / 0.0071 px before, 0.041 / 0.0035 px now (tilts of
    30, 40, 45, 55 deg at 400-700 mm gave 0.035-0.057 / 0.004-0.012 px on 6 seeds).
    """
    camera = Camera(
        width=2592,
        height=1944,
        fx=5246.25,
        fy=5200.63,
        cx=1247.889,
        cy=955.033,
        dist=(-0.0105, 0.0, 0.0, 0.0, 0.0),
    )
    return _rig(camera, "dots:8x6:24:d9.6", n_views, seed, distance_mm=distance_mm, max_tilt_deg=max_tilt_deg)


def detector_rig(width: int = 1280, height: int = 960, n_views: int = 10, seed: int = 3) -> Rig:
    """Views for the detector benchmark: mild distortion, the seed board, tilts up to 45 deg.

    The focal length scales with the width (about a 60 deg horizontal field), so
    1280x960 and 2592x1944 see the same scenes at two resolutions.
    """
    scale = width / 1280.0
    camera = Camera(
        width=width,
        height=height,
        fx=1100.0 * scale,
        fy=1100.0 * scale,
        cx=(width - 1) / 2.0 + 3.1 * scale,
        cy=(height - 1) / 2.0 - 2.3 * scale,
        dist=(-0.08, 0.02, 0.0, 0.0, 0.0),
    )
    return _rig(camera, "dots:8x6:24:d9.6", n_views, seed, distance_mm=(260.0, 700.0), max_tilt_deg=45.0)


def render_view(
    camera: Camera,
    target: str,
    pose: Pose,
    noise: float = DEFAULT_NOISE,
    blur: float = DEFAULT_BLUR,
    light: float = DEFAULT_LIGHT,
    seed: int = 1,
    **options: Any,
) -> View:
    """Render one view; options go to `_render.render_board` (supersample, dark, bright, light_dots,
    background, texture)."""
    image, truth = _render.render_board(
        camera.to_dict(),
        target,
        pose.rvec,
        pose.tvec,
        noise=noise,
        blur=blur,
        light=light,
        seed=seed,
        **options,
    )
    return View(image, truth)


def render_rig(rig: Rig, **options: Any) -> list[View]:
    """Every view of a rig, view k rendered with seed k + 1 unless a seed is given."""
    seed = options.pop("seed", None)
    return [
        render_view(rig.camera, rig.target, pose, seed=(k + 1 if seed is None else seed + k), **options)
        for k, pose in enumerate(rig.poses)
    ]


def truth_views(rig: Rig, which: str) -> list[dict[str, np.ndarray]]:
    """Solver views of a rig's visible dots at the renderer's exact positions: `which` is
    "contour" (the imaged rim's centre, what a perfect detector reports) or "centre" (the
    projection of the dot's centre)."""
    cam = rig.camera.to_dict()
    views = []
    for pose in rig.poses:
        t = _render.ideal_contour_centres(cam, rig.target, pose.rvec, pose.tvec)
        ok = t["visible"] > 0
        views.append(
            {
                "row": t["row"][ok],
                "col": t["col"][ok],
                "u": t[f"u_{which}"][ok],
                "v": t[f"v_{which}"][ok],
            }
        )
    return views


def detector_offsets(rig: Rig, detections: list[dict[str, Any]]) -> dict[tuple[int, int, int], np.ndarray]:
    """(view, row, col) -> detected centre minus the renderer's truth contour centre, px,
    over the views where the board was found."""
    cam = rig.camera.to_dict()
    out = {}
    for k, (pose, det) in enumerate(zip(rig.poses, detections, strict=True)):
        if not det["found"]:
            continue
        t = _render.ideal_contour_centres(cam, rig.target, pose.rvec, pose.tvec)
        where = {(int(r), int(c)): i for i, (r, c) in enumerate(zip(t["row"], t["col"], strict=True))}
        for dot in det["dots"]:
            i = where[(int(dot["row"]), int(dot["col"]))]
            out[(k, int(dot["row"]), int(dot["col"]))] = np.array(
                [dot["u"] - t["u_contour"][i], dot["v"] - t["v_contour"][i]]
            )
    return out
