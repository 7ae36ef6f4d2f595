"""The detector on the benchmark renders: every view with the whole board in
sight is found, and each dot gets the board position the renderer put there
(up to the board's own symmetry for boards that have one, and then by the
upright convention), never a mirrored ordering."""

from __future__ import annotations

import numpy as np
import pytest

from detect_views import (
    board_symmetries,
    convention_score,
    make_views,
    match_to_truth,
    render,
)
from dotcal import _native, _render

VIEWS_1280 = make_views(1280, 960, 20, seed=2024)
VIEWS_2592 = make_views(2592, 1944, 3, seed=77)


def _check_view(view) -> None:
    image, truth = render(view)
    result = _native.detect(image, view.target)
    assert result["found"], f"{view.target} tilt {view.tilt_deg:.0f}: {result['reason']}"
    board = _native.parse_target(view.target)
    cols, rows = board["cols"], board["rows"]
    dots = result["dots"]
    assert len(dots) == cols * rows
    idx = match_to_truth(dots, truth)
    assert (idx >= 0).all(), "a detected dot is not at any true dot"
    assert len(set(idx.tolist())) == len(idx), "two detections on one true dot"
    truth_rc = [(int(truth["row"][j]), int(truth["col"][j])) for j in idx]
    got_rc = [(d["row"], d["col"]) for d in dots]
    # the detector's ordering is the truth under exactly one proper symmetry
    symmetries = board_symmetries(cols, rows, board["kind"])
    matching = [s for s in symmetries if all(s(*t) == g for t, g in zip(truth_rc, got_rc, strict=True))]
    assert len(matching) == 1, "ordering is not the board's up to its symmetry (mirrored or scrambled)"
    if board["marker"] or (board["kind"] == "adots" and rows % 2 == 1):
        assert matching[0] is symmetries[0], "orientation is decidable here and must be exact"
    else:
        # the orientation convention (grid.h): of the symmetric orderings, the best score
        grid = {(d["row"], d["col"]): np.array([d["u"], d["v"]]) for d in dots}
        square = board["kind"] == "dots" and cols == rows

        def score_of(g: dict) -> float:
            return convention_score(g[0, cols - 1] - g[0, 0], g[rows - 1, 0] - g[0, 0], square)

        score = score_of(grid)
        for s in symmetries:
            # the score another symmetric ordering would have had
            assert score >= score_of({s(r, c): p for (r, c), p in grid.items()}) - 0.05
    # sanity of the centres against the truth (precision itself: bench_detect)
    du = [d["u"] - truth["u_contour"][j] for d, j in zip(dots, idx, strict=True)]
    dv = [d["v"] - truth["v_contour"][j] for d, j in zip(dots, idx, strict=True)]
    assert np.sqrt(np.mean(np.square(du) + np.square(dv))) < 0.1


@pytest.mark.parametrize("view", VIEWS_1280, ids=lambda v: f"{v.target}-tilt{v.tilt_deg:.0f}")
def test_render_1280_found_and_ordered(view) -> None:
    _check_view(view)


@pytest.mark.parametrize("view", VIEWS_2592, ids=lambda v: f"{v.target}-tilt{v.tilt_deg:.0f}")
def test_render_2592_found_and_ordered(view) -> None:
    _check_view(view)


def test_views_cover_the_issue_range() -> None:
    """The generated views do span the specified range (radii, tilts, distortion)."""
    tilts = [v.tilt_deg for v in VIEWS_1280]
    assert max(tilts) == 50.0
    radii = []
    for v in VIEWS_1280:
        t = _render.ideal_contour_centres(v.camera, v.target, v.rvec, v.tvec)
        radii += [t["major"].min() / 2, t["major"].max() / 2]
    assert min(radii) < 10 and max(radii) > 35
    assert {v.camera["dist"][0] for v in VIEWS_1280} == {-0.3}


def _erase_dots(image: np.ndarray, truth: dict, keep) -> np.ndarray:
    """Paints over the dots for which keep(row, col) is false with the board's
    grey around them, as if they were not there."""
    out = image.copy()
    vv, uu = np.mgrid[0 : image.shape[0], 0 : image.shape[1]]
    for i in range(len(truth["row"])):
        if keep(int(truth["row"][i]), int(truth["col"][i])):
            continue
        u, v, r = truth["u_contour"][i], truth["v_contour"][i], truth["major"][i] / 2
        y0, y1 = int(max(v - r - 8, 0)), int(min(v + r + 9, image.shape[0]))
        x0, x1 = int(max(u - r - 8, 0)), int(min(u + r + 9, image.shape[1]))
        d = np.hypot(uu[y0:y1, x0:x1] - u, vv[y0:y1, x0:x1] - v)
        ring = image[y0:y1, x0:x1][(d > r + 4) & (d < r + 8)]
        out[y0:y1, x0:x1][d <= r + 4] = np.uint8(np.median(ring))
    return out


def test_partial_board_is_placed_by_its_marker() -> None:
    view = next(v for v in VIEWS_1280 if v.target.endswith(":marker"))
    image, truth = render(view)
    half = _erase_dots(image, truth, lambda r, c: c < 5)
    whole = _native.detect(half, view.target)
    assert whole["status"] == "not_found" and whole["reason"] == "no grid of the board's shape"
    part = _native.detect(half, view.target, allow_partial=True)
    assert part["status"] == "partial" and part["found"] is False and part["reason"] is None
    assert len(part["dots"]) == 50
    idx = match_to_truth(part["dots"], truth)
    assert (idx >= 0).all()
    assert [(d["row"], d["col"]) for d in part["dots"]] == [
        (int(truth["row"][j]), int(truth["col"][j])) for j in idx
    ]
    # without its marker the same half cannot be placed
    no_marker = _erase_dots(image, truth, lambda r, c: c >= 5)
    res = _native.detect(no_marker, view.target, allow_partial=True)
    assert res["status"] == "not_found" and "ambiguous" in res["reason"]


def test_working_memory_at_2592x1944() -> None:
    spec = VIEWS_2592[0].target
    budget = _native.detect_arena_bytes(2592, 1944, spec)
    image, _ = render(VIEWS_2592[0])
    res = _native.detect(image, spec)
    assert res["found"]
    assert 0 < res["arena_peak"] <= res["arena_bytes"] == budget
    assert res["arena_peak"] <= 8 * 2**20  # the arena budget: <= 8 MiB beyond the frame
