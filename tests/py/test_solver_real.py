"""Real photographs (no truth; published reference intrinsics, see tests/data/real/)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from dotcal.calibration.detect import detect_images
from dotcal.calibration.solve import solve_detections
from real_data import BOOFCV_FILES, BOOFCV_SPEC, RCT_FILES, RCT_SPEC, require


@pytest.fixture(scope="module")
def boofcv():
    dets = detect_images(require(BOOFCV_FILES), BOOFCV_SPEC)
    return dets, solve_detections(dets, BOOFCV_SPEC)


def test_boofcv_uses_every_view(boofcv) -> None:
    """Every view: the board is whole in all six (in image00000 its bottom
    row comes within 5 px of the frame's edge, and dots are measured to it)."""
    _, r = boofcv
    assert len(r["views"]) == 6
    assert all(v["used"] for v in r["views"])


def test_boofcv_agrees_with_opencv_on_the_same_points(boofcv) -> None:
    dets, r = boofcv
    obj, img = _boofcv_points(dets)
    _, k, _, _, _ = cv2.calibrateCamera(obj, img, (640, 480), None, None)
    assert r["camera"]["fx"] == pytest.approx(k[0, 0], rel=0.01)
    assert r["camera"]["fy"] == pytest.approx(k[1, 1], rel=0.01)


def _boofcv_points(dets) -> tuple[list[np.ndarray], list[np.ndarray]]:
    obj = [
        np.stack([d.view["col"] * 25, d.view["row"] * 25, 0 * d.view["row"]], 1).astype(np.float32)
        for d in dets
        if d.view is not None
    ]
    img = [np.stack([d.view["u"], d.view["v"]], 1).astype(np.float32) for d in dets if d.view is not None]
    return obj, img


def test_boofcv_photos_contradict_the_other_boards_702_px(boofcv) -> None:
    """One could expect fx within 1% of 702, the value this camera's OTHER
    boards give. These photos fit fx ~456 (OpenCV too, above; k1 ~ 0 where
    the other boards give -0.25), and holding fx = fy = 702 leaves residuals
    many times the free fit's: another zoom setting, not a solver error."""
    dets, r = boofcv
    obj, img = _boofcv_points(dets)
    guess = np.array([[702.0, 0, 320.0], [0, 702.0, 240.0], [0, 0, 1]])
    flags = cv2.CALIB_USE_INTRINSIC_GUESS | cv2.CALIB_FIX_FOCAL_LENGTH
    rms_702, _, _, _, _ = cv2.calibrateCamera(obj, img, (640, 480), guess, None, flags=flags)
    # Far from the other boards' 702 px (the value itself is checked against
    # OpenCV on the same points above, not against this code's earlier fit).
    assert r["camera"]["fx"] < 0.8 * 702.0
    assert rms_702 > 4.0 * r["rms_px"]


def test_rct_matches_the_published_intrinsics() -> None:
    dets = detect_images(require(RCT_FILES), RCT_SPEC)
    r = solve_detections(dets, RCT_SPEC)
    assert r["camera"]["fx"] == pytest.approx(542.324, rel=0.005)
    assert r["camera"]["fy"] == pytest.approx(543.515, rel=0.005)
    assert sum(v["used"] for v in r["views"]) >= 9
