"""The Cramér-Rao bound on dot centres (tests/bench/crb.py), and dotcal against it.

Checks that the bound's image model is the renderer's (noise-free render =
model up to the 8-bit rounding), that the bound agrees with the closed form of a
frontal disc (measured within 1 % at blur 0.8-1.5 px, radius 5-35 px; 6 % low
at blur 0.4, where the pixel footprint makes the edge non-Gaussian), and, on
the seed replica's renders (noise 2, blur 0.8), that
dotcal's detector sits between the bound and twice it (1.29x on the default
seed: 0.0035 px against a bound of 0.0027 px RMS; 1.29-1.31x on pose seeds
101, 202, 303 as well) and that the solver fed the truth plus noise at the bound
still misses 0.01 px plain model error on average (measured 0.040 +- 0.020 px
over 32 draws): a 0.01 px plain target is beyond any unbiased detector on these
views. The test's 8 draws: over 40 draw seeds their mean plain error was
0.022-0.061 px (bound: above 0.01 px), and the mean predicted error 0.68-1.90x
the mean actual one (bound 0.5-2.5x; 8 draws of an error dominated by one
direction pin that ratio only loosely, test_solver_model_uncertainty.py pins it
with 30).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

import sim
import solver_synth as ss
from dotcal import _native
from dotcal.camera import model_difference

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))

import crb


def test_the_bounds_image_is_the_renders_before_rounding() -> None:
    rig = sim.wide_angle_rig(n_views=3)
    cam = rig.camera.to_dict()
    for k, pose in enumerate(rig.poses):
        image = sim.render_view(rig.camera, rig.target, pose, noise=0.0, seed=k + 5).image
        model = crb.noise_free_image(cam, rig.target, pose, seed=k + 5)
        diff = image.astype(float) - model
        # only the rounding to 8 bit separates render_board_float from render_board (the light of another seed
        # is off by several grey levels)
        assert np.abs(diff).max() <= 0.5 + 1e-3
        assert np.sqrt(np.mean(diff**2)) == pytest.approx(np.sqrt(1.0 / 12.0), rel=0.05)
        other = crb.noise_free_image(cam, rig.target, pose, seed=k + 6)
        assert np.abs(image.astype(float) - other).max() > 3.0


@pytest.mark.parametrize(
    ("radius_px", "blur", "noise"),
    [(20.0, 0.8, 2.0), (10.0, 1.5, 2.0), (35.0, 0.8, 5.0)],
)
def test_frontal_disc_matches_the_closed_form(radius_px: float, blur: float, noise: float) -> None:
    camera = sim.Camera(width=640, height=480, fx=800.0, fy=800.0, cx=319.7, cy=240.2)
    distance = 800.0 * 8.0 / radius_px  # dots of 8 mm radius
    pose = sim.Pose(np.zeros(3), np.array([-30.0, -30.0, distance]))  # middle dot on the axis
    rig = sim.Rig(camera, "dots:3x3:30:d16", [pose])
    bound = crb.rig_crb(rig, noise=noise, blur_sigma=blur, light=0.0)
    sd = crb.crb_sd(bound)
    expected = crb.disc_crb_sd(radius_px, 210.0 - 40.0, blur, noise)
    assert len(sd) == 9
    assert np.all(np.abs(sd / expected - 1.0) < 0.02), (sd, expected)
    # a frontal disc: the bound is isotropic and u, v uncorrelated
    cov = bound[0].covariance
    assert np.allclose(cov[:, 0, 0], cov[:, 1, 1], rtol=0.02)
    assert np.all(np.abs(cov[:, 0, 1]) < 0.02 * cov[:, 0, 0])


def test_seed_rig_detector_is_near_the_bound_and_the_bound_misses_the_target() -> None:
    rig, _, dets = ss.rendered_detections("seed")
    bound = crb.rig_crb(rig)
    limit = crb.rms(crb.crb_sd(bound))
    detector = crb.rms(crb.detector_errors(rig, dets))
    assert len(crb.detector_errors(rig, dets)) == sum(len(b.truth["row"]) for b in bound)
    assert limit < detector < 2.0 * limit
    errors = crb.model_error_at_crb(rig, bound, draws=8)
    # the mean plain error of the best unbiased detector: ~0.04 px, four times the
    # the 0.01 px target (the lowest 8-draw mean of 40 was 0.022 px)
    assert errors[:, 0].mean() > 0.01
    # and the solver's covariance agrees with what the draws give
    assert 0.5 < errors[:, 2].mean() / errors[:, 0].mean() < 2.5
    # the same set-up without the noise recovers the camera: the noise is the error
    cam = rig.camera.to_dict()
    perfect = crb.crb_views(bound, np.random.default_rng(0), scale=0.0)
    r = _native.calibrate(perfect, rig.target, cam["width"], cam["height"])
    assert model_difference(cam, r["camera"]).rms_px < 1e-6
