"""Uncertainty: the predicted standard deviations match the spread over repeated noisy solves."""

from __future__ import annotations

import cv2
import numpy as np

import solver_synth as ss
from dotcal import _native
from dotcal.camera import model_difference

NOISE = 0.05


def test_std_matches_monte_carlo_spread() -> None:
    cam = ss.WIDE_ANGLE
    views = ss.make_views(cam, ss.WIDE_ANGLE_TARGET, 8, 45, seed=6, samples=16)
    keys = ("fx", "fy", "cx", "cy")
    estimates, predicted, sigmas = [], [], []
    pose_err, pose_std = [], []
    r_true = cv2.Rodrigues(views[2].rvec)[0]
    for trial in range(40):
        obs = ss.as_solver_views(views, "centre", noise_px=NOISE, seed=100 + trial)
        r = _native.calibrate(
            obs,
            ss.WIDE_ANGLE_TARGET,
            cam["width"],
            cam["height"],
            bias_correction=False,
        )
        estimates.append([r["camera"][k] for k in keys] + r["camera"]["dist"][:2])
        predicted.append([r["std"][k] for k in keys] + r["std"]["dist"][:2])
        sigmas.append(r["sigma_px"])
        v = r["views"][2]
        # rotation error about the camera axes (the solver's left perturbation), and translation
        d_rot = cv2.Rodrigues(cv2.Rodrigues(np.array(v["rvec"]))[0] @ r_true.T)[0].ravel()
        pose_err.append(np.r_[np.degrees(d_rot), v["tvec"]])
        pose_std.append(np.r_[v["rotation_std_deg"], v["tvec_std_mm"]])
    spread = np.std(estimates, axis=0, ddof=1)
    ratio = spread / np.mean(predicted, axis=0)
    # 40 trials pin a standard deviation down to about +-22 % (2 sigma)
    assert np.all(ratio > 0.65) and np.all(ratio < 1.5), ratio
    pose_ratio = np.std(pose_err, axis=0, ddof=1) / np.mean(pose_std, axis=0)
    assert np.all(pose_ratio > 0.65) and np.all(pose_ratio < 1.5), pose_ratio
    # n - k degrees of freedom: the residual variance estimates the noise without bias
    assert abs(np.mean(sigmas) / NOISE - 1) < 0.02


def test_robust_loss_reports_and_resists_outliers() -> None:
    cam = ss.WIDE_ANGLE
    views = ss.as_solver_views(
        ss.make_views(cam, ss.WIDE_ANGLE_TARGET, 8, 45, seed=7, samples=16),
        "centre",
        0.02,
    )
    bad = [(1, 5), (3, 20), (3, 40), (6, 11)]
    for v, i in bad:
        views[v]["u"] = views[v]["u"].copy()
        views[v]["u"][i] += 6.0
    spec, w, h = ss.WIDE_ANGLE_TARGET, cam["width"], cam["height"]
    plain = _native.calibrate(views, spec, w, h, bias_correction=False)
    robust = _native.calibrate(views, spec, w, h, bias_correction=False, robust="huber", robust_px=0.1)
    flagged = {
        (int(a), int(b))
        for a, b, o in zip(
            robust["dots"]["view"],
            robust["dots"]["row"] * 9 + robust["dots"]["col"],
            robust["dots"]["outlier"],
            strict=True,
        )
        if o
    }
    truth = {(v, int(views[v]["row"][i] * 9 + views[v]["col"][i])) for v, i in bad}
    assert flagged == truth
    err_plain = model_difference(cam, plain["camera"]).rms_px
    err_robust = model_difference(cam, robust["camera"]).rms_px
    # over 60 pose/noise seeds (this one, 71-129) the plain solve was 2.7x to 40x worse
    # (10.6x here): the outliers, not the noise, set its error
    assert err_robust * 2 < err_plain
