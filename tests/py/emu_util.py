"""Starts build/bin/dotcam-emu for end-to-end tests and stops it again; the
scenario's true camera and the `dotcal` command lines those tests share.

A test that needs a program `make firmware` builds and finds it missing fails
with the path; it never skips, so a build that lost a program cannot pass."""

from __future__ import annotations

import json
import os
import select
import signal
import subprocess
import threading
import time
import tty
from pathlib import Path
from typing import Any, Self

import pytest

from dotcal import _native
from dotcal.device.protocol import MessageType

ROOT = Path(__file__).resolve().parents[2]
EMU = ROOT / "build" / "bin" / "dotcam-emu"
DOTCAMD = ROOT / "build" / "bin" / "dotcamd"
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


def second_scenario() -> dict[str, Any]:
    """A second camera beside TEST_SCENARIO's: another lens, noise and serial."""
    sc = json.loads(json.dumps(TEST_SCENARIO))
    sc["camera"].update(fx=760.0, fy=758.0, cx=396.0, cy=305.5, dist=[-0.12, 0.03, -0.0004, 0.0002, 0.0])
    sc["render"]["seed"] = 11
    sc["serial"] = "EMU-TEST-43"
    return sc


#: Deadlines for events (a first line, an answer, a frame; all the views of
#: a calibration): they only bound a hang, so a loaded machine never reaches them.
EVENT_TIMEOUT_S = 60.0
COLLECT_TIMEOUT_S = 600.0


def scenario_camera(scenario: dict[str, Any]) -> dict[str, Any]:
    """The camera a scenario renders with, as a solver camera (the emulator's has no skew)."""
    cam = scenario["camera"]
    return {k: cam[k] for k in ("width", "height", "fx", "fy", "cx", "cy")} | {
        "skew": 0.0,
        "dist": cam["dist"],
    }


def live_calibrate_args(*ports: str, views: int, target: str = TEST_SCENARIO["target"]) -> list[str]:
    """`dotcal calibrate` over these cameras' ports, as CliRunner arguments to add options to."""
    port_args = [arg for port in ports for arg in ("--port", port)]
    return ["calibrate", *port_args, "--target", target, "--views", str(views)]


def cli_stdout(result: Any) -> str:
    """A CliRunner result's standard output alone, where click keeps it apart from stderr."""
    return getattr(result, "stdout", result.output)


def built(program: Path) -> str:
    """The path of a program `make firmware` builds; fails the test naming it
    when it is missing."""
    if not (program.is_file() and os.access(program, os.X_OK)):
        pytest.fail(f"{program} is missing: run `make firmware`", pytrace=False)
    return str(program)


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
            scenario_path.write_text(json.dumps(TEST_SCENARIO if scenario is None else scenario))
        self.link = workdir / "port"
        self.truth_path = workdir / "truth.jsonl"
        self.gpio_path = workdir / "gpio"
        args = [
            built(EMU),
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
        self.proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        self.first_line = self._read_first_line(timeout=EVENT_TIMEOUT_S)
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

    def frames_rendered(self) -> int:
        """How many frames the camera has captured so far (whole lines of its
        truth file): a way to wait for the camera without reading its port."""
        if not self.truth_path.exists():
            return 0
        return self.truth_path.read_bytes().count(b"}\n")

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
    """Polls `pred` until it holds; `timeout` only bounds a hang."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if pred():
            return True
        time.sleep(step)
    return bool(pred())


class HoldingRelay:
    """A pty of its own (`port`) between a host and a camera's port, passing
    bytes both ways, except that the host's first frame of type `hold` and
    everything after it wait until `release()`: a test then knows for certain
    that this request is under way, unanswered, while it acts. `held` is set
    when that frame has arrived. Close it before the camera's port is opened
    directly (two readers would share its bytes)."""

    def __init__(self, camera_port: str, hold: int) -> None:
        from dotcal import _native  # the codec the camera itself uses

        self._cobs_decode = _native.cobs_decode
        self._hold = hold
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave)  # kept open: the master never sees a hang-up
        self.port = os.ttyname(self._slave)
        self._camera = os.open(camera_port, os.O_RDWR | os.O_NOCTTY)
        tty.setraw(self._camera)
        self.held = threading.Event()
        self._release = threading.Event()
        self._stop = threading.Event()
        self._up = bytearray()  # host bytes since the last delimiter
        self._waiting = bytearray()  # held host bytes
        self._holding = False
        self.error: OSError | None = None
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def release(self) -> None:
        self._release.set()

    def _frame_type(self, chunk: bytes) -> int | None:
        try:
            block = self._cobs_decode(chunk)
        except ValueError:
            return None
        return block[1] if len(block) > 1 else None

    def _from_host(self, data: bytes) -> None:
        self._up += data
        while (end := self._up.find(0)) >= 0:
            chunk = bytes(self._up[: end + 1])
            del self._up[: end + 1]
            if not self.held.is_set() and len(chunk) > 1 and self._frame_type(chunk[:-1]) == self._hold:
                self._holding = True
                self.held.set()
            if self._holding:
                self._waiting += chunk
            else:
                _write_all(self._camera, chunk)

    def _run(self) -> None:
        try:
            while not self._stop.is_set():
                if self._holding and self._release.is_set():
                    _write_all(self._camera, bytes(self._waiting))
                    self._waiting.clear()
                    self._holding = False
                fds = [self._master, self._camera]
                ready, _, _ = select.select(fds, [], [], 0.02)
                if self._master in ready:
                    self._from_host(os.read(self._master, 65536))
                if self._camera in ready:
                    _write_all(self._master, os.read(self._camera, 65536))
        except OSError as exc:
            self.error = exc

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=10)
        for fd in (self._master, self._slave, self._camera):
            os.close(fd)
        assert self.error is None, f"relay to the camera failed: {self.error}"

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _write_all(fd: int, data: bytes) -> None:
    view = memoryview(data)
    while view:
        view = view[os.write(fd, view) :]


def raw_answer(session: Any, msg_type: Any, seq: int, payload: bytes) -> dict[str, Any]:
    """Sends one message with this payload as is (no host-side checks) and waits for the
    camera's ACK or NAK to that seq; returns its fields with its "type"."""
    session.send_raw(_native.frame_encode(msg_type, seq, payload))
    end = time.monotonic() + EVENT_TIMEOUT_S
    while time.monotonic() < end:
        session._poll(0.1)
        for m in session._pending:
            if m.seq == seq and m.type in (MessageType.NAK, MessageType.ACK):
                return {"type": m.type, **m.fields}
    raise AssertionError(f"no answer to {msg_type} seq {seq}")


def built_or_skip(env: str, default: str, marker: str, make: str, what: str) -> Path:
    """The folder a slow make target builds (`what`, by `make`): $env when set (absolute,
    or relative to the tree), else ROOT/default. A folder without `marker` skips the test,
    or fails it when $env named that folder: a path given by hand must hold what it says."""
    import pytest

    given = os.environ.get(env)
    out = Path(given) if given else ROOT / default
    out = out if out.is_absolute() else ROOT / out
    if not (out / marker).exists():
        if given:
            pytest.fail(f"{env}={given}: no {what} there ({make})")
        pytest.skip(f"no {what}: {make} (or set {env})")
    return out
