"""The detector on real photographs (tests/data/real): the grid is found
and ordered correctly. Real photos have no truth, so the ordering is checked
by what a wrong ordering would break: a plane-to-image homography fitted on
the ordered dots (globally for the mildly distorted rct set, on every 3x3
neighbourhood for the strongly distorted boofcv set), the image handedness
of the board's axes (never mirrored), the marker's size at row 0, col 0, and
the upright convention for the symmetric board."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from dotcal import _native
from dotcal.images import load_grey
from real_data import BOOFCV_FILES, BOOFCV_SPEC, RCT_FILES, RCT_SPEC, require


def fit_homography(src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """Normalised DLT: 3x3 H with dst ~ H src, from N >= 4 point pairs."""

    def normaliser(p: np.ndarray) -> np.ndarray:
        c = p.mean(axis=0)
        s = np.sqrt(2) / max(np.sqrt(((p - c) ** 2).sum(axis=1)).mean(), 1e-12)
        return np.array([[s, 0, -s * c[0]], [0, s, -s * c[1]], [0, 0, 1]])

    ts, td = normaliser(src), normaliser(dst)
    sh = np.c_[src, np.ones(len(src))] @ ts.T
    dh = np.c_[dst, np.ones(len(dst))] @ td.T
    rows = []
    for (x, y, w), (u, v, q) in zip(sh, dh, strict=True):
        rows.append([0, 0, 0, -q * x, -q * y, -q * w, v * x, v * y, v * w])
        rows.append([q * x, q * y, q * w, 0, 0, 0, -u * x, -u * y, -u * w])
    _, _, vt = np.linalg.svd(np.asarray(rows))
    h = vt[-1].reshape(3, 3)
    return np.linalg.inv(td) @ h @ ts


def homography_residuals(src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    h = fit_homography(src, dst)
    p = np.c_[src, np.ones(len(src))] @ h.T
    return np.hypot(*(p[:, :2] / p[:, 2:3] - dst).T)


def ordered_grid(result: dict, cols: int, rows: int) -> np.ndarray:
    """rows x cols x 2 image positions from the detector's row-major dots."""
    grid = np.full((rows, cols, 2), np.nan)
    for d in result["dots"]:
        grid[d["row"], d["col"]] = (d["u"], d["v"])
    return grid


def handedness(grid: np.ndarray) -> float:
    """cross(+X, +Y) in the image (u right, v down); > 0 unless mirrored."""
    x = grid[0, -1] - grid[0, 0]
    y = grid[-1, 0] - grid[0, 0]
    return float(x[0] * y[1] - x[1] * y[0])


def check_common(result: dict, cols: int, rows: int) -> np.ndarray:
    assert result["found"], result["reason"]
    assert result["status"] == "found"
    assert len(result["dots"]) == cols * rows
    assert [(d["row"], d["col"]) for d in result["dots"]] == [
        (r, c) for r in range(rows) for c in range(cols)
    ]
    grid = ordered_grid(result, cols, rows)
    assert handedness(grid) > 0, "mirrored ordering"
    return grid


# In 2.png the marker runs into the frame's outermost pixel column, past its
# centre (those pixels are some 60 % of the way from the paper's grey to the
# marker's; its fitted outline reaches the frame's edge): a dot whose outline
# may leave the image is never reported, so that view has no orientation and
# no board.
MARKER_CUT = "2.png"


def test_rct_view_whose_marker_is_cut_is_not_found() -> None:
    path = next(p for p in RCT_FILES if p.name == MARKER_CUT)
    image = load_grey(require([path])[0])
    result = _native.detect(image, RCT_SPEC)
    assert result["status"] == "not_found"
    # the dot next to it, whole, is still a candidate; the marker is not
    blobs = _native.find_blobs(image)
    assert any(b["u"] - b["major"] / 2 < 8 and b["v"] > 400 for b in blobs)
    assert all(b["u"] - b["major"] / 2 > 1 for b in blobs)


@pytest.mark.parametrize("path", [p for p in RCT_FILES if p.name != MARKER_CUT], ids=lambda p: p.name)
def test_rct_marker_board_found_and_ordered(path: Path) -> None:
    image = load_grey(require([path])[0])
    result = _native.detect(image, RCT_SPEC)
    grid = check_common(result, 10, 10)
    # Every 3x3 neighbourhood fits a homography to well under a pixel (lens
    # distortion is negligible at that scale); one swapped or shifted dot
    # would leave residuals of a sizeable part of the ~20 px pitch.
    local = np.array([(c * 25.4, r * 25.4) for r in range(3) for c in range(3)])
    worst = max(
        homography_residuals(local, grid[r : r + 3, c : c + 3].reshape(-1, 2)).max()
        for r in range(10 - 2)
        for c in range(10 - 2)
    )
    assert worst < 0.5
    # the whole board under one homography: only lens distortion is left, up
    # to ~3 px in the corners of views that fill the frame, far below
    # the one-pitch error of a misplaced row or column
    board = np.array([(c * 25.4, r * 25.4) for r in range(10) for c in range(10)])
    res = homography_residuals(board, grid.reshape(-1, 2))
    assert np.sqrt(np.mean(res**2)) < 1.0
    assert res.max() < 4.0
    # the marker (twice the diameter) sits at row 0, col 0
    area = {(d["row"], d["col"]): d["major"] * d["minor"] for d in result["dots"]}
    assert area[0, 0] > 2.0 * max(area[0, 1], area[1, 0])
    others = [a for k, a in area.items() if k != (0, 0)]
    assert area[0, 0] > 2.0 * max(others)


# In image00000.jpg the bottom row's outlines come within 5 px of the frame's
# edge: whole dots, measured and reported (before dots were measured to the
# edge, that row was lost with the view).
NEAR_EDGE = "image00000.jpg"


def test_boofcv_view_with_dots_near_the_edge_is_found() -> None:
    path = next(p for p in BOOFCV_FILES if p.name == NEAR_EDGE)
    image = load_grey(require([path])[0])
    result = _native.detect(image, BOOFCV_SPEC)
    check_common(result, 10, 8)
    bottom = max(d["v"] + d["major"] / 2 for d in result["dots"])
    assert image.shape[0] - 0.5 - bottom < 5


@pytest.mark.parametrize("path", BOOFCV_FILES, ids=lambda p: p.name)
def test_boofcv_board_with_clutter_found_and_ordered(path: Path) -> None:
    result = _native.detect(load_grey(require([path])[0]), BOOFCV_SPEC)
    grid = check_common(result, 10, 8)
    # strong barrel distortion: homographies on each 3x3 neighbourhood
    local = np.array([(c * 25.0, r * 25.0) for r in range(3) for c in range(3)])
    worst = 0.0
    for r in range(8 - 2):
        for c in range(10 - 2):
            patch = grid[r : r + 3, c : c + 3].reshape(-1, 2)
            worst = max(worst, homography_residuals(local, patch).max())
    assert worst < 1.0
    # symmetric rectangular board: the orientation convention of grid.h, +X
    # along the (+u, +v) diagonal rather than against it (the half-turned
    # ordering would score the negative)
    x = (grid[:, -1] - grid[:, 0]).mean(axis=0)
    y = (grid[-1, :] - grid[0, :]).mean(axis=0)
    assert x @ np.array([1, 1]) / np.linalg.norm(x) + y @ np.array([-1, 1]) / np.linalg.norm(y) > 0


def test_real_photos_are_present() -> None:
    assert len(require(BOOFCV_FILES)) == 6
    assert len(require(RCT_FILES)) == 15


def test_a_missing_photo_is_named() -> None:
    gone = RCT_FILES[0].with_name("no-such-view.png")
    with pytest.raises(FileNotFoundError, match="no-such-view.png"):
        require([RCT_FILES[0], gone])


def test_shuffled_order_is_detected_as_wrong() -> None:
    """The checks above can fail: a swapped pair of dots breaks the homography."""
    board = np.array([(c * 25.4, r * 25.4) for r in range(10) for c in range(10)])
    grid = np.array(
        [(100 + 30 * c + 0.5 * r, 80 + 28 * r) for r in range(10) for c in range(10)],
        float,
    )
    assert homography_residuals(board, grid).max() < 1e-6
    grid[[11, 12]] = grid[[12, 11]]
    assert homography_residuals(board, grid).max() > 3
