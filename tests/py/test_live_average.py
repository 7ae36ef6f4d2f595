"""Still-frame averaging in the live capture (dotcal.live.capture.AutoCapture): a view
takes the mean of its still spell, so its noise falls as 1/sqrt(N); a board
that drifts or moves ends the spell and is not smeared into the mean."""

from __future__ import annotations

import numpy as np
import pytest

from dotcal.device.link import LinkError
from dotcal.device.protocol import DetectStatus, Message, MessageType
from dotcal.live.capture import AutoCapture, collect_views

W, H = 1280, 960
TARGET = "dots:9x7:20"
COLS, ROWS = 9, 7


def board_at(offset_u: float, offset_v: float = 0.0, scale: float = 60.0) -> dict[str, np.ndarray]:
    rr, cc = np.mgrid[0:ROWS, 0:COLS]
    return {
        "row": rr.ravel().astype(float),
        "col": cc.ravel().astype(float),
        "u": 300.0 + offset_u + scale * cc.ravel(),
        "v": 200.0 + offset_v + scale * rr.ravel(),
        "major": np.full(rr.size, 20.0),
        "minor": np.full(rr.size, 18.0),
    }


def frame(
    dots: dict[str, np.ndarray],
    frame_id: int,
    noise: float = 0.0,
    rng: np.random.Generator | None = None,
) -> Message:
    n = dots["u"].size
    if noise and rng is None:
        raise ValueError("noise needs an rng")
    du = rng.normal(0.0, noise, n) if noise and rng is not None else np.zeros(n)
    dv = rng.normal(0.0, noise, n) if noise and rng is not None else np.zeros(n)
    fields = {
        "status": DetectStatus.FOUND,
        "frame_id": frame_id,
        "timestamp_us": frame_id * 66_000,
        "dots": [
            {
                "row": int(dots["row"][i]),
                "col": int(dots["col"][i]),
                "u": float(dots["u"][i] + du[i]),
                "v": float(dots["v"][i] + dv[i]),
                "major": float(dots["major"][i]),
                "minor": float(dots["minor"][i]),
            }
            for i in range(n)
        ],
    }
    return Message(MessageType.DOTS, frame_id, fields)


def rms_error(view_dots: dict[str, np.ndarray], truth: dict[str, np.ndarray]) -> float:
    return float(np.sqrt(np.mean((view_dots["u"] - truth["u"]) ** 2 + (view_dots["v"] - truth["v"]) ** 2)))


@pytest.mark.parametrize("frames", [4, 8, 16])
def test_a_still_spell_is_averaged_and_its_noise_falls(frames: int) -> None:
    rng = np.random.default_rng(5)
    truth = board_at(0.0)
    auto = AutoCapture(TARGET, W, H, average_frames=frames)
    single = AutoCapture(TARGET, W, H, average_frames=1)
    for k in range(frames + 3):  # the spell outlasts the averaging
        msg = frame(truth, k, noise=0.05, rng=rng)
        auto.feed(msg)
        single.feed(msg)
    assert len(auto.views) == 1 and not auto.settling
    view = auto.views[0]
    assert view.frames == frames
    one = rms_error(single.views[0].dots, truth)
    many = rms_error(view.dots, truth)
    # the noise falls as 1/sqrt(N): allow 40 % over the expectation
    assert many < 1.4 * one / np.sqrt(frames)
    assert view.dots["major"] == pytest.approx(truth["major"])


def test_the_view_is_closed_by_motion_and_the_next_pose_is_new() -> None:
    auto = AutoCapture(TARGET, W, H, average_frames=8)
    fid = 0
    for _ in range(3):  # three still frames, then the board moves away
        auto.feed(frame(board_at(0.0), fid))
        fid += 1
    assert auto.settling and auto.views[0].frames == 3
    auto.feed(frame(board_at(200.0, 150.0), fid))
    assert not auto.settling
    assert auto.views[0].frames == 3
    assert auto.views[0].dots["u"] == pytest.approx(board_at(0.0)["u"])
    fid += 1
    auto.feed(frame(board_at(200.0, 150.0), fid))
    assert len(auto.views) == 2 and auto.views[1].frames == 2


def test_a_slow_drift_ends_the_spell_instead_of_smearing_the_mean() -> None:
    # 0.15 px a frame: each step is "still" (< 0.5 px), but the spell must
    # not average frames more than 0.5 px from its first
    auto = AutoCapture(TARGET, W, H, still_px=0.5, average_frames=16)
    for k in range(12):
        auto.feed(frame(board_at(0.15 * k), k))
    first = auto.views[0]
    assert first.frames <= 4
    spread = 0.15 * (first.frames - 1)
    assert spread <= 0.5
    assert np.mean(first.dots["u"] - board_at(0.0)["u"]) == pytest.approx(spread / 2, abs=1e-9)


def test_a_lost_board_ends_the_spell() -> None:
    auto = AutoCapture(TARGET, W, H, average_frames=8)
    for k in range(3):
        auto.feed(frame(board_at(0.0), k))
    lost = Message(MessageType.DOTS, 3, {"status": DetectStatus.NOT_FOUND, "dots": []})
    auto.feed(lost)
    assert not auto.settling and auto.views[0].frames == 3


class _Stream:
    """A Session stand-in for collect_views: plays `frames`, then the camera
    goes quiet (next_dots raises LinkError, as a real Session's timeout)."""

    port = "fake"

    def __init__(self, frames: list[Message]) -> None:
        self.frames = list(frames)
        self.dots: list[Message] = []
        self.stopped = False

    def set_target(self, spec: str) -> None:
        pass

    def start_stream(self, mode: str = "free_run", *, partial: bool = False) -> int:
        assert partial, "the camera's parts of a plain board are views too (placed unambiguously)"
        return 15000

    def stop_stream(self) -> None:
        self.stopped = True

    def drain(self, seconds: float = 0.0) -> None:
        pass

    def next_dots(self, timeout: float | None = None) -> Message:
        if not self.frames:
            raise LinkError(f"{self.port}: no DOTS frame within the timeout")
        return self.frames.pop(0)


def test_the_last_view_is_kept_when_the_stream_stops_while_it_settles() -> None:
    # two poses, each held for 3 frames (fewer than --average 8), then the
    # camera stops sending: the run has its views and must not fail for the
    # last one's unfinished averaging
    frames = [frame(board_at(0.0), k) for k in range(3)]
    frames += [frame(board_at(200.0, 150.0), 3 + k) for k in range(3)]
    stream = _Stream(frames)
    auto = collect_views(stream, TARGET, 2, width=W, height=H, average_frames=8)  # type: ignore[arg-type]
    assert len(auto.views) == 2 and not auto.settling
    assert [v.frames for v in auto.views] == [3, 3]
    assert auto.views[1].dots["u"] == pytest.approx(board_at(200.0, 150.0)["u"])
    assert stream.stopped


def test_a_stream_that_stops_before_the_views_are_in_still_fails() -> None:
    stream = _Stream([frame(board_at(0.0), k) for k in range(3)])
    with pytest.raises(LinkError, match="no DOTS frame"):
        collect_views(stream, TARGET, 2, width=W, height=H, min_views=2)  # type: ignore[arg-type]
    assert stream.stopped


def test_with_still_frames_1_the_first_frame_of_a_spell_is_a_view() -> None:
    # a spell of one frame is still enough when the operator asks for it
    auto = AutoCapture(TARGET, W, H, still_frames=1, average_frames=4)
    auto.feed(frame(board_at(0.0), 0))
    assert len(auto.views) == 1 and auto.views[0].frames == 1 and auto.settling
    for k in range(1, 6):
        auto.feed(frame(board_at(0.0), k))
    assert len(auto.views) == 1 and auto.views[0].frames == 4 and not auto.settling
    auto.feed(frame(board_at(200.0, 150.0), 6))
    assert len(auto.views) == 2 and auto.views[1].frames == 1


def test_verify_views_finish_their_averaging_like_calibrate_views() -> None:
    # dotcal verify captures its views with the same AutoCapture: its last view
    # must average its still spell as the others do, not stop at the 2 frames
    # that captured it (and the camera going quiet then keeps what it has)
    from dotcal.live.verify import capture_views

    frames = [frame(board_at(0.0), k) for k in range(5)]
    frames += [frame(board_at(200.0, 150.0), 5 + k) for k in range(12)]
    got = capture_views(_Stream(frames), TARGET, W, H, 2, timeout_s=10.0)  # type: ignore[arg-type]
    assert [v.frames for v in got] == [5, 8]
    quiet = [frame(board_at(0.0), k) for k in range(5)]
    quiet += [frame(board_at(200.0, 150.0), 5 + k) for k in range(4)]
    got = capture_views(_Stream(quiet), TARGET, W, H, 2, timeout_s=10.0)  # type: ignore[arg-type]
    assert [v.frames for v in got] == [5, 4]
