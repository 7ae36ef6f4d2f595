"""Previews end to end against dotcam-emu over its pty (PROTOCOL.md 3.7): off
unless asked for, the size asked for, exactly the rendered frame downscaled
(the emulator writes the frames it rendered, --frames), following the board
as it moves, stopped by an off request, and refused with a NAK and its code
when malformed or over the limits."""

from __future__ import annotations

import struct
import time
from pathlib import Path

import numpy as np
import pytest

from dotcal.device.link import Session
from dotcal.device.preview import Preview, PreviewSettings
from dotcal.device.protocol import MessageType, NakCode
from emu_util import EVENT_TIMEOUT_S, TEST_SCENARIO, Emulator, raw_answer

TARGET = TEST_SCENARIO["target"]
W, H = TEST_SCENARIO["camera"]["width"], TEST_SCENARIO["camera"]["height"]


@pytest.fixture
def emu(tmp_path: Path):
    frames = tmp_path / "frames"
    frames.mkdir()
    with Emulator(tmp_path / "emu", tmp_path / "store", extra=["--frames", str(frames)]) as e:
        e.frames_dir = frames  # type: ignore[attr-defined]
        yield e


def rendered_frame(emu: Emulator, frame_id: int) -> np.ndarray:
    path = emu.frames_dir / f"{frame_id}.pgm"  # type: ignore[attr-defined]
    assert path.is_file(), f"the emulator wrote no {path}"
    data = path.read_bytes()
    header = f"P5\n{W} {H}\n255\n".encode()
    assert data.startswith(header) and len(data) == len(header) + W * H
    return np.frombuffer(data[len(header) :], dtype=np.uint8).reshape(H, W)


def box_downscale(img: np.ndarray, f: int) -> np.ndarray:
    """PROTOCOL.md 3.7's preview of img at scale f, with numpy."""
    h, w = img.shape[0] // f, img.shape[1] // f
    sums = img[: h * f, : w * f].astype(np.int64).reshape(h, f, w, f).sum(axis=(1, 3))
    return ((sums + f * f // 2) // (f * f)).astype(np.uint8)


def streaming(s: Session, rate_mfps: int) -> None:
    s.set_target(TARGET)
    s.start_stream(max_rate_mfps=rate_mfps)


def test_off_unless_asked(emu: Emulator) -> None:
    with Session(emu.port) as s:
        streaming(s, 10000)
        for _ in range(15):
            s.next_dots(timeout=EVENT_TIMEOUT_S)
        s.drain(0.2)
        assert s.preview_frames.chunks == 0
        assert s.latest_preview is None


def test_preview_has_the_size_asked_for_and_is_the_frame_downscaled(emu: Emulator) -> None:
    with Session(emu.port) as s:
        streaming(s, 5000)
        cases = [(200, 4, 4096), (800, 1, 4096), (799, 2, 512), (123, 7, 64)]
        for width, scale, chunk in cases:
            assert (s.request_preview(PreviewSettings(width, 10000, chunk))) == (W // scale, H // scale)
            for _ in range(2):
                p = s.next_preview(timeout=EVENT_TIMEOUT_S)
                assert p.scale == scale
                assert (p.width, p.height) == (W // scale, H // scale)
                assert p.width <= width
                np.testing.assert_array_equal(p.image, box_downscale(rendered_frame(emu, p.frame_id), scale))
        s.stop_preview()
        s.stop_stream()


def darkness_follows_the_dots(p: Preview, truth: dict) -> float:
    """The fraction of neighbouring dot pairs, by the renderer's truth, whose
    centres are darker in the preview than the paper midway between them."""
    dots = {(d[0], d[1]): d for d in truth["dots"] if d[8] == 1}

    def at(u: float, v: float) -> int:
        x, y = (round(c) for c in p.from_sensor(u, v))
        return int(p.image[min(max(y, 0), p.height - 1), min(max(x, 0), p.width - 1)])

    darker = pairs = 0
    for (row, col), d in dots.items():
        e = dots.get((row, col + 1))
        if e is None:
            continue
        pairs += 1
        paper = at((d[2] + e[2]) / 2, (d[3] + e[3]) / 2)
        darker += at(d[2], d[3]) < paper and at(e[2], e[3]) < paper
    assert pairs > 0
    return darker / pairs


def test_preview_follows_the_board(emu: Emulator) -> None:
    """Previews of still frames from two views: each shows its own view's dots
    where the truth puts them, and the two views' previews differ."""
    by_view: dict[int, Preview] = {}
    with Session(emu.port) as s:
        streaming(s, 10000)
        s.request_preview(PreviewSettings(400, 10000, 4096))
        end = time.monotonic() + 4 * EVENT_TIMEOUT_S
        while len(by_view) < 2 and time.monotonic() < end:
            p = s.next_preview(timeout=EVENT_TIMEOUT_S)
            t = emu.truth().get(p.frame_id)
            if t is not None and t["still"]:
                by_view.setdefault(t["view"], p)
        s.stop_stream()
    assert len(by_view) == 2, "no still frames of two views were previewed"
    truth = emu.truth()
    (va, a), (vb, b) = sorted(by_view.items())
    for p in (a, b):
        np.testing.assert_array_equal(p.image, box_downscale(rendered_frame(emu, p.frame_id), p.scale))
        assert darkness_follows_the_dots(p, truth[p.frame_id]) >= 0.9
    assert truth[a.frame_id]["R"] != truth[b.frame_id]["R"]
    # Each view's dots are not where the other view's preview has them.
    assert (
        darkness_follows_the_dots(a, truth[b.frame_id]) < 0.9
        or darkness_follows_the_dots(b, truth[a.frame_id]) < 0.9
    )
    assert not np.array_equal(a.image, b.image)


def test_off_request_stops_previews(emu: Emulator) -> None:
    with Session(emu.port) as s:
        streaming(s, 10000)
        s.request_preview(PreviewSettings(200, 10000, 1024))
        s.next_preview(timeout=EVENT_TIMEOUT_S)
        assert s.request_preview(PreviewSettings(0, 0, 0)) == (0, 0)
        chunks = s.preview_frames.chunks
        for _ in range(15):
            s.next_dots(timeout=EVENT_TIMEOUT_S)
        assert s.preview_frames.chunks == chunks
        assert any("preview" in m.fields["text"] and "off" in m.fields["text"] for m in s.logs)


def raw_preview(s: Session, payload: bytes, seq: int) -> dict:
    """Sends PREVIEW with this payload as is; the camera's ACK or NAK fields."""
    return raw_answer(s, int(MessageType.PREVIEW), seq, payload)


BAD_REQUESTS = [
    # payload, NAK code, a word of its text
    (struct.pack("<HHI", 2000, 4096, 5000), NakCode.BAD_PREVIEW, "max_width 2000"),
    (struct.pack("<HHI", 8, 4096, 5000), NakCode.BAD_PREVIEW, "max_width 8"),
    (struct.pack("<HHI", 640, 8192, 5000), NakCode.BAD_PREVIEW, "max_chunk"),
    (struct.pack("<HHI", 640, 4096, 60000), NakCode.BAD_PREVIEW, "max_rate_mfps"),
    (struct.pack("<HHI", 640, 4096, 0), NakCode.BAD_PREVIEW, "max_rate_mfps"),
    (struct.pack("<HHI", 0, 0, 5000), NakCode.BAD_PREVIEW, "off"),
    (struct.pack("<HHI", 640, 4096, 5000)[:7], NakCode.BAD_FRAME, "ends inside"),
    (struct.pack("<HHI", 640, 4096, 5000) + b"\0", NakCode.BAD_FRAME, "after the last"),
    (b"", NakCode.BAD_FRAME, "ends inside"),
]


def test_bad_requests_get_a_nak_with_its_code(emu: Emulator) -> None:
    with Session(emu.port) as s:
        streaming(s, 10000)
        for seq, (payload, code, text) in enumerate(BAD_REQUESTS, start=4000):
            got = raw_preview(s, payload, seq)
            assert got["type"] == MessageType.NAK, (payload, got)
            assert got["acked_type"] == MessageType.PREVIEW
            assert got["code"] == code, (payload, got)
            assert text in got["text"], (payload, got)
        # Refused means unchanged: previews stay off while the stream goes on,
        for _ in range(8):
            s.next_dots(timeout=EVENT_TIMEOUT_S)
        assert s.preview_frames.chunks == 0
        # and a good request still works afterwards.
        got = raw_preview(s, struct.pack("<HHI", 640, 4096, 5000), 5000)
        assert got["type"] == MessageType.ACK
        assert got["value"] == 400 | (300 << 16)
        assert s.next_preview(timeout=EVENT_TIMEOUT_S).image.shape == (300, 400)
