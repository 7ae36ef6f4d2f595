"""Plausible calibration results for the export/report/station tests, built without the solver.

The camera and poses are the renderer's rig (ground truth); each dot's observed
centre is the true projection plus a smooth "contour bias" and Gaussian noise
of known size, so every figure the result carries (RMS, per-view RMS, physical
error, radius spread) is computed here from known quantities, the way the
solver defines it, and the code under test must reproduce it.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

import sim
from dotcal import _native, _render

RATIONAL_DIST = (-0.30, 0.12, 0.0008, -0.0005, -0.025, 0.01, -0.004, 0.002)


def make_result(
    model: str = "opencv5",
    n_views: int = 6,
    noise_px: float = 0.05,
    noisy_view: int | None = 2,
    seed: int = 0,
) -> dict[str, Any]:
    """A result dict in `dotcal calibrate`'s JSON shape; view `noisy_view` gets 6x the noise."""
    rig = sim.wide_angle_rig(n_views=n_views, seed=7)
    camera = rig.camera
    cam = camera.to_dict()
    if model == "rational8":
        cam["dist"] = list(RATIONAL_DIST)
    rng = np.random.default_rng(seed)
    spec = _native.parse_target(rig.target)
    points = _native.target_object_points(rig.target)
    board = np.array([(x, y, 0.0) for _, _, x, y in points])
    radius_mm = spec["diameter_mm"] / 2.0
    views, dots = [], []
    sum2 = sum2_raw = 0.0
    errors = []
    for k, pose in enumerate(rig.poses):
        proj = _render.project_points(cam, pose.rvec, pose.tvec, board)
        # A smooth bias that grows towards the image corners, like the contour-centre offset.
        offset = 0.02 * (proj - [cam["cx"], cam["cy"]]) / cam["fx"]
        sigma = noise_px * (6.0 if k == noisy_view else 1.0)
        noise = rng.normal(0.0, sigma, proj.shape)
        observed = proj + offset + noise
        depth = (sim.rotation_matrix(pose.rvec) @ board.T).T[:, 2] + pose.tvec[2]
        v2 = v2_raw = 0.0
        for i, (row, col, x, y) in enumerate(points):
            err = rng.normal(0.0, 0.01, 2)
            r_mm = radius_mm + rng.normal(0.0, 0.02)
            raw = noise[i] + offset[i]
            dots.append(
                {
                    "view": k,
                    "row": int(row),
                    "col": int(col),
                    "u": float(observed[i, 0]),
                    "v": float(observed[i, 1]),
                    "u_corrected": float(observed[i, 0] - offset[i, 0]),
                    "v_corrected": float(observed[i, 1] - offset[i, 1]),
                    "offset_u": float(offset[i, 0]),
                    "offset_v": float(offset[i, 1]),
                    "residual_u": float(noise[i, 0]),
                    "residual_v": float(noise[i, 1]),
                    "residual_px": float(np.hypot(*noise[i])),
                    "residual_raw_px": float(np.hypot(*raw)),
                    "radius_px": float(r_mm * cam["fx"] / depth[i]),
                    "radius_mm": float(r_mm),
                    "x_mm": float(x + err[0]),
                    "y_mm": float(y + err[1]),
                    "x_nominal_mm": float(x),
                    "y_nominal_mm": float(y),
                    "outlier": False,
                    "file": f"view{k:02d}.png",
                }
            )
            errors.append(float(np.hypot(*err)))
            v2 += float(noise[i] @ noise[i])
            v2_raw += float(raw @ raw)
        n = len(points)
        views.append(
            {
                "file": f"view{k:02d}.png",
                "used": True,
                "rms_px": math.sqrt(v2 / n),
                "rms_raw_px": math.sqrt(v2_raw / n),
                "rvec": [float(a) for a in pose.rvec],
                "tvec": [float(a) for a in pose.tvec],
                "dots": n,
            }
        )
        sum2 += v2
        sum2_raw += v2_raw
    count = len(dots)
    errs = np.array(errors)
    radii_px = np.array([d["radius_px"] for d in dots])
    radii_mm = np.array([d["radius_mm"] for d in dots])
    n_dist = len(cam["dist"])
    return {
        "camera": {"model": model, **cam},
        "std": {
            "fx": 0.31,
            "fy": 0.29,
            "cx": 0.22,
            "cy": 0.2,
            "skew": None,
            "dist": [1e-4] * n_dist,
        },
        "rms_px": math.sqrt(sum2 / count),
        "rms_raw_px": math.sqrt(sum2_raw / count),
        "sigma_px": noise_px,
        "views": views,
        "physical_error_mm": {
            "mean": float(errs.mean()),
            "rms": float(np.sqrt(np.mean(errs**2))),
            "max": float(errs.max()),
        },
        "radius_mean_px": float(radii_px.mean()),
        "radius_std_px": float(radii_px.std(ddof=1)),
        "radius_mean_mm": float(radii_mm.mean()),
        "radius_std_mm": float(radii_mm.std(ddof=1)),
        "distortion_pct": 12.0,
        "notes": [],
        "dots": dots,
        "serial": "CAM-0001",
        "firmware": "dotcamd 0.1.0",
    }
