"""Dot candidates (dc_find_blobs through _native.find_blobs) against the
renderer's ground truth on the issue's renders: noise sigma 2, blur 0.8 px,
uneven light, dot radius 8 to 40 px, tilts up to 50 degrees, k1 = -0.3.

The reference is the centre of the ellipse fitted to each dot's exact
projected boundary (truth u_contour, v_contour): the detector applies no
perspective bias correction, so that is what its ellipse centre estimates."""

from __future__ import annotations

import numpy as np
import pytest
from detect_views import make_views, render
from dotcal import _native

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


def _errors(views) -> tuple[np.ndarray, int]:
    errors = []
    complete = 0
    for view in views:
        image, truth = render(view)
        blobs = _native.find_blobs(image)
        idx, dist = _match(blobs, truth)
        # every dot found, each by its own candidate, and nothing else taken
        assert np.all(dist < 1.0), f"{view.target}: a dot has no candidate"
        assert len(set(idx.tolist())) == len(idx)
        complete += len(blobs) == len(idx)
        errors.append(dist)
    return np.concatenate(errors), complete


def test_centres_at_1280_meet_the_issue_precision() -> None:
    err, complete = _errors(VIEWS_1280)
    rms, worst = float(np.sqrt(np.mean(err**2))), float(err.max())
    print(f"1280x960: {len(err)} dots, RMS {rms:.4f} px, max {worst:.4f} px")
    assert complete == len(VIEWS_1280)  # no clutter candidates on clean renders
    assert rms <= 0.008
    assert worst <= 0.04


def test_centres_at_2592_meet_the_issue_precision() -> None:
    err, complete = _errors(VIEWS_2592)
    rms, worst = float(np.sqrt(np.mean(err**2))), float(err.max())
    print(f"2592x1944: {len(err)} dots, RMS {rms:.4f} px, max {worst:.4f} px")
    assert complete == len(VIEWS_2592)
    assert rms <= 0.008
    assert worst <= 0.04


def test_shape_and_quality_fields_agree_with_the_truth() -> None:
    view = VIEWS_1280[3]
    image, truth = render(view)
    blobs = _native.find_blobs(image)
    idx, _ = _match(blobs, truth)
    for j, i in enumerate(idx):
        b = blobs[i]
        major, minor = float(truth["major"][j]), float(truth["minor"][j])
        # the gradient maximum of a blurred dot sits slightly inside its edge
        assert -0.6 - 6.0 / major < b["major"] - major < 0.1
        assert -0.6 - 6.0 / minor < b["minor"] - minor < 0.1
        if minor < 0.9 * major:
            diff = (b["angle_deg"] - float(truth["angle_deg"][j]) + 90.0) % 180.0 - 90.0
            assert abs(diff) < 2.0
        assert b["polarity"] == "dark"
        assert 60 < b["contrast"] < 200  # rendered dark 40 on bright 210, uneven light
        assert 0 < b["residual"] < 0.1
        assert b["edge_points"] >= 2 * minor


def test_light_dots_are_found_with_their_polarity() -> None:
    view = VIEWS_1280[5]
    image, truth = _native.render_board(
        view.camera, view.target, view.rvec, view.tvec, light_dots=True, seed=view.seed
    )
    for polarity in ("any", "light"):
        blobs = _native.find_blobs(image, polarity=polarity)
        _, dist = _match(blobs, truth)
        assert np.all(dist < 0.05)
        assert all(b["polarity"] == "light" for b in blobs)
    assert _native.find_blobs(image, polarity="dark") == []


@pytest.mark.parametrize("fill", [0, 128, 255])
def test_featureless_frames_give_no_candidates(fill: int) -> None:
    assert _native.find_blobs(np.full((480, 640), fill, np.uint8)) == []
    assert _native.find_blobs(np.full((1, 1), fill, np.uint8)) == []
