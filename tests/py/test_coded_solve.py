"""Per-dot diameters in the circle-centre bias correction, on renders of a coded board.

A coded board's big dots are 1.5x the spec's diameter, and the contour centre of a circle
is displaced from the projected centre by an amount that grows with the circle's size, so
a solver that took every dot at the one diameter leaves a systematic residual on the big
ones. The views are tests/py/coded_rig.py's (whole and partial views of
dots:24x16:20:d9:coded on a wide-angle camera, rendered, detected by dotcal's detector), and
the yardstick is the detector's own error against the renderer's contour centres: once the
model is right, what is left in the residuals is that error (less the few degrees of
freedom the fit takes).

Figures over pose seeds 1-12 (scratch runs of the functions below):
- calibrate: corrected residual RMS 0.0079-0.0095 px, 0.983-0.990 of the detector's error
  RMS, with the coded spec; the same detections solved as `dots:24x16:20:d9` (one
  diameter, the product owner's experiment) leave 0.026-0.035 px, 2.8-4.3x the detector's
  error.
- board_pose with the true camera, per partial view (seeds 1-8): 0.913-0.996 of the view's
  detector error with the coded spec; with the one-diameter spec at least 2.6x, the median
  per seed 5.5-7.1x.
Bounds: coded at most 1.02 (a systematic residual a quarter of the detector's error, added
in quadrature, would already break it) and at least 0.9 (the fit takes ~1.5 % of the
degrees of freedom); one diameter at least 2x pooled, for calibrate and for the poses:
both sides fail if the per-dot diameters are lost.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

import coded_rig as cr
from dotcal import _native

ONE_DIAMETER = "dots:24x16:20:d9"  # the coded board's spec without :coded
SEEDS = (4, 12, 21)
CODED_MAX_RATIO = 1.02
CODED_MIN_RATIO = 0.9
ONE_DIAMETER_MIN_RATIO = 2.0


@functools.cache
def detections(seed: int) -> list[cr.Detected]:
    cam = cr.camera()
    return [cr.detect(v, cam) for v in cr.views(seed)]


def test_spec_lists_big_dots_at_one_and_a_half_diameters() -> None:
    dots = _native.target_dots(cr.TARGET)
    assert {(d["big"], d["diameter_mm"]) for d in dots} == {(False, 9.0), (True, 13.5)}


@pytest.mark.parametrize("seed", SEEDS)
def test_calibration_residual_is_the_detectors_error(seed: int) -> None:
    dets = [d for d in detections(seed) if d.status in ("found", "partial")]
    assert any(d.status == "partial" for d in dets), "the rig has partial views"
    views = [cr.solver_view(d) for d in dets]
    cam = cr.camera()
    detector = cr.detector_rms_px(dets)
    coded = _native.calibrate(views, cr.TARGET, cam.width, cam.height)
    one = _native.calibrate(views, ONE_DIAMETER, cam.width, cam.height)
    assert coded["bias_corrected"] and one["bias_corrected"]
    assert CODED_MIN_RATIO * detector <= coded["rms_px"] <= CODED_MAX_RATIO * detector
    assert one["rms_px"] >= ONE_DIAMETER_MIN_RATIO * detector


@pytest.mark.parametrize("seed", SEEDS)
def test_single_view_pose_uses_each_dots_diameter(seed: int) -> None:
    cam = cr.camera()
    partial = [d for d in detections(seed) if d.status == "partial"]
    assert len(partial) >= 10
    coded_sq, one_sq, det_sq, n = 0.0, 0.0, 0.0, 0
    for d in partial:
        view = cr.solver_view(d)
        coded = _native.board_pose(cam.to_dict(), cr.TARGET, view)
        one = _native.board_pose(cam.to_dict(), ONE_DIAMETER, view)
        detector = cr.detector_rms_px([d])
        assert coded["rms_px"] <= CODED_MAX_RATIO * detector
        k = len(d.dots)
        coded_sq += coded["rms_px"] ** 2 * k
        one_sq += one["rms_px"] ** 2 * k
        det_sq += detector**2 * k
        n += k
    assert np.sqrt(one_sq / n) >= ONE_DIAMETER_MIN_RATIO * np.sqrt(det_sq / n)
    assert np.sqrt(coded_sq / n) <= CODED_MAX_RATIO * np.sqrt(det_sq / n)
