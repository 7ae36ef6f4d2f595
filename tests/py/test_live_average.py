"""Still-frame averaging in the live capture (dotcal.live.AutoCapture): a view
takes the mean of its still spell, so its noise falls as 1/sqrt(N); a board
that drifts or moves ends the spell and is not smeared into the mean."""

from __future__ import annotations

import numpy as np
import pytest
from dotcal.live import AutoCapture
from dotcal.protocol import DetectStatus, Message, MessageType

W, H = 1280, 960
TARGET = "dots:9x7:20"
COLS, ROWS = 9, 7


def board_at(
    offset_u: float, offset_v: float = 0.0, scale: float = 60.0
) -> dict[str, np.ndarray]:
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
    dots: dict[str, np.ndarray], frame_id: int, noise: float = 0.0, rng=None
) -> Message:
    n = dots["u"].size
    du = rng.normal(0.0, noise, n) if noise else np.zeros(n)
    dv = rng.normal(0.0, noise, n) if noise else np.zeros(n)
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
    return float(
        np.sqrt(
            np.mean(
                (view_dots["u"] - truth["u"]) ** 2 + (view_dots["v"] - truth["v"]) ** 2
            )
        )
    )


@pytest.mark.parametrize("frames", [4, 8, 16])
def test_a_still_spell_is_averaged_and_its_noise_falls(frames: int) -> None:
    rng = np.random.default_rng(5)
    truth = board_at(0.0)
    auto = AutoCapture(TARGET, W, H, average_frames=frames)
    single = AutoCapture(TARGET, W, H, average_frames=1)
    for k in range(frames + 3):  # the spell outlasts the averaging
        msg = frame(truth, k, noise=0.05, rng=rng)
        auto.offer(msg)
        single.offer(msg)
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
        auto.offer(frame(board_at(0.0), fid))
        fid += 1
    assert auto.settling and auto.views[0].frames == 3
    auto.offer(frame(board_at(200.0, 150.0), fid))
    assert not auto.settling
    assert auto.views[0].frames == 3
    assert auto.views[0].dots["u"] == pytest.approx(board_at(0.0)["u"])
    fid += 1
    auto.offer(frame(board_at(200.0, 150.0), fid))
    assert len(auto.views) == 2 and auto.views[1].frames == 2


def test_a_slow_drift_ends_the_spell_instead_of_smearing_the_mean() -> None:
    # 0.15 px a frame: each step is "still" (< 0.5 px), but the spell must
    # not average frames more than 0.5 px from its first
    auto = AutoCapture(TARGET, W, H, still_px=0.5, average_frames=16)
    for k in range(12):
        auto.offer(frame(board_at(0.15 * k), k))
    first = auto.views[0]
    assert first.frames <= 4
    spread = 0.15 * (first.frames - 1)
    assert spread <= 0.5
    assert np.mean(first.dots["u"] - board_at(0.0)["u"]) == pytest.approx(
        spread / 2, abs=1e-9
    )


def test_a_lost_board_ends_the_spell() -> None:
    auto = AutoCapture(TARGET, W, H, average_frames=8)
    for k in range(3):
        auto.offer(frame(board_at(0.0), k))
    lost = Message(MessageType.DOTS, 3, {"status": DetectStatus.NOT_FOUND, "dots": []})
    auto.offer(lost)
    assert not auto.settling and auto.views[0].frames == 3
