"""Renders of boards pushed against one border of the frame, shared by
tests/py/test_detect_border.py and tests/bench/bench_border.py.

A board is posed a little turned in plane and tilted, then slid towards one
side until its closest dot's true outline (the ideal contour's ellipse, as
the renderer's truth gives it) is `gap` px from the frame's edge: the outer
edge of the outermost pixel, half a pixel beyond its centre. A negative gap
cuts that dot by -gap px. Conditions are bench-detect's: noise 2, blur
0.8 px, uneven light, k1 = -0.3, with the blur taking in what lies beyond
the frame, as a lens does."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from detect_views import _rotation, _rvec, board_points, camera_for, render_pose
from dotcal import _render

W, H = 640, 480
SIDES = ("left", "right", "top", "bottom")
GAPS = (0.5, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0)
CUTS = (0.5, 1.5, 4.0)
PAD = 8
# (name, spec, share of the frame the board's dot centres span, in the
# dimension that binds): one of each target kind
KINDS = (
    ("dots", "dots:9x7:20:d10", 0.65),
    ("adots", "adots:4x11:20:d10", 0.75),
    ("marker", "dots:8x8:20:d10:marker", 0.65),
    ("coded", "dots:11x9:20:d9:coded", 0.7),
)


@dataclass
class BorderView:
    kind: str
    spec: str
    side: str
    gap: float  # px from the closest dot's outline to the frame; < 0: cut by -gap
    image: np.ndarray
    truth: dict


def outline_gaps(truth: dict, side: str, width: int = W, height: int = H) -> np.ndarray:
    """Each truth dot's gap (px) from its ideal outline to the frame's edge on
    side, negative when the outline crosses it; +inf for dots not rendered."""
    a, b = truth["major"] / 2, truth["minor"] / 2
    t = np.radians(truth["angle_deg"])
    hu = np.hypot(a * np.cos(t), b * np.sin(t))
    hv = np.hypot(a * np.sin(t), b * np.cos(t))
    u, v = truth["u_contour"], truth["v_contour"]
    gap = {
        "left": u - hu + 0.5,
        "right": width - 0.5 - (u + hu),
        "top": v - hv + 0.5,
        "bottom": height - 0.5 - (v + hv),
    }[side]
    return np.where(np.isfinite(gap), gap, np.inf)


def min_gap(truth: dict, width: int = W, height: int = H) -> np.ndarray:
    """Each dot's gap to the nearest side of the frame."""
    return np.min([outline_gaps(truth, s, width, height) for s in SIDES], axis=0)


def _pose(spec: str, fraction: float, seed: int) -> tuple[dict, np.ndarray, np.ndarray]:
    """A camera and a board pose spanning `fraction` of the frame, centred,
    turned 2-6 degrees in plane and tilted 5 to 15."""
    rng = np.random.default_rng(seed)
    camera = camera_for(W, H)
    pts = board_points(spec)
    extent = pts.max(axis=0) - pts.min(axis=0)
    z = camera["fx"] * max(extent[0] / (fraction * W), extent[1] / (fraction * H))
    spin = np.radians(rng.uniform(2, 6) * rng.choice([-1, 1]))
    axis = np.array([np.cos(a := rng.uniform(0, np.pi)), np.sin(a), 0.0])
    r = _rotation(axis, np.radians(rng.uniform(5, 15))) @ _rotation(np.array([0.0, 0, 1]), spin)
    t = np.array([0.0, 0.0, z]) - r @ ((pts.min(axis=0) + pts.max(axis=0)) / 2)
    return camera, _rvec(r), t


def border_view(kind: str, side: str, gap: float, seed: int = 5) -> BorderView:
    """The view of kind pushed against side until its closest dot's outline
    is gap px from the frame (cut by -gap when negative)."""
    name, spec, fraction = next(k for k in KINDS if k[0] == kind)
    camera, rvec, tvec = _pose(spec, fraction, seed)
    axis = np.array([1.0, 0, 0]) if side in ("left", "right") else np.array([0, 1.0, 0])

    def off(d: float) -> float:  # the closest gap with the board moved d mm along axis, minus gap
        truth = _render.ideal_contour_centres(camera, spec, rvec, tvec + d * axis)
        return float(np.min(outline_gaps(truth, side))) - gap

    # Newton's method on a smooth, monotonic function: a few steps to 1e-6 px
    d, step = 0.0, 1e-3
    for _ in range(20):
        f = off(d)
        if abs(f) < 1e-7:
            break
        d -= f * step / (off(d + step) - f)
    # Rendered PAD px wider all round and cropped: a camera's optics blur in
    # what lies beyond its frame (the renderer repeats its border pixels there).
    big = dict(camera, width=W + 2 * PAD, height=H + 2 * PAD, cx=camera["cx"] + PAD, cy=camera["cy"] + PAD)
    image, truth = render_pose(big, spec, rvec, tvec + d * axis, seed)
    for key in ("u_centre", "u_contour", "v_centre", "v_contour"):
        truth[key] = truth[key] - PAD
    return BorderView(name, spec, side, gap, np.ascontiguousarray(image[PAD : PAD + H, PAD : PAD + W]), truth)
