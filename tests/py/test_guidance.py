"""Operator guidance on synthetic views: the coverage grid, the tilt reading,
the sharpness figure, the hint, and the plain lines printed without a TTY."""

from __future__ import annotations

import io

import numpy as np
import pytest
from rich.console import Console

from dotcal.device.protocol import DetectStatus, Message, MessageType
from dotcal.live.capture import AutoCapture, LiveView, Step
from dotcal.live.coverage import Coverage, board_quad, coverage_grid, image_corner_counts, quad_tilt
from dotcal.live.display import MultiDisplay, SingleDisplay
from dotcal.live.guidance import block_map, frame_sharpness, guidance_for, next_hint

W, H = 800, 600
TARGET = "dots:9x7:20"
COLS, ROWS = 9, 7


def _homography(quad: np.ndarray) -> np.ndarray:
    """Unit square (0,0),(1,0),(1,1),(0,1) -> quad (4 x 2)."""
    src = np.array([(0, 0), (1, 0), (1, 1), (0, 1)], dtype=float)
    a = []
    for (x, y), (u, v) in zip(src, quad, strict=True):
        a.append([x, y, 1, 0, 0, 0, -u * x, -u * y, -u])
        a.append([0, 0, 0, x, y, 1, -v * x, -v * y, -v])
    return np.linalg.svd(np.array(a))[2][-1].reshape(3, 3)


def make_view(quad: list[tuple[float, float]], frame_id: int = 0) -> LiveView:
    """A board whose corner dots are at quad (TL, TR, BR, BL) in the image."""
    hm = _homography(np.array(quad, dtype=float))
    rr, cc = np.mgrid[0:ROWS, 0:COLS]
    p = np.stack([cc.ravel() / (COLS - 1), rr.ravel() / (ROWS - 1), np.ones(rr.size)])
    q = hm @ p
    u, v = q[0] / q[2], q[1] / q[2]
    n = u.size
    dots = {
        "row": rr.ravel().astype(float),
        "col": cc.ravel().astype(float),
        "u": u,
        "v": v,
        "major": np.full(n, 8.0),
        "minor": np.full(n, 8.0),
    }
    quad = np.array([(u[i], v[i]) for i in (0, COLS - 1, n - 1, n - COLS)])
    return LiveView(frame_id, 0, dots, quad)


def rect(x0: float, y0: float, x1: float, y1: float) -> list[tuple[float, float]]:
    return [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]


def coverage_of(views: list[LiveView]) -> Coverage:
    return Coverage.of([v.dots for v in views], [v.quad for v in views], W, H)


def hint_of(views: list[LiveView]) -> str:
    return next_hint(coverage_of(views))


def test_coverage_grid_counts_dots_per_cell() -> None:
    top_left = make_view(rect(20, 20, 180, 180))  # inside cell (0, 0) of 4 x 3 (200 x 200 px)
    grid = coverage_grid([top_left.dots], W, H)
    assert grid.shape == (3, 4)
    assert grid[0, 0] == COLS * ROWS and grid.sum() == COLS * ROWS
    bottom_right = make_view(rect(620, 420, 780, 580))
    grid = coverage_grid([top_left.dots, bottom_right.dots], W, H)
    assert grid[0, 0] == grid[2, 3] == COLS * ROWS and grid.sum() == 2 * COLS * ROWS
    lines = block_map(grid)
    assert len(lines) == 3 and lines[1] == "|" + " " * 12 + "|"  # the middle row is empty


def test_hint_names_the_empty_corner() -> None:
    # Boards over everything but the bottom-right cell.
    views = [
        make_view(rect(20, 20, 780, 380)),
        make_view(rect(20, 220, 580, 580)),
    ]
    grid = coverage_grid([v.dots for v in views], W, H)
    assert grid[2, 3] == 0 and (grid > 0).sum() == 11
    assert "bottom-right corner" in hint_of(views)
    views.append(make_view(rect(620, 420, 780, 580)))
    assert "bottom-right" not in hint_of(views)


@pytest.mark.parametrize(
    ("quad", "sign"),
    [
        ([(100, 50), (700, 150), (700, 450), (100, 550)], (-1, 0)),  # left side longer
        ([(100, 150), (700, 50), (700, 550), (100, 450)], (1, 0)),  # right side longer
        ([(50, 100), (750, 100), (650, 500), (150, 500)], (0, -1)),  # top longer
        ([(150, 100), (650, 100), (750, 500), (50, 500)], (0, 1)),  # bottom longer
    ],
)
def test_quad_tilt_reads_which_side_is_nearer(quad: list[tuple[float, float]], sign: tuple[int, int]) -> None:
    h, v = quad_tilt(make_view(quad).quad)
    for value, s in ((h, sign[0]), (v, sign[1])):
        if s == 0:
            assert abs(value) < 0.01
        else:
            assert np.sign(value) == s and abs(value) > 0.2


def _full_frontal() -> list[LiveView]:
    # Frontal boards that together reach every cell.
    return [make_view(rect(20, 20, 780, 580)), make_view(rect(30, 30, 770, 570))]


def test_hint_asks_for_the_missing_tilt() -> None:
    views = _full_frontal()
    assert "tilt the board" in hint_of(views)
    views.append(make_view([(100, 50), (700, 150), (700, 450), (100, 550)]))  # tilted left
    views.append(make_view([(50, 100), (750, 100), (650, 500), (150, 500)]))  # tilted up
    views.append(make_view([(150, 100), (650, 100), (750, 500), (50, 500)]))  # tilted down
    assert hint_of(views).startswith("tilt the board right")
    views.append(make_view([(100, 150), (700, 50), (700, 550), (100, 450)]))  # tilted right
    assert "tilt" not in hint_of(views)


def test_hint_asks_for_size_when_all_views_are_far() -> None:
    w, h = 180.0, 140.0
    views = []
    for x0 in (10, 210, 410, 610):
        for y0 in (10, 230, 450):
            views.append(make_view(rect(x0, y0, x0 + w, y0 + h)))
    # small tilts both ways in both axes
    views.append(make_view([(300, 200), (480, 230), (480, 370), (300, 400)]))
    views.append(make_view([(300, 230), (480, 200), (480, 400), (300, 370)]))
    views.append(make_view([(290, 200), (490, 200), (470, 380), (310, 380)]))
    views.append(make_view([(310, 200), (470, 200), (490, 380), (290, 380)]))
    assert "closer" in hint_of(views)


def test_no_views_asks_for_the_board() -> None:
    assert "show the whole board" in hint_of([])


def _fields(contrast: int, residual: float, n: int = COLS * ROWS) -> dict:
    return {
        "dots": [{"contrast": contrast, "residual": residual} for _ in range(n)],
        "status": 0,
    }


def test_sharpness_from_contrast_and_residual() -> None:
    sharp = frame_sharpness(_fields(80, 0.03))
    assert sharp.contrast == 80 and sharp.residual_px == pytest.approx(0.03)
    assert sharp.quality == "good"
    assert frame_sharpness(_fields(10, 0.03)).quality.startswith("poor")
    assert frame_sharpness(_fields(80, 0.5)).quality.startswith("poor")
    assert frame_sharpness({"dots": []}).quality == "no dots"


def test_plain_lines_without_a_terminal() -> None:
    out = io.StringIO()
    console = Console(file=out, force_terminal=False, width=200)
    auto = AutoCapture(TARGET, W, H, average_frames=1)
    view = make_view(rect(20, 20, 180, 180))
    steps = [auto.feed(_frame(view, DetectStatus.FOUND, k)).step for k in range(2)]
    assert steps == [Step.MOVED, Step.CAPTURED]
    g = guidance_for(auto, _fields(60, 0.05), 20)
    with SingleDisplay(console) as display:
        display.frame("/dev/ttyACM0", g, captured=False)
        assert out.getvalue() == ""  # a frame without a new view prints nothing
        display.frame("/dev/ttyACM0", g, captured=True)
    line = out.getvalue().strip()
    assert line.startswith("/dev/ttyACM0: view 1/20") and "contrast 60" in line
    assert "next: move the board towards the bottom-right corner" in line

    out = io.StringIO()
    multi = MultiDisplay(Console(file=out, force_terminal=False, width=200), ["A", "B"])
    with multi:
        multi.state("A", "collecting")
        multi.frame("B", g, captured=True)
    assert out.getvalue().splitlines() == [
        "A: collecting",
        line.replace("/dev/ttyACM0", "B"),
    ]


def _frame(view: LiveView, status: int, frame_id: int, keep: np.ndarray | None = None) -> Message:
    d = view.dots
    idx = np.arange(len(d["u"])) if keep is None else np.flatnonzero(keep)
    dots = [
        {
            k: (int(d[k][i]) if k in ("row", "col") else float(d[k][i]))
            for k in ("row", "col", "u", "v", "major", "minor")
        }
        for i in idx
    ]
    fields = {"status": status, "frame_id": frame_id, "timestamp_us": frame_id * 66_000, "dots": dots}
    return Message(MessageType.DOTS, frame_id, fields)


def test_corners_are_asked_for_once_the_centre_has_dots() -> None:
    centre = make_view(rect(300, 200, 500, 400))
    left_half = make_view(rect(20, 20, 380, 380))  # reaches the top-left corner's square (90 px)
    # Not yet the centre: no corner is asked for before the centre is covered ...
    assert coverage_of([left_half]).next_image_corner is None
    views = [centre, left_half]
    counts = image_corner_counts([v.dots for v in views], W, H)
    assert (
        counts["top-left"] > 0 and counts["top-right"] == counts["bottom-right"] == counts["bottom-left"] == 0
    )
    # ... then the empty corner farthest from the dots seen, named, and marked on the map.
    assert "bottom-right corner" in hint_of(views) and "as far in as the whole board" in hint_of(views)
    grid = coverage_grid([v.dots for v in views], W, H)
    assert coverage_of(views).next_image_corner == "bottom-right"
    assert block_map(grid, "bottom-right")[2].endswith("◎|")
    assert "◎" not in "".join(block_map(grid, None))


def test_a_corner_is_covered_only_by_dots_inside_it() -> None:
    # A board whose outline spans the bottom-right corner's cell but whose dots stay out of the
    # corner's square (the last dot at 700, 500: 100 px from both edges, the square is 90 px).
    near = make_view(rect(300, 200, 700, 500))
    assert image_corner_counts([near.dots], W, H)["bottom-right"] == 0
    into = make_view(rect(500, 400, 790, 590))
    assert image_corner_counts([into.dots], W, H)["bottom-right"] > 0


def test_partial_views_are_taken_and_a_coded_board_runs_off_the_image() -> None:
    coded = "dots:9x7:20:d8:coded"
    auto = AutoCapture(coded, W, H, average_frames=1)
    assert auto.partial
    view = make_view(rect(100, 100, 700, 500))
    part = (view.dots["row"] >= 2) & (view.dots["col"] >= 3)
    fed = [auto.feed(_frame(view, DetectStatus.PARTIAL, k, part)) for k in range(2)]
    assert [(f.step, f.partial) for f in fed] == [(Step.MOVED, True), (Step.CAPTURED, True)]
    got = fed[-1].view
    assert got is not None and len(got.dots["u"]) == int(part.sum()) and auto.views == (got,)
    # the part's own corner dots, (2,3), (2,8), (6,8), (6,3), make its quad
    expected = [(r, c) for r, c in ((2, 3), (2, 8), (6, 8), (6, 3))]
    for vertex, (r, c) in zip(got.quad, expected, strict=True):
        k = int(np.flatnonzero((view.dots["row"] == r) & (view.dots["col"] == c))[0])
        assert vertex == pytest.approx((view.dots["u"][k], view.dots["v"][k]))
    centre = make_view(rect(300, 200, 500, 400))
    seen = Coverage.of([centre.dots], [got.quad], W, H)
    assert "let the board run off the image" in next_hint(seen, partial=True)
    # A plain board takes the camera's parts too (a few dots lost, placed unambiguously:
    # grid.h), but it does not run off the image: its guidance asks for the whole board.
    plain = AutoCapture(TARGET, W, H, average_frames=1)
    assert plain.partial and not plain.coded and auto.coded
    corner_lost = (view.dots["row"] + view.dots["col"]) > 0
    steps = [plain.feed(_frame(view, DetectStatus.PARTIAL, k, corner_lost)).step for k in range(2)]
    assert steps == [Step.MOVED, Step.CAPTURED] and len(plain.views[0].dots["u"]) == int(corner_lost.sum())
    assert "as far in as the whole board stays in view" in next_hint(seen, partial=plain.coded)


def test_a_part_seen_as_a_diamond_has_four_distinct_corners() -> None:
    """A coded board turned 45 degrees, seen in part: the dots inside |r| + |c| <= 3. Its sides
    run along the lattice diagonals, where the extremes tie; the corners are still its four
    tips, so a frontal view does not read as tilted."""
    rr, cc = np.mgrid[-3:4, -3:4]
    keep = (np.abs(rr) + np.abs(cc)) <= 3
    row, col = rr[keep] + 5.0, cc[keep] + 5.0
    dots = {"row": row, "col": col, "u": 300 + 20 * (col - row), "v": 300 + 20 * (col + row - 10)}
    quad = board_quad(dots)
    assert len({tuple(c) for c in quad}) == 4
    h, v = quad_tilt(quad)
    assert abs(h) < 0.01 and abs(v) < 0.01
