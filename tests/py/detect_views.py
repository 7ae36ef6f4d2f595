"""Rendered detector views (the benchmark's kind), shared by the detector tests
and tests/bench/bench_detect.py: noise sigma 2, blur 0.8 px, uneven light,
dot radius 8 to 40 px, tilts up to 50 degrees, barrel distortion k1 = -0.3,
the whole board in view. Poses are drawn from a seeded generator, so every
run renders the same images."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dotcal import _native, _render

# Boards of several shapes and dot-to-pitch ratios; (spec, dot radius mm).
TARGETS = (
    ("dots:10x8:25:d15", 7.5),
    ("dots:14x10:15:d7.5", 3.75),
    ("dots:7x5:40:d24", 12.0),
    ("dots:10x10:25.4:d10:marker", 5.0),
    ("adots:4x11:20:d10", 5.0),
    ("dots:8x6:24:d9.6", 4.8),
    ("dots:5x4:30:d18", 9.0),
)


@dataclass
class View:
    camera: dict
    target: str
    rvec: np.ndarray
    tvec: np.ndarray
    radius_px: float
    tilt_deg: float
    seed: int


def camera_for(width: int, height: int) -> dict:
    """A wide-angle camera with strong barrel distortion (k1 = -0.3)."""
    f = 1.17 * width
    return {
        "width": width,
        "height": height,
        "fx": f,
        "fy": f,
        "cx": width / 2 - 0.5 + 3.3,
        "cy": height / 2 - 0.5 - 2.1,
        "skew": 0.0,
        "dist": [-0.3, 0.0, 0.0, 0.0],
    }


def _rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    axis = axis / np.linalg.norm(axis)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * (k @ k)


def _rvec(r: np.ndarray) -> np.ndarray:
    angle = np.arccos(np.clip((np.trace(r) - 1) / 2, -1, 1))
    if angle < 1e-12:
        return np.zeros(3)
    w = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]]) / (2 * np.sin(angle))
    return w * angle


def board_points(target: str) -> np.ndarray:
    return np.array([(x, y, 0.0) for _, _, x, y in _native.target_object_points(target)])


def make_views(
    width: int, height: int, count: int, seed: int, targets: tuple[tuple[str, float], ...] = TARGETS
) -> list[View]:
    """count views with the whole board inside the frame (with a margin), of the
    targets (spec, dot radius mm) in turn."""
    rng = np.random.default_rng(seed)
    camera = camera_for(width, height)
    views: list[View] = []
    attempts = 0
    while len(views) < count:
        attempts += 1
        if attempts > 200 * count:
            raise RuntimeError("cannot place boards in view")
        spec, radius_mm = targets[len(views) % len(targets)]
        pts = board_points(spec)
        # the largest radius at which this board still fits the frame
        extent = pts.max(axis=0) - pts.min(axis=0) + 2 * radius_mm
        fit = 0.9 * min(width / extent[0], height / extent[1]) * radius_mm * 1280 / width
        radius_px = float(rng.uniform(8, max(8.5, min(40.0, fit)))) * width / 1280
        tilt = float(rng.uniform(0, 50)) if len(views) % 4 else 50.0
        axis_deg = rng.uniform(0, 180)
        spin = rng.uniform(0, 2 * np.pi)
        centre = (pts.min(axis=0) + pts.max(axis=0)) / 2
        z = camera["fx"] * radius_mm / radius_px
        axis = np.array([np.cos(np.radians(axis_deg)), np.sin(np.radians(axis_deg)), 0.0])
        r = _rotation(axis, np.radians(tilt)) @ _rotation(np.array([0.0, 0, 1]), spin)
        # off-centre placement within the room the board leaves in the frame
        room = 0.45 * max(0.0, 1.0 - radius_px * 1280 / width / fit)
        shift = rng.uniform(-room, room, 2) * z * np.array([width, height]) / camera["fx"]
        t = np.array([shift[0], shift[1], z]) - r @ centre
        rvec = _rvec(r)
        # the dots' outlines (centre +- radius, both axes) must be in view
        offsets = np.array([[0, 0, 0], [1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0]]) * radius_mm * 2.2
        outline = (pts[:, None, :] + offsets[None]).reshape(-1, 3)
        uv = _render.project_points(camera, rvec, t, outline)
        margin = 4
        if not np.all(np.isfinite(uv)):
            continue
        if uv[:, 0].min() < margin or uv[:, 1].min() < margin:
            continue
        if uv[:, 0].max() > width - 1 - margin or uv[:, 1].max() > height - 1 - margin:
            continue
        # keep the radius range (8-40 px) after perspective and distortion
        truth = _render.ideal_contour_centres(camera, spec, rvec, t)
        if not truth["visible"].all():
            continue
        if truth["major"].max() / 2 > 40 * width / 1280 * 1.3:
            continue
        views.append(View(camera, spec, rvec, t, radius_px, tilt, int(rng.integers(1, 2**31))))
    return views


def render_pose(
    camera: dict, target: str, rvec: np.ndarray, tvec: np.ndarray, seed: int
) -> tuple[np.ndarray, dict]:
    """The benchmark's render conditions: noise 2, blur 0.8, uneven light."""
    return _render.render_board(camera, target, rvec, tvec, noise=2.0, blur=0.8, light=0.3, seed=seed)


def render(view: View) -> tuple[np.ndarray, dict]:
    """(image, truth) of a view, rendered as render_pose does."""
    return render_pose(view.camera, view.target, view.rvec, view.tvec, view.seed)


def match_to_truth(dots: list[dict], truth: dict, max_px: float = 2.0) -> np.ndarray:
    """Index of the truth dot nearest to each detected dot (-1 if none is
    within max_px of its ideal contour centre)."""
    return nearest(dots, np.asarray(truth["u_contour"]), np.asarray(truth["v_contour"]), max_px)


def nearest(dots: list[dict], tu: np.ndarray, tv: np.ndarray, max_px: float) -> np.ndarray:
    """Index of the point (tu, tv) nearest to each detected dot, -1 when none is within max_px."""
    out = np.full(len(dots), -1)
    for i, d in enumerate(dots):
        dist = np.hypot(tu - d["u"], tv - d["v"])
        j = int(np.argmin(dist))
        if dist[j] <= max_px:
            out[i] = j
    return out


def board_symmetries(cols: int, rows: int, kind: str) -> list:
    """The board's proper symmetries as maps (row, col) -> (row, col).

    Plain symmetric boards: the half turn (and quarter turns if square).
    adots boards: the half turn when the row count is even, else none.
    """
    ident = [lambda r, c: (r, c)]
    half = [lambda r, c: (rows - 1 - r, cols - 1 - c)]
    if kind == "adots":
        return ident + (half if rows % 2 == 0 else [])
    syms = ident + half
    if cols == rows:
        syms += [lambda r, c: (c, cols - 1 - r), lambda r, c: (rows - 1 - c, r)]
    return syms


def convention_score(x: np.ndarray, y: np.ndarray, square: bool) -> float:
    """The documented orientation convention of grid.h for boards whose
    symmetry leaves it open: +X (image vector along a row) and +Y (down the
    rows) should point along (+u) and (+v) for square boards, along the
    (+u, +v) diagonal and its right-handed partner (-u, +v) otherwise.
    The detector's choice maximises this."""
    dx, dy = (
        (np.array([1.0, 0.0]), np.array([0.0, 1.0]))
        if square
        else (np.array([1.0, 1.0]), np.array([-1.0, 1.0]))
    )
    return float(x @ dx / np.linalg.norm(x) + y @ dy / np.linalg.norm(y))
