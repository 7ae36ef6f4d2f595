"""The expected model error (dotcal.calibration.uncertainty, from the solver's covariance) matches the
actual model error against the truth over repeated noisy solves of the two acceptance rigs.

Observations: the ideal contour centres of sim's rigs plus Gaussian noise at the
detector's measured level. Measured when written (30 draws, predicted vs actual
RMS): wide plain 0.0219 vs 0.0207, rot-comp 0.0072 vs 0.0068; seed plain 0.072 vs
0.063, rot-comp 0.0087 vs 0.0087 px. On the detector's own points over 12 render
seeds: wide 0.025 vs 0.019 (rot-comp 0.0082 vs 0.0069), seed 0.052 vs 0.049
(0.0059 vs 0.0042) - the detector's errors are not quite independent, see
dotcal.calibration.detect.detection_weights.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

import sim
from dotcal import _native, _render
from dotcal.calibration.detect import Detection
from dotcal.calibration.solve import solve_detections
from dotcal.calibration.uncertainty import model_uncertainty
from dotcal.camera import model_difference

DRAWS = 30


def _ideal(rig: sim.Rig) -> list[dict]:
    cam = rig.camera.to_dict()
    return [_render.ideal_contour_centres(cam, rig.target, p.rvec, p.tvec) for p in rig.poses]


def _noisy(ideal: list[dict], sigma: float, rng: np.random.Generator) -> list[dict]:
    return [
        {
            "row": t["row"],
            "col": t["col"],
            "u": t["u_contour"] + rng.normal(0.0, sigma, len(t["row"])),
            "v": t["v_contour"] + rng.normal(0.0, sigma, len(t["row"])),
        }
        for t in ideal
    ]


@pytest.mark.parametrize("make, sigma", [(sim.wide_angle_rig, 0.0055), (sim.seed_rig, 0.0033)])
def test_predicted_model_error_matches_the_spread_of_noisy_solves(make, sigma) -> None:
    rig = make()
    cam = rig.camera.to_dict()
    ideal = _ideal(rig)
    rng = np.random.default_rng(42)
    actual, predicted = [], []
    for _ in range(DRAWS):
        r = _native.calibrate(_noisy(ideal, sigma, rng), rig.target, cam["width"], cam["height"])
        d = model_difference(cam, r["camera"])
        u = model_uncertainty(r["camera"], r["free_parameters"], r["covariance"])
        actual.append((d.rms_px**2, d.rms_rotation_compensated_px**2))
        predicted.append((u["rms"] ** 2, u["rms_rotation_compensated"] ** 2))
    # RMS over draws of the actual error vs the predicted RMS. Over 30 (wide) and 40
    # (seed replica) draw seeds of these 30 draws the plain ratio was 0.91-1.15 and
    # 0.89-1.20: the bound 0.72-1.38 holds it, and a covariance off by 2x in variance
    # falls outside. The rotation-compensated ratio ranged 0.86-1.29 and 0.77-1.50: that
    # figure rests on about one direction of the parameters, whose mean square over 30
    # draws is a chi-square of 30 degrees of freedom / 30: below 0.28 (ratio 1.9) with
    # probability 4e-5, above 2.8 (ratio 0.6) with 1e-6.
    ratio = np.sqrt(np.mean(predicted, axis=0) / np.mean(actual, axis=0))
    assert 0.72 < ratio[0] < 1.38, ratio
    assert 0.6 < ratio[1] < 1.9, ratio
    # and the rotation-compensated figure is the smaller one
    assert np.mean(predicted, axis=0)[1] < np.mean(predicted, axis=0)[0]


def test_prediction_scales_with_the_noise() -> None:
    rig = sim.wide_angle_rig(n_views=8)
    cam = rig.camera.to_dict()
    ideal = _ideal(rig)
    rng = np.random.default_rng(3)
    figures = []
    for sigma in (0.005, 0.05):
        r = _native.calibrate(_noisy(ideal, sigma, rng), rig.target, cam["width"], cam["height"])
        figures.append(model_uncertainty(r["camera"], r["free_parameters"], r["covariance"])["rms"])
    assert 7 < figures[1] / figures[0] < 14


def test_calibrate_json_states_the_expected_model_error() -> None:
    rig = sim.wide_angle_rig(n_views=6)
    cam = rig.camera.to_dict()
    views = _noisy(_ideal(rig), 0.02, np.random.default_rng(5))
    dets = [Detection(f"v{i}.png", cam["width"], cam["height"], True, None, v) for i, v in enumerate(views)]
    out = solve_detections(dets, rig.target)
    unc = out["model_uncertainty_px"]
    assert set(unc) == {
        "rms",
        "max",
        "rms_rotation_compensated",
        "max_rotation_compensated",
    }
    assert 0 < unc["rms_rotation_compensated"] <= unc["rms"] <= unc["max"]
    # an honest figure: the truth's actual error is within a few times the expectation
    d = model_difference(cam, out["camera"])
    assert d.rms_px < 4 * unc["rms"]


INTRINSICS = ("fx", "fy", "cx", "cy", "skew")


@pytest.mark.parametrize(
    "model, fix",
    [
        ("opencv5", ["skew"]),
        ("opencv5", ["aspect", "skew", "k3"]),
        ("rational8", ["principal", "tangential"]),
    ],
)
def test_the_map_python_propagates_with_is_the_solvers(model, fix) -> None:
    """The solver states each intrinsic's std from its own parameter map; the same covariance
    taken through the map the binding exports for the result's free_parameters gives the
    same std, so the uncertainty over the image moves what the solver moved."""
    rig = sim.wide_angle_rig(n_views=8)
    cam = rig.camera.to_dict()
    views = _noisy(_ideal(rig), 0.02, np.random.default_rng(8))
    r = _native.calibrate(views, rig.target, cam["width"], cam["height"], model=model, fix=fix)
    p = _native.parameter_map(r["free_parameters"])
    assert p.shape == (13, len(r["free_parameters"]))
    variance = np.diag(r["covariance"])
    if r["covariance_views"] is not None:
        variance = np.maximum(variance, np.diag(r["covariance_views"]))
    stds = np.sqrt(np.diag(p @ np.diag(variance) @ p.T))
    for i, name in enumerate(INTRINSICS):
        assert stds[i] == pytest.approx(r["std"][name], rel=1e-12, abs=1e-300), name
    assert stds[5 : 5 + len(r["std"]["dist"])] == pytest.approx(r["std"]["dist"], rel=1e-12, abs=1e-300)
    if "aspect" in fix:
        assert r["free_parameters"][0] == "f" and list(p[:2, 0]) == [1.0, 1.0]


def test_the_parameter_map_refuses_names_it_does_not_know() -> None:
    with pytest.raises(ValueError, match="unknown free parameter 'k7'"):
        _native.parameter_map(["fx", "k7"])
    with pytest.raises(ValueError, match="twice"):
        _native.parameter_map(["f", "fy"])


def test_the_report_draws_the_map_the_result_states(monkeypatch) -> None:
    """honest_summary's figures and the report's map come from one HonestMap: the report
    finds the one the solve made instead of making it again, and its figures are the JSON's."""
    from dotcal.calibration import uncertainty

    made = []
    real = uncertainty.uncertainty_map
    monkeypatch.setattr(uncertainty, "uncertainty_map", lambda *a, **k: made.append(1) or real(*a, **k))
    rig = sim.wide_angle_rig(n_views=8)
    cam = rig.camera.to_dict()
    views = _noisy(_ideal(rig), 0.02, np.random.default_rng(9))
    dets = [Detection(f"v{i}.png", cam["width"], cam["height"], True, None, v) for i, v in enumerate(views)]
    out = solve_detections(dets, rig.target)
    assert len(made) == 1
    honest = uncertainty.honest_map_of(json.loads(json.dumps(out)))
    assert len(made) == 1, "the report made the map again"
    again = uncertainty.honest_summary(honest)
    assert again["model_uncertainty_px"] == out["model_uncertainty_px"]
    assert again["extrapolated"]["fraction"] == out["uncertainty"]["extrapolated_fraction"]
