"""dotcal.camera.Camera: one typed camera with one set of validation errors, and the
native model behind it: analytic Jacobians against finite differences of the renderer's
independent model, and unprojection's validity flag at the fold of a strong lens."""

from __future__ import annotations

import math

import numpy as np
import pytest

import sim
from dotcal import _native, _render
from dotcal.camera import Camera

WIDE = Camera(1280, 960, 640.0, 642.0, 645.3, 478.6, 0.7, (-0.3, 0.095, 0.0012, -0.0009, -0.01))
RATIONAL = Camera(
    1920,
    1080,
    700.0,
    701.5,
    962.0,
    541.0,
    0.0,
    (0.9, -0.12, 0.0015, 0.002, 0.015, 1.3, 0.05, 0.002),
)
NAMES = ("fx", "fy", "cx", "cy", "skew", "k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6")


def test_the_dict_shape_round_trips_and_the_model_follows_dist() -> None:
    d = WIDE.as_dict()
    assert list(d) == ["model", "width", "height", "fx", "fy", "cx", "cy", "skew", "dist"]
    assert d["model"] == "opencv5" and d["dist"] == list(WIDE.dist)
    assert Camera.from_dict(d) == WIDE
    assert RATIONAL.model == "rational8" and Camera.from_dict(RATIONAL.as_dict()) == RATIONAL
    four = Camera.from_dict({**d, "dist": [-0.2, 0.05, 0.001, 0.0], "fps": 15})  # extra keys ignored
    assert four.model == "opencv5" and four.dist == (-0.2, 0.05, 0.001, 0.0)
    assert np.array_equal(four.coefficients(), [-0.2, 0.05, 0.001, 0.0, 0, 0, 0, 0])
    assert Camera(64, 48, 50.0, 50.0, 32.0, 24.0).dist == ()
    assert sim.Camera is Camera  # the simulator's camera is the product's


@pytest.mark.parametrize(
    "change, words",
    [
        ({"fx": None}, "missing key 'fx'"),
        ({"fy": "5200"}, "'fy' must be a number"),
        ({"cx": True}, "'cx' must be a number"),
        ({"cy": float("nan")}, "'cy' must be finite"),
        ({"fx": -1.0}, "'fx' must be positive"),
        ({"width": 12.5}, "'width' must be a whole number"),
        ({"height": 0}, "'height' must be a whole number"),
        ({"dist": [0.1, 0.2, 0.3]}, "'dist' must have 0, 4, 5 or 8 coefficients"),
        ({"dist": "k1"}, "'dist' must be a list of numbers"),
        ({"dist": [0.1, "x", 0, 0, 0]}, "'dist' must be a list of numbers"),
        ({"model": "fisheye"}, "'model' must be 'opencv5' or 'rational8'"),
        ({"model": "rational8"}, "model 'rational8' takes 8"),
    ],
)
def test_a_bad_field_is_one_clear_error_everywhere(change: dict, words: str) -> None:
    bad = {**WIDE.as_dict(), **change}
    if change.get("fx", 0) is None:
        del bad["fx"]
    calls = [
        Camera.from_dict,
        lambda c: _native.camera_project(c, np.zeros((1, 3))),
        lambda c: _native.contour_centre_offsets(c, [0, 0, 0], [0, 0, 500], np.zeros((1, 2)), 5.0),
        lambda c: _native.board_pose(c, "dots:5x4:30", {"row": [], "col": [], "u": [], "v": []}),
        lambda c: _render.project_points(c, [0, 0, 0], [0, 0, 500], np.zeros((1, 3))),
    ]
    for call in calls:
        with pytest.raises(ValueError, match=words) as info:
            call(bad)
        assert isinstance(info.value, _native.FieldError | _render.FieldError)
    if "fx" in bad:  # built directly, the dataclass checks the same way
        with pytest.raises(ValueError, match=words):
            Camera(**bad)


def test_a_wrong_type_is_a_type_error_too() -> None:
    with pytest.raises(TypeError, match="'fy' must be a number"):
        Camera.from_dict({**WIDE.as_dict(), "fy": "5200"})


def _numeric(f, x: np.ndarray, h: np.ndarray) -> np.ndarray:
    cols = []
    for i in range(len(x)):
        d = np.zeros(len(x))
        d[i] = h[i]
        cols.append((f(x + d) - f(x - d)) / (2 * h[i]))
    return np.stack(cols, axis=-1)


@pytest.mark.parametrize("cam", [WIDE, RATIONAL], ids=["opencv5", "rational8"])
def test_analytic_jacobians_match_differences_of_the_renderers_model(
    cam: Camera,
) -> None:
    rng = np.random.default_rng(8)
    pixels = rng.uniform([0, 0], [cam.width - 1, cam.height - 1], (40, 2))
    rays, valid = cam.rays(pixels)
    assert valid.all()
    points = rays * rng.uniform(100.0, 2000.0, (len(rays), 1))
    uv, d_intr, d_point = cam.project_with_jacobians(points)
    base = np.zeros(13)
    base[:5] = [cam.fx, cam.fy, cam.cx, cam.cy, cam.skew]
    base[5 : 5 + len(cam.dist)] = cam.dist

    def render(v: np.ndarray, p: np.ndarray) -> np.ndarray:
        d = {
            "width": cam.width,
            "height": cam.height,
            "fx": v[0],
            "fy": v[1],
            "cx": v[2],
            "cy": v[3],
        }
        d |= {"skew": v[4], "dist": list(v[5:13])}
        return _render.project_points(d, [0, 0, 0], [0, 0, 0], p.reshape(-1, 3)).ravel()

    assert np.abs(uv - render(base, points).reshape(-1, 2)).max() < 1e-9
    # K enters linearly (any step is exact); the distortion's steps balance truncation and rounding
    step = np.where(np.arange(13) < 5, 1e-2 * np.abs(base).clip(1.0), 1e-6)
    numeric = _numeric(lambda v: render(v, points), base, step).reshape(-1, 2, 13)
    scale = np.abs(numeric).max(axis=(0, 1)) + 1e-3
    for j, name in enumerate(NAMES):
        err = np.abs(d_intr[:, :, j] - numeric[:, :, j]).max() / scale[j]
        assert err < 1e-6, (name, err)
    for i, p in enumerate(points[:10]):
        num = _numeric(lambda q: render(base, q), p, np.full(3, 1e-5 * np.linalg.norm(p)))
        assert np.abs(d_point[i] - num).max() < 1e-7 * np.abs(num).max(), i


def test_unprojection_is_valid_exactly_up_to_the_fold() -> None:
    # Pure k1 < 0: r_d = r (1 + k1 r^2) grows to its largest value 2/3 r* at r* = 1/sqrt(-3 k1)
    # and folds back after; beyond 2/3 r* no ray exists, before it the unfolded ray is the one.
    k1 = -0.45
    cam = Camera(1600, 1200, 600.0, 600.0, 799.5, 599.5, 0.0, (k1, 0.0, 0.0, 0.0, 0.0))
    fold = (2.0 / 3.0) / math.sqrt(-3.0 * k1)
    angles = np.linspace(0, 2 * np.pi, 50, endpoint=False)
    for radius, expect in ((0.98 * fold, True), (1.02 * fold, False)):
        pixels = np.column_stack(
            [
                cam.cx + cam.fx * radius * np.cos(angles),
                cam.cy + cam.fy * radius * np.sin(angles),
            ]
        )
        xy, valid = cam.unproject(pixels)
        assert valid.all() == expect and valid.any() == expect, radius
        if expect:
            r = np.hypot(xy[:, 0], xy[:, 1])
            assert (r < 1.0 / math.sqrt(-3.0 * k1)).all()  # the unfolded side
            assert np.abs(cam.project(np.column_stack([xy, np.ones(len(xy))])) - pixels).max() < 1e-9
        else:
            assert np.isnan(xy).all()
    assert np.isnan(cam.project(np.array([[0.0, 0.0, -1.0]]))).all()  # behind the camera: no image
