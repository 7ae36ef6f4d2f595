"""Ctrl-C during `dotcal calibrate --port ...`: the CLI runs as a subprocess
against emulated cameras and gets SIGINT once their streams are flowing. It
must exit with status 130, say which cameras had finished and which were
interrupted, flash nothing, and leave the cameras idle (stream stopped, port
closed) so that a fresh `dotcal info` gets its answer. How promptly it exits
is printed, not asserted: the deadlines here only bound a hang."""

from __future__ import annotations

import copy
import json
import signal
import sqlite3
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import pytest
from click.testing import CliRunner

from dotcal.cli import main
from dotcal.device.link import Session
from dotcal.device.protocol import MessageType
from emu_util import (
    COLLECT_TIMEOUT_S,
    EVENT_TIMEOUT_S,
    TEST_SCENARIO,
    Emulator,
    HoldingRelay,
    wait_for,
)

DOTCAL = Path(sys.executable).with_name("dotcal")
TARGET = TEST_SCENARIO["target"]


class _Run:
    """`dotcal ARGS` as a subprocess; its stderr lines are collected as they come."""

    def __init__(self, args: list[str]) -> None:
        self.proc = subprocess.Popen(
            [str(DOTCAL), *args],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        self.lines: list[str] = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        assert self.proc.stderr is not None
        for line in self.proc.stderr:
            self.lines.append(line.rstrip("\n"))

    def saw(self, text: str) -> bool:
        return any(text in line for line in self.lines)

    def interrupt(self, timeout: float) -> tuple[int | None, float, str]:
        """SIGINT; (exit status or None if still running after timeout, seconds, stdout)."""
        self.proc.send_signal(signal.SIGINT)
        return self.finish(timeout)

    def finish(self, timeout: float) -> tuple[int | None, float, str]:
        """Waits for the exit; (status or None if still running after timeout,
        seconds waited, stdout)."""
        start = time.monotonic()
        try:
            code: int | None = self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            code = None
        elapsed = time.monotonic() - start
        if code is None:
            self.proc.kill()
            self.proc.wait(timeout=10)
        self._reader.join(timeout=5)
        assert self.proc.stdout is not None
        out = self.proc.stdout.read()
        self.proc.stdout.close()
        return code, elapsed, out


def _second_scenario() -> dict[str, Any]:
    sc = copy.deepcopy(TEST_SCENARIO)
    sc["camera"].update(fx=760.0, fy=758.0, cx=396.0, cy=305.5)
    sc["render"]["seed"] = 11
    sc["serial"] = "EMU-TEST-43"
    return sc


def _calibrate_args(ports: list[str], db: Path) -> list[str]:
    # far more views than the emulator's poses: the run would collect until
    # its idle stop (20 s), so the interrupt lands while streaming
    args = ["calibrate"]
    for p in ports:
        args += ["--port", p]
    return [
        *args,
        "--target",
        TARGET,
        "--views",
        "200",
        "--flash",
        "--yes",
        "--db",
        str(db),
    ]


def _info(port: str) -> dict[str, Any]:
    res = CliRunner().invoke(main, ["info", "--port", port, "--json", "--timeout", "30"])
    assert res.exit_code == 0, res.output
    return json.loads(res.output)


def _assert_idle(port: str, serial: str) -> None:
    """The camera answers INFO, holds no calibration (nothing was flashed) and
    does not stream: it takes CAPTURE, which a free-running camera refuses
    (BAD_STATE), and captures that one frame and no other."""
    first = _info(port)
    assert first["serial"] == serial
    assert first["stats"]["frames"] > 0  # it had streamed for the calibration
    assert not first["calibration"]["present"]
    with Session(port, timeout=30) as s:
        s.capture()
        s.next_dots(timeout=30)
        frames = s.stats()["frames"]
    assert frames == first["stats"]["frames"] + 1, (first["stats"], frames)


def test_ctrl_c_stops_two_cameras_promptly(tmp_path: Path) -> None:
    db = tmp_path / "station.db"
    with (
        Emulator(tmp_path / "a", tmp_path / "store_a") as a,
        Emulator(tmp_path / "b", tmp_path / "store_b", _second_scenario()) as b,
    ):
        run = _Run(_calibrate_args([a.port, b.port], db))
        # both cameras are streaming, and views are being captured
        started = wait_for(
            lambda: run.saw(f"{a.port}: view 1/") and run.saw(f"{b.port}: view 1/"),
            timeout=EVENT_TIMEOUT_S,
        )
        assert started, "\n".join(run.lines)
        code, elapsed, _ = run.interrupt(timeout=EVENT_TIMEOUT_S)
        stderr = "\n".join(run.lines)
        assert code == 130, (code, elapsed, stderr)
        assert "Traceback" not in stderr
        summary = [line for line in run.lines if line.startswith("interrupted (Ctrl-C):")]
        assert len(summary) == 1, stderr
        # neither camera had finished: both named as interrupted while collecting
        assert "finished: none" in summary[0]
        assert f"{a.port} (stopped while collecting views" in summary[0]
        assert f"{b.port} (stopped while collecting views" in summary[0]
        assert "nothing flashed after the interrupt" in summary[0]
        _assert_idle(a.port, "EMU-TEST-42")
        _assert_idle(b.port, "EMU-TEST-43")
    # nothing was solved, so nothing was judged or logged
    if db.exists():
        assert sqlite3.connect(db).execute("SELECT COUNT(*) FROM calibrations").fetchone() == (0,)
    print(f"two cameras: exit 130 {elapsed:.2f} s after SIGINT")


def test_ctrl_c_stops_one_camera_cleanly(tmp_path: Path) -> None:
    with Emulator(tmp_path / "a", tmp_path / "store_a") as a:
        run = _Run(_calibrate_args([a.port], tmp_path / "station.db"))
        assert wait_for(lambda: run.saw(f"{a.port}: view 1/"), timeout=EVENT_TIMEOUT_S), "\n".join(run.lines)
        code, elapsed, out = run.interrupt(timeout=EVENT_TIMEOUT_S)
        stderr = "\n".join(run.lines)
        assert code == 130, (code, elapsed, stderr)
        assert "Traceback" not in stderr and "Aborted" not in stderr
        # one line says so, and it is the last; nothing on stdout (no result)
        assert [line for line in run.lines if "interrupted" in line] == [run.lines[-1]]
        assert run.lines[-1].startswith(f"interrupted (Ctrl-C): {a.port}: stopped while collecting views")
        assert run.lines[-1].endswith("nothing flashed")
        assert out == ""
        _assert_idle(a.port, "EMU-TEST-42")
    print(f"one camera: exit 130 {elapsed:.2f} s after SIGINT")


def test_ctrl_c_during_a_flash_lets_it_finish_and_flashes_no_other(
    tmp_path: Path,
) -> None:
    """SIGINT while one camera's WRITE_CALIB is on its way: a relay holds the
    request back until the CLI has taken the interrupt, so the flash is under
    way for certain. That camera's write and read-back complete (it is
    reported finished, flashed, and holds the calibration); the other camera,
    still collecting (its board is not the one asked for, so it never gets a
    view), is named interrupted and holds none."""
    other = _second_scenario()
    other["target"] = "dots:7x5:25:d12"
    with (
        Emulator(tmp_path / "a", tmp_path / "store_a") as a,
        Emulator(tmp_path / "b", tmp_path / "store_b", other) as b,
    ):
        with HoldingRelay(a.port, MessageType.WRITE_CALIB) as relay:
            args = _calibrate_args([relay.port, b.port], tmp_path / "station.db")
            args[args.index("--views") + 1] = "12"  # the emulator's poses
            run = _Run([*args, "--accept", "rms<0.05"])
            try:
                assert wait_for(relay.held.is_set, timeout=COLLECT_TIMEOUT_S), "\n".join(run.lines)
                run.proc.send_signal(signal.SIGINT)
                # the collecting camera stopping shows that the CLI took it
                assert wait_for(lambda: run.saw(f"{b.port}: interrupted"), timeout=EVENT_TIMEOUT_S), (
                    "\n".join(run.lines)
                )
                assert run.saw(f"{relay.port}: flashing")
            finally:
                relay.release()
            code, elapsed, _ = run.finish(timeout=EVENT_TIMEOUT_S)
        stderr = "\n".join(run.lines)
        assert code == 130, (code, elapsed, stderr)
        summary = [line for line in run.lines if line.startswith("interrupted (Ctrl-C):")]
        assert len(summary) == 1, stderr
        finished, interrupted = summary[0].split("; interrupted: ")
        assert f"{relay.port} (PASS, flashed)" in finished, summary
        assert f"{b.port} (stopped while collecting views" in interrupted, summary
        flashed = _info(a.port)["calibration"]
        assert flashed["present"] and flashed["sequence"] == 1
        assert not _info(b.port)["calibration"]["present"]
    print(f"flash under way: exit 130 {elapsed:.2f} s after the flash was let go on")


@pytest.mark.parametrize("when", ["before the prompt", "entering the prompt"])
def test_ctrl_c_at_the_flash_prompt_is_an_interrupt_not_a_question(
    when: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Ctrl-C after the solve's check but before the prompt (event set, nothing
    raised) must not leave the prompt waiting for a key; one that lands as the
    prompt is entered (KeyboardInterrupt before click turns it into Abort) is
    the same interrupt. Either way: Interrupted, nothing flashed."""
    from dotcal.calibration.accept import Verdict
    from dotcal.cli import calibrate as cli_calibrate
    from dotcal.cli.interrupt import CtrlC
    from dotcal.live import several
    from dotcal.live.capture import Interrupted

    ctrl_c = CtrlC()
    asked: list[str] = []

    def fake_over_port(port: str, *args: Any, confirm: Any, **kw: Any) -> dict[str, Any]:
        if when == "before the prompt":
            ctrl_c.event.set()  # the operator's Ctrl-C lands here
        result: dict[str, Any] = {"camera_serial": "X", "firmware": "f"}
        if not confirm("write this calibration?", result):
            result["flash"] = {"written": False}
        return result

    def fake_confirm(*args: Any, **kw: Any) -> bool:
        asked.append(str(args[0]))
        if when == "entering the prompt":
            ctrl_c.event.set()  # what CtrlC's handler does, then it raises
            raise KeyboardInterrupt
        return True

    monkeypatch.setattr(several, "calibrate_over_port", fake_over_port)
    monkeypatch.setattr(cli_calibrate.click, "confirm", fake_confirm)
    with pytest.raises(Interrupted, match="flash prompt"):
        job = several.LiveJob(
            TARGET,
            12,
            8,
            flash=True,
            yes=False,  # ask
            force=False,
            model="opencv5",
            fix=[],
            bias=True,
            judge=lambda *a: Verdict(passed=True, failures=[]),
        )
        several.calibrate_camera("P", job, ask=cli_calibrate._prompt(ctrl_c), cancel=ctrl_c.event)
    assert asked == ([] if when == "before the prompt" else ["write this calibration?"])
