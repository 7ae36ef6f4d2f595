"""The rational model and the --fix options."""

from __future__ import annotations

import numpy as np
import pytest

import solver_synth as ss
from dotcal import _native
from dotcal.camera import as_camera, model_difference

SPEC = ss.WIDE_ANGLE_TARGET


def solve(cam, n=10, seed=8, **kw):
    views = ss.as_solver_views(ss.make_views(cam, SPEC, n, 45, seed=seed, samples=16), "centre")
    return _native.calibrate(views, SPEC, cam["width"], cam["height"], bias_correction=False, **kw)


def seen_pixels(cam, n=14, seed=8) -> np.ndarray:
    """The pixels at which solve(cam, n) saw dots."""
    views = ss.make_views(cam, SPEC, n, 45, seed=seed, samples=16)
    return np.concatenate([v.centre for v in views])


def seen_difference(truth, estimate, pixels: np.ndarray) -> np.ndarray:
    """Per pixel: where the estimate projects the ray that the truth sees there, px."""
    xy = as_camera(truth).unproject(pixels)[0]
    back = as_camera(estimate).project(np.concatenate([xy, np.ones((len(xy), 1))], axis=1))
    return np.linalg.norm(back - pixels, axis=1)


def test_rational_model_recovers_a_rational_camera() -> None:
    cam = dict(
        ss.WIDE_ANGLE,
        model="rational8",
        dist=[0.1, -0.02, 0.0004, -0.0003, 0.0, 0.4, 0.05, 0.0],
    )
    r = solve(cam, n=14, model="rational8")
    assert len(r["camera"]["dist"]) == 8
    assert r["camera"]["model"] == "rational8"
    assert r["rms_px"] < 1e-9
    # The rational coefficients are nearly redundant (numerator and denominator
    # trade off), so they are pinned only where dots were seen. Over 30 pose sets
    # (seeds 8, 81-109) the two models agreed to 2e-8 px at the seen dots, but over
    # the whole image only to 1.9e-3 px RMS and 0.026 px max (this pose set:
    # 8e-9 and 3e-7 px); the bounds are 50x and 2.5x those worst cases.
    seen = seen_pixels(cam)
    assert seen_difference(cam, r["camera"], seen).max() < 1e-6
    d = model_difference(cam, r["camera"])
    assert d.rms_px < 5e-3 and d.max_px < 0.05
    # the 5-coefficient model cannot follow it, not even at the seen dots (0.0067 px
    # RMS on the most favourable of the 30 pose sets)
    five = solve(cam, n=14)["camera"]
    assert np.sqrt(np.mean(seen_difference(cam, five, seen) ** 2)) > 1e-3


def test_fix_principal_point_holds_the_image_centre() -> None:
    cam = ss.WIDE_ANGLE
    r = solve(cam, fix=["skew", "principal"])
    assert r["camera"]["cx"] == (cam["width"] - 1) / 2
    assert r["camera"]["cy"] == (cam["height"] - 1) / 2
    assert r["std"]["cx"] == 0.0


def test_fix_aspect_ties_fy_to_fx() -> None:
    cam = dict(ss.WIDE_ANGLE, fy=ss.WIDE_ANGLE["fx"])
    r = solve(cam, fix=["skew", "aspect"])
    assert r["camera"]["fx"] == r["camera"]["fy"]
    assert r["camera"]["fx"] == pytest.approx(cam["fx"], abs=1e-6)


def test_fix_tangential_and_k3() -> None:
    cam = dict(ss.WIDE_ANGLE, dist=[-0.3, 0.095, 0.0, 0.0, 0.0])
    r = solve(cam, fix=["skew", "tangential", "k3"])
    k1, k2, p1, p2, k3 = r["camera"]["dist"]
    assert p1 == 0.0 and p2 == 0.0 and k3 == 0.0
    assert k1 == pytest.approx(-0.3, abs=1e-8) and k2 == pytest.approx(0.095, abs=1e-8)
    assert r["free_parameters"] == ["fx", "fy", "cx", "cy", "k1", "k2"]


def test_skew_is_held_at_zero_by_default_and_free_on_request() -> None:
    cam = dict(ss.WIDE_ANGLE, skew=0.8)
    held = solve(cam)
    assert held["camera"]["skew"] == 0.0
    free = solve(cam, fix=[])
    assert free["camera"]["skew"] == pytest.approx(0.8, abs=1e-6)
    assert model_difference(cam, free["camera"]).max_px < 1e-4
    assert np.isfinite(free["std"]["skew"]) and free["std"]["skew"] > 0
