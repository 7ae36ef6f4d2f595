"""Previews from the camera (common/PROTOCOL.md 3.7): what to ask for, and
the reassembly of PREVIEW_CHUNK messages into whole downscaled frames.

The camera sends a preview of a frame it detects on as chunks after that
frame's DOTS; a chunk that is lost drops its frame (it is never patched),
and a preview the link could not carry before the next one was due stops
short on the camera's side. ``PreviewAssembler`` applies the protocol's
rule, so what it returns is always one whole frame.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from dotcal.errors import DotcalError

# PROTOCOL.md 3.7 and section 6 (the camera's codec refuses anything else).
MIN_WIDTH, MAX_WIDTH = 16, 1024
MIN_CHUNK, MAX_CHUNK = 64, 4096
MAX_RATE_MFPS = 10000


class PreviewError(DotcalError, ValueError):
    """A preview request outside the protocol's limits."""


@dataclass(frozen=True)
class PreviewSettings:
    """One PREVIEW request: the widest preview, the previews per second x 1000
    and the pixel bytes per chunk. ``OFF`` turns previews off."""

    max_width: int
    max_rate_mfps: int
    max_chunk: int = MAX_CHUNK

    def __post_init__(self) -> None:
        if (self.max_width, self.max_rate_mfps, self.max_chunk) == (0, 0, 0):
            return
        for name, value, lo, hi, unit in (
            ("width", self.max_width, MIN_WIDTH, MAX_WIDTH, "px"),
            ("rate", self.max_rate_mfps, 1, MAX_RATE_MFPS, "mfps (previews per second x 1000)"),
            ("chunk", self.max_chunk, MIN_CHUNK, MAX_CHUNK, "bytes"),
        ):
            if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
                raise PreviewError(f"preview {name} {value!r} is outside {lo}..{hi} {unit}")

    def fields(self) -> dict[str, int]:
        """The PREVIEW message's fields."""
        return {"max_width": self.max_width, "max_chunk": self.max_chunk, "max_rate_mfps": self.max_rate_mfps}


OFF = PreviewSettings(0, 0, 0)
#: USB, the emulator's pty: a 518 x 388 preview of a 2592 x 1944 sensor, 5 a second (about 1 MB/s).
FAST_LINK = PreviewSettings(640, 5000, 4096)
#: A 921600-baud UART (92 KB/s): 152 x 114, once a second, in chunks that hold a DOTS back 6 ms at most.
UART_921600 = PreviewSettings(160, 1000, 512)

# Device names of real UARTs (a USB-serial bridge is one at its far end);
# USB CDC ACM (/dev/ttyACM*), ptys and sockets are fast links.
_UART_PREFIXES = ("ttyS", "ttyAMA", "ttyUSB", "ttyTHS", "ttymxc", "ttySAC", "ttyO", "serial")


def defaults_for_port(port: str) -> PreviewSettings:
    """The default preview for a port: UART_921600 for a UART device (a
    symlink such as /dev/dotcal-SERIAL is followed), FAST_LINK otherwise."""
    if "://" in port:
        return FAST_LINK
    name = os.path.basename(os.path.realpath(port))
    return UART_921600 if name.startswith(_UART_PREFIXES) else FAST_LINK


@dataclass(frozen=True)
class Preview:
    """One whole preview: ``image`` is (height, width) uint8, read-only;
    ``frame_id`` is the frame's DOTS frame_id; one preview pixel is the mean
    of ``scale`` x ``scale`` sensor pixels."""

    frame_id: int
    scale: int
    image: np.ndarray

    @property
    def width(self) -> int:
        return int(self.image.shape[1])

    @property
    def height(self) -> int:
        return int(self.image.shape[0])

    def from_sensor(self, u: float, v: float) -> tuple[float, float]:
        """Where a sensor point (a DOTS centre, px) lies in the preview's pixels."""
        c = (self.scale - 1) / 2
        return (u - c) / self.scale, (v - c) / self.scale


class PreviewAssembler:
    """Joins PREVIEW_CHUNK fields into Previews by PROTOCOL.md 3.7's rule:
    a chunk at offset 0 starts a frame, a chunk at the next offset of the
    frame in progress continues it, anything else drops that frame.
    ``completed`` and ``dropped`` count frames, ``chunks`` the chunks fed."""

    def __init__(self) -> None:
        self._key: tuple[int, int, int, int] | None = None
        self._buf = bytearray()
        self._next = 0
        self.completed = 0
        self.dropped = 0
        self.chunks = 0

    def feed(self, chunk: Mapping[str, Any]) -> Preview | None:
        """The preview this chunk completes, else None."""
        self.chunks += 1
        key = (chunk["frame_id"], chunk["width"], chunk["height"], chunk["scale"])
        data: bytes = chunk["data"]
        offset: int = chunk["offset"]
        if self._key is not None and (key != self._key or offset != self._next):
            self.dropped += 1
            self._key = None
        if self._key is None:
            if offset != 0:
                return None
            self._key = key
            self._buf = bytearray(chunk["width"] * chunk["height"])
            self._next = 0
        self._buf[offset : offset + len(data)] = data
        self._next = offset + len(data)
        if self._next < len(self._buf):
            return None
        frame_id, width, height, scale = key
        image = np.frombuffer(bytes(self._buf), dtype=np.uint8).reshape(height, width)
        self._key = None
        self.completed += 1
        return Preview(frame_id, scale, image)
