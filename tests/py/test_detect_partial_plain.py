"""Plain boards seen with a few dots lost (firmware/vision/grid.h): renders of each plain
kind with 1 to 3 dots painted over, in the board's grey (a clip, a finger) or saturated
(glare), at corners, on edges, inside and beside the marker.

Where the placement is unambiguous the view is PARTIAL and every dot reported carries its
true (row, col): the renderer's truth under the one board symmetry that the whole board
gets in the same pose (exactly the truth where the marker or the staggering decide), and
every dot left visible is reported. Where it is not (a whole outer row or column lost, the
marker lost, a part the board's symmetry does not explain) the view is refused. A solve
over views that include such parts is as accurate as the usual one. Painting, not the
frame's edge, takes the dots away: which dots near the border are measured is another
matter (blobs.h)."""

from __future__ import annotations

import functools
import json
from collections.abc import Callable

import numpy as np
import pytest
from click.testing import CliRunner
from PIL import Image

import solver_synth as ss
from detect_views import board_symmetries, make_views, match_to_truth, render
from dotcal import _native
from dotcal.calibration.detect import detection_to_view
from dotcal.calibration.uncertainty import model_uncertainty
from dotcal.camera import model_difference
from dotcal.cli import main

#: kind -> (spec, dot radius mm): each rule that orients a plain board.
KINDS = {
    "symmetric": ("dots:9x6:25:d12", 6.0),  # the image-direction convention, of two
    "square": ("dots:7x7:25:d12", 6.0),  # the convention, of four
    "adots-odd": ("adots:4x11:20:d10", 5.0),  # the staggering
    "adots-even": ("adots:5x8:20:d10", 5.0),  # the convention, of two
    "marker": ("dots:10x10:25.4:d10:marker", 5.0),  # the big dot
}

Cells = Callable[[int, int], set[tuple[int, int]]]  # (cols, rows) -> the dots lost

#: Lost dots that leave the placement unambiguous (the marker's own corner apart).
PLACED: dict[str, Cells] = {
    "corner": lambda c, r: {(0, 0)},
    "far corner": lambda c, r: {(r - 1, c - 1)},
    "edge": lambda c, r: {(0, c // 2)},
    "inside": lambda c, r: {(r // 2, c // 2)},
    "corner and neighbour": lambda c, r: {(r - 1, 0), (r - 1, 1)},
    "corner and both neighbours": lambda c, r: {(0, c - 1), (0, c - 2), (1, c - 1)},
    "corner cut off": lambda c, r: {(r - 1, 1), (r - 2, 0)},  # (r-1, 0) stays, apart
    "three apart": lambda c, r: {(0, 0), (r // 2, c // 2), (r - 1, c - 1)},
    "marker's neighbour": lambda c, r: {(0, 1)},
    "marker's two neighbours": lambda c, r: {(0, 1), (1, 0)},
}
#: Lost dots that leave it ambiguous, per kind.
REFUSED: dict[str, dict[str, Cells]] = {
    kind: {
        "first row": lambda c, r: {(0, j) for j in range(c)},
        "last column": lambda c, r: {(i, c - 1) for i in range(r)},
    }
    for kind in KINDS
}
REFUSED["marker"] = {
    "marker": lambda c, r: {(0, 0)},
    "marker and a neighbour": lambda c, r: {(0, 0), (0, 1)},
    "marker, first row": lambda c, r: {(0, j) for j in range(c)},
}
# the marker places a part without its last column: it is not ambiguous there
PLACED_MARKER_ONLY: dict[str, Cells] = {"last column": lambda c, r: {(i, c - 1) for i in range(r)}}


def paint(image: np.ndarray, truth: dict, cells: set[tuple[int, int]], glare: bool) -> np.ndarray:
    """The dots at cells painted over: a disk 4 px beyond the rim in the board's grey
    around it, or (glare) blended to white 6 px beyond it."""
    out = image.astype(float)
    vv, uu = np.mgrid[0 : image.shape[0], 0 : image.shape[1]]
    for i in range(len(truth["row"])):
        if (int(truth["row"][i]), int(truth["col"][i])) not in cells:
            continue
        u, v, r = truth["u_contour"][i], truth["v_contour"][i], truth["major"][i] / 2
        y0, y1 = int(max(v - r - 10, 0)), int(min(v + r + 11, image.shape[0]))
        x0, x1 = int(max(u - r - 10, 0)), int(min(u + r + 11, image.shape[1]))
        d = np.hypot(uu[y0:y1, x0:x1] - u, vv[y0:y1, x0:x1] - v)
        patch = out[y0:y1, x0:x1]
        if glare:
            w = np.clip((r + 6 - d) / 3, 0, 1)
            patch[:] = patch * (1 - w) + 255 * w
        else:
            patch[d <= r + 4] = np.median(image[y0:y1, x0:x1][(d > r + 4) & (d < r + 8)])
    return np.clip(out, 0, 255).astype(np.uint8)


@functools.cache
def kind_views(kind: str) -> list:
    spec, radius = KINDS[kind]
    return make_views(1280, 960, 3, seed=61, targets=((spec, radius),))  # one at 50 degrees of tilt


@functools.cache
def rendered(kind: str, k: int) -> tuple[np.ndarray, dict, dict]:
    """(image, truth, whole board's detection) of view k of a kind."""
    view = kind_views(kind)[k]
    image, truth = render(view)
    return image, truth, _native.detect(image, view.target)


def symmetry_of(dots: list[dict], truth: dict, spec: str) -> list[int]:
    """The board symmetries (detect_views.board_symmetries) under which every dot's
    (row, col) is its true dot's."""
    board = _native.parse_target(spec)
    idx = match_to_truth(dots, truth)
    assert (idx >= 0).all() and len(set(idx.tolist())) == len(idx), "a dot at no true dot, or two at one"
    true_rc = [(int(truth["row"][j]), int(truth["col"][j])) for j in idx]
    got = [(d["row"], d["col"]) for d in dots]
    syms = board_symmetries(board["cols"], board["rows"], board["kind"])
    return [k for k, s in enumerate(syms) if all(s(*t) == g for t, g in zip(true_rc, got, strict=True))]


def fixed_orientation(spec: str) -> bool:
    board = _native.parse_target(spec)
    return bool(board["marker"]) or (board["kind"] == "adots" and board["rows"] % 2 == 1)


#: PLACED's cases that lose the marker's corner: refused on a marker board.
LOSE_ORIGIN = ("corner", "three apart")


def placed_cases(kind: str) -> dict[str, Cells]:
    if kind != "marker":
        return PLACED
    return {n: f for n, f in PLACED.items() if n not in LOSE_ORIGIN} | PLACED_MARKER_ONLY


@pytest.mark.parametrize("kind", KINDS)
def test_dots_lost_are_placed_with_true_indices(kind: str) -> None:
    spec = KINDS[kind][0]
    board = _native.parse_target(spec)
    cols, rows = board["cols"], board["rows"]
    failures = []
    for k in range(len(kind_views(kind))):
        image, truth, whole = rendered(kind, k)
        assert whole["status"] == "found"
        expected = symmetry_of(whole["dots"], truth, spec)
        assert len(expected) == 1 and (not fixed_orientation(spec) or expected == [0])
        for n, (name, cells_of) in enumerate(placed_cases(kind).items()):
            cells = cells_of(cols, rows)
            glare = (n + k) % 2 == 1
            res = _native.detect(paint(image, truth, cells, glare), spec, allow_partial=True)
            what = f"view {k} {name} ({'glare' if glare else 'clip'})"
            if res["status"] != "partial":
                failures.append(f"{what}: {res['status']} {res['reason']}")
            elif len(res["dots"]) != cols * rows - len(cells):
                failures.append(f"{what}: {len(res['dots'])} dots of {cols * rows - len(cells)}")
            elif symmetry_of(res["dots"], truth, spec) != expected:
                failures.append(f"{what}: indices not the whole board's")
    assert not failures, failures


@pytest.mark.parametrize("kind", KINDS)
def test_ambiguous_losses_are_refused(kind: str) -> None:
    spec = KINDS[kind][0]
    board = _native.parse_target(spec)
    failures = []
    for k in range(len(kind_views(kind))):
        image, truth, _ = rendered(kind, k)
        for name, cells_of in REFUSED[kind].items():
            painted = paint(image, truth, cells_of(board["cols"], board["rows"]), glare=k == 1)
            res = _native.detect(painted, spec, allow_partial=True)
            if res["status"] != "not_found" or res["dots"]:
                failures.append(f"view {k} {name}: {res['status']} with {len(res['dots'])} dots")
    assert not failures, failures


def test_a_part_is_reported_only_when_asked_for() -> None:
    image, truth, _ = rendered("symmetric", 0)
    painted = paint(image, truth, {(0, 0)}, glare=False)
    res = _native.detect(painted, KINDS["symmetric"][0])
    assert res["status"] == "not_found" and res["reason"] == "no grid of the board's shape"


# ---- a solve over views of which half lost dots ----


@functools.cache
def wide_solves() -> tuple[dict, dict, list[int], dict]:
    """The wide-angle rig's 20 renders solved whole and with 1 to 3 dots painted over in
    every other view (1, 2, 3, 1, ... dots: a corner and others drawn from a seeded
    generator): (solve of
    the whole views, solve with the partial ones, dots lost per view, truth camera)."""
    rig, views, _ = ss.rendered_detections("wide_angle")
    spec = rig.target
    board = _native.parse_target(spec)
    cols, rows = board["cols"], board["rows"]
    rng = np.random.default_rng(22)
    corners = [(0, 0), (0, cols - 1), (rows - 1, 0), (rows - 1, cols - 1)]
    whole, partial, lost = [], [], []
    for k, v in enumerate(views):
        det = _native.detect(v.image, spec)
        assert det["status"] == "found"
        whole.append(det)
        if k % 2:
            partial.append(det)
            lost.append(0)
            continue
        n = 1 + (k // 2) % 3
        cells = {corners[int(rng.integers(0, 4))]}
        while len(cells) < n:
            cells.add((int(rng.integers(0, rows)), int(rng.integers(0, cols))))
        part = _native.detect(paint(v.image, v.truth, cells, glare=k % 4 == 0), spec, allow_partial=True)
        assert part["status"] == "partial" and len(part["dots"]) == cols * rows - n, (k, sorted(cells))
        # every index the renderer's own (this rig's poses are upright: no symmetry needed)
        idx = match_to_truth(part["dots"], v.truth)
        assert all(
            (d["row"], d["col"]) == (int(v.truth["row"][j]), int(v.truth["col"][j]))
            for d, j in zip(part["dots"], idx, strict=True)
        )
        partial.append(part)
        lost.append(n)
    cam = rig.camera.to_dict()

    def solve(dets: list[dict]) -> dict:
        return _native.calibrate([detection_to_view(d) for d in dets], spec, cam["width"], cam["height"])

    return solve(whole), solve(partial), lost, cam


def test_a_solve_with_partial_views_is_as_accurate() -> None:
    whole, partial, lost, cam = wide_solves()
    assert sum(n > 0 for n in lost) == 10 and sum(lost) == 19
    assert partial["converged"] and partial["bias_corrected"]
    d = model_difference(cam, partial["camera"])
    e = model_uncertainty(partial["camera"], partial["free_parameters"], partial["covariance"])
    # the envelope and the predicted spread of test_solver_accuracy's wide rig
    assert d.rms_rotation_compensated_px <= 0.025 and d.rms_px <= 0.07
    assert d.rms_rotation_compensated_px <= 4 * e["rms_rotation_compensated"]
    assert d.rms_px <= 4 * e["rms"]
    # and so is the same set solved whole, for comparison
    w = model_difference(cam, whole["camera"])
    assert w.rms_rotation_compensated_px <= 0.025 and w.rms_px <= 0.07


def test_the_cli_uses_a_view_whose_corner_dot_is_lost(tmp_path) -> None:
    """`dotcal detect` and `dotcal calibrate --images` ask for parts on a plain board too:
    a view whose corner dot is lost is found (partial) and solved, not dropped."""
    rig, views, _ = ss.rendered_detections("wide_angle")
    paths = []
    for k, v in enumerate(views):
        image = paint(v.image, v.truth, {(0, 0)}, glare=False) if k == 0 else v.image
        paths.append(tmp_path / f"view{k:02d}.png")
        Image.fromarray(image).save(paths[-1])
    res = CliRunner().invoke(main, ["detect", "--target", rig.target, "--json", str(paths[0])])
    assert res.exit_code == 0, res.output
    record = json.loads(res.output)["images"][0]
    assert record["found"] and record["partial"] and len(record["dots"]) == 62
    assert (0, 0) not in {(d["row"], d["col"]) for d in record["dots"]}
    res = CliRunner().invoke(
        main, ["calibrate", "--images", *map(str, paths), "--target", rig.target, "--json"]
    )
    assert res.exit_code == 0, res.output
    out = json.loads(res.output)
    assert [v["used"] for v in out["views"]] == [True] * 20 and out["views"][0]["dots"] == 62
    d = model_difference(rig.camera.to_dict(), out["camera"])
    assert d.rms_rotation_compensated_px <= 0.025 and d.rms_px <= 0.07
