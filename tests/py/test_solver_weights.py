"""Per-dot weights: dots known to be noisier count less, and the covariance follows."""

from __future__ import annotations

import numpy as np
import pytest

import sim
from dotcal import _native, _render
from dotcal.calibration.detect import detection_weights
from dotcal.camera import model_difference


def _views(rig: sim.Rig, rng: np.random.Generator, weighted: bool) -> list[dict]:
    """Ideal contour centres; every other dot 10x noisier than the rest."""
    cam = rig.camera.to_dict()
    out = []
    for p in rig.poses:
        t = _render.ideal_contour_centres(cam, rig.target, p.rvec, p.tvec)
        sigma = np.where(np.arange(len(t["row"])) % 2 == 0, 0.005, 0.05)
        view = {
            "row": t["row"],
            "col": t["col"],
            "u": t["u_contour"] + rng.normal(0.0, 1.0, len(sigma)) * sigma,
            "v": t["v_contour"] + rng.normal(0.0, 1.0, len(sigma)) * sigma,
        }
        if weighted:
            view["weight"] = 1.0 / sigma**2
        out.append(view)
    return out


def test_weights_by_the_true_noise_give_a_better_model() -> None:
    rig = sim.wide_angle_rig(n_views=8)
    cam = rig.camera.to_dict()
    errors = {True: [], False: []}
    for weighted in (True, False):
        rng = np.random.default_rng(9)  # the same noise for both
        for _ in range(6):
            r = _native.calibrate(_views(rig, rng, weighted), rig.target, cam["width"], cam["height"])
            errors[weighted].append(model_difference(cam, r["camera"]).rms_px ** 2)
    # optimal weights cut the variance by 17-65x over 12 draw seeds (this one and 91-101);
    # equal weights waste the good dots
    assert np.mean(errors[True]) * 2.5 < np.mean(errors[False])


def test_weighted_sigma_is_that_of_an_average_dot() -> None:
    rig = sim.wide_angle_rig(n_views=8)
    cam = rig.camera.to_dict()
    r = _native.calibrate(
        _views(rig, np.random.default_rng(4), True),
        rig.target,
        cam["width"],
        cam["height"],
    )
    # weights scaled to mean 1: sigma^2 = 1 / mean(1 / sigma_i^2) of the two groups
    expected = 1.0 / np.sqrt(np.mean([1 / 0.005**2, 1 / 0.05**2]))
    assert r["sigma_px"] == pytest.approx(expected, rel=0.1)


def test_bad_weights_are_refused() -> None:
    rig = sim.wide_angle_rig(n_views=4)
    cam = rig.camera.to_dict()
    views = _views(rig, np.random.default_rng(1), True)
    views[1]["weight"] = views[1]["weight"][:-1]
    with pytest.raises(ValueError, match="mismatched counts"):
        _native.calibrate(views, rig.target, cam["width"], cam["height"])
    views = _views(rig, np.random.default_rng(1), True)
    views[2]["weight"][3] = -1.0
    with pytest.raises(ValueError, match="view 2: dot 3 .* weight that is not positive"):
        _native.calibrate(views, rig.target, cam["width"], cam["height"])


def test_detection_weights_follow_edge_points_and_contrast() -> None:
    det = {
        "dots": [
            {"edge_points": 100, "contrast": 50.0},
            {"edge_points": 400, "contrast": 50.0},
            {"edge_points": 100, "contrast": 100.0},
        ]
    }
    w = detection_weights(det)
    assert w[1] == pytest.approx(4 * w[0]) and w[2] == pytest.approx(4 * w[0])
