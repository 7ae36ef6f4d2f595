"""Measure mode end to end on the seed-like default scenario: the camera,
given the true model's undistortion table and the board's plane as the work
plane, reports every dot's centre and radius in millimetres, computed in
integer arithmetic (firmware/app/measure.c); compared with the renderer's
truth on frames other than the one the plane came from."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
from click.testing import CliRunner

from dotcal.cli import main
from dotcal.device.link import Session
from dotcal.device.protocol import DetectStatus
from dotcal.device.record import calibration_record
from emu_util import DEFAULT_SCENARIO, EVENT_TIMEOUT_S, Emulator, scenario_camera


def measure_record(
    scenario: dict[str, Any], serial: str, sequence: int, truth_frame: dict[str, Any]
) -> bytes:
    """The true model, and the true board plane of one frame as the work plane."""
    pose = (np.array(truth_frame["R"]).reshape(3, 3), np.array(truth_frame["t"]))
    return calibration_record(scenario_camera(scenario), serial, sequence, pose=pose)


def test_measure_mode_against_truth(tmp_path: Path) -> None:
    scenario = json.loads(DEFAULT_SCENARIO.read_text())
    cycle = scenario["motion"]["hold_frames"] + scenario["motion"]["move_frames"]
    hold = scenario["motion"]["hold_frames"]
    centre_err: list[float] = []
    radius_err: list[float] = []
    with (
        Emulator(tmp_path / "emu", tmp_path / "store", DEFAULT_SCENARIO) as emu,
        Session(emu.port) as s,
    ):
        info = s.hello()
        s.set_target(scenario["target"])
        s.start_stream("single")
        frame = 0
        for view, seq in ((0, 1), (3, 2)):
            # Frames are rendered one per CAPTURE: walk to the view's first still frame.
            while frame < view * cycle + 1:
                s.capture()
                frame = s.next_dots(timeout=EVENT_TIMEOUT_S).fields["frame_id"]
            truth = emu.truth()
            ref = truth[frame]
            assert ref["still"] and ref["view"] == view
            s.write_calib(measure_record(scenario, info["serial"], seq, ref))
            s.start_stream("single", measure=True)
            for _ in range(hold - 1):  # the rest of the still frames: fresh noise, same plane
                s.capture()
                d = s.next_dots(timeout=EVENT_TIMEOUT_S).fields
                frame = d["frame_id"]
                t = emu.truth()[frame]
                assert t["view"] == view and t["still"]
                assert d["status"] == DetectStatus.FOUND and d["measured"]
                by_pos = {(r[0], r[1]): r for r in t["dots"]}
                for dot in d["dots"]:
                    r = by_pos[(dot["row"], dot["col"])]
                    centre_err.append(math.hypot(dot["x_mm"] - r[6], dot["y_mm"] - r[7]))
                    radius_err.append(dot["radius_mm"] - 4.8)
            s.start_stream("single")
    centre = np.array(centre_err)
    radius = np.array(radius_err)
    print(
        f"\nmeasure mode, seed-like rig, {len(centre)} dots on {len(centre) // 48} frames: "
        f"centre error mean {centre.mean() * 1000:.2f} um, max {centre.max() * 1000:.2f} um; "
        f"radius error mean {radius.mean() * 1000:+.2f} um, std {radius.std() * 1000:.2f} um"
    )
    assert len(centre) == 2 * (hold - 1) * 48
    assert centre.mean() <= 0.005  # the specified bound; the paper reports 0.0329 mm
    assert centre.max() < 0.03
    assert abs(radius.mean()) < 0.02


def test_cli_measure_prints_table_5_1(tmp_path: Path) -> None:
    scenario = json.loads(DEFAULT_SCENARIO.read_text())
    target = scenario["target"]
    with Emulator(tmp_path / "emu", tmp_path / "store", DEFAULT_SCENARIO) as emu:
        with Session(emu.port) as s:
            info = s.hello()
            s.set_target(target)
            s.start_stream("single")
            s.capture()
            ref = emu.truth()[s.next_dots(timeout=EVENT_TIMEOUT_S).fields["frame_id"]]
            s.write_calib(measure_record(scenario, info["serial"], 1, ref))
        result = CliRunner().invoke(main, ["measure", "--port", emu.port, "--target", target, "--json"])
        assert result.exit_code == 0, result.output
        r = json.loads(result.output)
        truth = emu.truth()[r["frame_id"]]
        assert truth["view"] == ref["view"] and truth["still"]
        assert len(r["dots"]) == 48 and r["mean_error_mm"] <= 0.005
        by_pos = {(t[0], t[1]): t for t in truth["dots"]}
        for d in r["dots"]:
            t = by_pos[(d["row"], d["col"])]
            assert math.hypot(d["x_mm"] - t[6], d["y_mm"] - t[7]) < 0.005
            assert abs(d["radius_mm"] - 4.8) < 0.05
        table = CliRunner().invoke(main, ["measure", "--port", emu.port])
        assert table.exit_code == 0 and "radius standard deviation" in table.output
