"""Dots up to the frame's edge (issue 22, acceptance 1): boards of each target
kind pushed against each of the four borders until the closest dot's true
outline is 0.5 to 6 px from the frame, or cut by 0.5, 1.5 or 4 px
(border_views.py). Every whole dot is reported and measured against the
renderer's truth (the ideal contour's centre); no dot the frame cuts by
0.5 px or more ever is."""

from __future__ import annotations

import numpy as np
import pytest

from border_views import CUTS, GAPS, KINDS, SIDES, border_view, min_gap
from detect_views import nearest
from dotcal import _native

RMS_PX, MAX_PX = 0.02, 0.06
NEAR_PX = 7.0  # dots this close to the frame are the ones this file is about


def _errors(dots: list[dict], truth: dict) -> tuple[np.ndarray, np.ndarray]:
    """(index of the true dot each reported dot is at, -1 if none within
    a quarter of its size; distance to its ideal contour centre)."""
    tu = np.nan_to_num(np.asarray(truth["u_contour"]), nan=1e9)
    tv = np.nan_to_num(np.asarray(truth["v_contour"]), nan=1e9)
    idx = nearest(dots, tu, tv, 0.25 * float(np.nanmin(truth["minor"])))
    err = np.array(
        [
            np.hypot(d["u"] - tu[j], d["v"] - tv[j]) if j >= 0 else np.inf
            for d, j in zip(dots, idx, strict=True)
        ],
        dtype=float,
    )
    return idx, err


@pytest.mark.parametrize("kind", [k[0] for k in KINDS])
def test_whole_dots_by_the_border_are_all_found_and_measured(kind: str) -> None:
    near, everywhere = [], []
    for side in SIDES:
        for gap in GAPS:
            view = border_view(kind, side, gap)
            gaps = min_gap(view.truth)
            assert abs(gaps.min() - gap) < 1e-6
            res = _native.detect(view.image, view.spec)
            assert res["status"] == "found", (side, gap, res["reason"])
            idx, err = _errors(res["dots"], view.truth)
            assert (idx >= 0).all() and len(set(idx)) == len(gaps), (side, gap)
            everywhere += list(err)
            near += list(err[gaps[idx] < NEAR_PX])
    for name, e in (("near the border", near), ("all", everywhere)):
        e = np.asarray(e)
        assert np.sqrt(np.mean(e**2)) <= RMS_PX, (name, np.sqrt(np.mean(e**2)))
        assert e.max() <= MAX_PX, (name, e.max())


@pytest.mark.parametrize("kind", [k[0] for k in KINDS])
def test_dots_cut_by_the_frame_are_never_reported(kind: str) -> None:
    """The candidate stage drops every cut dot and keeps every whole one; a
    detection, whatever its status, reports no cut dot either. (A plain
    board with a dot cut is not located until the grid stage takes boards
    with dots missing: only the coded board is asked to be.)"""
    errors = []
    for side in SIDES:
        for cut in CUTS:
            view = border_view(kind, side, -cut)
            gaps = min_gap(view.truth)
            assert abs(gaps.min() + cut) < 1e-6
            blobs = _native.find_blobs(view.image)
            idx, err = _errors(blobs, view.truth)
            found = idx[idx >= 0]
            assert not (gaps[found] <= -0.5).any(), (side, cut, gaps[found].min())
            whole = np.flatnonzero(gaps >= 0.5)
            assert set(whole) <= set(found), (side, cut, sorted(set(whole) - set(found)))
            errors += list(err[(idx >= 0) & (gaps[np.maximum(idx, 0)] >= 0.5)])
            res = _native.detect(view.image, view.spec, allow_partial=True)
            idx, _ = _errors(res["dots"], view.truth)
            assert (idx >= 0).all() and not (gaps[idx] <= -0.5).any(), (side, cut)
            if kind == "coded":
                assert res["status"] == "partial", (side, cut, res["reason"])
    e = np.asarray(errors)
    assert np.sqrt(np.mean(e**2)) <= RMS_PX and e.max() <= MAX_PX, (np.sqrt(np.mean(e**2)), e.max())
