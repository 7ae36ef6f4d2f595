"""The ground-truth renderer against independent truth: OpenCV's projection, analytic
conics, analytic areas and centroids, and the requested noise and blur statistics."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from dotcal import _native, _render

FLAT = {
    "width": 800,
    "height": 600,
    "fx": 1000.0,
    "fy": 1000.0,
    "cx": 399.5,
    "cy": 299.5,
    "dist": [],
}
WIDE5 = {
    "width": 1280,
    "height": 960,
    "fx": 1050.0,
    "fy": 1048.0,
    "cx": 652.3,
    "cy": 487.9,
    "dist": [-0.30, 0.12, 0.0008, -0.0005, -0.025],
}
RATIONAL8 = {
    "width": 1280,
    "height": 960,
    "fx": 900.0,
    "fy": 905.0,
    "cx": 640.2,
    "cy": 479.1,
    "dist": [0.4, -0.1, 0.001, 0.002, 0.02, 0.6, -0.05, 0.01],
}
CLEAN = {"noise": 0.0, "blur": 0.0, "light": 0.0}


def k_matrix(cam: dict) -> np.ndarray:
    return np.array(
        [
            [cam["fx"], cam.get("skew", 0.0), cam["cx"]],
            [0.0, cam["fy"], cam["cy"]],
            [0.0, 0.0, 1.0],
        ]
    )


@pytest.mark.parametrize("cam", [WIDE5, RATIONAL8], ids=["5 coefficients", "8 coefficients"])
def test_project_points_matches_opencv(cam: dict) -> None:
    rng = np.random.default_rng(5)
    for _ in range(5):
        rvec = rng.normal(0.0, 0.4, 3)
        tvec = np.array([rng.uniform(-80, 80), rng.uniform(-60, 60), rng.uniform(300, 900)])
        pts = np.column_stack(
            [
                rng.uniform(-150, 150, 200),
                rng.uniform(-150, 150, 200),
                rng.uniform(-5, 5, 200),
            ]
        )
        ours = _render.project_points(cam, rvec, tvec, pts)
        ref, _ = cv2.projectPoints(pts, rvec, tvec, k_matrix(cam), np.array(cam["dist"]))
        assert np.max(np.abs(ours - ref[:, 0, :])) < 1e-9


def test_points_behind_the_camera_are_nan() -> None:
    uv = _render.project_points(FLAT, [0, 0, 0], [0, 0, 100], np.array([[0.0, 0.0, -200.0], [0.0, 0.0, 0.0]]))
    assert np.all(np.isnan(uv[0])) and np.all(np.isfinite(uv[1]))


def conic_centre(cam: dict, rvec: np.ndarray, tvec: np.ndarray, x: float, y: float, r: float) -> np.ndarray:
    """Centre of the exact image of a board circle: C' = H^-T C H^-1 with H = K [r1 r2 t]."""
    rot, _ = cv2.Rodrigues(np.asarray(rvec, dtype=float))
    h = k_matrix(cam) @ np.column_stack([rot[:, 0], rot[:, 1], np.asarray(tvec, dtype=float)])
    circle = np.array([[1.0, 0.0, -x], [0.0, 1.0, -y], [-x, -y, x * x + y * y - r * r]])
    hi = np.linalg.inv(h)
    c = hi.T @ circle @ hi
    return np.linalg.solve(c[:2, :2], -c[:2, 2])


def test_contour_centre_is_the_projected_conic_centre() -> None:
    target = "dots:6x5:20:d12"
    rvec, tvec = np.array([0.5, -0.4, 0.1]), np.array([-40.0, -30.0, 350.0])
    truth = _render.ideal_contour_centres(FLAT, target, rvec, tvec)
    bias = []
    for k in range(len(truth["row"])):
        centre = conic_centre(FLAT, rvec, tvec, truth["x_mm"][k], truth["y_mm"][k], truth["radius_mm"][k])
        assert abs(truth["u_contour"][k] - centre[0]) < 1e-6
        assert abs(truth["v_contour"][k] - centre[1]) < 1e-6
        bias.append(
            math.hypot(
                truth["u_contour"][k] - truth["u_centre"][k],
                truth["v_contour"][k] - truth["v_centre"][k],
            )
        )
    # A tilted view shifts the contour centre away from the projected centre.
    assert min(bias) > 1e-3
    assert max(bias) > 0.02


def test_fronto_parallel_contour_centre_is_the_projected_centre() -> None:
    truth = _render.ideal_contour_centres(FLAT, "dots:6x5:20:d12", [0, 0, 0], [-50.0, -40.0, 400.0])
    assert np.max(np.abs(truth["u_contour"] - truth["u_centre"])) < 1e-9
    assert np.max(np.abs(truth["v_contour"] - truth["v_centre"])) < 1e-9
    assert np.allclose(truth["major"], 2 * 1000.0 * 6.0 / 400.0, atol=1e-9)
    assert np.allclose(truth["minor"], truth["major"], atol=1e-9)


def dot_sums(image: np.ndarray, truth: dict, dark: float, bright: float, half: int):
    """Per dot: (coverage sum, centroid u, centroid v) over a window around its truth centre."""
    weights = (bright - image.astype(np.float64)) / (bright - dark)
    out = []
    for k in range(len(truth["row"])):
        i0, j0 = round(truth["u_contour"][k]), round(truth["v_contour"][k])
        win = weights[j0 - half : j0 + half + 1, i0 - half : i0 + half + 1]
        jj, ii = np.mgrid[j0 - half : j0 + half + 1, i0 - half : i0 + half + 1]
        total = win.sum()
        out.append((total, (win * ii).sum() / total, (win * jj).sum() / total))
    return np.array(out)


def test_coverage_sum_is_the_analytic_ellipse_area() -> None:
    # Tilted, with lens distortion: the imaged area differs from pi a b of the fitted
    # ellipse only by the distortion's non-elliptic part, so check zero distortion
    # tilted, where the image of each dot is an exact ellipse.
    target = "dots:5x4:25:d14"
    rvec, tvec = np.array([0.35, 0.3, 0.2]), np.array([-50.0, -40.0, 420.0])
    image, truth = _render.render_board(FLAT, target, rvec, tvec, **CLEAN)
    sums = dot_sums(image, truth, 40.0, 210.0, half=int(truth["major"].max() / 2) + 4)
    area = math.pi * truth["major"] * truth["minor"] / 4.0
    assert np.max(np.abs(sums[:, 0] / area - 1.0)) < 5e-4


@pytest.mark.parametrize("offset", [0.0, 0.25, 0.5, 0.75])
def test_centroid_matches_truth_at_subpixel_offsets(offset: float) -> None:
    # Fronto-parallel, no distortion: the dot's intensity centroid is the circle's
    # centre. A half-pixel convention error would show up as 0.5 px.
    z = 500.0
    tvec = [-60.0 + offset * z / 1000.0, -40.0 + 0.5 * offset * z / 1000.0, z]
    image, truth = _render.render_board(FLAT, "dots:5x4:30:d16", [0, 0, 0], tvec, **CLEAN)
    assert abs(truth["u_centre"][0] - (399.5 - 120.0 + offset)) < 1e-9
    sums = dot_sums(image, truth, 40.0, 210.0, half=20)
    assert np.max(np.abs(sums[:, 1] - truth["u_centre"])) < 0.002
    assert np.max(np.abs(sums[:, 2] - truth["v_centre"])) < 0.002


def test_same_seed_same_image_and_seeds_differ() -> None:
    args = (WIDE5, "dots:9x7:30:d16", [0.2, -0.3, 0.1], [-100.0, -60.0, 500.0])
    a, _ = _render.render_board(*args, seed=3)
    b, _ = _render.render_board(*args, seed=3)
    c, _ = _render.render_board(*args, seed=4)
    assert np.array_equal(a, b)
    assert np.mean(a != c) > 0.3


def test_noise_seed_changes_the_noise_and_keeps_the_lighting() -> None:
    # A camera's frames: one scene lighting (seed), fresh noise each frame.
    args = (WIDE5, "dots:9x7:30:d16", [0.2, -0.3, 0.1], [-100.0, -60.0, 500.0])
    a, _ = _render.render_board(*args, seed=3, noise_seed=11, light=0.6)
    b, _ = _render.render_board(*args, seed=3, noise_seed=12, light=0.6)
    other_light, _ = _render.render_board(*args, seed=4, noise_seed=11, light=0.6)
    clean_a, _ = _render.render_board(*args, seed=3, noise_seed=11, light=0.6, noise=0.0)
    clean_b, _ = _render.render_board(*args, seed=3, noise_seed=12, light=0.6, noise=0.0)
    assert np.array_equal(clean_a, clean_b)
    diff = a.astype(float) - b.astype(float)
    assert np.mean(a != b) > 0.3
    assert abs(diff.mean()) < 0.05  # the same lighting under both
    assert abs(diff.std() / (2.0 * math.sqrt(2.0)) - 1.0) < 0.1  # two independent draws of sigma 2
    # another seed moves the light: far more than noise apart on average
    assert np.mean(np.abs(other_light.astype(float) - a.astype(float))) > 3 * np.mean(np.abs(diff))


def test_noise_sigma_on_a_flat_region() -> None:
    # The camera sees only the middle of a large board: a flat field.
    target = "dots:3x3:200:d10"
    for sigma in (2.0, 5.0):
        image, _ = _render.render_board(
            FLAT,
            target,
            [0, 0, 0],
            [-300.0, -300.0, 400.0],
            noise=sigma,
            blur=0.0,
            light=0.0,
        )
        region = image[100:500, 100:700].astype(np.float64)
        assert abs(region.mean() - 210.0) < 0.1
        # Rounding to integers adds 1/12 grey level^2 of variance.
        measured = math.sqrt(max(region.var() - 1.0 / 12.0, 0.0))
        assert abs(measured / sigma - 1.0) < 0.05


def _psi(z: np.ndarray) -> np.ndarray:
    """Antiderivative of the standard normal cdf: z Phi(z) + phi(z)."""
    phi = np.exp(-0.5 * z * z) / math.sqrt(2.0 * math.pi)
    cdf = 0.5 * np.vectorize(math.erfc)(-z / math.sqrt(2.0))
    return z * cdf + phi


def _edge_profile(cols: np.ndarray, edge: float, sigma: float) -> np.ndarray:
    """255 x the integral over pixel c of Phi((edge - x) / sigma): a step (255 left of
    edge, 0 right) blurred by continuous optics, then integrated by the pixel."""
    a = (edge - (cols - 0.5)) / sigma
    b = (edge - (cols + 0.5)) / sigma
    return 255.0 * sigma * (_psi(a) - _psi(b))


def _render_right_edge(sigma: float, shift: float) -> tuple[np.ndarray, float]:
    """The board's right edge, vertical in a distortion-free fronto-parallel view,
    over a black background; returns the image and the edge's u."""
    tvec = [-100.0 + shift * 0.5, -20.0, 500.0]
    edge_u = 399.5 + 1000.0 * (80.0 - 100.0) / 500.0 + shift  # board x_max = 40 + 40 mm
    image, _ = _render.render_board(
        FLAT,
        "dots:2x2:40:d10",
        [0, 0, 0],
        tvec,
        noise=0.0,
        blur=sigma,
        light=0.0,
        dark=0,
        bright=255,
        background=0,
    )
    return image, edge_u


@pytest.mark.parametrize("sigma", [0.8, 1.5])
def test_blur_step_edge_width_matches_sigma(sigma: float) -> None:
    # The optics blur the irradiance, then each pixel integrates its area, so a step
    # reaches the image through box (*) G_sigma, and the differences of neighbouring
    # pixels sample box (*) box (*) G_sigma at the edge: variance sigma^2 + 1/6 whatever
    # the edge's phase (the old order, a discrete Gaussian after the pixel integral,
    # gave sigma^2 + f (1 - f) for a step at fractional position f).
    image, edge_u = _render_right_edge(sigma, 0.3)
    cols = np.arange(int(edge_u) - 15, int(edge_u) + 16)

    def moments(profile: np.ndarray) -> tuple[float, float]:
        deriv = profile[:-1] - profile[1:]  # falls from board to background
        pos = cols[:-1] + 0.5
        mean = (deriv * pos).sum() / deriv.sum()
        return mean, (deriv * (pos - mean) ** 2).sum() / deriv.sum()

    mean, var = moments(image[300:400, cols].astype(np.float64).mean(axis=0))
    assert abs(mean - edge_u) < 0.005
    # Rounding the faint tails to 0 takes about 1 % off the width.
    assert abs(math.sqrt(var - 1.0 / 6.0) / sigma - 1.0) < 0.02
    # Against the rounded analytic profile the variance agrees far more closely
    # (the old order was 0.043 off at this phase).
    _, var_want = moments(np.round(_edge_profile(cols.astype(np.float64), edge_u, sigma)))
    assert abs(var - var_want) < 0.002


@pytest.mark.parametrize("sigma", [0.5, 0.8])
def test_blur_straight_edge_matches_continuous_optics(sigma: float) -> None:
    # At nine subpixel phases, every pixel near the edge is 255 x the integral over
    # the pixel of Phi((edge - x) / sigma) to within the uint8 rounding (the old
    # order was up to 18 grey levels off at blur 0.5 and 7 at 0.8), and the edge
    # fitted to the profile by least squares is at its truth to within what the
    # rounding leaves (the float radiance is checked to 2e-4 px in
    # tests/c/emu/test_blur.c).
    for n in range(9):
        image, edge_u = _render_right_edge(sigma, n / 9.0 + 0.037)
        cols = np.arange(int(edge_u) - 8, int(edge_u) + 9).astype(np.float64)
        rows = image[250:350, cols.astype(int)].astype(np.float64)
        want = _edge_profile(cols, edge_u, sigma)
        assert np.abs(rows - want).max() < 0.52
        profile = rows.mean(axis=0)
        edge = edge_u
        for _ in range(4):  # Gauss-Newton on the edge position alone
            resid = profile - _edge_profile(cols, edge, sigma)
            a = (edge - cols + 0.5) / (sigma * math.sqrt(2.0))
            b = (edge - cols - 0.5) / (sigma * math.sqrt(2.0))
            slope = 127.5 * (np.vectorize(math.erfc)(-a) - np.vectorize(math.erfc)(-b))
            edge += (resid * slope).sum() / (slope * slope).sum()
        assert abs(edge - edge_u) < 0.006


def test_uneven_light_is_smooth_and_as_strong_as_asked() -> None:
    target = "dots:3x3:200:d10"
    image, _ = _render.render_board(
        FLAT, target, [0, 0, 0], [-300.0, -300.0, 400.0], noise=0.0, blur=0.0, light=0.4
    )
    flat = image[100:500, 100:700].astype(np.float64) / 210.0
    assert flat.max() - flat.min() > 0.15
    assert flat.max() < 1.25 and flat.min() > 0.6
    # Smooth: neighbouring pixels differ by at most one grey level plus rounding.
    assert np.max(np.abs(np.diff(image[100:500, 100:700].astype(int), axis=1))) <= 1


def test_light_dots_on_a_dark_board() -> None:
    image, truth = _render.render_board(
        FLAT,
        "dots:5x4:30:d16",
        [0, 0, 0],
        [-60.0, -40.0, 500.0],
        light_dots=True,
        **CLEAN,
    )
    u, v = round(truth["u_centre"][7]), round(truth["v_centre"][7])
    assert image[v, u] == 210
    assert image[v, u + 20] == 40  # between dots: the board


def test_marker_dot_is_enlarged() -> None:
    truth = _render.ideal_contour_centres(FLAT, "dots:5x4:30:d10:marker", [0, 0, 0], [-60.0, -40.0, 500.0])
    assert truth["radius_mm"][0] == pytest.approx(8.0)  # 1.6 x 10 mm, under 0.9 x 30 mm
    assert np.all(truth["radius_mm"][1:] == pytest.approx(5.0))
    capped = _render.ideal_contour_centres(FLAT, "dots:5x4:10:d8:marker", [0, 0, 0], [-20.0, -15.0, 300.0])
    assert capped["radius_mm"][0] == pytest.approx(4.5)  # 0.9 x pitch


def test_distorted_render_puts_dots_at_their_truth() -> None:
    rvec, tvec = np.array([0.3, -0.45, 0.1]), np.array([-150.0, -100.0, 450.0])
    image, truth = _render.render_board(WIDE5, "dots:9x7:30:d16", rvec, tvec, **CLEAN)
    assert truth["visible"].sum() > 50
    for k in np.flatnonzero(truth["visible"]):
        u, v = round(truth["u_contour"][k]), round(truth["v_contour"][k])
        assert image[v, u] == 40
        # Just outside the ellipse along its minor axis the board shows.
        a = math.radians(truth["angle_deg"][k] + 90.0)
        d = truth["minor"][k] / 2 + 2
        assert image[round(v + d * math.sin(a)), round(u + d * math.cos(a))] == 210


def test_bad_inputs_raise_value_error() -> None:
    good = dict(FLAT)
    with pytest.raises(ValueError, match="dist"):
        _render.render_board({**good, "dist": [0.1, 0.2, 0.3]}, "dots:5x4:30", [0, 0, 0], [0, 0, 500])
    with pytest.raises(ValueError, match="fx"):
        _render.render_board(
            {k: v for k, v in good.items() if k != "fx"},
            "dots:5x4:30",
            [0, 0, 0],
            [0, 0, 500],
        )
    with pytest.raises(ValueError, match="target"):
        _render.render_board(good, "dots:5x:30", [0, 0, 0], [0, 0, 500])
    with pytest.raises(ValueError, match="DIAMETER|overlap"):
        _render.render_board(good, "dots:5x4:10:d12", [0, 0, 0], [0, 0, 500])
    with pytest.raises(ValueError, match="tvec"):
        _render.render_board(good, "dots:5x4:30", [0, 0, 0], [0, 0])
    with pytest.raises(ValueError, match="supersample"):
        _render.render_board(good, "dots:5x4:30", [0, 0, 0], [0, 0, 500], supersample=0)
    with pytest.raises(ValueError, match="points_mm"):
        _render.project_points(good, [0, 0, 0], [0, 0, 500], np.zeros((4, 2)))


def test_coverage_matches_brute_force_on_a_distorted_rig() -> None:
    # Random pixels anywhere plus pixels on dot edges, in wide-angle views: each
    # pixel's radiance against 16x16 point samples mapped by exact undistortion and
    # a plane intersection computed here. A pixel wrongly taken as "pure" would be
    # off by a large part of the contrast; 16x16 samples are good to about 1/32.
    import sim

    rig = sim.wide_angle_rig(n_views=3, seed=21)
    cam = rig.camera.to_dict()
    centres, radius = sim.board_geometry(rig.target)
    pitch = _native.parse_target(rig.target)["pitch_mm"]
    (x0, y0), (x1, y1) = centres.min(0) - pitch, centres.max(0) + pitch
    rng = np.random.default_rng(1)
    n = 16
    o = (np.arange(n) + 0.5) / n - 0.5
    for pose in rig.poses:
        scene, _ = _render.render_radiance(
            cam, rig.target, pose.rvec, pose.tvec, dark=0, bright=100, background=200
        )
        truth = _render.ideal_contour_centres(cam, rig.target, pose.rvec, pose.tvec)
        anywhere = np.column_stack([rng.integers(0, 1280, 1000), rng.integers(0, 960, 1000)])
        k = rng.integers(0, len(truth["row"]), 1000)
        a = rng.uniform(0, 2 * np.pi, 1000)
        edge = np.column_stack(
            [
                truth["u_contour"][k] + truth["major"][k] / 2 * np.cos(a),
                truth["v_contour"][k] + truth["minor"][k] / 2 * np.sin(a),
            ]
        )
        pix = np.vstack([anywhere, np.clip(np.round(edge), 0, [1279, 959]).astype(int)])
        su = np.repeat(pix[:, 0, None, None] + o[None, None, :], n, axis=1)
        sv = np.repeat(pix[:, 1, None, None] + o[None, :, None], n, axis=2)
        xy = _render.undistort_points(cam, np.column_stack([su.ravel(), sv.ravel()]))
        rot = cv2.Rodrigues(np.asarray(pose.rvec, dtype=float))[0]
        ray = np.column_stack([xy, np.ones(len(xy))])
        depth = (rot[:, 2] @ pose.tvec) / (ray @ rot[:, 2])
        board = (ray * depth[:, None] - pose.tvec) @ rot
        bx, by = board[:, 0], board[:, 1]
        on_board = (bx >= x0) & (bx <= x1) & (by >= y0) & (by <= y1)
        # Symmetric grid: the nearest dot is the rounded grid position.
        col = np.clip(np.round(bx / pitch), 0, centres[:, 0].max() / pitch)
        row = np.clip(np.round(by / pitch), 0, centres[:, 1].max() / pitch)
        d2 = (bx - col * pitch) ** 2 + (by - row * pitch) ** 2
        value = np.where(~on_board, 200.0, np.where(d2 < radius**2, 0.0, 100.0))
        reference = value.reshape(len(pix), n * n).mean(axis=1)
        err = np.abs(scene[pix[:, 1], pix[:, 0]] - reference) / 100.0
        assert err.max() < 0.035
        assert err.mean() < 0.003


def test_textured_background_varies_smoothly_around_the_board() -> None:
    args = (FLAT, "dots:3x3:20:d10", [0, 0, 0], [-20.0, -20.0, 600.0])
    plain, _ = _render.render_board(*args, **CLEAN, background=90)
    textured, truth = _render.render_board(*args, **CLEAN, background=90, texture=30)
    corner = textured[:100, :100].astype(np.float64)
    assert np.all(plain[:100, :100] == 90)
    assert corner.max() - corner.min() > 10.0
    # Smooth: wavelengths of 15 px and more keep steps well under the 60-level range.
    assert np.max(np.abs(np.diff(corner, axis=1))) <= 10
    # The board itself is untouched by the texture.
    u, v = round(truth["u_centre"][4]), round(truth["v_centre"][4])
    assert np.array_equal(
        plain[v - 30 : v + 30, u - 30 : u + 30],
        textured[v - 30 : v + 30, u - 30 : u + 30],
    )


def test_asymmetric_grid_dots_sit_at_their_truth() -> None:
    image, truth = _render.render_board(FLAT, "adots:4x11:20:d8", [0, 0, 0], [-70.0, -100.0, 500.0], **CLEAN)
    assert len(truth["row"]) == 44
    # Odd rows are shifted by one pitch (OpenCV's layout).
    assert truth["x_mm"][4] == pytest.approx(20.0) and truth["x_mm"][0] == pytest.approx(0.0)
    u = np.round(truth["u_centre"]).astype(int)
    v = np.round(truth["v_centre"]).astype(int)
    assert np.all(image[v, u] == 40)
    assert np.all(image[v, u + 12] == 210)  # 6 mm right of each centre: board


def test_board_partly_behind_the_camera() -> None:
    # Tilted 80 degrees and close: part of the board plane is behind the camera.
    image, truth = _render.render_board(FLAT, "dots:10x10:30:d10", [-1.4, 0.0, 0.0], [-135.0, 0.0, 30.0])
    assert image.shape == (600, 800)
    behind = ~np.isfinite(truth["u_centre"])
    assert behind.any() and (~behind).any()
    assert not truth["visible"][behind].any()


def test_folding_distortion_is_refused() -> None:
    with pytest.raises(ValueError, match="distortion"):
        _render.render_board(
            {**FLAT, "dist": [-1.5, 0.0, 0.0, 0.0, 0.0]},
            "dots:5x4:30",
            [0, 0, 0],
            [0, 0, 500],
        )


def test_a_frame_does_not_depend_on_the_frames_before() -> None:
    # The blur's per-frame state (kernel tables, the correction image, tile marks) is
    # rebuilt or cleared by every frame: A, then frames differing in blur (radius
    # beyond a tile, tiny, none), supersampling, texture, light dots, pose and camera,
    # then A again gives the same floats and bytes.
    args = (WIDE5, "dots:9x7:30:d16", [0.2, -0.3, 0.1], [-100.0, -60.0, 500.0])
    first = _render.render_board_float(*args, blur=0.8, seed=3)
    first_u8, _ = _render.render_board(*args, blur=0.8, seed=3)
    others: list[dict[str, float | int | bool]] = [
        {"blur": 5.0, "supersample": 3, "texture": 12.0, "light_dots": True},
        {"blur": 0.05, "supersample": 32},
        {"blur": 0.0},
        {"blur": 2.0, "supersample": 1},
    ]
    for kw in others:
        _render.render_board(WIDE5, "dots:9x7:30:d16", [-0.3, 0.2, 0.4], [-60.0, -90.0, 380.0], **kw)
        _render.render_board(FLAT, "dots:5x4:30:d12", [0, 0, 0], [-60, -40, 400], **kw)
        again = _render.render_board_float(*args, blur=0.8, seed=3)
        assert np.array_equal(first, again)
        again_u8, _ = _render.render_board(*args, blur=0.8, seed=3)
        assert np.array_equal(first_u8, again_u8)


def test_render_board_float_is_the_image_before_noise_and_rounding() -> None:
    args = (WIDE5, "dots:9x7:30:d16", [0.2, -0.3, 0.1], [-100.0, -60.0, 500.0])
    settings: list[dict[str, float]] = [
        {"blur": 0.8, "light": 0.5, "texture": 10.0},
        {"blur": 0.0, "light": 0.0},
    ]
    for kw in settings:
        image, _ = _render.render_board(*args, noise=0.0, seed=5, **kw)
        floats = _render.render_board_float(*args, seed=5, **kw)
        assert floats.dtype == np.float32 and floats.shape == image.shape
        want = np.floor(np.clip(floats, 0.0, 255.0) + np.float32(0.5)).astype(np.uint8)
        assert np.array_equal(image, want)
        # not a constant image: dots, board and background all present
        assert floats.min() < 60.0 and floats.max() > 180.0
