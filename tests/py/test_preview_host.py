"""The host's side of previews without a camera: reassembly by PROTOCOL.md
3.7's rule (a lost chunk drops its frame, never patches it), the request
limits as the camera's codec applies them, the defaults per kind of port,
and where a sensor point falls in a preview."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest

from dotcal.device import preview, protocol
from dotcal.device.preview import PreviewAssembler, PreviewError, PreviewSettings

RNG = np.random.default_rng(5)


def chunks_of(frame_id: int, image: np.ndarray, size: int, scale: int = 2) -> list[dict]:
    flat = image.tobytes()
    h, w = image.shape
    return [
        {
            "frame_id": frame_id,
            "width": w,
            "height": h,
            "scale": scale,
            "offset": o,
            "data": flat[o : o + size],
        }
        for o in range(0, len(flat), size)
    ]


def feed_all(a: PreviewAssembler, chunks: list[dict]) -> list[preview.Preview]:
    return [p for c in chunks if (p := a.feed(c)) is not None]


def image(h: int = 30, w: int = 41) -> np.ndarray:
    return RNG.integers(0, 256, (h, w), dtype=np.uint8)


def test_whole_frames_come_out_as_sent() -> None:
    a = PreviewAssembler()
    imgs = [image(), image(), image(12, 16)]
    got = feed_all(a, [c for k, img in enumerate(imgs) for c in chunks_of(10 + k, img, 100)])
    assert [p.frame_id for p in got] == [10, 11, 12]
    for p, img in zip(got, imgs, strict=True):
        np.testing.assert_array_equal(p.image, img)
        assert (p.width, p.height, p.scale) == (img.shape[1], img.shape[0], 2)
        assert not p.image.flags.writeable
    assert (a.completed, a.dropped, a.chunks) == (3, 0, 13 + 13 + 2)


@pytest.mark.parametrize("lost", [0, 1, 6, 12])
def test_a_lost_chunk_drops_its_frame(lost: int) -> None:
    a = PreviewAssembler()
    first, second = image(), image()
    sent = chunks_of(1, first, 100)
    del sent[lost]
    got = feed_all(a, sent + chunks_of(2, second, 100))
    assert [p.frame_id for p in got] == [2]
    np.testing.assert_array_equal(got[0].image, second)
    assert a.dropped == (0 if lost == 0 else 1)  # without its first chunk frame 1 never started


def test_a_frame_cut_short_by_the_next_is_dropped() -> None:
    a = PreviewAssembler()
    cut = chunks_of(1, image(), 100)[:5]
    nxt = image()
    got = feed_all(a, cut + chunks_of(2, nxt, 100))
    assert [p.frame_id for p in got] == [2]
    assert a.dropped == 1


def test_repeats_and_strangers_drop_the_frame_in_progress() -> None:
    img = image()
    sent = chunks_of(1, img, 100)
    a = PreviewAssembler()
    assert feed_all(a, [*sent[:3], sent[2], *sent[3:]]) == []  # a repeat
    assert a.dropped == 1
    stranger = dict(sent[3], frame_id=9)
    assert feed_all(a, [*sent[:3], stranger, *sent[3:]]) == []  # another frame, not at 0
    other_size = dict(sent[3], width=40)
    assert feed_all(a, [*sent[:3], other_size, *sent[3:]]) == []
    assert a.dropped == 3
    assert [p.frame_id for p in feed_all(a, sent)] == [1]  # and then a whole one again


def test_settings_refuse_exactly_what_the_codec_refuses() -> None:
    widths, rates, chunks = (0, 15, 16, 640, 1024, 1025), (0, 1, 5000, 10000, 10001), (0, 63, 64, 4096, 4097)
    for w, r, c in itertools.product(widths, rates, chunks):
        try:
            protocol.encode_payload("PREVIEW", {"max_width": w, "max_rate_mfps": r, "max_chunk": c})
            codec_ok = True
        except ValueError:
            codec_ok = False
        try:
            settings = PreviewSettings(w, r, c)
            host_ok = True
        except PreviewError as exc:
            host_ok = False
            assert "outside" in str(exc)
        assert host_ok == codec_ok, (w, r, c)
        if host_ok:
            assert protocol.decode_payload(
                "PREVIEW", protocol.encode_payload("PREVIEW", settings.fields())
            ) == (settings.fields())
    for s in (preview.OFF, preview.FAST_LINK, preview.UART_921600):
        protocol.encode_payload("PREVIEW", s.fields())


def test_defaults_per_port(tmp_path: Path) -> None:
    uart = tmp_path / "dotcal-CAM1"
    uart.symlink_to("/dev/ttyUSB0")
    gadget = tmp_path / "dotcal-CAM2"
    gadget.symlink_to("/dev/ttyACM0")
    assert preview.defaults_for_port(str(uart)) == preview.UART_921600
    assert preview.defaults_for_port("/dev/ttyAMA0") == preview.UART_921600
    assert preview.defaults_for_port(str(gadget)) == preview.FAST_LINK
    assert preview.defaults_for_port("/dev/pts/7") == preview.FAST_LINK
    assert preview.defaults_for_port("socket://localhost:5000") == preview.FAST_LINK
    # The slow default leaves most of the line to DOTS: under a quarter of 92 160 bytes/s (2592 px sensor).
    s = preview.UART_921600
    f = 2592 // (s.max_width + 1) + 1
    pixels = (2592 // f) * (1944 // f)
    per_second = (pixels * (1 + 1 / 254) + 35 * -(-pixels // s.max_chunk)) * s.max_rate_mfps / 1000
    assert per_second < 92160 / 4


def test_sensor_points_in_preview_pixels() -> None:
    p = preview.Preview(1, 4, np.zeros((10, 20), np.uint8))
    # preview pixel (3, 2) is the mean of sensor pixels 12..15 x 8..11, centred at (13.5, 9.5)
    assert p.from_sensor(13.5, 9.5) == (3.0, 2.0)
    assert p.from_sensor(1.5, 1.5) == (0.0, 0.0)
    assert preview.Preview(1, 1, np.zeros((2, 2), np.uint8)).from_sensor(5.0, 7.25) == (5.0, 7.25)
