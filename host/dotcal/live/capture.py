"""Live view collection from a streaming camera: the one capture core that `dotcal
calibrate --port`, `dotcal verify` and the browser station all drive.

The camera streams DOTS frames while an operator moves the board. A view is
captured automatically when the board has been found in consecutive frames
that agree to within `still_px` (the board is still, so there is no motion
blur and no rolling-shutter skew) and its pose is new: a view whose quad (the
image positions of its corner dots, dotcal.live.coverage) lies within
`duplicate_frac` of the image diagonal of an already captured view's quad is a
near-duplicate and is rejected.

A view may be partial (the camera's PARTIAL status): a coded board (`...:coded`)
is located from any part of it (at least 20 dots, spanning 4 pitches both
ways), so the board can run off the image and put dots into the image corners;
a plain board is located with a few dots missing (under a clip, in glare, cut
by the frame) when its placement on the board is unambiguous (grid.h).

A captured view keeps averaging the frames of its still spell (up to
`average_frames`, all within `still_px` of the spell's first frame): the
board has not moved, so the mean of N detections has 1/sqrt(N) of one
frame's noise. A board that drifts slowly ends the spell rather than being
smeared into the mean. Stillness is judged on the dots two frames share, so a
dot that flickers in and out (at the border, in glare) does not end the spell;
each dot of the view is the mean of the spell's frames that have it.

`AutoCapture.feed` takes one frame and says what it did with it (Fed); the views'
Coverage is made again only when a view is added, averaged or deleted. `feed_stream`
is the one loop from a session's frames to `feed`; `collect_views` runs it until
enough views are in.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from enum import StrEnum
from typing import Any

import numpy as np

from dotcal import _native
from dotcal.device.link import LinkError, Session
from dotcal.device.protocol import DetectStatus, Message
from dotcal.live.coverage import Coverage, board_quad

VIEW_KEYS = ("row", "col", "u", "v", "major", "minor")


@dataclass(frozen=True)
class LiveView:
    """One captured view: the DOTS frame's dots as the solver's arrays."""

    frame_id: int
    timestamp_us: int
    dots: dict[str, np.ndarray]
    quad: np.ndarray  # 4 x 2: the corner dots' image positions (dotcal.live.coverage.board_quad)
    frames: int = 1  # still frames averaged into dots
    number: int = 0  # the view's number in its AutoCapture (1, 2, ...; never given twice)


class Step(StrEnum):
    """What AutoCapture.feed did with a frame."""

    NO_BOARD = "no board"  # no view in it: no board, or a part the camera could not place
    MOVED = "moved"  # the board moved (or was just found): a still spell starts
    STILL = "still"  # held still, not a view yet (or the views are full)
    DUPLICATE = "duplicate"  # held still in a pose already captured
    CAPTURED = "captured"  # a new view
    AVERAGED = "averaged"  # one more still frame averaged into the newest view


@dataclass(frozen=True)
class Fed:
    """The outcome of one frame: the step, whether the board in it is a part (PARTIAL: a
    coded board's, or a board with a few dots lost), and the view it made or averaged into."""

    step: Step
    partial: bool = False
    view: LiveView | None = None


@dataclass(frozen=True)
class Captured:
    """The views and their coverage as they were at one moment (AutoCapture.snapshot):
    what a solve works on while the capture goes on."""

    views: tuple[LiveView, ...]
    coverage: Coverage


def view_arrays(dots: Sequence[dict[str, Any]]) -> dict[str, np.ndarray]:
    """A DOTS message's dots as the solver's arrays (VIEW_KEYS), one entry a dot."""
    return {k: np.array([d[k] for d in dots], dtype=float) for k in VIEW_KEYS}


class AutoCapture:
    """Decides, frame by frame, which views to keep; holds them and their coverage.

    `limit`: no view is captured while this many are held (a deleted one makes room);
    `first_number`: the number of the first view (then 2, 3, ...)."""

    def __init__(
        self,
        target: str,
        width: int,
        height: int,
        *,
        still_px: float = 0.5,
        still_frames: int = 2,
        duplicate_frac: float = 0.05,
        average_frames: int = 8,
        limit: int | None = None,
        first_number: int = 1,
    ) -> None:
        self.target, self.width, self.height = target, width, height
        self.still_px, self.still_frames, self.duplicate_frac = still_px, still_frames, duplicate_frac
        self.average_frames, self.limit = average_frames, limit
        t = _native.parse_target(target)
        self.cols, self.rows = int(t["cols"]), int(t["rows"])
        self.count = self.cols * self.rows
        # a coded board runs off the image; any board's partial views are views
        self.coded = bool(t.get("coded"))
        self.partial = True
        self.rejected_duplicates = 0
        self._views: list[LiveView] = []
        self.next_number = first_number
        self._previous: dict[str, np.ndarray] | None = None
        self._still_run = 0
        self._spell: list[dict[str, np.ndarray]] = []
        self._open = False  # whether the newest view is still taking frames
        self.coverage = self._measure()

    @property
    def views(self) -> tuple[LiveView, ...]:
        return tuple(self._views)

    @property
    def settling(self) -> bool:
        """True while the newest view is still averaging its still spell."""
        return self._open

    def usable(self, fields: dict[str, Any]) -> bool:
        """Whether a DOTS frame holds a view: the whole board, or a part the camera placed."""
        status, n = fields.get("status"), len(fields.get("dots") or [])
        if status == DetectStatus.FOUND:
            return n == self.count
        return self.partial and status == DetectStatus.PARTIAL and n > 0

    def feed(self, msg: Message) -> Fed:
        """Takes one DOTS frame; says what it did with it."""
        f = msg.fields
        if not self.usable(f):
            self.close()
            return Fed(Step.NO_BOARD)
        partial = f.get("status") == DetectStatus.PARTIAL
        dots = view_arrays(f["dots"])
        prev, self._previous = self._previous, dots
        if prev is None or self._moved(prev, dots) > self.still_px:
            self._end_spell()
            self._spell, self._still_run = [dots], 1
        elif self._moved(self._spell[0], dots) > self.still_px:  # a slow drift
            self._end_spell()
            self._spell, self._still_run = [prev, dots], 2
        else:
            self._spell.append(dots)
            self._still_run += 1
        if self._open:
            return Fed(Step.AVERAGED, partial, self._absorb())
        step = self._capture(dots, f)
        return Fed(step, partial, self._views[-1] if step == Step.CAPTURED else None)

    def _capture(self, dots: dict[str, np.ndarray], f: dict[str, Any]) -> Step:
        if self._still_run != self.still_frames:
            return Step.MOVED if self._still_run == 1 else Step.STILL
        if self.limit is not None and len(self._views) >= self.limit:
            return Step.STILL
        quad = board_quad(dots)
        near = self.duplicate_frac * math.hypot(self.width, self.height)
        if any(float(np.max(np.linalg.norm(v.quad - quad, axis=1))) < near for v in self._views):
            self.rejected_duplicates += 1
            return Step.DUPLICATE
        view = LiveView(int(f["frame_id"]), int(f["timestamp_us"]), dots, quad, number=self.next_number)
        self.next_number += 1
        self._views.append(view)
        self._open = True
        self._absorb()
        return Step.CAPTURED

    def _absorb(self) -> LiveView:
        """Averages the spell into the open (newest) view; closes it when full."""
        spell = self._spell[: self.average_frames]
        dots = _mean_dots(spell)
        view = replace(self._views[-1], dots=dots, quad=board_quad(dots), frames=len(spell))
        self._views[-1] = view
        self._open = len(spell) < self.average_frames
        self.coverage = self._measure()
        return view

    def close(self) -> None:
        """Ends the still spell: the open view keeps the frames it has averaged."""
        self._end_spell()
        self._previous = None

    def snapshot(self) -> Captured:
        """The views as they are now (a view still averaging keeps what it has)."""
        self.close()
        return Captured(self.views, self.coverage)

    def delete(self, number: int) -> bool:
        """Deletes the view of that number; False when there is none."""
        self.close()  # a view still averaging is finished before any is removed
        kept = [v for v in self._views if v.number != number]
        if len(kept) == len(self._views):
            return False
        self._views = kept
        self.coverage = self._measure()
        return True

    def clear(self) -> None:
        """Deletes every view (their numbers are not given again)."""
        self.close()
        self._views, self.rejected_duplicates = [], 0
        self.coverage = self._measure()

    def _measure(self) -> Coverage:
        return Coverage.of(
            [v.dots for v in self._views], [v.quad for v in self._views], self.width, self.height
        )

    def _end_spell(self) -> None:
        self._open, self._spell, self._still_run = False, [], 0

    @staticmethod
    def _moved(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> float:
        """How far the dots two frames share moved (px); infinite when they share too
        few to tell (fewer than SHARED_MIN, or than half the larger frame's dots)."""
        _, ia, ib = np.intersect1d(_dot_keys(a), _dot_keys(b), return_indices=True)
        if len(ia) < max(SHARED_MIN, (max(len(a["u"]), len(b["u"])) + 1) // 2):
            return math.inf
        return float(np.max(np.hypot(b["u"][ib] - a["u"][ia], b["v"][ib] - a["v"][ia])))


#: A still spell needs at least this many dots shared by its frames (a planar board's
#: pose takes four points).
SHARED_MIN = 4


def _dot_keys(dots: dict[str, np.ndarray]) -> np.ndarray:
    """One integer per dot from its (row, col): a board side is at most 100 dots."""
    return np.asarray(dots["row"], dtype=np.int64) * 1000 + np.asarray(dots["col"], dtype=np.int64)


def _mean_dots(frames: Sequence[dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
    """Every dot that any of the frames has, each the mean over the frames that have it,
    in (row, col) order."""
    keys = [_dot_keys(d) for d in frames]
    union, where = np.unique(np.concatenate(keys), return_inverse=True)
    counts = np.bincount(where, minlength=len(union)).astype(float)
    return {
        k: np.bincount(where, weights=np.concatenate([d[k] for d in frames]), minlength=len(union)) / counts
        for k in VIEW_KEYS
    }


#: Called with each frame, what the capture did with it, and the capture.
OnFrame = Callable[[Message, Fed], None]
Progress = Callable[[AutoCapture, Message, Fed], None]

#: How often a loop that also waits on other things (a cancel event, a front end's own
#: work) looks at them while it waits for a frame (each look reads what has arrived:
#: a frame waits no longer).
CANCEL_POLL_S = 0.02


class Interrupted(Exception):  # noqa: N818 (not an error: the operator asked to stop)
    """The collection was cancelled (Ctrl-C); the stream has been stopped."""


class TooFewViewsError(LinkError):
    """The time for collecting ran out with fewer views than asked for."""


def feed_stream(
    session: Session,
    auto: AutoCapture,
    *,
    done: Callable[[], bool],
    on_frame: OnFrame | None = None,
    idle: Callable[[], None] | None = None,
    frame_timeout_s: float | None = 5.0,
    cancel: threading.Event | None = None,
) -> None:
    """The one loop from a session's DOTS frames to views: feeds each frame to `auto`
    (and to `on_frame`) until `done()`. Waiting for a frame gives up after
    `frame_timeout_s` (LinkError; None: never); with `idle` or `cancel`, the wait looks
    every CANCEL_POLL_S at `cancel` (Interrupted once set), runs `idle` (the station's
    commands and previews: only when no frame is waiting, so a preview always comes
    after its frame) and asks `done()` again."""
    while not done():
        msg = _next_dots(session, frame_timeout_s, cancel, idle, done)
        if msg is None:
            return
        fed = auto.feed(msg)
        if on_frame is not None:
            on_frame(msg, fed)


def _next_dots(
    session: Session,
    timeout_s: float | None,
    cancel: threading.Event | None,
    idle: Callable[[], None] | None,
    done: Callable[[], bool],
) -> Message | None:
    """The next DOTS frame, or None once done() while waiting for it."""
    if cancel is None and idle is None:
        return session.next_dots(timeout=timeout_s)
    end = math.inf if timeout_s is None else time.monotonic() + timeout_s
    while True:
        if cancel is not None and cancel.is_set():  # looked at for every frame, even with frames queued
            raise Interrupted(f"{session.port}: stopped while streaming")
        if session.dots:
            return session.next_dots(timeout=0.0)
        if idle is not None:
            idle()
        if done():
            return None
        left = end - time.monotonic()
        if left <= 0:
            return session.next_dots(timeout=0.0)  # the usual "no DOTS frame" error
        session.drain(min(CANCEL_POLL_S, left))


def collect_views(
    session: Session,
    target: str,
    views: int,
    *,
    width: int,
    height: int,
    timeout_s: float = 120.0,
    stop_on_coverage: bool = False,
    min_views: int = 10,
    idle_stop_s: float = 20.0,
    average_frames: int = 8,
    on_progress: Progress | None = None,
    cancel: threading.Event | None = None,
) -> AutoCapture:
    """Streams until `views` views are captured, or coverage is sufficient
    with at least `min_views` (when stop_on_coverage; for a coded board, dots in
    every image corner too), or no new pose has come
    for `idle_stop_s` seconds with at least `min_views` (the operator has shown
    all the poses there are); raises LinkError when the camera stops sending
    or TooFewViewsError when `timeout_s` passes with too few views (once all `views`
    are in, the camera going quiet while the last one averages its still spell only
    ends that spell). Once `cancel` is set (Ctrl-C),
    raises Interrupted within about CANCEL_POLL_S; the stream is stopped
    either way."""
    auto = AutoCapture(target, width, height, average_frames=average_frames)
    session.set_target(target)
    session.start_stream("free_run", partial=auto.partial)
    deadline = time.monotonic() + timeout_s
    last_new = [time.monotonic()]

    def done() -> bool:
        have = len(auto.views) >= min(min_views, views)
        if len(auto.views) >= views and not auto.settling:
            return True
        enough = have and not auto.settling
        # A coded board can reach the image corners, so its coverage includes them.
        cov = auto.coverage
        covered = cov.bars.sufficient() and (not auto.coded or cov.image_corners_filled())
        if enough and ((stop_on_coverage and covered) or time.monotonic() - last_new[0] > idle_stop_s):
            return True
        if time.monotonic() > deadline:
            if have:
                return True
            raise TooFewViewsError(
                f"{session.port}: only {len(auto.views)} of {views} views in {timeout_s:.0f} s "
                "(is the board in view and held still between moves?)"
            )
        return False

    def on_frame(msg: Message, fed: Fed) -> None:
        if fed.step == Step.CAPTURED:
            last_new[0] = time.monotonic()
        if on_progress is not None:
            on_progress(auto, msg, fed)

    try:
        try:
            feed_stream(session, auto, done=done, on_frame=on_frame, cancel=cancel)
        except TooFewViewsError:
            raise
        except LinkError:
            if len(auto.views) < views:
                raise
            # only the last view's averaging was left: it keeps what it has
        auto.close()  # a view still averaging (stopped by time or coverage) keeps what it has
    finally:
        session.stop_stream()
    return auto


def views_for_solver(captured: AutoCapture | Captured) -> list[dict[str, Any]]:
    return [v.dots for v in captured.views]
