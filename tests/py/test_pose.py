"""The single-view board pose (host/native/solver/pose.cpp, Camera.board_pose), which
flash.plane_pose (the work plane flashed into a camera) and `dotcal verify` use: against
the renderer's truth pose, on the renderer's ideal contour centres and on renders through
dotcal's detector; and its refusals of input that does not fix a pose."""

from __future__ import annotations

import numpy as np
import pytest

import sim
from dotcal import _native, _render
from dotcal.calibration.detect import detection_to_view
from dotcal.camera import Camera
from dotcal.device.record import plane_pose
from dotcal.live.verify import view_errors

#: Renders: a view's pose error against the prediction from its detector noise, sigma^2
#: (J^T J)^-1, per component (rotation about the camera axes, translation). Measured when
#: written over the 24 views below: the RMS of |error| / predicted sd is 0.75-1.4 per
#: component (the detector's errors are not quite independent), the worst 2.8. 5 sd leaves
#: room for that and fails a pose solver that is off by more than its data allow.
PREDICTED_MULTIPLE = 5.0


def _rotation_error(rotation: np.ndarray, rvec: np.ndarray) -> np.ndarray:
    """The small rotation (rad, camera axes) from the true rotation to the estimate."""
    return sim.rotation_vector(rotation @ sim.rotation_matrix(rvec).T)


def _ideal_dots(rig: sim.Rig, pose: sim.Pose) -> dict[str, np.ndarray]:
    t = _render.ideal_contour_centres(rig.camera.to_dict(), rig.target, pose.rvec, pose.tvec)
    return {"row": t["row"], "col": t["col"], "u": t["u_contour"], "v": t["v_contour"]}


@pytest.mark.parametrize("make", [sim.wide_angle_rig, sim.seed_rig], ids=["wide", "seed"])
def test_ideal_contour_centres_give_the_true_pose(make) -> None:
    # The renderer's contour centres are where a perfect detector puts the dots. The
    # solver's prediction of them agrees with the renderer's to ~1e-9 px, which at
    # these focal lengths and distances is ~1e-9 mm and ~1e-10 rad.
    rig = make()
    uncorrected = []
    for pose in rig.poses[:8]:
        dots = _ideal_dots(rig, pose)
        got = rig.camera.board_pose(rig.target, dots)
        assert np.degrees(np.linalg.norm(_rotation_error(got.rotation, pose.rvec))) < 1e-7
        assert np.linalg.norm(got.translation - pose.tvec) < 1e-6
        assert got.rms_px < 1e-7 and got.bias_rounds >= 2
        raw = rig.camera.board_pose(rig.target, dots, bias_correction=False)
        uncorrected.append(np.linalg.norm(raw.translation - pose.tvec))
    # Without the correction the tilted dots' contour centres pull the pose away.
    assert min(uncorrected) > 1e-3


def _cross(v: np.ndarray) -> np.ndarray:
    m = np.zeros((len(v), 3, 3))
    m[:, 0, 1], m[:, 0, 2], m[:, 1, 2] = -v[:, 2], v[:, 1], -v[:, 0]
    m[:, 1, 0], m[:, 2, 0], m[:, 2, 1] = v[:, 2], -v[:, 1], v[:, 0]
    return m


def _predicted_sd(cam: Camera, rig: sim.Rig, pose: sim.Pose, dots: dict, sigma: float) -> np.ndarray:
    """sd of the pose's 6 components from sigma px per coordinate: rotation about the camera
    axes on the left (d(R X)/dw = -[R X]x) and translation, through the model's point Jacobian."""
    pts = {(int(r), int(c)): (x, y) for r, c, x, y in _native.target_object_points(rig.target)}
    board = np.array([[*pts[(int(r), int(c))], 0.0] for r, c in zip(dots["row"], dots["col"], strict=True)])
    rx = board @ sim.rotation_matrix(pose.rvec).T
    _, _, d_point = cam.project_with_jacobians(rx + pose.tvec)
    jac = np.concatenate([-(d_point @ _cross(rx)), d_point], axis=2).reshape(-1, 6)
    return sigma * np.sqrt(np.diag(np.linalg.inv(jac.T @ jac)))


@pytest.mark.parametrize("make", [sim.wide_angle_rig, sim.seed_rig], ids=["wide", "seed"])
def test_pose_on_renders_is_within_what_the_detector_noise_allows(make) -> None:
    ratios = []
    for seed in (7, 101, 202):
        rig = make(n_views=4, seed=seed)
        for k, pose in enumerate(rig.poses):
            view = sim.render_view(rig.camera, rig.target, pose, seed=1000 * seed + k + 1)
            det = _native.detect(view.image, rig.target)
            assert det["found"]
            dots = detection_to_view(det)
            truth_rc = zip(view.truth["row"], view.truth["col"], strict=True)
            at = {(int(r), int(c)): i for i, (r, c) in enumerate(truth_rc)}
            i = [at[(int(r), int(c))] for r, c in zip(dots["row"], dots["col"], strict=True)]
            err = np.column_stack(
                [
                    dots["u"] - view.truth["u_contour"][i],
                    dots["v"] - view.truth["v_contour"][i],
                ]
            )
            sigma = float(np.sqrt(np.mean(err**2)))  # this view's detector noise, per coordinate
            got = rig.camera.board_pose(rig.target, dots)
            error = np.concatenate([_rotation_error(got.rotation, pose.rvec), got.translation - pose.tvec])
            ratios.append(np.abs(error) / _predicted_sd(rig.camera, rig, pose, dots, sigma))
            # the residual left is the detector's noise, not a pose error on top of it
            assert got.rms_px < 1.5 * np.sqrt(2.0) * sigma
    ratios = np.array(ratios)
    assert ratios.max() < PREDICTED_MULTIPLE, ratios.max(axis=0)
    # and the prediction is not loose either: the errors fill it
    assert np.sqrt(np.mean(ratios**2)) > 0.3


def test_plane_pose_and_verify_use_the_same_solver() -> None:
    rig = sim.wide_angle_rig(n_views=3)
    cam = rig.camera.as_dict()
    for pose in rig.poses:
        dots = _ideal_dots(rig, pose)
        _, t = plane_pose(cam, rig.target, dots)
        assert np.linalg.norm(t - pose.tvec) < 1e-6
        good = view_errors(cam, rig.target, dots)
        assert good["rms_px"] < 1e-7 and good["mean_mm"] < 1e-7
        # a focal length 1 % off cannot explain a tilted board: several times the detector's
        # noise of ~0.005 px on this rig remains (0.03-0.12 px on these views)
        bad = view_errors({**cam, "fx": cam["fx"] * 1.01, "fy": cam["fy"] * 1.01}, rig.target, dots)
        assert bad["rms_px"] > 0.02 and bad["mean_mm"] > 0.01


@pytest.mark.parametrize(
    "change, words",
    [
        (lambda d: {k: v[:3] for k, v in d.items()}, "needs at least 4 dots, got 3"),
        (lambda d: {k: v[d["row"] == 2] for k, v in d.items()}, "collinear"),
        (lambda d: {k: v[d["col"] == 4] for k, v in d.items()}, "collinear"),
        (
            lambda d: {k: np.concatenate([v, v[:1]]) for k, v in d.items()},
            "appears twice",
        ),
        (lambda d: {**d, "row": d["row"] + 7}, "outside the 9x7 board"),
        (lambda d: {**d, "u": d["u"][:-1]}, "same length"),
        (lambda d: {k: v for k, v in d.items() if k != "v"}, "missing key 'v'"),
        (
            lambda d: {**d, "u": np.where(np.arange(len(d["u"])) == 5, np.nan, d["u"])},
            "NaN",
        ),
    ],
)
def test_input_that_fixes_no_pose_is_refused_by_name(change, words: str) -> None:
    rig = sim.wide_angle_rig(n_views=1)
    dots = _ideal_dots(rig, rig.poses[0])
    with pytest.raises(ValueError, match=words):
        rig.camera.board_pose(rig.target, change(dots))


def test_a_dot_beyond_the_fold_of_the_lens_is_refused() -> None:
    # k1 = -0.45 on this camera folds at 0.574 of the focal length from the centre: a
    # detection out there has no ray, so no pose can be fitted to it.
    cam = Camera(1600, 1200, 600.0, 600.0, 799.5, 599.5, 0.0, (-0.45, 0.0, 0.0, 0.0, 0.0))
    rows, cols = np.meshgrid(np.arange(3), np.arange(3), indexing="ij")
    dots = {
        "row": rows.ravel().astype(float),
        "col": cols.ravel().astype(float),
        "u": 700.0 + 30.0 * cols.ravel(),
        "v": 500.0 + 30.0 * rows.ravel(),
    }
    cam.board_pose("dots:3x3:20", dots)  # near the centre: a pose
    dots["u"] = dots["u"] + np.where(dots["row"] * 3 + dots["col"] == 8, 400.0, 0.0)
    with pytest.raises(ValueError, match="valid field"):
        cam.board_pose("dots:3x3:20", dots)
