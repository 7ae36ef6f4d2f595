"""Solver floor: with perfect observations the recovered model is within 1e-4 px of the truth."""

from __future__ import annotations

import numpy as np
import pytest

import sim
import solver_synth as ss
from dotcal import _native, _render
from dotcal.camera import model_difference

FLOOR_PX = 1e-4


@pytest.fixture(scope="module", params=["wide_angle", "seed"])
def rig(request):
    return sim.wide_angle_rig() if request.param == "wide_angle" else sim.seed_rig()


def test_renderer_contour_centres_with_bias_correction_reach_the_floor(rig) -> None:
    cam = rig.camera.to_dict()
    r = _native.calibrate(sim.truth_views(rig, "contour"), rig.target, cam["width"], cam["height"])
    assert r["bias_corrected"]
    d = model_difference(cam, r["camera"])
    assert d.rms_px <= FLOOR_PX and d.max_px <= FLOOR_PX
    # the bias is real: the same observations read as centre projections are far off
    assert r["rms_raw_px"] > 100 * FLOOR_PX


def test_centre_projections_without_bias_correction_reach_the_floor(rig) -> None:
    cam = rig.camera.to_dict()
    views = sim.truth_views(rig, "centre")
    r = _native.calibrate(views, rig.target, cam["width"], cam["height"], bias_correction=False)
    d = model_difference(cam, r["camera"])
    assert d.rms_px <= FLOOR_PX and d.max_px <= FLOOR_PX
    assert r["rms_px"] < 1e-6


def test_contour_centres_read_as_centres_are_biased() -> None:
    rig = sim.wide_angle_rig()
    cam = rig.camera.to_dict()
    views = sim.truth_views(rig, "contour")
    r = _native.calibrate(views, rig.target, cam["width"], cam["height"], bias_correction=False)
    assert model_difference(cam, r["camera"]).rms_px > 100 * FLOOR_PX


def test_floor_on_independent_synthetic_views() -> None:
    """Observations made with cv2.projectPoints and a numpy conic fit, not the renderer."""
    cam = ss.WIDE_ANGLE
    views = ss.make_views(cam, ss.WIDE_ANGLE_TARGET, 12, 50, seed=4, samples=360)
    r = _native.calibrate(ss.as_solver_views(views), ss.WIDE_ANGLE_TARGET, cam["width"], cam["height"])
    d = model_difference(cam, r["camera"])
    assert d.rms_px <= FLOOR_PX and d.max_px <= FLOOR_PX


def test_few_rim_samples_predict_the_dense_contour_centre() -> None:
    rig = sim.wide_angle_rig(n_views=4)
    cam = rig.camera.to_dict()
    for pose in rig.poses:
        t = _render.ideal_contour_centres(cam, rig.target, pose.rvec, pose.tvec)
        board = np.stack([t["x_mm"], t["y_mm"]], axis=1)
        for samples in (16, 720):
            off = _native.contour_centre_offsets(cam, pose.rvec, pose.tvec, board, t["radius_mm"][0], samples)
            err = np.hypot(
                t["u_centre"] + off[:, 0] - t["u_contour"],
                t["v_centre"] + off[:, 1] - t["v_contour"],
            )
            assert err.max() < 1e-7
