"""Steep views of the coded board, as an operator on the line holds it: nothing drawn again.

1. The steep rig (coded_rig.steep_views: sim.wide_angle_rig's 1280x960 camera, k1 -0.30;
   16 whole views at tilts to 50 degrees to the optical axis, up to ~79 degrees to the line
   of sight at the frame's edge, and 24 close views aimed at the image corners whose board
   the line of sight there meets at up to 70 degrees, every third at 70; parts of the board
   in view reach 77-80 degrees). Per pose seed: no reported dot at a wrong (row, col) or off
   the truth; no reported dot read as the other size than the code has at its true place
   (the detector's own count, res["coded"]["misread"]); every reported centre within
   MAX_CENTRE_PX of the renderer's contour centre; at most MAX_REFUSED views refused, each
   printed with its obliquity; and the camera from the views located within 0.01 px RMS and
   0.05 px max of the renderer's, rotation-compensated, over the whole image.
2. Big and small, judged against the truth: every dot the detector measures in the steep
   rig's views (candidates matched to the truth within 1 px), its measured ellipse's area
   over its true lattice cell (the truth's contour centres of its neighbours) falls on its
   own side of grid_coded.h's thresholds, at every obliquity to 80 degrees.
3. Any part of a board larger than the frame that meets the spec (at least two complete 4x4
   windows of measurable dots, which cover at least 20 dots over 4 pitches both ways) is
   located with true indices: the detect_views camera at 1440x1080 (k1 -0.3), parts at the
   four corners, the four edges and the centre, tilted 0-60 degrees to the line of sight
   about axes in every direction.
4. Five-row strips of a board tilted 56 degrees in an image corner (the held-out set's lost
   case: 32 whole dots over 5 rows and 13 columns).

Where the bounds come from (steep rig, pose seeds 1-12, before this test was written): no
wrong index; 0-2 views refused per seed (seeds 2, 4, 10: one; seed 9: two), every one a
close view whose board part in view is seen 76-78 degrees from its normal, where most of
its dots are too edge-on to report; reported centres within 0.106 px (seed 4) of the truth,
RMS 0.0087-0.0101 px; rot-comp model error at most 0.0035 px RMS (seed 10) and 0.0173 px
max (seed 3). The seeds here are the worst on refusals (9), centre error (4) and model RMS
(10). Before the thin-dot rule of grid_coded.c (dots both longer than 5:2 and sharper at
their tips than 1.5 px are placed but not reported) the same rig gave centres up to 0.55 px
off and 0.0114 px RMS of model error (seed 5).
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest

import coded_rig as cr
from detect_views import _rotation, _rvec, camera_for, nearest, render_pose
from dotcal import _native, _render
from dotcal.geometry import rotation_matrix

STEEP_SEEDS = (4, 9, 10)
MAX_REFUSED = 3  # of 40 views, per seed
MAX_CENTRE_PX = 0.15
MAX_ROT_RMS_PX = 0.01
MAX_ROT_MAX_PX = 0.05
SMALL_MAX_Q, BIG_MIN_Q = 1.3, 1.75  # grid_coded.h, step 1
BINS = (0.0, 50.0, 60.0, 70.0, 75.0, 90.0)


@functools.cache
def steep(seed: int) -> tuple[list[cr.Detected], cr.ErrorMap]:
    cam = cr.camera()
    dets = [cr.detect(v, cam) for v in cr.steep_views(seed)]
    return dets, cr.error_map(cam, cr.solve(dets, cam)["camera"])


def _bin(obliquity: float) -> str:
    k = int(np.searchsorted(BINS, obliquity, side="right")) - 1
    return f"{BINS[k]:.0f}-{BINS[k + 1]:.0f}"


@pytest.mark.parametrize("seed", STEEP_SEEDS)
def test_steep_rig_never_misindexes_and_keeps_the_model(seed: int) -> None:
    dets, em = steep(seed)
    assert len(dets) == cr.WHOLE_VIEWS + cr.STEEP_VIEWS == 40
    table: dict[str, list[int]] = {}
    for d in dets:
        row = table.setdefault(_bin(d.obliquity), [0, 0])
        row[d.status == "not_found"] += 1
    refused = [(k, round(d.obliquity, 1)) for k, d in enumerate(dets) if d.status == "not_found"]
    print(f"\nseed {seed}: located / refused by the obliquity of the board in view (degrees)")
    for name in sorted(table, key=lambda s: float(s.split("-")[0])):
        print(f"  {name:>6}: {table[name][0]:2d} located, {table[name][1]} refused")
    print(
        f"  refused (view, obliquity): {refused}; thin dots placed, not reported: "
        f"{sum(d.coded['thin'] for d in dets if d.coded)}"
    )
    print(f"  model error rot-comp RMS {em.rms_rot:.4f} px, max {em.max_rot:.4f} px")
    assert len(refused) <= MAX_REFUSED
    assert sum(d.wrong for d in dets) == 0
    assert sum(d.unmatched for d in dets) == 0
    located = [d for d in dets if d.status != "not_found"]
    assert sum(d.coded["misread"] for d in located) == 0
    error = np.concatenate([np.hypot(*d.error.T) for d in located])
    assert error.max() <= MAX_CENTRE_PX
    assert em.rms_rot <= MAX_ROT_RMS_PX
    assert em.max_rot <= MAX_ROT_MAX_PX


def _true_cell_area(tu: np.ndarray, tv: np.ndarray, r: int, c: int) -> float:
    """|e_col x e_row| at (r, c) from the truth's contour centres (central where it can)."""
    rows, cols = tu.shape

    def step(dr: int, dc: int) -> np.ndarray:
        r1, c1 = min(r + dr, rows - 1), min(c + dc, cols - 1)
        r0, c0 = max(r - dr, 0), max(c - dc, 0)
        n = (r1 - r0) + (c1 - c0)
        return np.array([tu[r1, c1] - tu[r0, c0], tv[r1, c1] - tv[r0, c0]]) / n

    s, t = step(0, 1), step(1, 0)
    return abs(float(s[0] * t[1] - s[1] * t[0]))


def test_big_and_small_read_right_to_80_degrees() -> None:
    spec = _native.parse_target(cr.TARGET)
    rows, cols = spec["rows"], spec["cols"]
    rq2 = (spec["diameter_mm"] / spec["pitch_mm"]) ** 2
    centres, _ = cr.sim.board_geometry(cr.TARGET)
    cam = cr.camera()
    per_bin: dict[str, list[float]] = {}
    wrong = []
    for view in cr.steep_views(STEEP_SEEDS[0]):
        rendered = cr.render(view, cam)
        truth = rendered.truth
        blobs = _native.find_blobs(rendered.image)
        idx = nearest(
            blobs,
            *(np.nan_to_num(np.asarray(truth[k], dtype=float), nan=1e9) for k in ("u_contour", "v_contour")),
            1.0,
        )
        tu = np.asarray(truth["u_contour"], dtype=float).reshape(rows, cols)
        tv = np.asarray(truth["v_contour"], dtype=float).reshape(rows, cols)
        rot = rotation_matrix(view.pose.rvec)
        for b, j in zip(blobs, idx, strict=True):
            if j < 0:
                continue
            cell = _true_cell_area(tu, tv, int(truth["row"][j]), int(truth["col"][j]))
            if not np.isfinite(cell):
                continue
            q = b["major"] * b["minor"] / (cell * rq2)
            big = truth["diameter_mm"][j] > spec["diameter_mm"]
            p = rot @ np.array([*centres[j], 0.0]) + view.pose.tvec
            obliquity = math.degrees(
                math.acos(min(1.0, abs(float(p @ rot[:, 2])) / float(np.linalg.norm(p))))
            )
            per_bin.setdefault(_bin(obliquity), []).append(q if big else -q)
            if (big and q < BIG_MIN_Q) or (not big and q > SMALL_MAX_Q):
                wrong.append((round(obliquity, 1), bool(big), round(q, 2)))
    print("\narea / true cell over the small dot's, by obliquity (degrees): small max, big min")
    for name in sorted(per_bin, key=lambda s: float(s.split("-")[0])):
        qs = np.array(per_bin[name])
        small, big = -qs[qs < 0], qs[qs > 0]
        print(f"  {name:>6}: {len(qs):5d} dots, small max {small.max():.2f}, big min {big.min():.2f}")
    assert "75-90" in per_bin  # the rig reaches past 75 degrees
    assert wrong == []


# ---- parts of a board larger than the frame --------------------------------------------

PART_SPEC = "dots:30x20:20:d9:coded"
PW, PH = 1440, 1080
BAND = 2  # a whole dot is measured to within a pixel of the frame; one pixel more of slack


def _part_pose(
    cam: dict,
    aim: tuple[float, float],
    tilt: float,
    axis_deg: float,
    spin_deg: float,
    z: float,
    board_pt: tuple[float, float],
) -> tuple[np.ndarray, np.ndarray]:
    """Board point board_pt (mm) on the ray through pixel aim at depth z, the board's normal
    tilt degrees from that line of sight, turned about an axis across it at axis_deg."""
    xy = _render.undistort_points(cam, np.array([aim], dtype=float))[0]
    ray = np.array([xy[0], xy[1], 1.0])
    sight = ray / np.linalg.norm(ray)
    across = np.cross(sight, [0.0, 1.0, 0.0])
    across /= np.linalg.norm(across)
    a = math.radians(axis_deg)
    normal = (
        _rotation(math.cos(a) * across + math.sin(a) * np.cross(sight, across), math.radians(tilt)) @ sight
    )
    x = np.cross([0.0, 1.0, 0.0], normal)
    x /= np.linalg.norm(x)
    s = math.radians(spin_deg)
    x = math.cos(s) * x + math.sin(s) * np.cross(normal, x)
    rot = np.column_stack([x, np.cross(normal, x), normal])
    return _rvec(rot), z * ray - rot @ np.array([*board_pt, 0.0])


def _measurable(cam: dict, spec: dict, truth: dict, rvec: np.ndarray, tvec: np.ndarray) -> np.ndarray:
    """rows x cols: the dots whose whole ideal outline lies BAND px inside the frame, in front
    of the camera and inside the lens's fold (k1 < 0 maps rays beyond r = 1/sqrt(-3 k1) back
    into the frame, where the renderer draws nothing but its truth still puts them)."""
    a, b = np.asarray(truth["major"]) / 2, np.asarray(truth["minor"]) / 2
    th = np.radians(np.asarray(truth["angle_deg"]))
    hu, hv = np.hypot(a * np.cos(th), b * np.sin(th)), np.hypot(a * np.sin(th), b * np.cos(th))
    u, v = np.asarray(truth["u_contour"]), np.asarray(truth["v_contour"])
    pts = np.array([(x, y, 0.0) for _, _, x, y in _native.target_object_points(PART_SPEC)])
    p = pts @ rotation_matrix(rvec).T + tvec
    with np.errstate(invalid="ignore", divide="ignore"):
        r = np.hypot(p[:, 0] / p[:, 2], p[:, 1] / p[:, 2])
        ok = (
            np.asarray(truth["visible"]).astype(bool)
            & (p[:, 2] > 0)
            & (r < 0.9 / math.sqrt(-3.0 * cam["dist"][0]))
            & (u - hu >= BAND)
            & (v - hv >= BAND)
            & (u + hu <= PW - 1 - BAND)
            & (v + hv <= PH - 1 - BAND)
        )
    return ok.reshape(spec["rows"], spec["cols"])


def meets_spec(measurable: np.ndarray) -> bool:
    """Two complete 4x4 windows of measurable dots, which cover 20 dots over 4 pitches both ways."""
    covered = np.zeros_like(measurable)
    windows = 0
    rows, cols = measurable.shape
    for r in range(rows - 3):
        for c in range(cols - 3):
            if measurable[r : r + 4, c : c + 4].all():
                windows += 1
                covered[r : r + 4, c : c + 4] = True
    if windows < 2:
        return False
    rr, cc = np.nonzero(covered)
    return int(covered.sum()) >= 20 and rr.max() - rr.min() >= 4 and cc.max() - cc.min() >= 4


def _detect_part(cam: dict, rvec: np.ndarray, tvec: np.ndarray, seed: int) -> tuple[dict, list, np.ndarray]:
    spec = _native.parse_target(PART_SPEC)
    image, truth = render_pose(cam, PART_SPEC, rvec, tvec, seed)
    res = _native.detect(image, PART_SPEC, allow_partial=True)
    tu, tv = (np.nan_to_num(np.asarray(truth[k], dtype=float), nan=1e9) for k in ("u_contour", "v_contour"))
    idx = nearest(res["dots"], tu, tv, 1.0)
    wrong = [
        (d["row"], d["col"])
        for d, j in zip(res["dots"], idx, strict=True)
        if j < 0 or (d["row"], d["col"]) != (int(truth["row"][j]), int(truth["col"][j]))
    ]
    return res, wrong, _measurable(cam, spec, truth, rvec, tvec)


PLACES = {
    "top-left": (0.06, 0.06),
    "top": (0.5, 0.05),
    "top-right": (0.94, 0.06),
    "left": (0.05, 0.5),
    "centre": (0.5, 0.5),
    "right": (0.95, 0.5),
    "bottom-left": (0.06, 0.94),
    "bottom": (0.5, 0.95),
    "bottom-right": (0.94, 0.94),
}


@pytest.mark.parametrize("place", list(PLACES))
def test_any_part_meeting_the_spec_is_located(place: str) -> None:
    """At each place, a part at each tilt of 0-60 degrees, about axes turned 70 degrees apart
    from tilt to tilt: a board corner one to four pitches from the aimed point, the board
    turned at random so that it runs off the frame (at the centre it shows a quadrant), drawn
    again until the part meets the spec (the truth alone decides, before any rendering)."""
    cam = camera_for(PW, PH)
    spec = _native.parse_target(PART_SPEC)
    rows, cols, pitch = spec["rows"], spec["cols"], spec["pitch_mm"]
    rng = np.random.default_rng(sorted(PLACES).index(place) + 1)
    fu, fv = PLACES[place]
    shown = []
    for k, tilt in enumerate((0.0, 15.0, 30.0, 45.0, 60.0)):
        for _ in range(50):
            corner = rng.integers(0, 2, 2)
            board_pt = (
                (cols - 1) * pitch * corner[0] + (1 - 2 * corner[0]) * rng.uniform(1, 4) * pitch,
                (rows - 1) * pitch * corner[1] + (1 - 2 * corner[1]) * rng.uniform(1, 4) * pitch,
            )
            spin, z = float(rng.uniform(0, 360)), float(rng.uniform(300, 700))
            rvec, tvec = _part_pose(cam, (fu * PW, fv * PH), tilt, 70.0 * k, spin, z, board_pt)
            truth = _render.ideal_contour_centres(cam, PART_SPEC, rvec, tvec)
            if meets_spec(_measurable(cam, spec, truth, rvec, tvec)):
                break
        else:
            raise AssertionError(f"no part meeting the spec drawn at {place}, {tilt} degrees")
        res, wrong, measurable = _detect_part(cam, rvec, tvec, int(rng.integers(1, 2**31)))
        shown.append(f"{tilt:.0f} deg: {len(res['dots'])} of {int(measurable.sum())}")
        assert wrong == [], (tilt, wrong)
        assert res["status"] == "partial", (tilt, int(measurable.sum()), res["reason"])
        assert len(res["dots"]) >= 20
    print(f"\n{place}: dots reported of those measurable: {', '.join(shown)}")


#: (tilt, turn, z, aim u, aim v, board point x, y): five-row strips from a search over poses
#: with the board's rows running up and out of the frame in its top-left corner.
STRIPS = (
    (-56.1, 14.9, 573.0, 190.0, 108.0, 125.4, 23.7),
    (-56.3, -12.3, 587.0, 246.0, 101.0, 109.0, 35.7),
)


@pytest.mark.parametrize("strip", STRIPS)
def test_five_row_strip_tilted_in_a_corner_is_located(strip: tuple[float, ...]) -> None:
    tilt, turn, z, au, av, bx, by = strip
    cam = camera_for(PW, PH)
    xy = _render.undistort_points(cam, np.array([[au, av]]))[0]
    ray = np.array([xy[0], xy[1], 1.0])
    # board +X along -u and +Y along -v (its rows run up, out of the frame), then tilted about +X
    base = np.column_stack([[-1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0]])
    rot = (
        _rotation(np.array([0.0, 0.0, 1.0]), math.radians(turn))
        @ base
        @ _rotation(np.array([1.0, 0.0, 0.0]), math.radians(tilt))
    )
    rvec, tvec = _rvec(rot), z * ray - rot @ np.array([bx, by, 0.0])
    res, wrong, measurable = _detect_part(cam, rvec, tvec, 5)
    rr, cc = np.nonzero(measurable)
    assert rr.max() - rr.min() + 1 == 5 and cc.max() - cc.min() + 1 >= 11  # a five-row strip
    assert meets_spec(measurable)
    assert res["status"] == "partial", res["reason"]
    assert wrong == []
    assert len(res["dots"]) >= 20
