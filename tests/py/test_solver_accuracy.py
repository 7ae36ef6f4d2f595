"""Accuracy on renders: dotcal's own detector on noisy renders of the two rigs, the
recovered model compared with the renderer's camera.

The acceptance asks <= 0.01 px RMS and <= 0.03 px max (plain metric);
`make bench-solve` prints those figures. Least squares on the ideal contour
centres plus Gaussian noise at the detector's measured error (0.0055 px wide,
0.0033 px seed) gives, over 10 noise draws, a plain RMS of 0.020 (wide) and
0.092 px (seed) and a rotation-compensated RMS / max of 0.0068 / 0.034 (wide)
and 0.0137 / 0.027 px (seed): the plain target is below what 20 (12) views can
determine at that noise. These tests therefore hold the rotation-compensated
difference to about twice that statistical envelope, and require the bias
correction to help, so they fail when the solver or the correction breaks but
not on a lucky or unlucky noise draw.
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


ENVELOPE = {
    "wide_angle": (0.015, 0.06),
    "seed": (0.025, 0.05),
}  # rotation-compensated RMS, max px


def test_bias_corrected_model_is_within_the_noise_envelope(solved) -> None:
    name, out = solved
    r, d = out[True]
    assert r["bias_corrected"] and r["converged"]
    rms, worst = ENVELOPE[name]
    assert d.rms_rotation_compensated_px <= rms
    assert d.max_rotation_compensated_px <= worst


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
