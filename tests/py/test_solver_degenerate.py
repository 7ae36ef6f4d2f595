"""Degenerate input: each gets a ValueError that names the cause."""

from __future__ import annotations

import numpy as np
import pytest

import solver_synth as ss
from dotcal import _native

SPEC = ss.WIDE_ANGLE_TARGET
W, H = ss.WIDE_ANGLE["width"], ss.WIDE_ANGLE["height"]


@pytest.fixture(scope="module")
def views() -> list[dict[str, np.ndarray]]:
    return ss.as_solver_views(ss.make_views(ss.WIDE_ANGLE, SPEC, 6, 45, seed=2, samples=32), "centre")


def solve(views, **kw):
    return _native.calibrate(views, SPEC, W, H, **kw)


def test_good_views_solve(views) -> None:
    assert solve(views, bias_correction=False)["rms_px"] < 1e-6


def test_fewer_than_three_views(views) -> None:
    with pytest.raises(ValueError, match="fewer than 3 usable views"):
        solve(views[:2])


def test_views_with_too_few_dots_do_not_count(views) -> None:
    cut = [views[0], views[1]] + [{k: a[:4] for k, a in v.items()} for v in views[2:]]
    with pytest.raises(ValueError, match=r"fewer than 3 usable views .*only 4 dots"):
        solve(cut)


def test_all_views_parallel() -> None:
    # One board orientation, moved and spun about its normal only: parallel planes.
    row, col, board, _ = ss.board_points(SPEC)
    out = []
    for k, (dx, spin) in enumerate([(-60, 0.0), (0, 0.3), (60, -0.2), (20, 0.5)]):
        rvec = np.array([0.35, 0.2, 0.0])
        r_tilt = ss.cv2.Rodrigues(rvec)[0] @ ss.cv2.Rodrigues(np.array([0, 0, spin]))[0]
        tvec = np.array([dx - 120.0, -90.0 + 10 * k, 600.0 + 80 * k])
        uv = ss.project(ss.WIDE_ANGLE, ss.cv2.Rodrigues(r_tilt)[0].ravel(), tvec, board)
        out.append({"row": row, "col": col, "u": uv[:, 0], "v": uv[:, 1]})
    with pytest.raises(ValueError, match="all views are parallel to each other"):
        solve(out)


def test_all_dots_collinear(views) -> None:
    one_row = [{k: a[v["row"] == 3] for k, a in v.items()} for v in views]
    with pytest.raises(ValueError, match="all dots are collinear"):
        solve(one_row)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_input(views, bad) -> None:
    broken = [dict(v) for v in views]
    broken[2] = dict(broken[2])
    broken[2]["v"] = broken[2]["v"].copy()
    broken[2]["v"][5] = bad
    with pytest.raises(ValueError, match=r"view 2: dot 5 .*NaN or infinite"):
        solve(broken)


def test_mismatched_counts(views) -> None:
    broken = [dict(v) for v in views]
    broken[1]["u"] = broken[1]["u"][:-1]
    with pytest.raises(ValueError, match=r"view 1: mismatched counts"):
        solve(broken)


def test_dots_outside_the_board(views) -> None:
    broken = [dict(v) for v in views]
    broken[0]["col"] = broken[0]["col"] + 5
    with pytest.raises(ValueError, match="outside the 9x7 board"):
        solve(broken)


def test_duplicate_dots(views) -> None:
    broken = [dict(v) for v in views]
    broken[0]["row"] = broken[0]["row"].copy()
    broken[0]["col"] = broken[0]["col"].copy()
    broken[0]["row"][1], broken[0]["col"][1] = broken[0]["row"][0], broken[0]["col"][0]
    with pytest.raises(ValueError, match="appears twice"):
        solve(broken)


def test_bad_options(views) -> None:
    with pytest.raises(ValueError, match="unknown model"):
        solve(views, model="fisheye")
    with pytest.raises(ValueError, match="unknown --fix item 'k9'"):
        solve(views, fix=["k9"])
