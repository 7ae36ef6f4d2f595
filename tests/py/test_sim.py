"""Test rigs: poses keep the board in view and spread as promised; the named rigs
have the cameras and image scales the accuracy tests rely on."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

import sim
from dotcal import _render


def tilt_deg(pose: sim.Pose) -> float:
    normal = sim.rotation_matrix(pose.rvec)[:, 2]
    return math.degrees(math.acos(min(1.0, abs(normal[2]))))


def test_rotation_helpers_match_opencv() -> None:
    rng = np.random.default_rng(2)
    for rvec in [
        *rng.normal(0, 1.0, (20, 3)),
        np.array([0.0, 0.0, 3.1415]),
        np.zeros(3),
    ]:
        ref, _ = cv2.Rodrigues(rvec)
        assert np.allclose(sim.rotation_matrix(rvec), ref, atol=1e-12)
        back = sim.rotation_vector(ref)
        assert np.allclose(cv2.Rodrigues(back)[0], ref, atol=1e-9)


def test_camera_dict_and_matrix() -> None:
    cam = sim.Camera(640, 480, 500.0, 501.0, 320.0, 240.0, 0.5, (0.1, 0.0, 0.0, 0.0))
    d = cam.to_dict()
    assert d["dist"] == [0.1, 0.0, 0.0, 0.0] and d["skew"] == 0.5
    assert np.array_equal(
        cam.matrix(),
        np.array([[500.0, 0.5, 320.0], [0.0, 501.0, 240.0], [0.0, 0.0, 1.0]]),
    )
    # The native model takes the dict as meant: skew, k1 and the principal
    # point all act on a point off the axis (by hand: x = 0.1, y = 0.05,
    # r^2 = 0.0125, radial factor 1 + 0.1 r^2).
    uv = _render.project_points(d, [0, 0, 0], [0, 0, 500], np.array([[50.0, 25.0, 0.0], [0.0, 0.0, 0.0]]))
    radial = 1.0 + 0.1 * (0.1**2 + 0.05**2)
    xd, yd = 0.1 * radial, 0.05 * radial
    want = [[500.0 * xd + 0.5 * yd + 320.0, 501.0 * yd + 240.0], [320.0, 240.0]]
    assert np.allclose(uv, want, rtol=0, atol=1e-9)


def test_random_poses_keep_the_board_in_view_and_spread() -> None:
    cam = sim.Camera(1280, 960, 1000.0, 1000.0, 640.0, 480.0, dist=(-0.1, 0.02, 0.0, 0.0, 0.0))
    target = "dots:7x5:25:d12"
    poses = sim.random_board_poses(
        cam,
        target,
        18,
        distance_mm=(350.0, 900.0),
        max_tilt_deg=45.0,
        rng=np.random.default_rng(4),
        margin_px=12.0,
    )
    assert len(poses) == 18
    centres = []
    for pose in poses:
        truth = _render.ideal_contour_centres(cam.to_dict(), target, pose.rvec, pose.tvec)
        assert truth["visible"].all()
        # The margin holds for every dot's whole ellipse.
        half = truth["major"] / 2
        assert np.all(truth["u_contour"] - half >= 11.0) and np.all(
            truth["u_contour"] + half <= cam.width - 12.0
        )
        assert np.all(truth["v_contour"] - half >= 11.0) and np.all(
            truth["v_contour"] + half <= cam.height - 12.0
        )
        centres.append((truth["u_centre"].mean(), truth["v_centre"].mean()))
        assert tilt_deg(pose) <= 45.0 + 1e-9
    tilts = [tilt_deg(p) for p in poses]
    assert max(tilts) > 30.0 and min(tilts) < 12.0
    # Boards sit in all four quadrants of the image, some well off centre.
    centres_arr = np.array(centres)
    quadrants = {(u > cam.width / 2, v > cam.height / 2) for u, v in centres_arr}
    assert len(quadrants) == 4
    off = np.hypot(centres_arr[:, 0] - cam.width / 2, centres_arr[:, 1] - cam.height / 2)
    assert off.max() > 250.0
    # Depths spread over the range.
    depths = [float(np.linalg.norm(p.tvec)) for p in poses]
    assert max(depths) - min(depths) > 250.0


def test_random_poses_are_deterministic() -> None:
    cam = sim.Camera(640, 480, 600.0, 600.0, 320.0, 240.0)

    def draw() -> list[sim.Pose]:
        return sim.random_board_poses(
            cam,
            "dots:4x3:20",
            5,
            distance_mm=(300, 600),
            max_tilt_deg=30,
            rng=np.random.default_rng(9),
        )

    a, b = draw(), draw()
    assert all(
        np.array_equal(p.rvec, q.rvec) and np.array_equal(p.tvec, q.tvec) for p, q in zip(a, b, strict=True)
    )


def test_impossible_distance_is_refused() -> None:
    cam = sim.Camera(640, 480, 600.0, 600.0, 320.0, 240.0)
    with pytest.raises(ValueError, match="in view"):
        sim.random_board_poses(
            cam,
            "dots:9x7:30",
            2,
            distance_mm=(20, 30),
            max_tilt_deg=10,
            rng=np.random.default_rng(1),
            max_tries=50,
        )


def test_wide_angle_rig() -> None:
    rig = sim.wide_angle_rig()
    cam = rig.camera
    assert (cam.width, cam.height, cam.cx, cam.cy) == (1280, 960, 652.3, 487.9)
    assert cam.dist[0] == pytest.approx(-0.3) and len(rig.poses) == 20 and rig.target == "dots:9x7:30:d16"
    radii, tilts = [], []
    for pose in rig.poses:
        truth = _render.ideal_contour_centres(cam.to_dict(), rig.target, pose.rvec, pose.tvec)
        assert len(truth["row"]) == 63 and truth["visible"].all()
        radii.extend(truth["major"] / 2)
        tilts.append(tilt_deg(pose))
    assert min(radii) < 10.0 and max(radii) > 30.0
    assert max(tilts) > 40.0 and max(tilts) <= 50.0


def test_seed_rig_replicates_the_paper() -> None:
    rig = sim.seed_rig()
    cam = rig.camera
    assert (cam.width, cam.height, cam.fx, cam.fy, cam.cx, cam.cy) == (
        2592,
        1944,
        5246.25,
        5200.63,
        1247.889,
        955.033,
    )
    # About 0.1 % radial distortion at the image corner.
    corner = np.array([[0.0, 0.0]])
    xy = _render.undistort_points(cam.to_dict(), corner)[0]
    xd = np.array([(0.0 - cam.cx) / cam.fx, (0.0 - cam.cy) / cam.fy])
    distortion = abs(np.linalg.norm(xd) / np.linalg.norm(xy) - 1.0)
    assert 0.0007 < distortion < 0.0013
    radii = []
    for pose in rig.poses:
        truth = _render.ideal_contour_centres(cam.to_dict(), rig.target, pose.rvec, pose.tvec)
        assert len(truth["row"]) == 48 and truth["visible"].all()
        radii.extend(truth["major"] / 2)
    # The paper's table: radii around 38.6 px.
    assert min(radii) < 38.6 < max(radii)


@pytest.mark.parametrize("size", [(1280, 960), (2592, 1944)])
def test_detector_rig_renders_visible_boards(size: tuple[int, int]) -> None:
    rig = sim.detector_rig(*size, n_views=3)
    assert (rig.camera.width, rig.camera.height) == size
    view = sim.render_view(rig.camera, rig.target, rig.poses[0])
    assert view.image.shape == (size[1], size[0]) and view.image.dtype == np.uint8
    assert view.truth["visible"].all()
    # Dots are dark where the truth puts them, the board bright around them.
    u = np.round(view.truth["u_contour"]).astype(int)
    v = np.round(view.truth["v_contour"]).astype(int)
    assert np.all(view.image[v, u] < 80)
    assert np.median(view.image) > 60
