"""`dotcal verify`: the stored calibration against a fresh view, on the
emulator; and the link errors (missing, busy, not dotcal) as the operator
sees them from `verify` and `calibrate --port`."""

from __future__ import annotations

import json
import math
import os
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from click.testing import CliRunner

from dotcal.cli import main
from dotcal.device.flash import flash_and_verify
from dotcal.device.link import Session
from dotcal.device.record import calibration_record
from emu_util import TEST_SCENARIO, Emulator, cli_stdout, live_calibrate_args

TARGET = TEST_SCENARIO["target"]


def _verify(port: str, db: Path, *extra: str) -> tuple[int, dict[str, Any]]:
    args = [
        "verify",
        "--port",
        port,
        "--target",
        TARGET,
        "--db",
        str(db),
        "--json",
        *extra,
    ]
    result = CliRunner().invoke(main, args)
    assert result.exit_code in (0, 1), result.output
    return result.exit_code, json.loads(cli_stdout(result))


def test_verify_passes_after_good_calibration_and_fails_after_wrong_fx(
    tmp_path: Path,
) -> None:
    db = tmp_path / "station.db"
    with Emulator(tmp_path / "emu", tmp_path / "store") as emu:
        before = CliRunner().invoke(main, ["verify", "--port", emu.port, "--target", TARGET, "--db", str(db)])
        assert before.exit_code == 1 and "holds no calibration" in before.output and emu.port in before.output
        args = [*live_calibrate_args(emu.port, views=12, target=TARGET), "--flash", "--yes"]
        cal = CliRunner().invoke(main, [*args, "--db", str(db), "--json"])
        assert cal.exit_code == 0, cal.output
        camera = json.loads(cli_stdout(cal))["camera"]

        code, good = _verify(emu.port, db, "--views", "2")
        assert code == 0 and good["acceptance"]["passed"], good["acceptance"]
        assert good["verify_rms_px"] < 0.05 and good["verify_mean_mm"] < 0.02
        # the pose found with the stored model is the renderer's pose
        truth = emu.truth()
        for v in good["views"]:
            true_distance = math.dist(truth[v["frame_id"]]["t"], (0, 0, 0))
            assert abs(v["distance_mm"] - true_distance) < 0.005 * true_distance

        wrong = dict(camera, fx=camera["fx"] * 1.02)
        with Session(emu.port) as s:
            info = s.hello()
            flash_and_verify(s, calibration_record(wrong, info["serial"], info["calib_sequence"] + 1))
        code, bad = _verify(emu.port, db, "--views", "2")
        assert code == 1 and not bad["acceptance"]["passed"]
        assert bad["calibration"]["fx"] == pytest.approx(wrong["fx"])
        assert bad["verify_rms_px"] > 5 * good["verify_rms_px"]
        assert "verify_rms<0.15" in bad["acceptance"]["failures"][0]
        # the same thresholds machinery: a loose --accept passes the same camera
        code, loose = _verify(emu.port, db, "--accept", "verify_rms<5,verify_mean_mm<5")
        assert code == 0 and loose["acceptance"]["thresholds"] == "verify_rms<5,verify_mean_mm<5"


def test_station_thresholds_split_between_calibrate_and_verify(tmp_path: Path) -> None:
    db = tmp_path / "station.db"
    station = ["--station", "line-3", "--db", str(db)]
    setting = CliRunner().invoke(
        main,
        ["station", "line-3", "--db", str(db), "--accept", "rms<0.05,verify_rms<0.001"],
    )
    assert setting.exit_code == 0, setting.output
    with Emulator(tmp_path / "emu", tmp_path / "store") as emu:
        args = [*live_calibrate_args(emu.port, views=10, target=TARGET), "--flash", "--yes"]
        cal = CliRunner().invoke(main, [*args, *station, "--json"])
        assert cal.exit_code == 0, cal.output
        # verify_rms is not a calibration's term: calibrate ignores it
        assert json.loads(cli_stdout(cal))["acceptance"]["passed"]
        code, out = _verify(emu.port, db, "--station", "line-3")
    # 0.001 px is below this camera's detection noise: the station's verify term applies, and fails
    assert out["acceptance"]["thresholds"] == "verify_rms<0.001"
    assert code == 1 and out["verify_rms_px"] > 0.001


@pytest.fixture
def silent_pty() -> Iterator[tuple[str, int]]:
    """A pty nobody answers on: (slave path, master fd)."""
    master, slave = os.openpty()
    try:
        yield os.ttyname(slave), master
    finally:
        os.close(slave)
        os.close(master)


def _both_commands(port: str) -> list[Any]:
    runner = CliRunner()
    return [
        runner.invoke(main, ["verify", "--port", port, "--target", TARGET, "--timeout", "2"]),
        runner.invoke(main, ["calibrate", "--port", port, "--target", TARGET]),
    ]


def test_missing_port_is_named_with_what_to_do(tmp_path: Path) -> None:
    port = str(tmp_path / "ttyACM9")
    for result in _both_commands(port):
        assert result.exit_code == 1
        assert port in result.output and "no such port" in result.output and "plug" in result.output


def test_silent_device_is_named_with_what_to_do(silent_pty: tuple[str, int]) -> None:
    port, _ = silent_pty
    result = CliRunner().invoke(main, ["verify", "--port", port, "--target", TARGET])
    assert result.exit_code == 1
    assert port in result.output and "does not speak the dotcal protocol" in result.output
    assert "dotcamd" in result.output


def test_garbage_device_is_named_with_what_to_do(silent_pty: tuple[str, int]) -> None:
    port, master = silent_pty
    stop = threading.Event()

    def babble() -> None:  # a modem-like device answering every line with noise
        while not stop.wait(0.05):
            os.write(master, b"AT OK\r\n\x00\xff garbage \x13\x37\r\n")

    t = threading.Thread(target=babble, daemon=True)
    t.start()
    try:
        result = CliRunner().invoke(main, ["calibrate", "--port", port, "--target", TARGET])
    finally:
        stop.set()
        t.join()
    assert result.exit_code == 1
    assert port in result.output and "does not speak the dotcal protocol" in result.output
    assert "bytes received" in result.output and "dotcal firmware" in result.output


def test_busy_port_is_named_with_what_to_do(tmp_path: Path) -> None:
    with Emulator(tmp_path / "emu", tmp_path / "store") as emu, Session(emu.port):
        for result in _both_commands(emu.port):
            assert result.exit_code == 1
            assert emu.port in result.output and "busy" in result.output and "close" in result.output
