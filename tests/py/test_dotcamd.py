"""build/bin/dotcamd (Linux build: PGM-file camera, termios link, A/B store)
over a pty: the same app as the emulator, on another HAL."""

from __future__ import annotations

import os
import select
import subprocess
import time
import tty
from pathlib import Path

import numpy as np

from dotcal import _render
from dotcal.device import protocol
from dotcal.device.protocol import Message, MessageType, NakCode
from dotcal.device.station_key import sign_record
from emu_util import DOTCAMD, EVENT_TIMEOUT_S, built

CAMERA = {
    "width": 640,
    "height": 480,
    "fx": 600.0,
    "fy": 600.0,
    "cx": 319.5,
    "cy": 239.5,
    "skew": 0.0,
    "dist": [],
}
TARGET = "dots:7x5:20:d10"


class MasterLink:
    """The host's end of a pty pair, speaking the protocol directly."""

    def __init__(self, fd: int) -> None:
        self.fd = fd
        self.dec = protocol.FrameDecoder()
        self.seq = 0
        self.inbox: list[Message] = []

    def request(
        self,
        t: MessageType,
        fields: dict | None = None,
        timeout: float = EVENT_TIMEOUT_S,
    ) -> Message:
        self.seq += 1
        os.write(self.fd, protocol.encode_frame(t, self.seq, fields or {}))
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            for m in self.inbox:
                if m.seq == self.seq and m.type != MessageType.DOTS:
                    self.inbox.remove(m)
                    return m
            self.pump(0.1)
        raise TimeoutError(t.name)

    def wait_dots(self, n: int, timeout: float = EVENT_TIMEOUT_S) -> list[Message]:
        """The first n DOTS frames; fails when they do not come at all."""
        end = time.monotonic() + timeout
        dots: list[Message] = []
        while len(dots) < n:
            assert time.monotonic() < end, f"{len(dots)} of {n} DOTS frames"
            self.pump(0.1)
            dots += [m for m in self.inbox if m.type == MessageType.DOTS]
            self.inbox = [m for m in self.inbox if m.type != MessageType.DOTS]
        return dots

    def pump(self, wait: float) -> None:
        if select.select([self.fd], [], [], wait)[0]:
            self.inbox += self.dec.feed(os.read(self.fd, 65536))


def test_dotcamd_serves_files_and_stores(tmp_path: Path) -> None:
    dotcamd = built(DOTCAMD)
    images = tmp_path / "images"
    images.mkdir()
    truth = []
    for k, (rx, z) in enumerate([(0.1, 420.0), (-0.2, 380.0), (0.25, 450.0)]):
        img, t = _render.render_board(CAMERA, TARGET, [rx, 0.1, 0.05], [-60.0, -40.0, z], seed=k)
        (images / f"frame{k:02d}.pgm").write_bytes(
            b"P5\n640 480\n255\n" + np.ascontiguousarray(img).tobytes()
        )
        truth.append(t)
    master, slave = os.openpty()
    tty.setraw(slave)  # what a real serial port would be: no echo, no line editing
    proc = subprocess.Popen(
        [
            dotcamd,
            "--port",
            os.ttyname(slave),
            "--store",
            str(tmp_path / "store"),
            "--images",
            str(images),
            "--serial",
            "BOARD-9",
            "--fps",
            "20",
        ],
        stderr=subprocess.PIPE,
    )
    try:
        assert proc.stderr is not None
        ready = select.select([proc.stderr], [], [], EVENT_TIMEOUT_S)[0]
        assert ready and b"dotcamd: BOARD-9" in proc.stderr.readline()  # started and listening
        link = MasterLink(master)
        info = link.request(MessageType.HELLO, {"host_version": "test"})
        assert info.fields["serial"] == "BOARD-9"
        assert (info.fields["width"], info.fields["height"]) == (640, 480)
        assert info.fields["sensor"] == "pgm-files"
        assert link.request(MessageType.SET_TARGET, {"spec": TARGET}).type == MessageType.ACK
        stream = {
            "mode": "free_run",
            "measure": False,
            "partial": False,
            "max_rate_mfps": 0,
        }
        assert link.request(MessageType.START_STREAM, stream).type == MessageType.ACK
        dots = link.wait_dots(6)
        for m in dots:
            t = truth[(m.fields["frame_id"] - 1) % 3]  # files in name order, round and round
            assert m.fields["status"] == 0
            u = np.array([d["u"] for d in m.fields["dots"]])
            assert np.max(np.abs(u - t["u_contour"])) < 0.3
        rec = protocol.encode_calib(
            {
                "sequence": 1,
                "serial": "BOARD-9",
                "width": 640,
                "height": 480,
                "model": "opencv5",
                "fx": 601.0,
                "fy": 600.5,
                "cx": 320.0,
                "cy": 240.0,
                "skew": 0.0,
                "dist": [0.0] * 5,
                "pose": None,
                "table": None,
            }
        )
        ack = link.request(MessageType.WRITE_CALIB, {"record": rec, "auth_tag": b""})
        assert ack.type == MessageType.ACK and ack.fields["value"] == int.from_bytes(rec[-4:], "little")
        back = link.request(MessageType.READ_CALIB)
        assert back.fields["record"] == rec
        assert len(list((tmp_path / "store").glob("slot_*.bin"))) == 1
        # a station key gates writes on the Linux build too, and survives in
        # its own store beside the calibration's
        key = bytes(range(32))
        ok = link.request(MessageType.PROVISION_KEY, {"key": key, "auth_tag": b""})
        assert ok.type == MessageType.ACK, ok.fields
        rec2 = protocol.encode_calib({**protocol.decode_calib(rec), "sequence": 2})
        refused = link.request(MessageType.WRITE_CALIB, {"record": rec2, "auth_tag": b""})
        assert refused.type == MessageType.NAK
        assert refused.fields["code"] == NakCode.AUTH_FAILED
        signed = link.request(
            MessageType.WRITE_CALIB,
            {"record": rec2, "auth_tag": sign_record(key, rec2)},
        )
        assert signed.type == MessageType.ACK
        assert list((tmp_path / "store" / "key").glob("slot_*.bin"))
    finally:
        proc.terminate()
        proc.wait(timeout=EVENT_TIMEOUT_S)
        if proc.stderr is not None:
            proc.stderr.close()
        os.close(master)
        os.close(slave)
