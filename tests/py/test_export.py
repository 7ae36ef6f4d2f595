"""Exports load in the tools people use: cv2.FileStorage, a YAML reader (ROS), mrcal's format."""

from __future__ import annotations

import ast
import json

import cv2
import numpy as np
import pytest
import yaml
from click.testing import CliRunner

import result_synth as rs
from dotcal import _native, _render
from dotcal.cli import main
from dotcal.report.export import ExportError, export_text


@pytest.fixture(scope="module", params=["opencv5", "rational8"])
def result(request):
    return rs.make_result(request.param, n_views=3)


def _k(cam):
    return np.array(
        [
            [cam["fx"], cam["skew"], cam["cx"]],
            [0.0, cam["fy"], cam["cy"]],
            [0.0, 0.0, 1.0],
        ]
    )


def _write(tmp_path, result, name="cal.json"):
    path = tmp_path / name
    path.write_text(json.dumps(result))
    return path


def test_opencv_export_reads_back_in_cv2_filestorage(result, tmp_path) -> None:
    cal = _write(tmp_path, result)
    out = tmp_path / "camera.yml"
    res = CliRunner().invoke(main, ["export", str(cal), "--format", "opencv", "--out", str(out)])
    assert res.exit_code == 0, res.output
    fs = cv2.FileStorage(str(out), cv2.FILE_STORAGE_READ)
    assert fs.isOpened()
    cam = result["camera"]
    k = fs.getNode("camera_matrix").mat()
    dist = fs.getNode("distortion_coefficients").mat()
    # Exactly the same doubles: the export must lose nothing.
    assert np.array_equal(k, _k(cam))
    assert dist.shape == (1, len(cam["dist"]))
    assert np.array_equal(dist.ravel(), np.array(cam["dist"]))
    assert int(fs.getNode("image_width").real()) == cam["width"]
    assert int(fs.getNode("image_height").real()) == cam["height"]
    fs.release()


def test_ros_export_has_the_keys_ros_expects(result) -> None:
    cam = result["camera"]
    info = yaml.safe_load(export_text(result, "ros"))
    expected = {
        "image_width",
        "image_height",
        "camera_name",
        "camera_matrix",
        "distortion_model",
        "distortion_coefficients",
        "rectification_matrix",
        "projection_matrix",
    }
    assert set(info) == expected
    assert info["image_width"] == cam["width"] and info["image_height"] == cam["height"]
    assert (
        info["distortion_model"] == {"opencv5": "plumb_bob", "rational8": "rational_polynomial"}[cam["model"]]
    )
    for key, shape in (
        ("camera_matrix", (3, 3)),
        ("distortion_coefficients", (1, len(cam["dist"]))),
        ("rectification_matrix", (3, 3)),
        ("projection_matrix", (3, 4)),
    ):
        block = info[key]
        assert (block["rows"], block["cols"]) == shape
        assert len(block["data"]) == shape[0] * shape[1]
    assert np.array_equal(np.reshape(info["camera_matrix"]["data"], (3, 3)), _k(cam))
    assert info["distortion_coefficients"]["data"] == cam["dist"]
    assert np.array_equal(np.reshape(info["rectification_matrix"]["data"], (3, 3)), np.eye(3))
    p = np.reshape(info["projection_matrix"]["data"], (3, 4))
    assert not p[:, 3].any() and p[0, 1] == 0.0 and np.array_equal(p[2, :3], [0, 0, 1])
    assert info["camera_name"] == "CAM_0001"  # the serial, made a valid ROS name


def _source_pixels(cam: dict, new_k: np.ndarray) -> np.ndarray:
    """Where each pixel of the image rectified to new_k comes from (cv2 as the referee)."""
    w, h = cam["width"], cam["height"]
    mx, my = cv2.initUndistortRectifyMap(
        _k(cam), np.array(cam["dist"]), np.eye(3), new_k, (w, h), cv2.CV_32FC1
    )
    return np.stack([mx, my], axis=-1)


@pytest.mark.parametrize("k1", [-0.3, -0.1, 0.15])
def test_ros_projection_is_the_rectified_camera_without_invalid_pixels(
    k1: float,
) -> None:
    cam = {
        "model": "opencv5",
        "width": 1280,
        "height": 960,
        "fx": 1050.0,
        "fy": 1048.0,
        "cx": 652.3,
        "cy": 487.9,
        "skew": 0.0,
        "dist": [k1, 0.05, 0.0008, -0.0005, 0.0],
    }
    info = yaml.safe_load(export_text({"camera": cam, "serial": "X"}, "ros"))
    p = np.reshape(info["projection_matrix"]["data"], (3, 4))[:, :3]
    src = _source_pixels(cam, p)
    w, h = cam["width"], cam["height"]
    inside = (src[..., 0] >= -0.01) & (src[..., 0] <= w - 0.99) & (src[..., 1] >= -0.01)
    inside &= src[..., 1] <= h - 0.99
    assert inside.all()  # every rectified pixel has a source pixel
    # and the rectangle is tight: 1 % more field of view shows invalid pixels
    wider = p.copy()
    wider[0, 0] *= 0.99
    wider[1, 1] *= 0.99
    wider[0, 2] = (p[0, 2] - (w - 1) / 2) * 0.99 + (w - 1) / 2
    wider[1, 2] = (p[1, 2] - (h - 1) / 2) * 0.99 + (h - 1) / 2
    loose = _source_pixels(cam, wider)
    assert ((loose[..., 0] < -0.5) | (loose[..., 0] > w - 0.5)).any() or (
        (loose[..., 1] < -0.5) | (loose[..., 1] > h - 0.5)
    ).any()
    # OpenCV's alpha-0 matrix, from a sparser border sampling, agrees closely
    cv_k, _ = cv2.getOptimalNewCameraMatrix(_k(cam), np.array(cam["dist"]), (w, h), 0.0)
    assert np.allclose(p, cv_k, rtol=0.01, atol=2.0)


def test_mrcal_export_follows_the_documented_format(result) -> None:
    """mrcal reads a .cameramodel with ast.literal_eval; check it field by field, then that its
    intrinsics, read in mrcal's order (fx fy cx cy, then OpenCV's distortion), project as the camera does."""
    cam = result["camera"]
    model = ast.literal_eval(export_text(result, "mrcal"))
    assert set(model) >= {"lensmodel", "intrinsics", "extrinsics", "imagersize"}
    n = len(cam["dist"])
    assert model["lensmodel"] == {5: "LENSMODEL_OPENCV5", 8: "LENSMODEL_OPENCV8"}[n]
    intr = model["intrinsics"]
    assert len(intr) == 4 + n and all(isinstance(x, float) for x in intr)
    assert model["extrinsics"] == [0.0] * 6
    assert model["imagersize"] == [cam["width"], cam["height"]]
    assert all(isinstance(x, int) for x in model["imagersize"])

    k = np.array([[intr[0], 0.0, intr[2]], [0.0, intr[1], intr[3]], [0.0, 0.0, 1.0]])
    view = result["views"][0]
    board = np.array([[x, y, 0.0] for _, _, x, y in _native.target_object_points("dots:9x7:30:d16")])
    truth = _render.project_points(cam, np.array(view["rvec"]), np.array(view["tvec"]), board)
    uv, _ = cv2.projectPoints(board, np.array(view["rvec"]), np.array(view["tvec"]), k, np.array(intr[4:]))
    assert np.abs(uv.reshape(-1, 2) - truth).max() < 1e-6


def test_mrcal_refuses_a_skewed_camera() -> None:
    result = rs.make_result(n_views=3)
    result["camera"]["skew"] = 0.4
    with pytest.raises(ExportError, match="skew"):
        export_text(result, "mrcal")


def test_json_export_and_stdout_match_out_file(tmp_path) -> None:
    result = rs.make_result(n_views=3)
    cal = _write(tmp_path, result)
    runner = CliRunner()
    printed = runner.invoke(main, ["export", str(cal), "--format", "json"])
    assert printed.exit_code == 0, printed.output
    out = tmp_path / "cam.json"
    assert runner.invoke(main, ["export", str(cal), "--format", "json", "--out", str(out)]).exit_code == 0
    assert out.read_text() == printed.output
    data = json.loads(printed.output)
    assert data["camera"] == result["camera"]
    assert data["camera_matrix"] == _k(result["camera"]).tolist()
    assert "dots" not in data


def _broken(edit):
    result = rs.make_result(n_views=3)
    edit(result)
    return result


@pytest.mark.parametrize(
    ("edit", "field"),
    [
        (lambda r: r["camera"].pop("fx"), "camera.fx: missing"),
        (
            lambda r: r["camera"].__setitem__("fy", "big"),
            "camera.fy: expected a number",
        ),
        (
            lambda r: r["camera"].__setitem__("fx", -800.0),
            "camera.fx: must be greater than 0",
        ),
        (
            lambda r: r["camera"].__setitem__("dist", [0.1, 0.2, 0.0]),
            "camera.dist: model opencv5 has 5",
        ),
        (
            lambda r: r["camera"].__setitem__("model", "fisheye"),
            "camera.model: unknown model",
        ),
        (
            lambda r: r["camera"].__setitem__("width", 0),
            "camera.width: must be at least 1",
        ),
        (lambda r: r["dots"][5].__setitem__("u", "x"), "dots[5].u: expected a number"),
        (
            lambda r: r["std"].__setitem__("fx", -1.0),
            "std.fx: a standard deviation cannot be negative",
        ),
        (lambda r: r.pop("camera"), "camera: missing"),
    ],
)
def test_hand_edited_nonsense_is_rejected_naming_the_field(tmp_path, edit, field) -> None:
    cal = _write(tmp_path, _broken(edit))
    res = CliRunner().invoke(main, ["export", str(cal), "--format", "opencv"])
    assert res.exit_code == 1
    assert field in res.output
    assert "Traceback" not in res.output


def test_nan_and_broken_json_are_rejected(tmp_path) -> None:
    good = json.dumps(rs.make_result(n_views=3))
    text = good.replace('"cx": 652.3', '"cx": NaN', 1)
    assert "NaN" in text
    bad = tmp_path / "nan.json"
    bad.write_text(text)
    res = CliRunner().invoke(main, ["export", str(bad), "--format", "ros"])
    assert res.exit_code == 1 and "camera.cx: expected a finite number, got nan" in res.output
    cut = tmp_path / "cut.json"
    cut.write_text(good[:200])
    res = CliRunner().invoke(main, ["export", str(cut), "--format", "ros"])
    assert res.exit_code == 1 and "not valid JSON (line 1" in res.output
    res = CliRunner().invoke(main, ["export", str(tmp_path / "none.json"), "--format", "ros"])
    assert res.exit_code == 1 and "cannot read" in res.output


def test_export_never_overwrites_its_input(tmp_path) -> None:
    cal = _write(tmp_path, rs.make_result(n_views=1))
    before = cal.read_text()
    res = CliRunner().invoke(main, ["export", str(cal), "--format", "json", "--out", str(cal)])
    assert res.exit_code == 2 and "would overwrite" in res.output
    assert cal.read_text() == before


def _camera(dist: list[float], f: float = 1000.0) -> dict:
    return {
        "model": "opencv5",
        "width": 1280,
        "height": 960,
        "fx": f,
        "fy": f,
        "cx": 640.0,
        "cy": 480.0,
        "skew": 0.0,
        "dist": dist,
    }


@pytest.mark.parametrize(
    ("dist", "f"),
    [
        # folds inside the image: r (1 + k1 r^2) peaks at r_d = 0.54 (corners at 0.8)
        ([-0.45, 0.0, 0.0, 0.0, 0.0], 1000.0),
        # folds just inside the corners (r_d peaks at 0.858, the corners are at
        # 0.873): unproject's unconverged corner rays gave a plausible matrix
        # (fx 982, fy 985) that was exported without a word
        ([0.29, -0.12, -0.002, 0.004, -0.383], 916.0),
        # folds at r_d 0.41, well inside the image: the matrix had cy = -129
        ([-0.64, -0.946, 0.009, -0.005, 0.726], 509.0),
    ],
)
def test_ros_export_refuses_a_border_it_cannot_undistort(dist: list[float], f: float) -> None:
    with pytest.raises(ExportError, match="image border"):
        export_text({"camera": _camera(dist, f), "serial": "X"}, "ros")


def test_ros_export_of_strong_but_invertible_barrel_distortion() -> None:
    # close to the limit (dr_d/dr falls to 0.25 at the corners) but invertible:
    # still exported, and cv2 agrees every rectified pixel has a source pixel
    cam = _camera([-0.25, 0.0, 0.0, 0.0, 0.0], 1050.0)
    info = yaml.safe_load(export_text({"camera": cam, "serial": "X"}, "ros"))
    p = np.reshape(info["projection_matrix"]["data"], (3, 4))[:, :3]
    src = _source_pixels(cam, p)
    assert (src[..., 0] >= -0.05).all() and (src[..., 0] <= 1280 - 0.95).all()
    assert (src[..., 1] >= -0.05).all() and (src[..., 1] <= 960 - 0.95).all()


def test_an_unwritable_out_file_is_a_clean_error(result, tmp_path) -> None:
    src = _write(tmp_path, result)
    out = tmp_path / "no-such-folder" / "cam.yaml"
    res = CliRunner().invoke(main, ["export", str(src), "--format", "ros", "--out", str(out)])
    assert res.exit_code != 0 and res.exception is not None
    assert isinstance(res.exception, SystemExit)  # click's error exit, not a traceback
    assert f"{out}: cannot write" in res.output
    ok = tmp_path / "cam.yaml"
    res = CliRunner().invoke(main, ["export", str(src), "--format", "ros", "--out", str(ok)])
    assert res.exit_code == 0 and ok.read_text().startswith("image_width:")
