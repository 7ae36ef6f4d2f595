"""The capture core every front end drives (dotcal.live.capture): what feed says of each
frame, views known by numbers that are never given twice, a snapshot that later frames
do not change, the coverage made again only when the views change, and the one loop
running a front end's own work only while no frame waits."""

from __future__ import annotations

from collections import deque

import numpy as np
import pytest

from dotcal.device.protocol import DetectStatus, Message, MessageType
from dotcal.live.capture import AutoCapture, Step, feed_stream
from test_live_average import COLS, ROWS, TARGET, H, W, board_at, frame


def _still(auto: AutoCapture, dots: dict[str, np.ndarray], first: int, n: int) -> list[Step]:
    return [auto.feed(frame(dots, first + k)).step for k in range(n)]


def test_feed_says_what_each_frame_did_and_coverage_follows_the_views_only() -> None:
    auto = AutoCapture(TARGET, W, H, average_frames=3)
    empty = auto.coverage
    assert empty.views == 0 and empty.grid.sum() == 0
    lost = Message(MessageType.DOTS, 0, {"status": DetectStatus.NOT_FOUND, "dots": []})
    assert auto.feed(lost).step == Step.NO_BOARD and auto.coverage is empty
    steps = _still(auto, board_at(0.0), 1, 5)
    assert steps == [Step.MOVED, Step.CAPTURED, Step.AVERAGED, Step.STILL, Step.STILL]
    # captured at 2 frames, averaged to 3: made again then, and not for the still frames after
    after_capture = auto.coverage
    assert after_capture.views == 1 and after_capture.grid.sum() == COLS * ROWS
    auto.feed(frame(board_at(0.0), 6))
    assert auto.coverage is after_capture
    # the board lost and held in the same pose again: a duplicate, which changes nothing either
    assert auto.feed(lost).step == Step.NO_BOARD
    assert _still(auto, board_at(0.1), 7, 2) == [Step.MOVED, Step.DUPLICATE]
    assert auto.coverage is after_capture and auto.rejected_duplicates == 1


def test_views_are_deleted_and_cleared_by_number_and_numbers_are_not_given_twice() -> None:
    auto = AutoCapture(TARGET, W, H, average_frames=1)
    for k, offset in enumerate((0.0, 200.0, 400.0)):
        _still(auto, board_at(offset, offset / 2), 10 * k, 2)
    assert [v.number for v in auto.views] == [1, 2, 3]
    assert auto.delete(2) and [v.number for v in auto.views] == [1, 3]
    assert auto.coverage.views == 2
    assert not auto.delete(2)  # gone already
    auto.clear()
    assert auto.views == () and auto.coverage.views == 0 and auto.rejected_duplicates == 0
    _still(auto, board_at(0.0), 100, 2)
    assert [v.number for v in auto.views] == [4]
    later = AutoCapture(TARGET, W, H, first_number=auto.next_number)
    _still(later, board_at(0.0), 0, 2)
    assert [v.number for v in later.views] == [5]


def test_a_snapshot_keeps_the_views_as_they_were() -> None:
    auto = AutoCapture(TARGET, W, H, average_frames=8)
    _still(auto, board_at(0.0), 0, 3)
    snap = auto.snapshot()  # ends the still spell: the view keeps its 3 frames
    assert [v.frames for v in snap.views] == [3] and not auto.settling
    _still(auto, board_at(0.3), 3, 6)  # a new spell of the same pose: a duplicate, no change
    _still(auto, board_at(300.0, 200.0), 10, 6)
    assert len(auto.views) == 2 and [v.frames for v in snap.views] == [3]
    assert snap.coverage.views == 1 and auto.coverage.views == 2


def test_no_view_is_captured_beyond_the_limit_until_one_is_deleted() -> None:
    auto = AutoCapture(TARGET, W, H, average_frames=1, limit=1)
    _still(auto, board_at(0.0), 0, 2)
    assert _still(auto, board_at(300.0, 200.0), 10, 3) == [Step.MOVED, Step.STILL, Step.STILL]
    assert auto.delete(1)  # which ends the still spell, as any change of the views does
    assert _still(auto, board_at(300.0, 200.0), 13, 2) == [Step.MOVED, Step.CAPTURED]


class _Session:
    """Frames that arrive one per drain, each followed by its preview."""

    port = "fake"

    def __init__(self, frames: list[Message]) -> None:
        self.coming = list(frames)
        self.dots: deque[Message] = deque()
        self.previews: deque[int] = deque()

    def drain(self, seconds: float = 0.0) -> None:
        if self.coming:
            msg = self.coming.pop(0)
            self.dots.append(msg)
            self.previews.append(int(msg.fields["frame_id"]))

    def next_dots(self, timeout: float | None = None) -> Message:
        return self.dots.popleft()


def test_the_loop_runs_the_front_ends_work_only_while_no_frame_waits() -> None:
    session = _Session([frame(board_at(0.0), k) for k in range(6)])
    auto = AutoCapture(TARGET, W, H)
    fed: list[int] = []
    previews_seen: list[tuple[int, list[int]]] = []

    def idle() -> None:  # as the station: each preview is drawn with its own frame's dots
        while session.previews:
            p = session.previews.popleft()
            previews_seen.append((p, list(fed)))

    feed_stream(
        session,  # type: ignore[arg-type]
        auto,
        done=lambda: len(previews_seen) == 6,
        on_frame=lambda msg, f: fed.append(int(msg.fields["frame_id"])),
        idle=idle,
        frame_timeout_s=None,
    )
    assert [p for p, _ in previews_seen] == list(range(6))
    assert all(p in seen for p, seen in previews_seen)
    assert len(auto.views) == 1 and auto.views[0].frames == 6  # captured at 2, then 4 averaged


@pytest.mark.parametrize("status", [DetectStatus.FOUND, DetectStatus.PARTIAL])
def test_feed_says_whether_the_board_was_a_part(status: int) -> None:
    coded = AutoCapture("dots:9x7:20:d8:coded", W, H)
    msg = frame(board_at(0.0), 0)
    msg.fields["status"] = status
    assert coded.feed(msg).partial == (status == DetectStatus.PARTIAL)


# ---- still spells judged on the dots two frames share ----


def _without(dots: dict[str, np.ndarray], lost: list[tuple[int, int]]) -> dict[str, np.ndarray]:
    keep = np.ones(len(dots["u"]), dtype=bool)
    for r, c in lost:
        keep &= ~((dots["row"] == r) & (dots["col"] == c))
    return {k: v[keep] for k, v in dots.items()}


def _part(dots: dict[str, np.ndarray], frame_id: int) -> Message:
    msg = frame(dots, frame_id)
    if len(dots["u"]) < COLS * ROWS:
        msg.fields["status"] = DetectStatus.PARTIAL
    return msg


def test_a_dot_flickering_at_the_border_does_not_restart_the_still_spell() -> None:
    board = board_at(0.0)
    # the corner dot (6, 8) is found in every other frame only, as a dot at the border is
    frames = [board if k % 2 == 0 else _without(board, [(ROWS - 1, COLS - 1)]) for k in range(8)]
    auto = AutoCapture(TARGET, W, H, average_frames=6)
    steps = [auto.feed(_part(d, k)).step for k, d in enumerate(frames)]
    assert steps == [Step.MOVED, Step.CAPTURED] + [Step.AVERAGED] * 4 + [Step.STILL] * 2
    (view,) = auto.views
    assert view.frames == 6 and len(view.dots["u"]) == COLS * ROWS  # the flickering dot kept
    # two dots lost in turn, and the board held: still one spell
    turns = [_without(board, [(0, k % 3)]) for k in range(4)]
    other = AutoCapture(TARGET, W, H, average_frames=4)
    assert [other.feed(_part(d, k)).step for k, d in enumerate(turns)] == [
        Step.MOVED,
        Step.CAPTURED,
        Step.AVERAGED,
        Step.AVERAGED,
    ]


def test_each_dot_is_the_mean_of_the_frames_that_have_it() -> None:
    board = board_at(0.0)
    frames = []
    for k in range(4):
        d = {key: v.copy() for key, v in board.items()}
        d["u"] = d["u"] + 0.1 * k  # a still board's noise: 0, 0.1, 0.2, 0.3 px
        frames.append(d if k in (0, 3) else _without(d, [(0, 0)]))
    auto = AutoCapture(TARGET, W, H, average_frames=4)
    for k, d in enumerate(frames):
        auto.feed(_part(d, k))
    dots = auto.views[0].dots
    first = int(np.flatnonzero((dots["row"] == 0) & (dots["col"] == 0))[0])
    other = int(np.flatnonzero((dots["row"] == 3) & (dots["col"] == 4))[0])
    assert dots["u"][first] == pytest.approx(board["u"][0] + 0.15)  # frames 0 and 3
    assert dots["u"][other] == pytest.approx(board["u"][other] + 0.15)  # all four
    assert list(zip(dots["row"], dots["col"], strict=True)) == sorted(
        zip(board["row"], board["col"], strict=True)
    )


def test_a_board_that_moves_while_a_dot_flickers_is_not_still() -> None:
    auto = AutoCapture(TARGET, W, H, average_frames=1)
    steps = []
    for k in range(4):
        d = board_at(2.0 * k)  # 2 px a frame, over still_px
        steps.append(auto.feed(_part(d if k % 2 else _without(d, [(0, 0)]), k)).step)
    assert steps == [Step.MOVED] * 4 and not auto.views


def test_frames_that_share_too_few_dots_are_not_one_spell() -> None:
    # two parts of a coded board at the same place share 3 dots: not enough to tell it held
    board = board_at(0.0)
    top = _without(board, [(r, c) for r in range(3, ROWS) for c in range(COLS)])
    lower = _without(
        board, [(r, c) for r in range(0, 2) for c in range(COLS)] + [(2, c) for c in range(3, COLS)]
    )
    coded = AutoCapture("dots:9x7:20:d8:coded", W, H, average_frames=1)
    steps = [coded.feed(_part(d, k)).step for k, d in enumerate((top, lower, top, lower))]
    assert steps == [Step.MOVED] * 4 and not coded.views
