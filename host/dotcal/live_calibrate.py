"""Live calibration over a camera's link: the engine behind
`dotcal calibrate --port PORT --target SPEC [--views N] [--flash] [--yes]`.

1. Streams DOTS and shows progress and coverage (rich, on stderr).
2. Captures a view when the board is still and its pose is new
   (dotcal.live.AutoCapture: near-duplicates are rejected).
3. Stops at N views, or when coverage is sufficient (with >= 10 views).
4. Solves with the native solver; the JSON is the `--images` one (views
   are named "frame <id>").
5. With flash: writes the calibration (with the undistortion table for
   measure mode; the work plane from the last view when plane_view is set),
   reads it back and compares the CRC and the values.

A `cancel` event (set on Ctrl-C) ends the run early with dotcal.live.Interrupted:
within a frame's wait while collecting (the stream is stopped), after the
solve, and before flashing; a flash already under way is finished (the
camera's store is power-safe, but a verified write is better than a
question).
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager, nullcontext
from types import FrameType
from typing import Any, Protocol, Self

from rich.console import Console
from rich.live import Live
from rich.table import Table

from dotcal import _native
from dotcal.calibrate import to_json
from dotcal.flash import Pose, calibration_record, flash_and_verify, plane_pose
from dotcal.guidance import Guidance, bar, block_map, guidance_for, progress_line
from dotcal.link import LinkError, Session
from dotcal.live import AutoCapture, Interrupted, collect_views, views_for_solver
from dotcal.protocol import Message


class Display(Protocol):
    """Where one camera's progress goes (a rich Live, plain lines, or a
    several-camera table)."""

    def frame(self, port: str, guidance: Guidance, captured: bool) -> None: ...

    def state(self, port: str, text: str) -> None: ...


class CtrlC:
    """While active (in the main thread), Ctrl-C sets `event` instead of raising
    KeyboardInterrupt wherever the main thread happens to be: the cameras see
    the event at their next check, stop their streams and close their ports, and
    a flash under way is never cut short. A second Ctrl-C raises KeyboardInterrupt
    as usual (the operator insists); so does one inside `raising()` (a prompt,
    which waits for the keyboard and checks no event)."""

    def __init__(self) -> None:
        self.event = threading.Event()
        self._previous: Any = None
        self._installed = False
        self._raise = False

    def __enter__(self) -> CtrlC:
        if threading.current_thread() is threading.main_thread():
            self._previous = signal.signal(signal.SIGINT, self._handle)
            self._installed = True
        return self

    def __exit__(self, *exc: object) -> None:
        if self._installed:
            previous = self._previous if self._previous is not None else signal.SIG_DFL
            signal.signal(signal.SIGINT, previous)
            self._installed = False

    def _handle(self, signum: int, frame: FrameType | None) -> None:
        again = self.event.is_set()
        self.event.set()
        if again or self._raise:
            raise KeyboardInterrupt

    @contextmanager
    def raising(self) -> Iterator[None]:
        """Ctrl-C raises KeyboardInterrupt here (and sets the event too)."""
        self._raise = True
        try:
            yield
        finally:
            self._raise = False


def guidance_panel(port: str, g: Guidance) -> Table:
    """The single-camera live display: bars, block map, sharpness, hint."""
    t = Table.grid(padding=(0, 1))
    state = "board found" if g.found else "no board"
    t.add_row("camera", port, "")
    t.add_row("views", f"{g.views} / {g.target_views}", state)
    for name, value in g.coverage.as_dict().items():
        t.add_row(name, bar(value), f"{value:.0%}")
    s = g.sharpness
    t.add_row("sharpness", f"contrast {s.contrast:.0f}, fit residual {s.residual_px:.3f} px", s.quality)
    for i, line in enumerate(block_map(g.grid)):
        t.add_row("image" if i == 0 else "", line, "dots seen per region" if i == 0 else "")
    t.add_row("next", f"[bold]{g.hint}[/bold]", "")
    return t


class _LiveDisplay:
    """A rich Live region while on a terminal (None otherwise), started and
    stopped with the display's `with` block."""

    def __init__(self, console: Console, live: Live | None) -> None:
        self.console = console
        self.live = live if console.is_terminal else None

    def __enter__(self) -> Self:
        if self.live is not None:
            self.live.start()
        return self

    def __exit__(self, *exc: object) -> None:
        if self.live is not None:
            self.live.stop()


class SingleDisplay(_LiveDisplay):
    """One camera: a rich Live panel on a terminal, else one plain line per
    captured view (and per state change)."""

    def __init__(self, console: Console) -> None:
        super().__init__(console, Live(console=console, transient=True, refresh_per_second=8))

    def frame(self, port: str, guidance: Guidance, captured: bool) -> None:
        if self.live is not None:
            self.live.update(guidance_panel(port, guidance))
        elif captured:
            self.console.print(progress_line(port, guidance), highlight=False, soft_wrap=True)

    def state(self, port: str, text: str) -> None:
        if self.live is None:
            self.console.print(f"{port}: {text}", highlight=False, soft_wrap=True)


def calibrate_over_port(
    port: str,
    target: str,
    views: int = 20,
    *,
    flash: bool = False,
    confirm: Callable[[str, dict[str, Any]], bool] | None = None,
    model: str = "opencv5",
    fix: Sequence[str] = ("skew",),
    bias_correction: bool = True,
    plane_view: bool = True,
    timeout_s: float = 300.0,
    average_frames: int = 8,
    console: Console | None = None,
    display: Display | None = None,
    cancel: threading.Event | None = None,
) -> dict[str, Any]:
    """Collects, solves and (optionally) flashes; returns the JSON dict.

    Progress goes to `display` when given (several cameras share one),
    else to a SingleDisplay on `console` (stderr by default). Raises
    Interrupted once `cancel` is set, unless the flash has begun."""
    opened = SingleDisplay(console or Console(stderr=True)) if display is None else nullcontext(display)
    with opened as display:

        def check(stage: str) -> None:
            if cancel is not None and cancel.is_set():
                raise Interrupted(f"{port}: stopped {stage}")

        display.state(port, "connecting")
        with Session(port) as s:
            info = s.hello()
            check("after connecting")
            width, height = info["width"], info["height"]
            display.state(port, f"camera {info['serial']}: collecting {views} views")
            captured = [0]

            def show(auto: AutoCapture, msg: Message) -> None:
                new = len(auto.views) != captured[0]
                captured[0] = len(auto.views)
                display.frame(port, guidance_for(auto, msg.fields, views), new)

            try:
                auto = collect_views(
                    s,
                    target,
                    views,
                    width=width,
                    height=height,
                    timeout_s=timeout_s,
                    stop_on_coverage=True,
                    average_frames=average_frames,
                    on_progress=show,
                    cancel=cancel,
                )
            except Interrupted:
                raise Interrupted(
                    f"{port}: stopped while collecting views ({captured[0]} of {views}), stream stopped"
                ) from None
            check(f"after collecting {len(auto.views)} views")
            if len(auto.views) < 3:
                raise LinkError(f"{port}: only {len(auto.views)} views captured")
            display.state(port, f"solving with {len(auto.views)} views")
            raw = _native.calibrate(
                views_for_solver(auto),
                target,
                width,
                height,
                model=model,
                fix=list(fix),
                bias_correction=bias_correction,
            )
            check("after solving")
            result = to_json(raw, [f"frame {v.frame_id}" for v in auto.views])
            for entry, v in zip(result["views"], auto.views, strict=True):
                entry["frames_averaged"] = v.frames
            result["port"] = port
            result["camera_serial"] = info["serial"]
            result["firmware"] = info.get("firmware_version")
            result["coverage"] = auto.coverage().as_dict()
            if flash:
                # confirm sees the solved result, so the caller can judge it
                # (acceptance thresholds) as well as ask the operator
                question = f"write this calibration into camera {info['serial']} on {port}?"
                if confirm is not None and not confirm(question, result):
                    result.setdefault("flash", {"written": False})
                    return result
                check("before flashing")
                display.state(port, "flashing")
                pose = plane_pose(raw["camera"], target, auto.views[-1].dots) if plane_view else None
                result["flash"] = _write_and_verify(s, raw["camera"], info, pose)
        return result


def _write_and_verify(
    s: Session, camera: dict[str, Any], info: dict[str, Any], pose: Pose | None
) -> dict[str, Any]:
    """Writes the calibration (with the work plane's pose, if any) as the
    camera's next sequence, reads it back and compares; the "flash" entry."""
    record = calibration_record(camera, info["serial"], info["calib_sequence"] + 1, pose=pose)
    stored = flash_and_verify(s, record)
    same = all(abs(stored[k] - camera[k]) < 1e-6 for k in ("fx", "fy", "cx", "cy")) and all(
        abs(a - b) < 1e-9 for a, b in zip(stored["dist"], camera["dist"], strict=False)
    )
    if not same:
        raise LinkError(f"{s.port}: the values read back differ from the calibration written")
    return {
        "written": True,
        "verified": True,
        "sequence": stored["sequence"],
        "crc": f"{stored['crc']:08x}",
        "record_bytes": len(record),
        "work_plane": "last view" if pose is not None else None,
    }


#: USB VID:PID of dotcal cameras: the Linux Foundation's "Multifunction
#: Composite Gadget" (1d6b:0104), which a board's libcomposite gadget setup
#: presents unless it is given its own ID. Override with --usb-id or the
#: DOTCAL_USB_ID environment variable.
DEFAULT_USB_ID = "1d6b:0104"


def parse_usb_id(text: str) -> tuple[int, int]:
    """'1d6b:0104' -> (0x1d6b, 0x0104); ValueError names the bad text."""
    parts = text.strip().lower().split(":")
    try:
        if len(parts) != 2:
            raise ValueError
        vid, pid = (int(p, 16) for p in parts)
        if not (0 <= vid <= 0xFFFF and 0 <= pid <= 0xFFFF):
            raise ValueError
    except ValueError:
        raise ValueError(f"USB id {text!r}: write VID:PID in hex, e.g. {DEFAULT_USB_ID}") from None
    return vid, pid


def discover_ports(usb_id: str = DEFAULT_USB_ID) -> list[str]:
    """Serial ports of attached USB devices with this VID:PID, sorted."""
    from serial.tools import list_ports

    vid, pid = parse_usb_id(usb_id)
    return sorted(p.device for p in list_ports.comports() if p.vid == vid and p.pid == pid)


class MultiDisplay(_LiveDisplay):
    """Several cameras: a rich table with one row per port on a terminal,
    else plain lines prefixed with the port. Threads call frame/state."""

    def __init__(self, console: Console, ports: Sequence[str]) -> None:
        self.rows: dict[str, dict[str, str]] = {p: {"state": "waiting"} for p in ports}
        self.lock = threading.Lock()
        live = Live(self._table(), console=console, transient=True, refresh_per_second=4)
        super().__init__(console, live)

    def _table(self) -> Table:
        t = Table(title="cameras")
        for col in ("port", "state", "views", "X", "Y", "size", "skew", "contrast", "next"):
            t.add_column(col, no_wrap=True, overflow="ellipsis")
        for port, row in self.rows.items():
            t.add_row(
                port, *(row.get(k, "") for k in ("state", "views", "x", "y", "size", "skew", "sharp", "hint"))
            )
        return t

    def frame(self, port: str, guidance: Guidance, captured: bool) -> None:
        c, s = guidance.coverage, guidance.sharpness
        with self.lock:
            self.rows[port].update(
                views=f"{guidance.views}/{guidance.target_views}",
                x=f"{c.x:.0%}",
                y=f"{c.y:.0%}",
                size=f"{c.size:.0%}",
                skew=f"{c.skew:.0%}",
                sharp=f"{s.contrast:.0f}",
                hint=guidance.hint,
            )
            if self.live is not None:
                self.live.update(self._table())
            elif captured:
                self.console.print(progress_line(port, guidance), highlight=False, soft_wrap=True)

    def state(self, port: str, text: str) -> None:
        with self.lock:
            self.rows[port]["state"] = text
            if self.live is not None:
                self.live.update(self._table())
            else:
                self.console.print(f"{port}: {text}", highlight=False, soft_wrap=True)
