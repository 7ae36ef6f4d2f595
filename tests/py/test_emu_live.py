"""The live loop against dotcam-emu: views captured automatically from the
stream (still boards, no near-duplicates), solved, flashed with read-back,
and measure mode with the solved model on a view the calibration never saw."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from dotcal import _native
from dotcal.camera import model_difference
from dotcal.device.flash import flash_and_verify
from dotcal.device.link import Session
from dotcal.device.protocol import DetectStatus
from dotcal.device.record import calibration_record, plane_pose
from dotcal.live.capture import AutoCapture, collect_views, views_for_solver
from emu_util import (
    COLLECT_TIMEOUT_S,
    DEFAULT_SCENARIO,
    EVENT_TIMEOUT_S,
    TEST_SCENARIO,
    Emulator,
    scenario_camera,
)


def collect_and_solve(s: Session, target: str) -> tuple[dict[str, Any], AutoCapture, dict[str, Any]]:
    """12 views captured from the camera's stream and solved: (its INFO, the capture, the solve)."""
    info = s.hello()
    auto = collect_views(
        s,
        target,
        12,
        width=info["width"],
        height=info["height"],
        timeout_s=COLLECT_TIMEOUT_S,
    )
    return info, auto, _native.calibrate(views_for_solver(auto), target, info["width"], info["height"])


def test_live_calibration_flash_and_restart(tmp_path: Path) -> None:
    store = tmp_path / "store"
    target = TEST_SCENARIO["target"]
    with Emulator(tmp_path / "a", store) as emu:
        with Session(emu.port) as s:
            info, auto, result = collect_and_solve(s, target)
            assert len(auto.views) == 12
            truth = emu.truth()
            for v in auto.views:
                assert truth[v.frame_id]["still"]  # captured only while the board was held
            assert len({truth[v.frame_id]["view"] for v in auto.views}) == 12  # no duplicates
            diff = model_difference(scenario_camera(TEST_SCENARIO), result["camera"])
            print(
                f"\nlive calibration, 800x600 k1=-0.22: model error {diff.rms_px:.4f} px RMS,"
                f" {diff.max_px:.4f} max"
            )
            assert diff.rms_px <= 0.02
            record = calibration_record(result["camera"], info["serial"], info["calib_sequence"] + 1)
            stored = flash_and_verify(s, record)
            for k in ("fx", "fy", "cx", "cy"):
                assert abs(stored[k] - result["camera"][k]) < 1e-9
            assert np.allclose(stored["dist"], result["camera"]["dist"], atol=1e-13)
        emu.kill()
    with Emulator(tmp_path / "b", store) as emu, Session(emu.port) as s:
        info = s.hello()
        assert info["calib_present"] and info["calib_crc"] == int.from_bytes(record[-4:], "little")
        assert bytes(s.read_calib()["record"]) == record


def test_measure_mode_with_the_solved_model(tmp_path: Path) -> None:
    scenario = json.loads(DEFAULT_SCENARIO.read_text())
    target = scenario["target"]
    hold = scenario["motion"]["hold_frames"]
    errors: list[float] = []
    with (
        Emulator(tmp_path / "e", tmp_path / "store", DEFAULT_SCENARIO) as emu,
        Session(emu.port) as s,
    ):
        info, auto, result = collect_and_solve(s, target)
        camera = result["camera"]
        diff = model_difference(scenario_camera(scenario), camera)
        used = {emu.truth()[v.frame_id]["view"] for v in auto.views}
        # Step frame by frame to the first still frame of a view not used above.
        s.start_stream("single")
        while True:
            s.capture()
            ref = s.next_dots(timeout=EVENT_TIMEOUT_S).fields
            t = emu.truth()[ref["frame_id"]]
            prev = emu.truth().get(ref["frame_id"] - 1)
            if t["still"] and t["view"] not in used and (prev is None or not prev["still"]):
                break
        assert ref["status"] == DetectStatus.FOUND
        dots = {k: np.array([d[k] for d in ref["dots"]], dtype=float) for k in ("row", "col", "u", "v")}
        pose = plane_pose(camera, target, dots)
        flash_and_verify(s, calibration_record(camera, info["serial"], 1, pose=pose))
        s.start_stream("single", measure=True)
        for _ in range(hold - 1):
            s.capture()
            d = s.next_dots(timeout=EVENT_TIMEOUT_S).fields
            t = emu.truth()[d["frame_id"]]
            assert t["view"] == emu.truth()[ref["frame_id"]]["view"] and t["still"]
            assert d["measured"] and d["status"] == DetectStatus.FOUND
            by_pos = {(r[0], r[1]): r for r in t["dots"]}
            for dot in d["dots"]:
                r = by_pos[(dot["row"], dot["col"])]
                errors.append(math.hypot(dot["x_mm"] - r[6], dot["y_mm"] - r[7]))
    e = np.array(errors)
    print(
        f"\nseed rig, solved from 12 live views (model error {diff.rms_px:.4f} px RMS, "
        f"{diff.rms_rotation_compensated_px:.4f} rotation-compensated): measure mode on an unseen "
        f"view, {len(e)} dots: mean error {e.mean() * 1000:.2f} um, max {e.max() * 1000:.2f} um"
    )
    assert len(e) == (hold - 1) * 48
    assert e.mean() <= 0.005


def test_calibrate_over_port_with_flash(tmp_path: Path) -> None:
    from dotcal.live.calibrate import calibrate_over_port

    asked: list[str] = []
    with Emulator(tmp_path / "a", tmp_path / "store") as emu:
        result = calibrate_over_port(
            emu.port,
            TEST_SCENARIO["target"],
            12,
            flash=True,
            confirm=lambda q, _result: asked.append(q) or True,
        )
        assert asked and TEST_SCENARIO["serial"] in asked[0]
        assert result["flash"]["verified"] and result["flash"]["sequence"] == 1
        diff = model_difference(scenario_camera(TEST_SCENARIO), result["camera"])
        assert diff.rms_px <= 0.02
        assert len(result["views"]) >= 10 and all(v["file"].startswith("frame ") for v in result["views"])
        with Session(emu.port) as s:
            info = s.hello()
        assert info["calib_present"] and f"{info['calib_crc']:08x}" == result["flash"]["crc"]
