"""The whole-image rig of the coded board, shared by tests/py/test_coded_rig.py and
tests/bench/bench_coded.py.

A wide-angle camera (sim.wide_angle_rig's: 1280x960, k1 = -0.30, k2 0.12, k3 -0.025, a little
tangential) and a coded board of 24x16 dots, 20 mm pitch, 9 mm dots (460 x 300 mm between
the outer dots), in 30 views:

- 16 whole views at 450-700 mm, the board anywhere in the frame (sim.random_board_poses:
  tilts stratified over 0-50 degrees, aimed over a 3x3 grid of image regions). Farther,
  a 50-degree view near a corner of this lens shrinks the dots to 2 px across and the
  detector (rightly) calls the code ambiguous. A draw that sees a corner of the board more
  than MAX_WHOLE_OBLIQUITY_DEG from its normal is drawn again (_whole_poses);
- 14 close views at 250-400 mm, aimed at the four corners of the frame in turn, every third
  at 50 degrees of tilt, turned by a random quarter turn plus up to 20 degrees: the board
  is larger than the field there and runs off the image, so only part of it is seen, and
  the corners of the image are full of dots. A draw that the corner's line of sight meets
  at more than MAX_OBLIQUITY_DEG from the board's normal is drawn again.

Every view is rendered (noise 2, blur 0.8, uneven light: the accuracy tests' conditions)
and detected with partial views allowed; each dot's (row, col) is checked against the
renderer's truth.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

import sim
from detect_views import nearest
from dotcal import _native, _render
from dotcal.camera import Camera, model_difference
from dotcal.geometry import rotation_matrix, rotation_vector

TARGET = "dots:24x16:20:d9:coded"
WHOLE_VIEWS = 16
CLOSE_VIEWS = 14
DEFAULT_SEED = 7
MAX_OBLIQUITY_DEG = 60.0  # close views, at the aimed board point
MAX_WHOLE_OBLIQUITY_DEG = 70.0  # whole views, at the board's corners
WHOLE_DISTANCE_MM = (450.0, 700.0)
STEEP_VIEWS = 24  # the steep rig's close views (steep_views)
STEEP_MAX_DEG = 70.0  # their largest obliquity, at the aimed board point
STEEP_DISTANCE_MM = (280.0, 500.0)


@dataclass
class RigView:
    pose: sim.Pose
    close: bool  # aimed at a corner from close range
    render_seed: int


@dataclass
class Detected:
    view: RigView
    status: str  # found, partial, not_found
    dots: list[dict]
    wrong: int  # dots whose (row, col) is not the truth's there
    unmatched: int  # dots no truth dot is near
    error: np.ndarray  # each matched dot's detected centre less the renderer's contour centre, px (N x 2)
    coded: dict | None = None  # the detector's counts on the located lattice (read, misread, thin)
    obliquity: float = float("nan")  # seen_obliquity_deg


def camera() -> Camera:
    return sim.wide_angle_rig(1).camera


def _close_pose(cam: Camera, rng: np.random.Generator, k: int) -> sim.Pose:
    """A board point on the ray through a pixel near corner k % 4, at close range.

    The tilt is to the optical axis, as the whole views'; a draw whose board the corner's
    line of sight (itself ~40 degrees off the axis there) meets at more than
    MAX_OBLIQUITY_DEG from its normal is drawn again: nobody holds a board that edge-on,
    and its dots are a pixel or two across.
    """
    while True:
        tilt = 50.0 if k % 3 == 0 else float(rng.uniform(0.0, 50.0))
        spin = float(rng.choice([0.0, 90.0, 180.0, 270.0]) + rng.uniform(-20.0, 20.0))
        axis_angle = rng.uniform(0.0, 2.0 * math.pi)
        axis = np.array([math.cos(axis_angle), math.sin(axis_angle), 0.0])
        rot = rotation_matrix(axis * math.radians(tilt)) @ rotation_matrix(
            np.array([0.0, 0.0, math.radians(spin)])
        )
        right, bottom = k % 2, (k // 2) % 2
        fu = 0.9 - 0.1 * rng.uniform() if right else 0.1 + 0.1 * rng.uniform()
        fv = 0.9 - 0.1 * rng.uniform() if bottom else 0.1 + 0.1 * rng.uniform()
        xy = _render.undistort_points(cam.to_dict(), np.array([[fu * cam.width, fv * cam.height]]))[0]
        ray = np.array([xy[0], xy[1], 1.0])
        cos_sight = abs(float(rot[:, 2] @ ray)) / float(np.linalg.norm(ray))
        if cos_sight >= math.cos(math.radians(MAX_OBLIQUITY_DEG)):
            break
    # a board point well inside the board, so the board covers the corner around the aim
    p0 = np.array([rng.uniform(140.0, 320.0), rng.uniform(100.0, 200.0), 0.0])
    z = float(rng.uniform(250.0, 400.0))
    return sim.Pose(rotation_vector(rot), z * ray - rot @ p0)


def obliquity_deg(pose: sim.Pose, board_mm: np.ndarray) -> float:
    """The largest angle between the board's normal and the line of sight to the board
    points board_mm (N x 2): how edge-on the camera sees the board there."""
    rot = rotation_matrix(pose.rvec)
    p = np.column_stack([board_mm, np.zeros(len(board_mm))]) @ rot.T + pose.tvec
    cos = np.abs(p @ rot[:, 2]) / np.linalg.norm(p, axis=1)
    return float(np.degrees(np.arccos(np.clip(cos.min(), 0.0, 1.0))))


def _whole_poses(cam: Camera, rng: np.random.Generator) -> list[sim.Pose]:
    """sim.random_board_poses's stratified whole views, each slot drawn again while a
    corner of the board is seen more than MAX_WHOLE_OBLIQUITY_DEG from its normal. A
    50-degree tilt to the optical axis is up to 75 degrees to the line of sight at the
    edge of this lens, where the big dots come out 4:1 and 4 px across, close to their
    neighbours, and the detector's centres are off by up to 0.6 px (renderer's truth)."""
    centres, _ = sim.board_geometry(TARGET)
    corners = np.array(
        [
            [x, y]
            for x in (centres[:, 0].min(), centres[:, 0].max())
            for y in (centres[:, 1].min(), centres[:, 1].max())
        ]
    )
    out: list[sim.Pose | None] = [None] * WHOLE_VIEWS
    while any(p is None for p in out):
        draw = sim.random_board_poses(
            cam, TARGET, WHOLE_VIEWS, distance_mm=WHOLE_DISTANCE_MM, max_tilt_deg=50.0, rng=rng
        )
        for k, pose in enumerate(draw):
            if out[k] is None and obliquity_deg(pose, corners) <= MAX_WHOLE_OBLIQUITY_DEG:
                out[k] = pose
    return out


def _steep_pose(cam: Camera, rng: np.random.Generator, k: int) -> sim.Pose:
    """A close view aimed near image corner k % 4 whose board the line of sight there meets
    at a drawn obliquity, every third at STEEP_MAX_DEG and the rest uniform over
    [0, STEEP_MAX_DEG]: the tilt is to the line of sight, not to the optical axis, and nothing
    is drawn again, as an operator on the line holds the board where it falls."""
    tilt = STEEP_MAX_DEG if k % 3 == 0 else float(rng.uniform(0.0, STEEP_MAX_DEG))
    right, bottom = k % 2, (k // 2) % 2
    fu = 0.92 - 0.1 * rng.uniform() if right else 0.08 + 0.1 * rng.uniform()
    fv = 0.92 - 0.1 * rng.uniform() if bottom else 0.08 + 0.1 * rng.uniform()
    xy = _render.undistort_points(cam.to_dict(), np.array([[fu * cam.width, fv * cam.height]]))[0]
    ray = np.array([xy[0], xy[1], 1.0])
    sight = ray / np.linalg.norm(ray)
    # the board's normal: the line of sight turned by tilt about an axis across it
    across = np.cross(sight, [0.0, 1.0, 0.0])
    across /= np.linalg.norm(across)
    turn = rng.uniform(0.0, 2.0 * math.pi)
    axis = math.cos(turn) * across + math.sin(turn) * np.cross(sight, across)
    normal = rotation_matrix(axis * math.radians(tilt)) @ sight
    x = np.cross([0.0, 1.0, 0.0], normal)
    x /= np.linalg.norm(x)
    spin = rng.uniform(0.0, 2.0 * math.pi)
    x = math.cos(spin) * x + math.sin(spin) * np.cross(normal, x)
    rot = np.column_stack([x, np.cross(normal, x), normal])
    p0 = np.array([rng.uniform(140.0, 320.0), rng.uniform(100.0, 200.0), 0.0])
    z = float(rng.uniform(*STEEP_DISTANCE_MM))
    return sim.Pose(rotation_vector(rot), z * ray - rot @ p0)


def steep_views(seed: int = DEFAULT_SEED) -> list[RigView]:
    """The steep rig: the 16 whole views of sim.random_board_poses (tilts to 50 degrees to
    the optical axis, up to ~80 to the line of sight at a board corner near the frame's
    edge) with none drawn again, and STEEP_VIEWS close views aimed at the image corners at
    obliquities to STEEP_MAX_DEG (_steep_pose)."""
    cam = camera()
    rng = np.random.default_rng(10_000 + seed)
    whole = sim.random_board_poses(
        cam, TARGET, WHOLE_VIEWS, distance_mm=WHOLE_DISTANCE_MM, max_tilt_deg=50.0, rng=rng
    )
    out = [RigView(p, False, int(rng.integers(1, 2**31))) for p in whole]
    for k in range(STEEP_VIEWS):
        out.append(RigView(_steep_pose(cam, rng, k), True, int(rng.integers(1, 2**31))))
    return out


def views(seed: int = DEFAULT_SEED) -> list[RigView]:
    """The rig's 30 views: whole first, then close."""
    cam = camera()
    rng = np.random.default_rng(seed)
    out = [RigView(p, False, int(rng.integers(1, 2**31))) for p in _whole_poses(cam, rng)]
    for k in range(CLOSE_VIEWS):
        pose = _close_pose(cam, rng, k)
        out.append(RigView(pose, True, int(rng.integers(1, 2**31))))
    return out


def _truth_index(dots: list[dict], truth: dict, max_px: float = 1.0) -> np.ndarray:
    """The truth dot whose ideal contour centre is nearest each detected dot (-1: none within max_px)."""
    tu = np.nan_to_num(np.asarray(truth["u_contour"], dtype=float), nan=1e9)
    tv = np.nan_to_num(np.asarray(truth["v_contour"], dtype=float), nan=1e9)
    return nearest(dots, tu, tv, max_px)


def seen_obliquity_deg(view: RigView, rendered: sim.View) -> float:
    """obliquity_deg over the board's dots the renderer sees in the frame: how edge-on the
    most oblique part of the board in view is."""
    centres, _ = sim.board_geometry(TARGET)
    seen = np.asarray(rendered.truth["visible"], dtype=bool)
    return obliquity_deg(view.pose, centres[seen]) if seen.any() else float("nan")


def render(view: RigView, cam: Camera | None = None) -> sim.View:
    return sim.render_view(cam or camera(), TARGET, view.pose, seed=view.render_seed)


def detect(view: RigView, cam: Camera | None = None) -> Detected:
    cam = cam or camera()
    rendered = render(view, cam)
    res = _native.detect(rendered.image, TARGET, allow_partial=True)
    idx = _truth_index(res["dots"], rendered.truth)
    rows, cols = rendered.truth["row"], rendered.truth["col"]
    wrong = sum(
        1
        for d, j in zip(res["dots"], idx, strict=True)
        if j >= 0 and (d["row"], d["col"]) != (int(rows[j]), int(cols[j]))
    )
    tu, tv = rendered.truth["u_contour"], rendered.truth["v_contour"]
    error = np.array(
        [(d["u"] - tu[j], d["v"] - tv[j]) for d, j in zip(res["dots"], idx, strict=True) if j >= 0]
    ).reshape(-1, 2)
    return Detected(
        view,
        res["status"],
        res["dots"],
        wrong,
        int(np.sum(idx < 0)),
        error,
        res["coded"],
        seen_obliquity_deg(view, rendered),
    )


def detector_rms_px(dets: list[Detected]) -> float:
    """RMS of the detector's true centre error over the dots of dets (the renderer's truth)."""
    e = np.concatenate([d.error for d in dets])
    return float(np.sqrt(np.mean(np.sum(e**2, axis=1))))


def without_partial(dets: list[Detected]) -> list[Detected]:
    """The views that show the whole board: the acceptance's "before"."""
    return [d for d in dets if d.status != "partial"]


def solver_view(det: Detected) -> dict[str, np.ndarray]:
    return {
        key: np.array([d[key] for d in det.dots], dtype=float)
        for key in ("row", "col", "u", "v", "major", "minor")
    }


def solve(dets: list[Detected], cam: Camera | None = None) -> dict:
    cam = cam or camera()
    located = [d for d in dets if d.status in ("found", "partial")]
    return _native.calibrate([solver_view(d) for d in located], TARGET, cam.width, cam.height)


@dataclass
class ErrorMap:
    """Model error over the whole image (step 16 px, corners included), px."""

    rms: float
    max: float
    rms_rot: float  # rotation-compensated
    max_rot: float
    corners_rot: tuple[float, float, float, float]  # top-left, top-right, bottom-left, bottom-right
    corners: tuple[float, float, float, float]


def _best_rotation(est: Camera, rays: np.ndarray, pixels: np.ndarray) -> np.ndarray:
    """The small rotation of the rays that best fits the estimate's projections to the
    pixels (Gauss-Newton, numeric Jacobian): model_difference's compensation, per pixel."""
    w = np.zeros(3)
    for _ in range(20):
        base = est.project(rays @ rotation_matrix(w).T) - pixels
        jac = np.empty((base.size, 3))
        for a in range(3):
            dw = np.zeros(3)
            dw[a] = 1e-7
            jac[:, a] = ((est.project(rays @ rotation_matrix(w + dw).T) - pixels) - base).ravel() / 1e-7
        step = np.linalg.lstsq(jac, -base.ravel(), rcond=None)[0]
        w = w + step
        if np.linalg.norm(step) < 1e-13:
            break
    return rotation_matrix(w)


def error_map(truth: Camera, estimate: dict) -> ErrorMap:
    est = Camera.coerce(estimate)
    grid = np.array(
        [
            (u, v)
            for v in [*range(0, truth.height, 16), truth.height - 1]
            for u in [*range(0, truth.width, 16), truth.width - 1]
        ],
        dtype=float,
    )
    grid = np.unique(grid, axis=0)
    xy, ok = truth.unproject(grid)
    grid, xy = grid[ok], xy[ok]
    rays = np.column_stack([xy, np.ones(len(xy))])
    plain = np.linalg.norm(est.project(rays) - grid, axis=1)
    rot = np.linalg.norm(est.project(rays @ _best_rotation(est, rays, grid).T) - grid, axis=1)
    w, h = truth.width - 1, truth.height - 1
    corner_px = ((0, 0), (w, 0), (0, h), (w, h))
    where = [int(np.flatnonzero((grid[:, 0] == u) & (grid[:, 1] == v))[0]) for u, v in corner_px]
    # the figures agree with the product's own metric over the same grid
    md = model_difference(truth, est)
    assert abs(md.rms_rotation_compensated_px - float(np.sqrt(np.mean(rot**2)))) < 1e-6
    return ErrorMap(
        rms=float(np.sqrt(np.mean(plain**2))),
        max=float(plain.max()),
        rms_rot=float(np.sqrt(np.mean(rot**2))),
        max_rot=float(rot.max()),
        corners_rot=tuple(float(rot[i]) for i in where),
        corners=tuple(float(plain[i]) for i in where),
    )


def dots_near_corners(dets: list[Detected], cam: Camera, share: float = 0.1) -> tuple[bool, bool, bool, bool]:
    """Whether some located dot lies within share of the width and height of each image corner."""
    out = [False] * 4
    for d in dets:
        for dot in d.dots:
            near_u = (dot["u"] < share * cam.width, dot["u"] > (1 - share) * cam.width)
            near_v = (dot["v"] < share * cam.height, dot["v"] > (1 - share) * cam.height)
            for c in range(4):
                out[c] |= near_u[c % 2] and near_v[c // 2]
    return tuple(out)
