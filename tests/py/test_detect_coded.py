"""The coded dot board on the camera side: partial views of a board larger
than the field of view of the wide-angle rig (1280x960, k1 = -0.3, tilts to
50 degrees, close range), located from any part of the board, checked
against the renderer's truth; and dots cut by the frame's edge, never
reported for any kind of board."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from detect_views import _rotation, _rvec, camera_for, make_views, nearest, render, render_pose
from dotcal import _native, _render

SPEC = "dots:30x20:20:d9:coded"  # 580 x 380 mm between the outer dots
W, H = 1280, 960
# How far inside the frame's edge a reported dot's outline must lie: dots are
# measured to the edge, and one the edge cuts by 0.5 px or more is never
# reported (blobs.c: a shallower cut may pass, and moves the centre by far less).
BAND = -0.5


@dataclass
class CodedView:
    rvec: np.ndarray
    tvec: np.ndarray
    tilt: float
    seed: int


def _pose(rng, spin_deg: float, tilt: float, aim_px, z: float) -> tuple:
    """Board -> camera pose with a random board point on the ray through
    pixel aim_px at depth z (mm), tilted about a random in-plane axis."""
    cam = camera_for(W, H)
    axis_deg = rng.uniform(0, 180)
    axis = np.array([np.cos(np.radians(axis_deg)), np.sin(np.radians(axis_deg)), 0])
    r = _rotation(axis, np.radians(tilt)) @ _rotation(np.array([0.0, 0, 1]), np.radians(spin_deg))
    ray = np.array([(aim_px[0] - cam["cx"]) / cam["fx"], (aim_px[1] - cam["cy"]) / cam["fy"], 1])
    p0 = np.array([rng.uniform(100, 480), rng.uniform(80, 300), 0.0])
    return _rvec(r), z * ray - r @ p0


def corner_views(count: int, seed: int) -> list[CodedView]:
    """Close-range views aimed at the four corners in turn (so the board
    fills the frame and runs off it), every third at 50 degrees of tilt,
    the board turned by a random multiple of 90 degrees plus up to 20."""
    rng = np.random.default_rng(seed)
    views = []
    for k in range(count):
        tilt = 50.0 if k % 3 == 0 else float(rng.uniform(0, 50))
        spin = float(rng.choice([0, 90, 180, 270]) + rng.uniform(-20, 20))
        right, bottom = k % 2, (k // 2) % 2
        u = (0.88 - 0.1 * rng.uniform()) * W if right else (0.12 + 0.1 * rng.uniform()) * W
        v = (0.88 - 0.1 * rng.uniform()) * H if bottom else (0.12 + 0.1 * rng.uniform()) * H
        rvec, tvec = _pose(rng, spin, tilt, (u, v), float(rng.uniform(250, 450)))
        views.append(CodedView(rvec, tvec, tilt, int(rng.integers(1, 2**31))))
    return views


def render_view(view: CodedView, spec: str = SPEC) -> tuple[np.ndarray, dict]:
    return render_pose(camera_for(W, H), spec, view.rvec, view.tvec, view.seed)


def truth_of(dots: list[dict], truth: dict, max_px: float = 1.0) -> np.ndarray:
    """Index of the truth dot whose ideal contour centre is nearest to each
    detected dot, -1 when none is within max_px. Dots far outside the frame
    have no contour (NaN) and are never nearest."""
    tu = np.nan_to_num(np.asarray(truth["u_contour"]), nan=1e9)
    tv = np.nan_to_num(np.asarray(truth["v_contour"]), nan=1e9)
    return nearest(dots, tu, tv, max_px)


def wrong_indices(dots: list[dict], truth: dict) -> list:
    """Detected dots that are not where the truth puts their (row, col)."""
    idx = truth_of(dots, truth)
    return [
        (d["row"], d["col"])
        for d, j in zip(dots, idx, strict=True)
        if j < 0 or (d["row"], d["col"]) != (int(truth["row"][j]), int(truth["col"][j]))
    ]


def outline_clear_of_band(truth: dict, j: int) -> bool:
    """The dot's ideal outline (its fitted ellipse's bounding box) lies
    BAND px inside the frame's edge, itself half a pixel beyond the
    outermost pixel centre."""
    a, b = truth["major"][j] / 2, truth["minor"][j] / 2
    t = np.radians(truth["angle_deg"][j])
    hu, hv = (
        np.hypot(a * np.cos(t), b * np.sin(t)),
        np.hypot(a * np.sin(t), b * np.cos(t)),
    )
    u, v = truth["u_contour"][j], truth["v_contour"][j]
    lo = BAND - 0.5
    return bool(u - hu >= lo and v - hv >= lo and u + hu <= W - 1 - lo and v + hv <= H - 1 - lo)


def test_thirty_views_reaching_every_corner_are_all_located() -> None:
    """The acceptance rig: 30 views, 20 aimed at the corners and 10 at the
    middle of the frame; every one located, and no dot given a wrong index."""
    views = corner_views(20, seed=7)
    rng = np.random.default_rng(8)
    for _ in range(10):
        spin = float(rng.uniform(0, 360))
        tilt = float(rng.uniform(0, 50))
        aim = (W * rng.uniform(0.4, 0.6), H * rng.uniform(0.4, 0.6))
        rvec, tvec = _pose(rng, spin, tilt, aim, float(rng.uniform(300, 700)))
        views.append(CodedView(rvec, tvec, tilt, int(rng.integers(1, 2**31))))
    partial = 0
    corners = np.zeros(4, dtype=bool)  # top-left, top-right, bottom-left, bottom-right
    errors = []
    for k, view in enumerate(views):
        image, truth = render_view(view)
        res = _native.detect(image, SPEC, allow_partial=True)
        assert res["status"] in ("partial", "found"), (k, res["reason"])
        assert len(res["dots"]) >= 20
        assert wrong_indices(res["dots"], truth) == [], k
        idx = truth_of(res["dots"], truth)
        errors += [
            np.hypot(d["u"] - truth["u_contour"][j], d["v"] - truth["v_contour"][j])
            for d, j in zip(res["dots"], idx, strict=True)
        ]
        partial += res["status"] == "partial"
        u = np.array([d["u"] for d in res["dots"]])
        v = np.array([d["v"] for d in res["dots"]])
        near_u, near_v = (u < 0.1 * W, u > 0.9 * W), (v < 0.1 * H, v > 0.9 * H)
        for c in range(4):
            corners[c] |= bool(np.any(near_u[c % 2] & near_v[c // 2]))
    assert partial >= 10
    assert corners.all(), corners
    # the located dots are measured as on whole boards (noise 2, blur 0.8)
    assert np.sqrt(np.mean(np.square(errors))) < 0.1
    assert max(errors) < 0.5


@pytest.mark.parametrize("turn", [0, 90, 180, 270])
def test_partial_view_at_each_quarter_turn(turn: int) -> None:
    rng = np.random.default_rng(100 + turn)
    rvec, tvec = _pose(rng, turn + 8.0, 35.0, (0.3 * W, 0.7 * H), 380.0)
    image, truth = render_view(CodedView(rvec, tvec, 35.0, 5))
    res = _native.detect(image, SPEC, allow_partial=True)
    assert res["status"] == "partial"
    assert len(res["dots"]) >= 20
    assert wrong_indices(res["dots"], truth) == []
    # without partial views asked for, a partial view is no board
    whole = _native.detect(image, SPEC)
    assert whole["status"] == "not_found" and whole["dots"] == []


def _paint(image: np.ndarray, truth: dict, j: int, scale: float, grey) -> None:
    """Paints dot j's ideal outline, scaled about its centre, with grey."""
    u, v = truth["u_contour"][j], truth["v_contour"][j]
    a, b = scale * truth["major"][j] / 2, scale * truth["minor"][j] / 2
    y0, y1 = max(int(v - a) - 1, 0), min(int(v + a) + 2, image.shape[0])
    x0, x1 = max(int(u - a) - 1, 0), min(int(u + a) + 2, image.shape[1])
    if y0 >= y1 or x0 >= x1:
        return
    vv, uu = np.mgrid[y0:y1, x0:x1]
    t = np.radians(truth["angle_deg"][j])
    du, dv = uu - u, vv - v
    x, y = du * np.cos(t) + dv * np.sin(t), -du * np.sin(t) + dv * np.cos(t)
    patch = image[y0:y1, x0:x1]
    patch[(x / a) ** 2 + (y / b) ** 2 <= 1] = grey


def _middle_view(seed: int = 3) -> tuple[np.ndarray, dict]:
    rng = np.random.default_rng(seed)
    rvec, tvec = _pose(rng, 20.0, 30.0, (0.5 * W, 0.5 * H), 420.0)
    return render_view(CodedView(rvec, tvec, 30.0, 9))


def _inner(truth: dict) -> list[int]:
    """Truth dots well inside the frame (25 % margin)."""
    return [
        j
        for j in range(len(truth["row"]))
        if truth["visible"][j]
        and 0.25 * W < truth["u_contour"][j] < 0.75 * W
        and 0.25 * H < truth["v_contour"][j] < 0.75 * H
    ]


def test_one_misread_dot_does_not_relocate_the_view() -> None:
    image, truth = _middle_view()
    small = [j for j in _inner(truth) if truth["diameter_mm"][j] < 10]
    big = [j for j in _inner(truth) if truth["diameter_mm"][j] > 10]
    assert small and big
    for j, make_big in ((small[0], True), (big[0], False)):
        img = image.copy()
        if make_big:  # a small dot printed big
            _paint(img, truth, j, 1.5, int(np.percentile(image, 1)))
        else:  # a big dot printed small: board white around a small one
            _paint(img, truth, j, 1.15, int(np.percentile(image, 99)))
            _paint(img, truth, j, 1 / 1.5, int(np.percentile(image, 1)))
        res = _native.detect(img, SPEC, allow_partial=True)
        assert res["status"] == "partial"
        assert wrong_indices(res["dots"], truth) == []
        # the misread dot itself keeps its place on the board
        at = {(d["row"], d["col"]) for d in res["dots"]}
        assert (int(truth["row"][j]), int(truth["col"][j])) in at


def _erase(image: np.ndarray, truth: dict, keep) -> np.ndarray:
    """Paints over every truth dot for which keep(j) is false."""
    out = image.copy()
    white = int(np.percentile(image, 99))
    for j in range(len(truth["row"])):
        if not keep(j) and np.isfinite(truth["u_contour"][j]):
            _paint(out, truth, j, 1.3, white)
    return out


def test_too_few_dots_are_no_view() -> None:
    image, truth = _middle_view()
    rows, cols = np.asarray(truth["row"]), np.asarray(truth["col"])
    r0, c0 = int(rows[_inner(truth)[0]]), int(cols[_inner(truth)[0]])

    def block(nr: int, nc: int):
        return lambda j: r0 <= rows[j] < r0 + nr and c0 <= cols[j] < c0 + nc

    # one 4x4 window (16 dots); 8x4 (32 dots but only 3 pitches high)
    for nr, nc in ((4, 4), (4, 8), (8, 4)):
        res = _native.detect(_erase(image, truth, block(nr, nc)), SPEC, allow_partial=True)
        assert res["status"] == "not_found", (nr, nc)
        assert res["dots"] == []
    # 5x5: 25 dots spanning 4 pitches each way, four windows: located
    res = _native.detect(_erase(image, truth, block(5, 5)), SPEC, allow_partial=True)
    assert res["status"] == "partial" and len(res["dots"]) == 25
    assert wrong_indices(res["dots"], truth) == []


def test_a_missing_column_does_not_shift_the_indices() -> None:
    """With one column of dots gone the two sides are separate lattices;
    whatever is reported keeps its true index (an off-by-one across the
    gap would put the far side one column off)."""
    image, truth = _middle_view()
    cols = np.asarray(truth["col"])
    gap = int(cols[_inner(truth)[0]])
    res = _native.detect(_erase(image, truth, lambda j: cols[j] != gap), SPEC, allow_partial=True)
    assert res["status"] == "partial"
    assert wrong_indices(res["dots"], truth) == []
    assert all(d["col"] != gap for d in res["dots"])


def _off_the_edge(view, to_u: float) -> tuple[np.ndarray, np.ndarray]:
    """The view's pose moved sideways so that the board's middle is seen at
    column to_u (about: the shift is taken at the board's mean depth)."""
    truth = _render.ideal_contour_centres(view.camera, view.target, view.rvec, view.tvec)
    t = np.array(view.tvec, dtype=float)
    t[0] += (to_u - float(np.nanmean(truth["u_centre"]))) * t[2] / view.camera["fx"]
    return view.rvec, t


def test_dots_cut_by_the_frame_edge_are_never_reported() -> None:
    """Whole-board views of every kind, and a coded board, pushed off the
    left and right edges of the frame: no reported dot has an outline that
    the frame cuts by 0.5 px or more, whatever the status, and a board with
    a cut dot is never FOUND."""
    views = make_views(W, H, 7, seed=2024)  # one of each kind of board
    coded = make_views(W, H, 1, seed=5)[0]
    coded.target = "dots:10x8:25:d11:coded"
    reported = 0
    for view in [*views, coded]:
        for to_u in (0.0, W - 1.0):
            rvec, tvec = _off_the_edge(view, to_u)
            image, truth = render_pose(view.camera, view.target, rvec, tvec, view.seed)
            cut = [
                j
                for j in range(len(truth["row"]))
                if np.isfinite(truth["u_contour"][j]) and not outline_clear_of_band(truth, j)
            ]
            assert cut, "the shift must cut some dots"
            for partial in (False, True):
                res = _native.detect(image, view.target, allow_partial=partial)
                assert res["status"] != "found"
                idx = truth_of(res["dots"], truth)
                assert (idx >= 0).all()
                assert all(outline_clear_of_band(truth, j) for j in idx)
                reported += len(res["dots"])
                if view is coded and partial:
                    assert res["status"] == "partial"
                    assert wrong_indices(res["dots"], truth) == []
    assert reported > 0


def test_whole_coded_board_is_found_at_any_turn() -> None:
    for k, view in enumerate(make_views(W, H, 4, seed=11)):
        view.target = "dots:12x9:20:d9:coded"
        image, truth = render(view)
        res = _native.detect(image, view.target)
        assert res["status"] == "found", (k, res["reason"])
        assert len(res["dots"]) == 108
        assert wrong_indices(res["dots"], truth) == []


def test_small_whole_coded_boards_are_found() -> None:
    """A 5x4 board (20 dots over 3 pitches, two windows) and a 4x4 one (one
    window) are too small to locate a part of, but whole they are FOUND."""
    poses = [v for v in make_views(W, H, 21, seed=3) if v.target == "dots:5x4:30:d18"]
    assert len(poses) == 3
    for view in poses:
        for spec, n in (
            ("dots:5x4:30:d13.5:coded", 20),
            ("dots:4x4:30:d13.5:coded", 16),
        ):
            view.target = spec
            image, truth = render(view)
            res = _native.detect(image, spec)
            assert res["status"] == "found", (spec, res["reason"])
            assert len(res["dots"]) == n
            assert wrong_indices(res["dots"], truth) == []


def test_target_dots_give_each_dot_its_diameter() -> None:
    dots = _native.target_dots(SPEC)
    assert len(dots) == 600
    big = [d for d in dots if d["big"]]
    assert 0 < len(big) < 600
    assert all(d["diameter_mm"] == pytest.approx(13.5) for d in big)
    assert all(d["diameter_mm"] == pytest.approx(9.0) for d in dots if not d["big"])
    # the renderer draws the same pattern, from the spec alone
    _, truth = _middle_view()
    by_pos = {(d["row"], d["col"]): d["diameter_mm"] for d in dots}
    for j in range(600):
        rc = (int(truth["row"][j]), int(truth["col"][j]))
        assert truth["diameter_mm"][j] == pytest.approx(by_pos[rc])
    plain = _native.target_dots("dots:8x6:24")
    assert all(d["diameter_mm"] is None and not d["big"] for d in plain)
    assert _native.parse_target(SPEC)["coded"] is True


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("dots:8x6:20:coded", "needs dDIAMETER"),
        ("dots:8x3:20:d9:coded", "at least 4x4"),
        ("dots:31x6:20:d9:coded", "at most 30x20"),
        ("dots:8x6:20:d9.5:coded", "7/15 of PITCH"),
        ("adots:8x6:20:d5:coded", "only for symmetric"),
        ("dots:8x6:20:d9:coded:marker", "'coded' must be the last option"),
    ],
)
def test_coded_specs_are_checked(spec: str, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        _native.parse_target(spec)
