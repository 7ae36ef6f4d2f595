"""The product's camera model (the solver's C++, dotcal.camera) against the ground-truth
renderer's own copy (firmware/hal/emu/render/camera_model.c, dotcal._render): the two are
written independently, so wherever they agree to 1e-9 px the oracle of every accuracy
test checks the model that is flashed into cameras.

Every supported form, with strong radial and tangential terms: OpenCV's 5 coefficients,
the 4-coefficient form (k3 = 0), the rational 8. Over a dense grid of the whole image,
corners included: the rays the renderer gives the pixels are projected by both models,
and both models unproject the pixels.
"""

from __future__ import annotations

import numpy as np
import pytest

from dotcal import _render
from dotcal.camera import Camera, pixel_grid

TOLERANCE_PX = 1e-9

CAMERAS = {
    # a barrel lens close to folding in its corners, which it moves by 350 px
    "opencv5": Camera(1280, 960, 640.0, 642.0, 645.3, 478.6, 0.0, (-0.31, 0.1, 0.0015, -0.0012, -0.01)),
    "opencv4": Camera(1600, 1200, 900.0, 905.0, 801.2, 596.7, 0.0, (-0.24, 0.07, -0.003, 0.0025)),
    # a fisheye-like rational lens: numerator and denominator both strong
    "rational8": Camera(
        1920,
        1080,
        700.0,
        701.5,
        962.0,
        541.0,
        0.4,
        (0.9, -0.12, 0.0015, 0.002, 0.015, 1.3, 0.05, 0.002),
    ),
}


def _grid(cam: Camera) -> np.ndarray:
    return pixel_grid(cam.width, cam.height, 8)


@pytest.mark.parametrize("name", list(CAMERAS))
def test_projection_of_the_renderers_rays_agrees(name: str) -> None:
    cam = CAMERAS[name]
    pixels = _grid(cam)
    xy = _render.undistort_points(cam.as_dict(), pixels)
    assert np.isfinite(xy).all(), "the renderer must invert its model over the whole image"
    depth = np.linspace(50.0, 5000.0, len(xy))[:, None]  # any depth: a ray is a ray
    points = np.column_stack([xy, np.ones(len(xy))]) * depth
    ours = cam.project(points)
    theirs = _render.project_points(cam.as_dict(), [0, 0, 0], [0, 0, 0], points)
    worst = np.abs(ours - theirs).max()
    assert worst < TOLERANCE_PX, worst
    # and both land on the pixel the ray came from (the renderer's inversion is exact)
    assert np.abs(ours - pixels).max() < TOLERANCE_PX


@pytest.mark.parametrize("name", list(CAMERAS))
def test_unprojection_agrees(name: str) -> None:
    cam = CAMERAS[name]
    pixels = _grid(cam)
    ours, valid = cam.unproject(pixels)
    theirs = _render.undistort_points(cam.as_dict(), pixels)
    assert valid.all() and np.isfinite(theirs).all()
    # normalised coordinates to pixels: the focal length is the scale of an error
    worst = np.abs((ours - theirs) * [cam.fx, cam.fy]).max()
    assert worst < TOLERANCE_PX, worst


@pytest.mark.parametrize("name", list(CAMERAS))
def test_distortion_agrees_where_the_renderer_projects(name: str) -> None:
    cam = CAMERAS[name]
    rng = np.random.default_rng(5)
    xy = rng.uniform(-0.9, 0.9, (2000, 2))
    distorted = cam.distort(xy)
    # the renderer exposes its distortion only through projection: K applied to distorted points
    uv = _render.project_points(cam.as_dict(), [0, 0, 0], [0, 0, 0], np.column_stack([xy, np.ones(len(xy))]))
    ours = cam.without_distortion().project(np.column_stack([distorted, np.ones(len(xy))]))
    assert np.abs(ours - uv).max() < TOLERANCE_PX


def test_the_renderer_and_the_model_refuse_the_same_cameras() -> None:
    good = CAMERAS["opencv5"].as_dict()
    for bad, field in (
        ({k: v for k, v in good.items() if k != "fx"}, "fx"),
        ({**good, "fy": "600"}, "fy"),
        ({**good, "cx": True}, "cx"),
        ({**good, "dist": [0.1, 0.2, 0.3]}, "dist"),
        ({**good, "width": 0}, "width"),
        ({**good, "model": "rational8"}, "model"),
    ):
        for convert in (
            Camera.from_dict,
            lambda d: _render.undistort_points(d, np.zeros((1, 2))),
        ):
            with pytest.raises(ValueError, match=field):
                convert(bad)
