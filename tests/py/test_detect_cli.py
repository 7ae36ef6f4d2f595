"""`dotcal detect`: image loading, the JSON shape of `--json`, tables and
clear errors."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from PIL import Image

from detect_views import make_views, render
from dotcal import _native
from dotcal.cli import main
from dotcal.images import ImageLoadError, load_grey, to_grey

VIEW = make_views(1280, 960, 1, seed=5)[0]
IMAGE, TRUTH = render(VIEW)
DOT_KEYS = {"row", "col", "u", "v", "major", "minor", "angle_deg", "contrast", "residual"}
IMAGE_KEYS = {"file", "width", "height", "found", "partial", "detect_ms", "dots", "error"}


def run(*args: str) -> tuple[int, str]:
    # wide enough that rich never wraps a title holding a long temp path
    result = CliRunner().invoke(main, ["detect", *args], env={"COLUMNS": "300"})
    return result.exit_code, result.output


@pytest.fixture(scope="module")
def board_png(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("img") / "board.png"
    Image.fromarray(IMAGE).save(path)
    return path


def test_json_has_the_issue_shape_and_true_centres(board_png: Path) -> None:
    code, out = run("--target", VIEW.target, "--json", str(board_png))
    assert code == 0
    doc = json.loads(out)
    assert set(doc) == {"images"}
    (rec,) = doc["images"]
    assert set(rec) == IMAGE_KEYS
    assert rec["file"] == str(board_png)
    assert (rec["width"], rec["height"]) == (1280, 960)
    assert rec["found"] is True and rec["error"] is None
    assert rec["detect_ms"] > 0
    board = _native.parse_target(VIEW.target)
    assert len(rec["dots"]) == board["cols"] * board["rows"]
    for d in rec["dots"]:
        assert set(d) == DOT_KEYS
        assert isinstance(d["row"], int) and isinstance(d["contrast"], int)
        assert d["major"] >= d["minor"] > 0
        assert 0 <= d["angle_deg"] < 180
    # (u, v) are the ellipse centres in OpenCV's pixel convention: compare with the renderer
    tu, tv = TRUTH["u_contour"], TRUTH["v_contour"]
    worst = max(float(np.min(np.hypot(tu - d["u"], tv - d["v"]))) for d in rec["dots"])
    assert worst < 0.1


def test_colour_and_pgm_inputs_give_the_same_dots(tmp_path: Path, board_png: Path) -> None:
    # a colour image whose BT.601 luma is the render
    rgb = np.repeat(IMAGE[..., None], 3, axis=2)
    colour = tmp_path / "colour.png"
    Image.fromarray(rgb).save(colour)
    pgm = tmp_path / "board.pgm"
    Image.fromarray(IMAGE).save(pgm)
    assert pgm.read_bytes().startswith(b"P5")
    assert np.array_equal(load_grey(colour), IMAGE)
    assert np.array_equal(load_grey(pgm), IMAGE)
    code, out = run("--target", VIEW.target, "--json", str(board_png), str(colour), str(pgm))
    assert code == 0
    recs = json.loads(out)["images"]
    assert [r["found"] for r in recs] == [True, True, True]
    assert recs[0]["dots"] == recs[1]["dots"] == recs[2]["dots"]


def test_jpeg_input(tmp_path: Path) -> None:
    jpg = tmp_path / "board.jpg"
    Image.fromarray(np.repeat(IMAGE[..., None], 3, axis=2)).save(jpg, quality=95)
    code, out = run("--target", VIEW.target, "--json", str(jpg))
    assert code == 0
    assert json.loads(out)["images"][0]["found"] is True


def test_bt601_weights() -> None:
    px = np.array([[[255, 0, 0], [0, 255, 0], [0, 0, 255], [255, 255, 255]]], np.uint8)
    assert to_grey(px).tolist() == [[76, 150, 29, 255]]
    rgba = np.concatenate([px, np.zeros((1, 4, 1), np.uint8)], axis=2)
    assert to_grey(rgba).tolist() == [[76, 150, 29, 255]]
    assert to_grey(np.array([[0, 65535]], np.uint16)).tolist() == [[0, 255]]


def test_16_bit_files_use_the_full_16_bit_range(tmp_path: Path) -> None:
    board16 = tmp_path / "board16.png"
    Image.fromarray(IMAGE.astype(np.uint16) * 257).save(board16)
    assert np.array_equal(load_grey(board16), IMAGE)
    # a dark 16-bit frame stays dark: the scale does not depend on the content
    dark = tmp_path / "dark16.png"
    Image.fromarray(np.full((8, 8), 200 * 257 // 255, np.uint16)).save(dark)
    assert Image.open(dark).mode.startswith("I")
    assert load_grey(dark).max() == 1
    pgm = tmp_path / "twelve_bit.pgm"
    pgm.write_bytes(b"P5 2 1 4095\n" + np.array([0, 4095], ">u2").tobytes())
    assert load_grey(pgm).tolist() == [[0, 255]]


def test_frame_over_the_size_limit_is_an_error_not_a_crash(tmp_path: Path) -> None:
    wide = tmp_path / "wide.png"
    Image.fromarray(np.zeros((16, 8193), np.uint8)).save(wide)
    code, out = run("--target", VIEW.target, "--json", str(wide))
    assert code == 1
    rec = json.loads(out)["images"][0]
    assert rec["found"] is False and rec["dots"] == []
    assert str(wide) in rec["error"] and "8193x16" in rec["error"] and "limit" in rec["error"]
    code, out = run("--target", VIEW.target, str(wide))  # the table form too
    assert code == 1 and "limit" in out


def test_bad_files_get_clear_errors(tmp_path: Path, board_png: Path) -> None:
    missing = tmp_path / "missing.png"
    corrupt = tmp_path / "corrupt.png"
    corrupt.write_bytes(b"this is not an image at all" * 10)
    truncated = tmp_path / "truncated.png"
    data = board_png.read_bytes()
    truncated.write_bytes(data[: len(data) // 2])
    for path, words in (
        (missing, "no such file"),
        (corrupt, "not a PNG"),
        (truncated, "truncated"),
    ):
        with pytest.raises(ImageLoadError, match=words):
            load_grey(path)
    code, out = run(
        "--target",
        VIEW.target,
        "--json",
        str(board_png),
        str(missing),
        str(corrupt),
        str(truncated),
    )
    assert code == 1  # not every image gave a board
    recs = json.loads(out)["images"]
    assert recs[0]["found"] is True
    for rec, words in zip(recs[1:], ("no such file", "not a PNG", "truncated"), strict=True):
        assert rec["found"] is False and rec["dots"] == []
        assert words in rec["error"] and rec["file"] in rec["error"]


def test_blank_frame_reports_the_reason(tmp_path: Path) -> None:
    blank = tmp_path / "blank.png"
    Image.fromarray(np.full((480, 640), 255, np.uint8)).save(blank)
    code, out = run("--target", VIEW.target, "--json", str(blank))
    assert code == 1
    rec = json.loads(out)["images"][0]
    assert rec["found"] is False and "no contrast" in rec["error"]
    assert (rec["width"], rec["height"]) == (640, 480)


def test_table_output(board_png: Path) -> None:
    code, out = run("--target", VIEW.target, str(board_png))
    assert code == 0
    assert "board.png" in out and "1280x960" in out
    board = _native.parse_target(VIEW.target)
    # rich may wrap the title on a narrow console (it does not always see COLUMNS)
    assert re.search(rf"\b{board['cols'] * board['rows']}\s+dots", out), out
    _, js = run("--target", VIEW.target, "--json", str(board_png))
    first = json.loads(js)["images"][0]["dots"][0]
    assert f"{first['u']:.3f}" in out and f"{first['v']:.3f}" in out


def test_bad_target_is_a_usage_error(board_png: Path) -> None:
    code, out = run("--target", "dots:1x0:5", str(board_png))
    assert code == 2
    assert "--target" in out


def test_polarity_option(board_png: Path) -> None:
    code, out = run("--target", VIEW.target, "--json", "--polarity", "light", str(board_png))
    # the render has dark dots: asking for light ones finds no board
    assert code == 1
    assert json.loads(out)["images"][0]["found"] is False
    code, _ = run("--target", VIEW.target, "--json", "--polarity", "dark", str(board_png))
    assert code == 0
