"""`dotcal calibrate --port` end to end: the real CLI against dotcam-emu over
its pty, with the station log, acceptance thresholds and the report."""

from __future__ import annotations

import json
import sqlite3
from pathlib import Path

from click.testing import CliRunner

from dotcal.camera import model_difference
from dotcal.cli import main
from dotcal.device.link import Session
from emu_util import TEST_SCENARIO, Emulator, live_calibrate_args, scenario_camera


def _calibrate(port: str, db: Path, *extra: str) -> dict:
    args = [*live_calibrate_args(port, views=12), "--db", str(db), "--json", *extra]
    result = CliRunner().invoke(main, args)
    assert result.exit_code == 0, result.output
    return json.loads(result.output[result.output.index("{") :])


def test_pass_is_flashed_and_logged(tmp_path: Path) -> None:
    db = tmp_path / "station.db"
    with Emulator(tmp_path / "emu", tmp_path / "store") as emu:
        out = _calibrate(
            emu.port,
            db,
            "--flash",
            "--yes",
            "--accept",
            "rms<0.05",
            "--report",
            str(tmp_path / "rep"),
        )
        assert out["acceptance"]["passed"]
        assert out["flash"]["written"] and out["flash"]["verified"]
        assert model_difference(scenario_camera(TEST_SCENARIO), out["camera"]).rms_px <= 0.02
        with Session(emu.port) as s:
            info = s.hello()
        assert info["calib_present"] and f"{info['calib_crc']:08x}" == out["flash"]["crc"]
    assert (tmp_path / "rep" / "report.html").stat().st_size > 0
    rows = sqlite3.connect(db).execute("SELECT count(*) FROM calibrations").fetchone()
    assert rows == (1,)


def test_fail_is_not_flashed_unless_forced(tmp_path: Path) -> None:
    db = tmp_path / "station.db"
    with Emulator(tmp_path / "emu", tmp_path / "store") as emu:
        out = _calibrate(emu.port, db, "--flash", "--yes", "--accept", "rms<0.0001")
        assert not out["acceptance"]["passed"]
        assert "rms<0.0001" in out["acceptance"]["failures"][0]
        assert out["flash"]["written"] is False and "FAIL" in out["flash"]["reason"]
        with Session(emu.port) as s:
            assert not s.hello()["calib_present"]
        forced = _calibrate(emu.port, db, "--flash", "--yes", "--force", "--accept", "rms<0.0001")
        assert forced["flash"]["written"] and not forced["acceptance"]["passed"]
        with Session(emu.port) as s:
            assert s.hello()["calib_present"]
    history = CliRunner().invoke(main, ["history", "--db", str(db), "--format", "json"])
    assert history.exit_code == 0, history.output
    assert [r["result"] for r in json.loads(history.output)] == ["FAIL", "FAIL"]


def test_images_and_port_together_is_a_usage_error(tmp_path: Path) -> None:
    result = CliRunner().invoke(
        main,
        [
            "calibrate",
            "--port",
            "x",
            "--images",
            "a.png",
            "--target",
            "dots:9x7:20:d10",
        ],
    )
    assert result.exit_code == 2 and "not both" in result.output
