"""Dot candidates (dc_find_blobs through _native.find_blobs) against the
renderer's ground truth on the benchmark renders: noise sigma 2, blur 0.8 px,
uneven light, dot radius 8 to 40 px, tilts up to 50 degrees, k1 = -0.3.

The reference is the centre of the ellipse fitted to each dot's exact
projected boundary (truth u_contour, v_contour): the detector applies no
perspective bias correction, so that is what its ellipse centre estimates.

Bounds, measured over 30 view sets of each size (make_views seeds 31, 2024 and
100-127 at 1280x960, 20 views each; 32, 77 and 200-227 at 2592x1944, 3 views each):
- centre RMS 0.0062-0.0074 px at 1280 (mean 0.0067, sd 0.0003) and 0.0037-0.0059 px
  at 2592: the bound 0.008 px is the detector's specified figure, 4 sd of the seed-to-seed spread
  above the 1280 mean;
- the worst dot 0.019-0.043 px at 1280 and 0.008-0.019 px at 2592: bound 0.06 px
  (the former 0.04 held on the default seed but not on seed 122);
- every dot found with its own candidate and nothing else, on every set.
The shape bounds are in test_shape_and_quality_fields_agree_with_the_truth.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

from detect_views import make_views, render
from dotcal import _native, _render

VIEWS_1280 = make_views(1280, 960, 20, seed=31)
VIEWS_2592 = make_views(2592, 1944, 3, seed=32)


def _match(blobs: list[dict], truth: dict) -> tuple[np.ndarray, np.ndarray]:
    """For each true dot: the index of the nearest candidate and its distance (px)."""
    bu = np.array([b["u"] for b in blobs])
    bv = np.array([b["v"] for b in blobs])
    tu = np.asarray(truth["u_contour"])
    tv = np.asarray(truth["v_contour"])
    d = np.hypot(bu[None, :] - tu[:, None], bv[None, :] - tv[:, None])
    idx = np.argmin(d, axis=1)
    return idx, d[np.arange(len(tu)), idx]


@functools.cache
def _found(size: int) -> list[tuple[dict, list[dict]]]:
    """(truth, candidates) of every view of one size; the images are not kept."""
    views = {1280: VIEWS_1280, 2592: VIEWS_2592}[size]
    out = []
    for view in views:
        image, truth = render(view)
        out.append((truth, _native.find_blobs(image)))
    return out


def _errors(size: int) -> tuple[np.ndarray, int]:
    errors = []
    complete = 0
    for truth, blobs in _found(size):
        idx, dist = _match(blobs, truth)
        # every dot found, each by its own candidate, and nothing else taken
        assert np.all(dist < 1.0), "a dot has no candidate"
        assert len(set(idx.tolist())) == len(idx)
        complete += len(blobs) == len(idx)
        errors.append(dist)
    return np.concatenate(errors), complete


@pytest.mark.parametrize("size", [1280, 2592])
def test_centres_meet_the_issue_precision(size: int) -> None:
    err, complete = _errors(size)
    rms, worst = float(np.sqrt(np.mean(err**2))), float(err.max())
    print(f"{size}: {len(err)} dots, RMS {rms:.4f} px, max {worst:.4f} px")
    assert complete == len(_found(size))  # no clutter candidates on clean renders
    assert rms <= 0.008
    assert worst <= 0.06


# Smoothing before the gradient maximum, px^2: the optics' blur 0.8^2, the pixel's
# footprint 1/12 and the 9-tap derivative kernels' own 2 (firmware/vision/subpixel.h).
SMOOTHING_PX2 = 0.8**2 + 1.0 / 12.0 + 2.0


@pytest.mark.parametrize("size", [1280, 2592])
def test_shape_and_quality_fields_agree_with_the_truth(size: int) -> None:
    """Every dot of every view. A blurred curved edge's gradient maximum lies s^2 / (2 rho)
    inside it (s^2 the smoothing, rho the radius of curvature); at the ends of the major
    axis rho = minor^2 / (2 major), so the fitted major axis is short by up to
    2 s^2 major / minor^2 and the minor by 2 s^2 minor / major^2 (2 s^2 / diameter for a
    round dot). Over 21 view sets of each size (seeds 31, 100-119 and 32, 200-219) the
    axes were at most 0.05 px shorter than that and always shorter than the truth (the
    closest by 0.005 px); the bounds allow 0.2 px beyond the model and 0.1 px above the
    truth. Angle errors reached 1.2 deg (bound 2), residuals 0.072 px (bound 0.1),
    edge points 3.5 per px of minor axis (bound 2), contrast 128-181 (bounds 60-200)."""
    s2 = SMOOTHING_PX2
    for truth, blobs in _found(size):
        idx, _ = _match(blobs, truth)
        for j, i in enumerate(idx):
            b = blobs[i]
            major, minor = float(truth["major"][j]), float(truth["minor"][j])
            assert -0.2 - 2 * s2 * major / minor**2 < b["major"] - major < 0.1
            assert -0.2 - 2 * s2 * minor / major**2 < b["minor"] - minor < 0.1
            if minor < 0.9 * major:
                diff = (b["angle_deg"] - float(truth["angle_deg"][j]) + 90.0) % 180.0 - 90.0
                assert abs(diff) < 2.0
            assert b["polarity"] == "dark"
            # rendered dark 40 on bright 210 under uneven light
            assert 60 < b["contrast"] < 200
            assert 0 < b["residual"] < 0.1
            assert b["edge_points"] >= 2 * minor


def test_light_dots_are_found_with_their_polarity() -> None:
    """The dark dots' bound: the worst light dot over the first 8 views of the 30
    1280x960 sets was 0.041 px."""
    view = VIEWS_1280[5]
    image, truth = _render.render_board(
        view.camera, view.target, view.rvec, view.tvec, light_dots=True, seed=view.seed
    )
    for polarity in ("any", "light"):
        blobs = _native.find_blobs(image, polarity=polarity)
        _, dist = _match(blobs, truth)
        assert np.all(dist < 0.06)
        assert all(b["polarity"] == "light" for b in blobs)
    assert _native.find_blobs(image, polarity="dark") == []


@pytest.mark.parametrize("fill", [0, 128, 255])
def test_featureless_frames_give_no_candidates(fill: int) -> None:
    assert _native.find_blobs(np.full((480, 640), fill, np.uint8)) == []
    assert _native.find_blobs(np.full((1, 1), fill, np.uint8)) == []
