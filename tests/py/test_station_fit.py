"""A station panel makes its preview smaller when the link cannot carry it (most previews of
a window broke off), says so, and leaves a preview that arrives alone."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from dotcal.device.preview import PreviewAssembler, PreviewSettings
from dotcal.storage.station import StationLog
from dotcal.ui.camera import FIT_WINDOW_S, CameraPanel, StationJob


class _Link:
    """What the panel reads of a session here: its preview counters and its requests."""

    def __init__(self) -> None:
        self.preview_frames = PreviewAssembler()
        self.requests: list[PreviewSettings] = []

    def request_preview(self, settings: PreviewSettings) -> tuple[int, int]:
        self.requests.append(settings)
        return settings.max_width, settings.max_width * 3 // 4


def _window(panel: CameraPanel, link: _Link, t: float, completed: int, dropped: int) -> float:
    link.preview_frames.completed += completed
    link.preview_frames.dropped += dropped
    t += FIT_WINDOW_S + 0.01
    panel._fit_preview_to_link(link, t)  # type: ignore[arg-type]
    return t


def test_a_preview_the_link_cannot_carry_is_halved_until_it_arrives(tmp_path: Path) -> None:
    states: list[dict[str, Any]] = []
    job = StationJob("dots:9x7:20", 12, StationLog("st", None, str(tmp_path / "log.db")), tmp_path)
    panel = CameraPanel(0, "/dev/pts/7", job, lambda _i, event: states.append(event))  # type: ignore[arg-type]
    link = _Link()
    assert panel.settings.max_width == 640
    t = 100.0
    panel._fit_preview_to_link(link, t)  # type: ignore[arg-type]  # starts the first window
    t = _window(panel, link, t, completed=1, dropped=6)
    assert [r.max_width for r in link.requests] == [320]
    assert link.requests[0].max_rate_mfps == 5000 and link.requests[0].max_chunk == 4096
    assert "320 px wide to fit the link: 1 of 7 previews arrived whole" in states[-1]["message"]
    assert states[-1]["preview"]["max_width"] == 320
    t = _window(panel, link, t, completed=9, dropped=1)  # it fits now: left alone
    t = _window(panel, link, t, completed=0, dropped=1)  # one broken preview is no pattern
    assert [r.max_width for r in link.requests] == [320]
    t = _window(panel, link, t, completed=0, dropped=4)
    assert [r.max_width for r in link.requests] == [320, 160]
    t = _window(panel, link, t, completed=0, dropped=4)  # never below SMALLEST_FIT_WIDTH
    assert [r.max_width for r in link.requests] == [320, 160]
