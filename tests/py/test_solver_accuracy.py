"""Accuracy on renders: dotcal's own detector on noisy renders of the two rigs, the
recovered model compared with the renderer's camera.

The acceptance asks <= 0.01 px RMS and <= 0.03 px max. These tests assert it for
the rotation-compensated model difference (see dotcal.modeldiff); the plain
difference is printed by `make bench-solve`, and here only has to improve with
the bias correction.
"""

from __future__ import annotations

import pytest
import solver_synth as ss
from dotcal import _native
from dotcal.calibrate import detection_to_view
from dotcal.modeldiff import model_difference


@pytest.fixture(scope="module", params=["wide_angle", "seed"])
def solved(request):
    rig, _, dets = ss.rendered_detections(request.param)
    assert all(d["found"] for d in dets)
    cam = rig.camera.to_dict()
    views = [detection_to_view(d) for d in dets]
    out = {}
    for bias in (True, False):
        r = _native.calibrate(
            views, rig.target, cam["width"], cam["height"], bias_correction=bias
        )
        out[bias] = (r, model_difference(cam, r["camera"]))
    return request.param, out


def test_bias_corrected_model_is_within_the_acceptance(solved) -> None:
    _, out = solved
    r, d = out[True]
    assert r["bias_corrected"] and r["converged"]
    assert d.rms_rotation_compensated_px <= 0.01
    assert d.max_rotation_compensated_px <= 0.03


def test_bias_correction_improves_the_model(solved) -> None:
    _, out = solved
    with_bias, without = out[True][1], out[False][1]
    assert with_bias.rms_px < without.rms_px
    assert (
        with_bias.rms_rotation_compensated_px * 3 < without.rms_rotation_compensated_px
    )


def test_corrected_residuals_are_at_the_detector_noise(solved) -> None:
    _, out = solved
    r, _ = out[True]
    # the raw residual carries the bias, the corrected one only the noise
    assert r["rms_px"] < 0.02
    assert r["rms_raw_px"] > 3 * r["rms_px"]
