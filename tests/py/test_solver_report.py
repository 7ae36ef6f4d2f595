"""The seed paper's report on the seed replica, checked against the renderer's truth."""

from __future__ import annotations

import numpy as np
import pytest

import solver_synth as ss
from dotcal import _native
from dotcal.calibration.detect import detection_to_view
from dotcal.calibration.solve import to_json
from dotcal.camera import as_camera, pixel_grid


@pytest.fixture(scope="module")
def seed_result():
    rig, _, dets = ss.rendered_detections("seed")
    cam = rig.camera.to_dict()
    r = _native.calibrate([detection_to_view(d) for d in dets], rig.target, cam["width"], cam["height"])
    return rig, r


def true_distortion_pct(cam) -> float:
    px = pixel_grid(cam["width"], cam["height"], 32)
    xy = as_camera(cam).unproject(px)[0]
    rd = np.linalg.norm(as_camera(cam).distort(xy), axis=1)
    ru = np.linalg.norm(xy, axis=1)
    keep = ru > 1e-3
    return float(100 * np.max(np.abs(rd[keep] - ru[keep]) / ru[keep]))


def test_report_has_the_papers_figures(seed_result) -> None:
    _, r = seed_result
    files = [f"view{i}.png" for i in range(len(r["views"]))]
    j = to_json(r, files)
    for key in (
        "physical_error_mm",
        "radius_std_px",
        "radius_std_mm",
        "distortion_pct",
        "dots",
        "views",
        "std",
    ):
        assert key in j
    assert {"mean", "rms", "max"} <= set(j["physical_error_mm"])
    dot = j["dots"][0]
    for key in (
        "view",
        "row",
        "col",
        "u",
        "v",
        "u_corrected",
        "v_corrected",
        "radius_px",
        "radius_mm",
    ):
        assert key in dot
    for key in ("x_mm", "y_mm", "residual_px"):
        assert key in dot
    assert len(j["dots"]) == sum(v["dots"] for v in j["views"])


def test_radius_matches_the_printed_dots(seed_result) -> None:
    rig, r = seed_result
    true_radius = _native.parse_target(rig.target)["diameter_mm"] / 2
    assert r["radius_mean_mm"] == pytest.approx(true_radius, rel=0.01)
    assert r["radius_std_mm"] < 0.01 * true_radius
    # in px the radius varies with distance and tilt, as in the paper's table
    assert r["radius_std_px"] > 0.3


def test_physical_error_is_small_and_measured_against_the_nominal_board(
    seed_result,
) -> None:
    _, r = seed_result
    dots = r["dots"]
    err = np.hypot(dots["x_mm"] - dots["x_nominal_mm"], dots["y_mm"] - dots["y_nominal_mm"])
    assert r["physical_error_mm"]["mean"] == pytest.approx(err.mean(), rel=1e-9)
    assert r["physical_error_mm"]["max"] == pytest.approx(err.max(), rel=1e-9)
    # detector noise of a few thousandths of a px at ~0.13 mm/px
    assert r["physical_error_mm"]["mean"] < 0.005


def test_distortion_percent_matches_the_true_camera(seed_result) -> None:
    rig, r = seed_result
    truth = true_distortion_pct(rig.camera.to_dict())
    assert r["distortion_pct"] == pytest.approx(truth, rel=0.15)


def test_worst_views_are_named() -> None:
    cam = ss.WIDE_ANGLE
    views = ss.as_solver_views(
        ss.make_views(cam, ss.WIDE_ANGLE_TARGET, 8, 45, seed=5, samples=64),
        noise_px=0.02,
    )
    rng = np.random.default_rng(3)
    views[4]["u"] = views[4]["u"] + rng.normal(0, 0.3, len(views[4]["u"]))
    r = _native.calibrate(views, ss.WIDE_ANGLE_TARGET, cam["width"], cam["height"])
    j = to_json(r, [f"img{i}.png" for i in range(8)])
    assert j["worst_views"][0]["file"] == "img4.png"
    assert j["views"][4]["rms_px"] > 3 * j["views"][0]["rms_px"]
