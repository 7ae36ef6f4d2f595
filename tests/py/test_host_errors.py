"""Host-side hostile input, each a clear error from the real CLI: corrupt or
truncated images, a calibration set with mixed image sizes, and a result file
edited by hand into nonsense."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from PIL import Image

from dotcal.cli import main
from result_synth import make_result


def png(path: Path, width: int, height: int) -> Path:
    Image.fromarray(np.full((height, width), 128, np.uint8)).save(path)
    return path


def calibrate(*files: Path) -> tuple[int, str]:
    r = CliRunner().invoke(main, ["calibrate", "--target", "dots:9x7:20:d10", *map(str, files)])
    return r.exit_code, r.output


def test_truncated_and_corrupt_images_are_named(tmp_path: Path) -> None:
    good = png(tmp_path / "good.png", 320, 240)
    data = good.read_bytes()
    cut = tmp_path / "cut.png"
    cut.write_bytes(data[: len(data) // 2])
    junk = tmp_path / "junk.png"
    junk.write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(range(256)) * 4)
    text = tmp_path / "notes.pgm"
    text.write_text("P5\n320 240\n255\n" + "x" * 100)  # header promises more pixels than follow
    for bad in (cut, junk, text):
        code, out = calibrate(good, good, bad)
        assert code != 0 and bad.name in out, out
        assert "corrupt" in out or "truncated" in out or "not a PNG" in out, out
        assert "Traceback" not in out


def test_mixed_image_sizes_name_both_sizes_and_files(tmp_path: Path) -> None:
    files = [png(tmp_path / f"a{i}.png", 320, 240) for i in range(3)] + [png(tmp_path / "odd.png", 400, 300)]
    code, out = calibrate(*files)
    assert code != 0 and "different sizes" in out
    assert "320x240 (a0.png)" in out and "400x300 (odd.png)" in out


@pytest.mark.parametrize(
    ("edit", "expect"),
    [
        (lambda d: "{not json", "JSON"),
        (lambda d: [1, 2, 3], "expected an object"),
        (
            lambda d: {**d, "camera": {**d["camera"], "fx": "seven hundred"}},
            "camera.fx",
        ),
        (lambda d: {**d, "camera": {**d["camera"], "fy": -5}}, "camera.fy"),
        (lambda d: {**d, "camera": {**d["camera"], "dist": [0.1, 0.2]}}, "camera.dist"),
        (
            lambda d: {**d, "camera": {**d["camera"], "model": "fisheye9"}},
            "camera.model",
        ),
        (lambda d: {k: v for k, v in d.items() if k != "camera"}, "camera: missing"),
    ],
)
def test_hand_edited_result_file_is_refused_by_export(tmp_path: Path, edit, expect: str) -> None:
    good = make_result(n_views=3)
    edited = edit(json.loads(json.dumps(good)))
    path = tmp_path / "cal.json"
    path.write_text(edited if isinstance(edited, str) else json.dumps(edited))
    r = CliRunner().invoke(main, ["export", str(path), "--format", "opencv"])
    assert r.exit_code != 0 and expect in r.output, r.output
    assert "Traceback" not in r.output


def test_the_unedited_result_file_exports(tmp_path: Path) -> None:
    path = tmp_path / "cal.json"
    path.write_text(json.dumps(make_result(n_views=3)))
    r = CliRunner().invoke(main, ["export", str(path), "--format", "opencv"])
    assert r.exit_code == 0 and "camera_matrix" in r.output, r.output
