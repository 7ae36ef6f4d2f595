"""What the station's server and its page agree on: a panel's statuses, the actions the page
may ask for, the fewest views a calibration takes and the preview sizes the operator can
pick. Written here once; the page is sent them (page_constants) in the websocket's hello
and keeps no copy of its own."""

from __future__ import annotations

from enum import StrEnum
from typing import Any

from dotcal.device.preview import FAST_LINK, UART_921600


class Status(StrEnum):
    """What one camera's panel is doing."""

    CONNECTING = "connecting"
    DISCONNECTED = "disconnected"
    STREAMING = "streaming"
    SOLVING = "solving"
    SOLVED = "solved"
    SOLVE_FAILED = "solve failed"
    FLASHING = "flashing"
    FLASHED = "flashed"
    FLASH_FAILED = "flash failed"
    VERIFYING = "verifying"
    VERIFIED = "verified"
    VERIFY_FAILED = "verify failed"
    ERROR = "error"

    @property
    def live(self) -> bool:
        """The camera's port is open and idle enough to take a command."""
        return self not in (Status.CONNECTING, Status.DISCONNECTED, Status.FLASHING, Status.VERIFYING)

    @property
    def busy(self) -> bool:
        """A solve, a flash or a verify is under way: the panel's other buttons wait."""
        return self in (Status.SOLVING, Status.FLASHING, Status.VERIFYING)


class Action(StrEnum):
    """What the page can ask of a camera (POST /api/cameras/N/ACTION)."""

    CALIBRATE = "calibrate"
    ACCEPT = "accept"
    FLASH = "flash"
    VERIFY = "verify"
    CLEAR = "clear"
    DELETE_VIEW = "delete_view"
    PREVIEW = "preview"

    @property
    def needs_camera(self) -> bool:
        """Asked of an absent camera, it is refused, not kept."""
        return self in (Action.FLASH, Action.VERIFY, Action.PREVIEW, Action.CALIBRATE)


#: Views below this make no calibration (the solver needs them for its uncertainty).
MIN_VIEWS = 3
#: The preview sizes the operator can pick: (name, width px, previews per second x 1000).
#: The station starts each camera at its link's default (dotcal.device.preview).
PREVIEW_PRESETS = (
    ("large", FAST_LINK.max_width, FAST_LINK.max_rate_mfps),
    ("medium", FAST_LINK.max_width // 2, 2000),
    ("small", UART_921600.max_width, UART_921600.max_rate_mfps),
)


def page_constants() -> dict[str, Any]:
    """The constants the page works with, as it is sent them."""
    return {
        "statuses": {s.name: s.value for s in Status},
        "actions": {a.name: a.value for a in Action},
        "min_views": MIN_VIEWS,
        "preview_presets": [
            {"label": f"{name} ({width} px, {rate / 1000:g}/s)", "width": width, "rate_mfps": rate}
            for name, width, rate in PREVIEW_PRESETS
        ],
    }
