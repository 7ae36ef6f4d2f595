"""The HTML report: its plots exist and are referenced, and its figures agree with the result's."""

from __future__ import annotations

import copy
import json
import re

import numpy as np
import pytest
from click.testing import CliRunner
from PIL import Image

import result_synth as rs
from dotcal import _render
from dotcal.cli import main
from dotcal.report.html import (
    PLOT_FILES,
    coverage_grid,
    distortion_field,
    dot_arrays,
    has_marker,
    write_report,
)


@pytest.fixture(scope="module")
def result():
    return rs.make_result(n_views=5, noisy_view=2)


@pytest.fixture(scope="module")
def report(result, tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    return write_report(result, out)


def _span(page: str, ident: str) -> float:
    match = re.search(rf'id="{ident}">([^<]+)<', page)
    assert match, ident
    return float(match.group(1))


def test_pngs_exist_are_images_and_are_referenced(report) -> None:
    page = report.read_text()
    referenced = set(re.findall(r'<img src="([^"]+)"', page))
    assert referenced == set(PLOT_FILES)
    for name in PLOT_FILES:
        path = report.parent / name
        assert path.stat().st_size > 5000, name  # a plot, not an empty canvas
        with Image.open(path) as im:
            assert im.format == "PNG"
            assert im.width >= 400 and im.height >= 300
            # Not a blank image: a plot has many distinct colours.
            assert len(im.convert("RGB").getcolors(maxcolors=1 << 20) or []) > 50


def test_per_dot_table_mean_error_and_spreads_equal_the_json(result, report) -> None:
    page = report.read_text()
    assert _span(page, "mean-error-mm") == pytest.approx(result["physical_error_mm"]["mean"], abs=1e-6)
    assert _span(page, "radius-std-px") == pytest.approx(result["radius_std_px"], abs=1e-6)
    assert _span(page, "radius-std-mm") == pytest.approx(result["radius_std_mm"], abs=1e-6)
    table = page[page.index('<table class="dots">') :]
    assert table.count("<tr>") == len(result["dots"]) + 1  # + the header row
    assert "the table's rows give" not in page  # no disagreement note


def test_worst_views_are_named_worst_first(result, report) -> None:
    page = report.read_text()
    line = re.search(r'<p id="worst-views">(.*?)</p>', page).group(1)
    names = re.findall(r"<b>([^<]+)</b>", line)
    rms = {v["file"]: v["rms_px"] for v in result["views"]}
    assert names[0] == "view02.png"  # the view given 6x the noise
    assert [rms[n] for n in names] == sorted(rms.values(), reverse=True)[: len(names)]


def test_residual_vectors_by_projection_match_the_truth(result) -> None:
    """A result that keeps only positions: the report projects the board points itself."""
    stripped = copy.deepcopy(result)
    for d in stripped["dots"]:
        for key in ("residual_u", "residual_v", "offset_u", "offset_v"):
            d.pop(key)
    truth = np.array(
        [[d["residual_u"] + d["offset_u"], d["residual_v"] + d["offset_v"]] for d in result["dots"]]
    )
    arrays = dot_arrays(stripped)
    assert np.abs(arrays.raw - truth).max() < 1e-6
    corrected = np.array([[d["residual_u"], d["residual_v"]] for d in result["dots"]])
    assert np.abs(arrays.corrected - corrected).max() < 1e-6


@pytest.mark.parametrize("model", ["opencv5", "rational8"])
def test_distortion_field_agrees_with_the_native_undistortion(model) -> None:
    cam = rs.make_result(model, n_views=1)["camera"]
    u, v, mag = distortion_field(cam, step_px=160.0)
    pixels = np.column_stack([u.ravel(), v.ravel()])
    x, y = (
        (pixels[:, 0] - cam["cx"]) / cam["fx"],
        (pixels[:, 1] - cam["cy"]) / cam["fy"],
    )
    # Go to the distorted position the field claims (|d| along the radial+tangential move), then undo it.
    from dotcal.report.html import distort_normalised, to_pixels

    ud, vd = to_pixels(cam, *distort_normalised(cam, x, y))
    back = _render.undistort_points(cam, np.column_stack([ud, vd]))
    assert np.abs(back[:, 0] - x).max() < 1e-6 and np.abs(back[:, 1] - y).max() < 1e-6
    assert np.allclose(mag.ravel(), np.hypot(ud - pixels[:, 0], vd - pixels[:, 1]))
    centre = np.argmin(np.hypot(pixels[:, 0] - cam["cx"], pixels[:, 1] - cam["cy"]))
    assert mag.ravel()[centre] < 1.0 < mag.max()  # barrel lens: small near the centre, large in corners


def test_marker_is_found_from_the_dot_sizes(result) -> None:
    assert not has_marker(result)
    marked = copy.deepcopy(result)
    for d in marked["dots"]:
        if d["row"] == 0 and d["col"] == 0:
            d["radius_mm"] *= 1.6
    assert has_marker(marked)
    assert has_marker({"target": "dots:10x10:25.4:marker", "dots": []})


def test_report_command_with_acceptance_and_minimal_result(tmp_path) -> None:
    result = rs.make_result("rational8", n_views=3)
    # The minimal result shape: no per-dot vectors, no poses, no optional figures.
    for d in result["dots"]:
        for key in (
            "residual_u",
            "residual_v",
            "offset_u",
            "offset_v",
            "x_nominal_mm",
            "y_nominal_mm",
        ):
            d.pop(key)
    for v in result["views"]:
        v["rvec"] = v["tvec"] = None
    for key in ("radius_std_px", "radius_std_mm", "notes", "sigma_px"):
        result.pop(key)
    cal = tmp_path / "cal.json"
    cal.write_text(json.dumps(result))
    out = tmp_path / "rep"
    res = CliRunner().invoke(main, ["report", str(cal), "--out", str(out), "--accept", "rms<0.01,views>=3"])
    assert res.exit_code == 0, res.output
    assert "FAIL" in res.output and "rms<0.01: measured" in res.output
    page = (out / "report.html").read_text()
    assert 'id="verdict">FAIL<' in page
    assert all((out / name).stat().st_size > 0 for name in PLOT_FILES)


def test_report_command_names_a_bad_file(tmp_path) -> None:
    cal = tmp_path / "cal.json"
    result = rs.make_result(n_views=1)
    result["camera"]["dist"] = result["camera"]["dist"][:4]
    cal.write_text(json.dumps(result))
    res = CliRunner().invoke(main, ["report", str(cal), "--out", str(tmp_path / "r")])
    assert res.exit_code == 1 and "camera.dist" in res.output
    assert not (tmp_path / "r").exists()


def test_focal_length_in_mm_from_the_pixel_pitch(result, tmp_path) -> None:
    page = write_report(result, tmp_path, pixel_um=2.2).read_text()
    fx_mm = result["camera"]["fx"] * 2.2 / 1000
    assert "focal length (mm) at 2.2 um pixels" in page
    assert f"{fx_mm:.4f} (x)" in page
    res = CliRunner().invoke(main, ["report", "x.json", "--out", str(tmp_path), "--pixel-um", "-1"])
    assert res.exit_code == 2 and "--pixel-um" in res.output


def test_coverage_grid_counts_dots_in_their_cells() -> None:
    cam = {"width": 1280, "height": 960}
    # Three dots in the top-left cell, one in the bottom-right, one outside, one NaN.
    u = np.array([0.0, 10.0, 79.0, 1279.0, 1500.0, np.nan])
    v = np.array([0.0, 50.0, 79.0, 959.0, 10.0, 5.0])
    counts, u_edges, v_edges = coverage_grid(cam, u, v)
    assert counts.shape == (12, 16)  # square 80 px cells
    assert u_edges[0] == -0.5 and v_edges[-1] == 959.5
    assert counts[0, 0] == 3 and counts[-1, -1] == 1 and counts.sum() == 4


def test_uncertainty_map_and_rows_when_the_result_has_its_covariance(tmp_path) -> None:
    """A result from the solver carries its covariance: the report draws the uncertainty map
    and states the expected error and the extrapolated part with the JSON's figures."""
    import sim
    from dotcal import _native
    from dotcal.calibration.detect import Detection, detection_to_view
    from dotcal.calibration.solve import solve_detections

    rig = sim.wide_angle_rig(n_views=8)
    dets = [_native.detect(v.image, rig.target) for v in sim.render_rig(rig)]
    views = [Detection(f"v{k}.png", 1280, 960, True, None, detection_to_view(d)) for k, d in enumerate(dets)]
    result = solve_detections(views, rig.target)
    page = write_report(result, tmp_path).read_text()
    assert 'src="uncertainty.png"' in page
    with Image.open(tmp_path / "uncertainty.png") as im:
        assert im.width >= 400 and len(im.convert("RGB").getcolors(maxcolors=1 << 20) or []) > 50
    fraction = result["uncertainty"]["extrapolated_fraction"]
    assert f"{fraction:.1%}" in page
    unc = result["model_uncertainty_px"]
    assert f"{unc['rms']:.4f} / {unc['max']:.4f}" in page
