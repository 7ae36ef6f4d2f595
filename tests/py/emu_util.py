"""Starts build/bin/dotcam-emu for end-to-end tests and stops it again."""

from __future__ import annotations

import json
import os
import select
import signal
import subprocess
import time
from pathlib import Path
from typing import Any, Self

import pytest

ROOT = Path(__file__).resolve().parents[2]
EMU = ROOT / "build" / "bin" / "dotcam-emu"
DEFAULT_SCENARIO = ROOT / "boards" / "emulator" / "scenario.json"

#: A camera unlike the default: another resolution, strong barrel distortion
#: with tangential terms, another board; small, so frames render fast.
TEST_SCENARIO: dict[str, Any] = {
    "camera": {
        "width": 800,
        "height": 600,
        "fx": 700.0,
        "fy": 705.0,
        "cx": 405.2,
        "cy": 297.1,
        "dist": [-0.22, 0.08, 0.0005, -0.0003, -0.01],
        "fps": 30,
        "sensor": "emu-test-vga",
    },
    "target": "dots:9x7:20:d10",
    "render": {"noise": 2.0, "blur": 0.8, "seed": 3},
    "motion": {"views": 12, "tilt_deg": 35, "hold_frames": 4, "move_frames": 2},
    "serial": "EMU-TEST-42",
    "board": "emulator-test",
}

requires_emu = pytest.mark.skipif(
    not EMU.exists(), reason=f"{EMU} is not built (run `make firmware`)"
)


class Emulator:
    """One dotcam-emu process; `port` is its pty (through the --link symlink)."""

    def __init__(
        self,
        workdir: Path,
        store: Path,
        scenario: dict[str, Any] | Path | None = None,
        extra: list[str] | None = None,
    ) -> None:
        workdir.mkdir(parents=True, exist_ok=True)
        if isinstance(scenario, Path):
            scenario_path = scenario
        else:
            scenario_path = workdir / "scenario.json"
            scenario_path.write_text(
                json.dumps(TEST_SCENARIO if scenario is None else scenario)
            )
        self.link = workdir / "port"
        self.truth_path = workdir / "truth.jsonl"
        self.gpio_path = workdir / "gpio"
        args = [
            str(EMU),
            "--scenario",
            str(scenario_path),
            "--store",
            str(store),
            "--link",
            str(self.link),
            "--truth",
            str(self.truth_path),
            "--gpio",
            str(self.gpio_path),
            *(extra or []),
        ]
        self.proc = subprocess.Popen(
            args, stdout=subprocess.PIPE, stderr=subprocess.PIPE
        )
        self.first_line = self._read_first_line(timeout=20.0)
        self.pts = self.first_line.removeprefix("serial port: ").strip()
        self.port = str(self.link)

    def _read_first_line(self, timeout: float) -> str:
        assert self.proc.stdout is not None
        ready, _, _ = select.select([self.proc.stdout], [], [], timeout)
        if not ready:
            self.kill()
            raise RuntimeError("dotcam-emu printed nothing")
        line = self.proc.stdout.readline().decode()
        if not line:
            err = self.proc.stderr.read().decode() if self.proc.stderr else ""
            raise RuntimeError(f"dotcam-emu exited: {err}")
        return line

    def set_write_protect(self, on: bool) -> None:
        self.gpio_path.write_text(f"write_protect={int(on)}\n")

    def trigger(self) -> None:
        os.kill(self.proc.pid, signal.SIGUSR1)

    def truth(self) -> dict[int, dict[str, Any]]:
        """Frame id -> the renderer's truth of that frame."""
        out: dict[int, dict[str, Any]] = {}
        for line in self.truth_path.read_text().splitlines():
            if line.endswith("}"):
                rec = json.loads(line)
                out[rec["frame_id"]] = rec
        return out

    def wait_exit(self, timeout: float) -> int | None:
        try:
            return self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            return None

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGKILL)
            self.proc.wait(timeout=10)

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
            if self.wait_exit(5) is None:
                self.kill()
        for f in (self.proc.stdout, self.proc.stderr):
            if f is not None:
                f.close()

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()


def wait_for(pred: Any, timeout: float, step: float = 0.05) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if pred():
            return True
        time.sleep(step)
    return bool(pred())
