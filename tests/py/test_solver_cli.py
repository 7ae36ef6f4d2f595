"""`dotcal calibrate --images` end to end on rendered images."""

from __future__ import annotations

import json

import pytest
from click.testing import CliRunner, Result
from PIL import Image

import solver_synth as ss
from dotcal.cli import main


@pytest.fixture(scope="module")
def image_files(tmp_path_factory):
    rig, renders, _ = ss.rendered_detections("wide_angle")
    folder = tmp_path_factory.mktemp("renders")
    paths = []
    for i, view in enumerate(renders[:8]):
        p = folder / f"view{i:02d}.png"
        Image.fromarray(view.image).save(p)
        paths.append(str(p))
    return rig, paths


def _calibrate(paths: list[str], target: str, *options: str) -> Result:
    return CliRunner().invoke(main, ["calibrate", "--images", *paths, "--target", target, *options])


def test_calibrate_json_and_out(image_files, tmp_path) -> None:
    rig, paths = image_files
    out = tmp_path / "cal.json"
    res = _calibrate(paths, rig.target, "--json", "--out", str(out))
    assert res.exit_code == 0, res.output
    printed = json.loads(res.output)
    written = json.loads(out.read_text())
    assert printed["camera"] == written["camera"]
    cam = printed["camera"]
    assert cam["model"] == "opencv5" and len(cam["dist"]) == 5
    assert cam["fx"] == pytest.approx(rig.camera.fx, rel=0.002)
    assert [v["file"] for v in printed["views"]] == paths
    assert all(v["used"] for v in printed["views"])
    assert len(printed["dots"]) == 8 * 63
    for key in (
        "rms_px",
        "rms_raw_px",
        "physical_error_mm",
        "radius_std_px",
        "radius_std_mm",
        "distortion_pct",
    ):
        assert key in printed


def test_calibrate_table_names_the_figures(image_files) -> None:
    rig, paths = image_files
    res = _calibrate(paths[:5], rig.target, "--fix", "k3", "--pixel-um", "2.2", "--dots")
    assert res.exit_code == 0, res.output
    for text in (
        "fx",
        "physical error",
        "distortion",
        "worst first",
        "focal length mm",
    ):
        assert text in res.output


def test_calibrate_rejects_too_few_images(image_files) -> None:
    rig, paths = image_files
    res = _calibrate(paths[:2], rig.target)
    assert res.exit_code != 0
    assert "fewer than 3 usable views" in res.output


def test_calibrate_rejects_unknown_fix(image_files) -> None:
    rig, paths = image_files
    res = _calibrate(paths, rig.target, "--fix", "k9")
    assert res.exit_code != 0
    assert "unknown item" in res.output


def test_skew_stays_fixed_with_other_fix_items_unless_freed(image_files) -> None:
    rig, paths = image_files
    held = json.loads(_calibrate(paths, rig.target, "--json", "--fix", "k3").output)
    assert held["camera"]["skew"] == 0.0 and held["camera"]["dist"][4] == 0.0
    assert "skew" not in held["free_parameters"]
    freed = json.loads(_calibrate(paths, rig.target, "--json", "--free-skew").output)
    assert "skew" in freed["free_parameters"]
    assert abs(freed["camera"]["skew"]) < 0.05  # the renderer's camera has none
