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
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from rich.console import Console
from rich.live import Live
from rich.table import Table

from dotcal import _native
from dotcal.calibrate import to_json
from dotcal.flash import calibration_record, flash_and_verify, plane_pose
from dotcal.link import LinkError, Session
from dotcal.live import AutoCapture, collect_views, views_for_solver
from dotcal.protocol import DetectStatus, Message


def _bar(fraction: float, width: int = 20) -> str:
    n = int(round(max(0.0, min(1.0, fraction)) * width))
    return "#" * n + "-" * (width - n)


def _progress_table(auto: AutoCapture, msg: Message, target_views: int) -> Table:
    t = Table.grid(padding=(0, 1))
    f = msg.fields
    state = "board found" if f["status"] == DetectStatus.FOUND else "no board"
    t.add_row("views", f"{len(auto.views)} / {target_views}", f"(frame {f['frame_id']}, {state})")
    cov = auto.coverage()
    for name, value in cov.as_dict().items():
        t.add_row(name, _bar(value), f"{value:.0%}")
    t.add_row("duplicates", str(auto.rejected_duplicates), "rejected")
    return t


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
    console: Console | None = None,
) -> dict[str, Any]:
    """Collects, solves and (optionally) flashes; returns the JSON dict."""
    console = console or Console(stderr=True)
    with Session(port) as s:
        info = s.hello()
        width, height = info["width"], info["height"]
        with Live(console=console, transient=True, refresh_per_second=8) as live:

            def show(auto: AutoCapture, msg: Message) -> None:
                live.update(_progress_table(auto, msg, views))

            auto = collect_views(
                s,
                target,
                views,
                width=width,
                height=height,
                timeout_s=timeout_s,
                stop_on_coverage=True,
                on_progress=show,
            )
        if len(auto.views) < 3:
            raise LinkError(f"{port}: only {len(auto.views)} views captured")
        raw = _native.calibrate(
            views_for_solver(auto),
            target,
            width,
            height,
            model=model,
            fix=list(fix),
            bias_correction=bias_correction,
        )
        result = to_json(raw, [f"frame {v.frame_id}" for v in auto.views])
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
            pose = plane_pose(raw["camera"], target, auto.views[-1].dots) if plane_view else None
            record = calibration_record(raw["camera"], info["serial"], info["calib_sequence"] + 1, pose=pose)
            stored = flash_and_verify(s, record)
            same = all(abs(stored[k] - raw["camera"][k]) < 1e-6 for k in ("fx", "fy", "cx", "cy")) and all(
                abs(a - b) < 1e-9 for a, b in zip(stored["dist"], raw["camera"]["dist"], strict=False)
            )
            if not same:
                raise LinkError(f"{port}: the values read back differ from the calibration written")
            result["flash"] = {
                "written": True,
                "verified": True,
                "sequence": stored["sequence"],
                "crc": f"{stored['crc']:08x}",
                "record_bytes": len(record),
                "work_plane": "last view" if pose is not None else None,
            }
    return result
