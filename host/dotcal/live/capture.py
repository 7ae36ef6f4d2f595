"""Live view collection from a streaming camera, for `dotcal calibrate --port`.

The camera streams DOTS frames while an operator moves the board. A view is
captured automatically when the board has been found in consecutive frames
that agree to within `still_px` (the board is still, so there is no motion
blur and no rolling-shutter skew) and its pose is new: a view whose four
corner dots all lie within `duplicate_frac` of the image diagonal of an
already captured view's corners is a near-duplicate and is rejected.

A coded board (`...:coded`) is located from any part of it, so its views may
be partial (the camera's PARTIAL status: at least 20 dots, spanning 4 pitches
both ways): the board can run off the image and put dots into its corners.
A view's "corner dots" are then those of the part seen: the dots at the
extremes of row + col and row - col, which for a whole board are its four
corners.

A captured view keeps averaging the frames of its still spell (up to
`average_frames`, all within `still_px` of the spell's first frame): the
board has not moved, so the mean of N detections has 1/sqrt(N) of one
frame's noise. A board that drifts slowly ends the spell rather than being
smeared into the mean.

Coverage follows ROS camera_calibration's bars: X and Y (where the board's
centre has been, across the image), size (how large it has looked) and skew
(how tilted); each is the fraction of its useful range the views span.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from dotcal import _native
from dotcal.device.link import LinkError, Session
from dotcal.device.protocol import DetectStatus, Message

VIEW_KEYS = ("row", "col", "u", "v", "major", "minor")
#: Each image corner's region: a square of this fraction of the image's shorter side.
CORNER_FRAC = 0.15
#: The corners in the order guidance names them among equals (clockwise from the top left).
CORNER_NAMES = ("top-left", "top-right", "bottom-right", "bottom-left")


@dataclass
class LiveView:
    """One captured view: the DOTS frame's dots as the solver's arrays."""

    frame_id: int
    timestamp_us: int
    dots: dict[str, np.ndarray]
    corners: np.ndarray  # 4 x 2: dots (0,0), (0,last), (last,last), (last,0)
    frames: int = 1  # still frames averaged into dots


@dataclass
class Coverage:
    x: float
    y: float
    size: float
    skew: float

    def as_dict(self) -> dict[str, float]:
        return {"x": self.x, "y": self.y, "size": self.size, "skew": self.skew}

    def sufficient(self, level: float = 0.7) -> bool:
        return min(self.x, self.y, self.size, self.skew) >= level


def corner_counts(
    views: Sequence[dict[str, np.ndarray]], width: int, height: int, frac: float = CORNER_FRAC
) -> dict[str, int]:
    """Dots seen inside each image corner's square (CORNER_FRAC), summed over the views."""
    side = frac * min(width, height)
    counts = dict.fromkeys(CORNER_NAMES, 0)
    for dots in views:
        u = np.asarray(dots["u"], dtype=float)
        v = np.asarray(dots["v"], dtype=float)
        left, right = u < side - 0.5, u > width - 0.5 - side
        top, bottom = v < side - 0.5, v > height - 0.5 - side
        for name, inside in zip(
            CORNER_NAMES, (top & left, top & right, bottom & right, bottom & left), strict=True
        ):
            counts[name] += int(np.count_nonzero(inside))
    return counts


def view_arrays(dots: Sequence[dict[str, Any]]) -> dict[str, np.ndarray]:
    """A DOTS message's dots as the solver's arrays (VIEW_KEYS), one entry a dot."""
    return {k: np.array([d[k] for d in dots], dtype=float) for k in VIEW_KEYS}


def board_corners(dots: dict[str, np.ndarray]) -> np.ndarray:
    """The corner dots (4 x 2, image px) of the part of the board seen, in the board's order
    (0,0), (0,last), (last,last), (last,0): the extremes of row + col and col - row."""
    row, col = dots["row"], dots["col"]
    diagonal, anti = row + col, col - row
    # Ties (a part seen as a diamond, whose sides run along the diagonals) are broken
    # each towards the next corner clockwise, so that no two corners are one dot;
    # lexsort's last key is the primary one.
    picks = (
        np.lexsort((row, diagonal))[0],  # least row + col, then least row
        np.lexsort((-col, -anti))[0],  # most col - row, then most col
        np.lexsort((-row, -diagonal))[0],  # most row + col, then most row
        np.lexsort((col, anti))[0],  # least col - row, then least col
    )
    return np.array([(dots["u"][k], dots["v"][k]) for k in picks])


@dataclass
class AutoCapture:
    """Decides, frame by frame, which views to keep."""

    target: str
    width: int
    height: int
    still_px: float = 0.5
    still_frames: int = 2
    duplicate_frac: float = 0.05
    average_frames: int = 8
    views: list[LiveView] = field(default_factory=list)
    rejected_duplicates: int = 0
    _previous: dict[str, np.ndarray] | None = None
    _still_run: int = 0
    _spell: list[dict[str, np.ndarray]] = field(default_factory=list)
    _open: LiveView | None = None  # the captured view still taking frames

    def __post_init__(self) -> None:
        t = _native.parse_target(self.target)
        self.cols, self.rows = int(t["cols"]), int(t["rows"])
        self.count = self.cols * self.rows
        self.partial = bool(t.get("coded"))  # a coded board's partial views are views

    def usable(self, fields: dict[str, Any]) -> bool:
        """Whether a DOTS frame holds a view: the whole board, or part of a coded one."""
        status, n = fields.get("status"), len(fields.get("dots") or [])
        if status == DetectStatus.FOUND:
            return n == self.count
        return self.partial and status == DetectStatus.PARTIAL and n > 0

    @property
    def settling(self) -> bool:
        """True while the newest view is still averaging its still spell."""
        return self._open is not None

    def offer(self, msg: Message) -> LiveView | None:
        """Feeds one DOTS frame; returns the view when it was captured."""
        f = msg.fields
        if not self.usable(f):
            self._end_spell()
            self._previous = None
            return None
        dots = view_arrays(f["dots"])
        prev, self._previous = self._previous, dots
        if prev is None or not self._same_dots(prev, dots) or self._moved(prev, dots) > self.still_px:
            self._end_spell()
            self._spell = [dots]
            self._still_run = 1
        elif self._moved(self._spell[0], dots) > self.still_px:  # a slow drift
            self._end_spell()
            self._spell = [prev, dots]
            self._still_run = 2
        else:
            self._spell.append(dots)
            self._still_run += 1
        if self._open is not None:
            self._absorb()
            return None
        if self._still_run != self.still_frames:
            return None
        corners = board_corners(dots)
        diag = math.hypot(self.width, self.height)
        for v in self.views:
            if float(np.max(np.linalg.norm(v.corners - corners, axis=1))) < self.duplicate_frac * diag:
                self.rejected_duplicates += 1
                return None
        view = LiveView(int(f["frame_id"]), int(f["timestamp_us"]), dots, corners)
        self.views.append(view)
        self._open = view
        self._absorb()
        return view

    def close(self) -> None:
        """Ends the still spell: the open view keeps the frames it has averaged."""
        self._end_spell()
        self._previous = None

    def _absorb(self) -> None:
        """Averages the spell into the open view; closes it when full."""
        view = self._open
        if view is None:
            return
        spell = self._spell[: self.average_frames]
        view.dots = {k: np.mean([d[k] for d in spell], axis=0) for k in VIEW_KEYS}
        view.frames = len(spell)
        view.corners = board_corners(view.dots)
        if len(spell) >= self.average_frames:
            self._open = None

    def _end_spell(self) -> None:
        self._open, self._spell, self._still_run = None, [], 0

    @staticmethod
    def _same_dots(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> bool:
        return bool(np.array_equal(a["row"], b["row"]) and np.array_equal(a["col"], b["col"]))

    @staticmethod
    def _moved(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> float:
        return float(np.max(np.hypot(b["u"] - a["u"], b["v"] - a["v"])))

    def corners_covered(self) -> bool:
        """Whether dots have been seen in every image corner's square."""
        counts = corner_counts([v.dots for v in self.views], self.width, self.height)
        return all(n > 0 for n in counts.values())

    def coverage(self) -> Coverage:
        if not self.views:
            return Coverage(0.0, 0.0, 0.0, 0.0)
        xs, ys, sizes, skews = [], [], [], []
        diag = math.hypot(self.width, self.height)
        for v in self.views:
            c = v.corners
            xs.append(float(c[:, 0].mean()) / self.width)
            ys.append(float(c[:, 1].mean()) / self.height)
            d1, d2 = c[2] - c[0], c[3] - c[1]
            area = 0.5 * abs(float(d1[0] * d2[1] - d1[1] * d2[0]))
            sizes.append(math.sqrt(area) / diag)
            # Tilt shows as unequal opposite sides of the corner quadrilateral.
            top, bottom = np.linalg.norm(c[1] - c[0]), np.linalg.norm(c[2] - c[3])
            left, right = np.linalg.norm(c[3] - c[0]), np.linalg.norm(c[2] - c[1])
            skews.append(max(abs(top - bottom) / max(top, bottom), abs(left - right) / max(left, right)))

        def span(values: list[float], lo: float, hi: float) -> float:
            return float(min(1.0, (max(values) - min(values)) / (hi - lo)))

        # Useful ranges: centres over the middle 60 % of the image, sizes from
        # a quarter to a half of the diagonal, skew up to 0.3 (about 35 deg).
        return Coverage(
            span(xs, 0.2, 0.8), span(ys, 0.2, 0.8), span(sizes, 0.15, 0.45), min(1.0, max(skews) / 0.3)
        )


Progress = Callable[[AutoCapture, Message], None]

#: How often a cancellable collection looks at its cancel event while it waits
#: for a frame (each look reads what has arrived: a frame waits no longer).
CANCEL_POLL_S = 0.02


class Interrupted(Exception):  # noqa: N818 (not an error: the operator asked to stop)
    """The collection was cancelled (Ctrl-C); the stream has been stopped."""


def _next_dots(session: Session, timeout_s: float, cancel: threading.Event | None) -> Message:
    """session.next_dots(timeout_s), but giving up within CANCEL_POLL_S once `cancel` is set."""
    if cancel is None:
        return session.next_dots(timeout=timeout_s)
    end = time.monotonic() + timeout_s
    while True:
        if cancel.is_set():  # looked at for every frame, even with frames queued
            raise Interrupted(f"{session.port}: stopped while streaming")
        left = end - time.monotonic()
        if session.dots or left <= 0:
            return session.next_dots(timeout=0.0)  # the frame, or the usual "no DOTS frame" error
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
    or `timeout_s` passes with too few views (once all `views` are in, the
    camera going quiet while the last one averages its still spell only ends
    that spell). Once `cancel` is set (Ctrl-C),
    raises Interrupted within about CANCEL_POLL_S; the stream is stopped
    either way."""
    auto = AutoCapture(target, width, height, average_frames=average_frames)
    session.set_target(target)
    session.start_stream("free_run", partial=auto.partial)
    deadline = time.monotonic() + timeout_s
    last_new = time.monotonic()
    try:
        while len(auto.views) < views or auto.settling:
            have = len(auto.views) >= min(min_views, views)
            enough = have and not auto.settling
            # A coded board can reach the image corners, so its coverage includes them.
            covered = auto.coverage().sufficient() and (not auto.partial or auto.corners_covered())
            if enough and stop_on_coverage and covered:
                break
            if enough and time.monotonic() - last_new > idle_stop_s:
                break
            if time.monotonic() > deadline:
                if have:
                    break
                raise LinkError(
                    f"{session.port}: only {len(auto.views)} of {views} views in {timeout_s:.0f} s "
                    "(is the board in view and held still between moves?)"
                )
            try:
                msg = _next_dots(session, 5.0, cancel)
            except LinkError:
                if len(auto.views) < views:
                    raise
                break  # only the last view's averaging was left: it keeps what it has
            if auto.offer(msg) is not None:
                last_new = time.monotonic()
            if on_progress is not None:
                on_progress(auto, msg)
        auto.close()  # a view still averaging (stopped by time or coverage) keeps what it has
    finally:
        session.stop_stream()
    return auto


def views_for_solver(auto: AutoCapture) -> list[dict[str, Any]]:
    return [v.dots for v in auto.views]
