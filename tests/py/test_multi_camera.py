"""`dotcal calibrate --port A --port B`: two emulated cameras calibrated at
once, each judged, flashed and logged on its own; `--all` discovery."""

from __future__ import annotations

import json
import sqlite3
from pathlib import Path

import pytest
from click.testing import CliRunner

from dotcal.camera import model_difference
from dotcal.cli import main
from dotcal.device.ports import discover_ports, parse_usb_id
from emu_util import (
    TEST_SCENARIO,
    Emulator,
    cli_stdout,
    live_calibrate_args,
    scenario_camera,
    second_scenario,
)


def test_two_cameras_at_once_pass_flash_and_log(tmp_path: Path) -> None:
    db = tmp_path / "station.db"
    scenarios = [TEST_SCENARIO, second_scenario()]
    with (
        Emulator(tmp_path / "a", tmp_path / "store_a", scenarios[0]) as a,
        Emulator(tmp_path / "b", tmp_path / "store_b", scenarios[1]) as b,
    ):
        args = live_calibrate_args(a.port, b.port, views=12)
        args += [
            "--flash",
            "--yes",
            "--accept",
            "rms<0.05",
            "--db",
            str(db),
            "--report",
            str(tmp_path / "reports"),
            "--json",
        ]
        result = CliRunner().invoke(main, args)
        assert result.exit_code == 0, result.output
        out = json.loads(cli_stdout(result))
        assert [r["port"] for r in out] == [a.port, b.port]
        for r, sc in zip(out, scenarios, strict=True):
            assert r["camera_serial"] == sc["serial"]
            assert r["acceptance"]["passed"], r["acceptance"]
            assert r["flash"]["written"] and r["flash"]["verified"]
            # one report folder per camera, named by its serial
            report = tmp_path / "reports" / sc["serial"] / "report.html"
            assert r["report"] == str(report) and "PASS" in report.read_text()
            diff = model_difference(scenario_camera(sc), r["camera"])
            # within the solver's own predicted model error (covariance), and small
            predicted = r["model_uncertainty_px"]["rms"]
            assert diff.rms_px <= max(0.02, 2.0 * predicted), (
                sc["serial"],
                diff.rms_px,
            )
            assert diff.rms_px <= 0.1
    rows = sqlite3.connect(db).execute("SELECT serial FROM calibrations ORDER BY serial").fetchall()
    assert rows == [("EMU-TEST-42",), ("EMU-TEST-43",)]
    history = CliRunner().invoke(main, ["history", "--db", str(db), "--format", "json"])
    assert history.exit_code == 0, history.output
    listed = json.loads(cli_stdout(history))
    assert sorted(r["serial"] for r in listed) == ["EMU-TEST-42", "EMU-TEST-43"]
    assert all(r["result"] == "PASS" for r in listed)


def test_one_camera_missing_fails_the_run_but_not_the_other(tmp_path: Path) -> None:
    db = tmp_path / "station.db"
    missing = str(tmp_path / "no-such-port")
    with Emulator(tmp_path / "a", tmp_path / "store_a") as a:
        args = [*live_calibrate_args(a.port, missing, views=8), "--db", str(db), "--json"]
        result = CliRunner().invoke(main, args)
    assert result.exit_code == 1
    out = json.loads(cli_stdout(result)[: cli_stdout(result).rindex("]") + 1])
    assert out[0]["acceptance"]["passed"] and "error" not in out[0]
    assert missing in out[1]["error"] and "no such port" in out[1]["error"]
    assert missing in result.output and "did not PASS" in result.output


def test_usb_id_parsing() -> None:
    assert parse_usb_id("1d6b:0104") == (0x1D6B, 0x0104)
    assert parse_usb_id("ABCD:ef01") == (0xABCD, 0xEF01)
    for bad in ("1d6b", "1d6b:zz", "12345:1", "1:2:3"):
        with pytest.raises(ValueError, match="VID:PID"):
            parse_usb_id(bad)


class _Port:
    def __init__(self, device: str, vid: int | None, pid: int | None) -> None:
        self.device, self.vid, self.pid = device, vid, pid


def test_all_discovers_by_usb_id_and_says_when_none(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    from serial.tools import list_ports

    ports = [_Port("/dev/ttyACM1", 0x1D6B, 0x0104), _Port("/dev/ttyS0", None, None)]
    ports.append(_Port("/dev/ttyACM0", 0x1D6B, 0x0104))
    ports.append(_Port("/dev/ttyUSB0", 0x0403, 0x6001))
    monkeypatch.setattr(list_ports, "comports", lambda: ports)
    assert discover_ports("1d6b:0104") == ["/dev/ttyACM0", "/dev/ttyACM1"]
    assert discover_ports("0403:6001") == ["/dev/ttyUSB0"]
    result = CliRunner().invoke(
        main, ["calibrate", "--all", "--usb-id", "1234:5678", "--target", "dots:9x7:20"]
    )
    assert result.exit_code == 1
    assert "1234:5678" in result.output and "no serial port" in result.output
