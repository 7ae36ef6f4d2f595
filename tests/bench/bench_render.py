"""Renderer benchmark: speed and coverage accuracy of dotcal's ground-truth renderer,
side by side with an OpenCV baseline on the same scenes in the same run.

The baseline draws every dot's projected outline (720-point polygon through
cv2.projectPoints, so the same lens model) filled on a canvas 8x finer than the image,
reduces it with INTER_AREA, then blurs and adds noise with OpenCV. Accuracy is
measured on distortion-free tilted views, where each dot's image is an exact ellipse:
the coverage sum of a dot must equal pi a b and its intensity centroid the ellipse
centre (computed analytically from the projected conic, not by either renderer).

Run: .venv/bin/python tests/bench/bench_render.py [--quick]
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from pathlib import Path

import cv2
import numpy as np
from rich.console import Console
from rich.table import Table

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "py"))

import sim
from dotcal import _native, _render

SCALE = 8  # baseline canvas oversampling, the renderer's default supersample


def opencv_render(
    camera: sim.Camera,
    target: str,
    pose: sim.Pose,
    noise: float,
    blur: float,
    rng: np.random.Generator,
) -> np.ndarray:
    centres, radius = sim.board_geometry(target)
    spec = _native.parse_target(target)
    k = camera.matrix().copy()
    k[:2, :] *= SCALE
    k[0, 2] += (SCALE - 1) / 2.0  # pixel centres: canvas (i*S + (S-1)/2) is image pixel i
    k[1, 2] += (SCALE - 1) / 2.0
    canvas = np.full((camera.height * SCALE, camera.width * SCALE), 90, np.uint8)
    pitch = spec["pitch_mm"]
    x0, y0 = centres.min(0) - pitch
    x1, y1 = centres.max(0) + pitch
    edge = np.linspace(0.0, 1.0, 200, endpoint=False)
    outline = np.concatenate(
        [
            np.column_stack([x0 + (x1 - x0) * edge, np.full_like(edge, y0)]),
            np.column_stack([np.full_like(edge, x1), y0 + (y1 - y0) * edge]),
            np.column_stack([x1 - (x1 - x0) * edge, np.full_like(edge, y1)]),
            np.column_stack([np.full_like(edge, x0), y1 - (y1 - y0) * edge]),
        ]
    )

    def project(xy: np.ndarray) -> np.ndarray:
        pts = np.column_stack([xy, np.zeros(len(xy))])
        uv, _ = cv2.projectPoints(pts, pose.rvec, pose.tvec, k, camera.dist_array())
        return np.round(uv[:, 0, :] * 16).astype(np.int32)  # 4 fractional bits

    cv2.fillPoly(canvas, [project(outline)], 210, lineType=cv2.LINE_8, shift=4)
    a = np.linspace(0.0, 2.0 * math.pi, 720, endpoint=False)
    ring = np.column_stack([np.cos(a), np.sin(a)]) * radius
    polys = [project(c + ring) for c in centres]
    cv2.fillPoly(canvas, polys, 40, lineType=cv2.LINE_8, shift=4)
    img = cv2.resize(canvas, (camera.width, camera.height), interpolation=cv2.INTER_AREA).astype(np.float32)
    if blur > 0:
        img = cv2.GaussianBlur(img, (0, 0), blur)
    if noise > 0:
        img += rng.normal(0.0, noise, img.shape).astype(np.float32)
    return np.clip(np.round(img), 0, 255).astype(np.uint8)


def conic_centres(camera: sim.Camera, target: str, pose: sim.Pose) -> np.ndarray:
    centres, radius = sim.board_geometry(target)
    rot = sim.rotation_matrix(pose.rvec)
    h = camera.matrix() @ np.column_stack([rot[:, 0], rot[:, 1], pose.tvec])
    hi = np.linalg.inv(h)
    out = []
    for x, y in centres:
        c = (
            hi.T
            @ np.array(
                [
                    [1.0, 0.0, -x],
                    [0.0, 1.0, -y],
                    [-x, -y, x * x + y * y - radius * radius],
                ]
            )
            @ hi
        )
        out.append(np.linalg.solve(c[:2, :2], -c[:2, 2]))
    return np.array(out)


def accuracy(image: np.ndarray, truth: dict, centres: np.ndarray) -> tuple[float, float]:
    """Worst relative area error and worst centroid error (px) over the dots."""
    w = (210.0 - image.astype(np.float64)) / 170.0
    worst_area = worst_c = 0.0
    for k in range(len(truth["row"])):
        half = int(truth["major"][k] / 2) + 4
        i0, j0 = round(centres[k][0]), round(centres[k][1])
        win = w[j0 - half : j0 + half + 1, i0 - half : i0 + half + 1]
        jj, ii = np.mgrid[j0 - half : j0 + half + 1, i0 - half : i0 + half + 1]
        total = win.sum()
        area = math.pi * truth["major"][k] * truth["minor"][k] / 4.0
        worst_area = max(worst_area, abs(total / area - 1.0))
        cu, cv = (win * ii).sum() / total, (win * jj).sum() / total
        worst_c = max(worst_c, math.hypot(cu - centres[k][0], cv - centres[k][1]))
    return worst_area, worst_c


def timed(fn, repeat: int) -> tuple[float, float]:
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return times[0], statistics.median(times[1:] if len(times) > 1 else times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer views")
    args = parser.parse_args()
    n_views = 3 if args.quick else 6
    console = Console(width=150)

    speed = Table(title="Render time per frame, ms (median over views; first call includes the camera cache)")
    for col in [
        "rig",
        "size",
        "dots",
        "dotcal first",
        "dotcal median",
        "dotcal truth only",
        "OpenCV 8x median",
    ]:
        speed.add_column(col, justify="right")
    rigs = [
        ("wide_angle", sim.wide_angle_rig(n_views=n_views)),
        ("detector 1280", sim.detector_rig(1280, 960, n_views=n_views)),
        ("seed", sim.seed_rig(n_views=n_views)),
        ("detector 2592", sim.detector_rig(2592, 1944, n_views=n_views)),
    ]
    rng = np.random.default_rng(0)
    for name, rig in rigs:
        cam = rig.camera.to_dict()
        ours, base, truth_t = [], [], []
        first = None
        for k, pose in enumerate(rig.poses):
            t = time.perf_counter()
            _render.render_board(cam, rig.target, pose.rvec, pose.tvec, seed=k + 1)
            dt = time.perf_counter() - t
            if first is None:
                first = dt
            ours.append(dt)
            _, med = timed(
                lambda p=pose, c=cam, t=rig.target: _render.ideal_contour_centres(c, t, p.rvec, p.tvec),
                2,
            )
            truth_t.append(med)
        # Repeat the views once more: the steady state of an emulator streaming frames.
        ours = []
        for k, pose in enumerate(rig.poses):
            t = time.perf_counter()
            _render.render_board(cam, rig.target, pose.rvec, pose.tvec, seed=k + 1)
            ours.append(time.perf_counter() - t)
        for pose in rig.poses[: max(2, n_views // 2)]:
            t = time.perf_counter()
            opencv_render(rig.camera, rig.target, pose, 2.0, 0.8, rng)
            base.append(time.perf_counter() - t)
        dots = len(_native.target_object_points(rig.target))
        speed.add_row(
            name,
            f"{rig.camera.width}x{rig.camera.height}",
            str(dots),
            f"{first * 1e3:.1f}",
            f"{statistics.median(ours) * 1e3:.1f}",
            f"{statistics.median(truth_t) * 1e3:.2f}",
            f"{statistics.median(base) * 1e3:.0f}",
        )
    console.print(speed)

    acc = Table(
        title="Coverage accuracy, distortion-free tilted views, no blur/noise/light (worst over dots)"
    )
    for col in [
        "renderer",
        "views",
        "dot radius px",
        "area error",
        "centroid error px",
    ]:
        acc.add_column(col, justify="right")
    camera = sim.Camera(1280, 960, 1100.0, 1100.0, 639.5, 479.5)
    target = "dots:8x6:24:d9.6"
    poses = sim.random_board_poses(
        camera,
        target,
        n_views,
        distance_mm=(300.0, 700.0),
        max_tilt_deg=45.0,
        rng=np.random.default_rng(5),
    )
    rows: dict[str, list[tuple[float, float]]] = {
        "dotcal (supersample 8)": [],
        "OpenCV 8x fillPoly + INTER_AREA": [],
    }
    radii = []
    for pose in poses:
        image, truth = _render.render_board(
            camera.to_dict(), target, pose.rvec, pose.tvec, noise=0, blur=0, light=0
        )
        centres = conic_centres(camera, target, pose)
        radii.extend(truth["major"] / 2)
        rows["dotcal (supersample 8)"].append(accuracy(image, truth, centres))
        base = opencv_render(camera, target, pose, 0.0, 0.0, rng)
        rows["OpenCV 8x fillPoly + INTER_AREA"].append(accuracy(base, truth, centres))
    for name, vals in rows.items():
        acc.add_row(
            name,
            str(len(vals)),
            f"{min(radii):.1f}-{max(radii):.1f}",
            f"{max(v[0] for v in vals) * 100:.3f} %",
            f"{max(v[1] for v in vals):.4f}",
        )
    console.print(acc)
    console.print(
        "Both images are rounded to uint8; the area and centroid references are analytic "
        "(pi a b and the projected conic's centre)."
    )


if __name__ == "__main__":
    main()
