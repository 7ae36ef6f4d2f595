"""Live calibration over a camera's link: the engine behind
`dotcal calibrate --port PORT --target SPEC [--views N] [--flash] [--yes]`.

1. Streams DOTS and shows progress and coverage (rich, on stderr).
2. Captures a view when the board is still and its pose is new
   (dotcal.live.capture.AutoCapture: near-duplicates are rejected).
3. Stops at N views, or when coverage is sufficient (with >= 10 views).
4. Solves with the native solver; the JSON is the `--images` one (views
   are named "frame <id>"); with cross_validate, also the halves of the views.
5. With flash: writes the calibration (with the undistortion table for
   measure mode; the work plane from the last view when plane_view is set),
   reads it back and compares the CRC and the values; then `flashed` is given
   the record (the station log files it). A write that is not proven (the
   record read back differs, or its values are not the calibration's) raises
   LinkError and `flashed` is not called: what the camera holds then is not
   known, so it is never logged as what the camera carries.

A `cancel` event (set on Ctrl-C) ends the run early with dotcal.live.capture.Interrupted:
within a frame's wait while collecting (the stream is stopped), after the
solve, and before flashing; a flash already under way is finished (the
camera's store is power-safe, but a verified write is better than a
question).
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Sequence
from contextlib import nullcontext
from dataclasses import dataclass
from typing import Any

from rich.console import Console

from dotcal import _native
from dotcal.calibration import crossval
from dotcal.calibration.crossval import Solve
from dotcal.calibration.solve import to_json
from dotcal.device.flash import flash_and_verify
from dotcal.device.link import LinkError, Session
from dotcal.device.protocol import Message
from dotcal.device.record import Pose, calibration_record, plane_pose
from dotcal.live.capture import AutoCapture, Captured, Fed, Interrupted, Step, collect_views, views_for_solver
from dotcal.live.display import Display, SingleDisplay
from dotcal.live.guidance import guidance_for


def calibrate_over_port(
    port: str,
    target: str,
    views: int = 20,
    *,
    flash: bool = False,
    confirm: Callable[[str, dict[str, Any]], bool] | None = None,
    flashed: Callable[[dict[str, Any], bytes], None] | None = None,
    model: str = "opencv5",
    fix: Sequence[str] = ("skew",),
    bias_correction: bool = True,
    plane_view: bool = True,
    timeout_s: float = 300.0,
    average_frames: int = 8,
    console: Console | None = None,
    display: Display | None = None,
    cancel: threading.Event | None = None,
    cross_validate: bool = False,
) -> dict[str, Any]:
    """Collects, solves and (optionally) flashes; returns the JSON dict. With
    cross_validate, the halves of the views are solved and compared before the flash
    (result["cross_validation"], dotcal.calibration.crossval).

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

            def show(auto: AutoCapture, msg: Message, fed: Fed) -> None:
                captured[0] = len(auto.views)
                display.frame(port, guidance_for(auto, msg.fields, views), fed.step == Step.CAPTURED)

            try:
                auto = collect_views(
                    s,
                    target,
                    views,
                    width=width,
                    height=height,
                    timeout_s=timeout_s,
                    stop_on_coverage=True,
                    # two halves, each with enough views for its own per-view uncertainty
                    min_views=max(10, 2 * crossval.MIN_VIEWS) if cross_validate else 10,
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
            solved = solve_views(
                auto.snapshot(), target, info, port, model=model, fix=fix, bias_correction=bias_correction
            )
            check("after solving")
            raw, result = solved.raw, solved.result
            if cross_validate:
                display.state(port, "cross-validating: solving halves of the views")
                crossval.cross_validate_into(result, len(auto.views), solved.solve, model)
                check("after cross-validating")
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
                result["flash"], record = write_and_verify(s, raw["camera"], info, pose)
                if flashed is not None:
                    flashed(result, record)
        return result


@dataclass
class Solved:
    """A live solve: the solver's own result (its camera is what a flash writes), the
    JSON dict the CLI prints, and how to solve any subset of the views again."""

    raw: dict[str, Any]
    result: dict[str, Any]
    solve: Solve


def solve_views(
    captured: Captured,
    target: str,
    info: dict[str, Any],
    port: str,
    *,
    model: str = "opencv5",
    fix: Sequence[str] = ("skew",),
    bias_correction: bool = True,
) -> Solved:
    """Solves the captured views (named "frame <id>") of the camera `info` (its HELLO
    answer) describes; the result carries the port, serial, firmware and coverage."""
    solver_views = views_for_solver(captured)
    names = [f"frame {v.frame_id}" for v in captured.views]
    width, height = info["width"], info["height"]

    def solve_raw(indices: Sequence[int], lens_model: str) -> dict[str, Any]:
        part = [solver_views[i] for i in indices]
        return _native.calibrate(
            part, target, width, height, model=lens_model, fix=list(fix), bias_correction=bias_correction
        )

    def solve(indices: Sequence[int], lens_model: str) -> dict[str, Any]:
        return to_json(solve_raw(indices, lens_model), [names[i] for i in indices])

    raw = solve_raw(range(len(solver_views)), model)
    result = to_json(raw, names)
    for entry, v in zip(result["views"], captured.views, strict=True):
        entry["frames_averaged"] = v.frames
    result["port"] = port
    result["camera_serial"] = info["serial"]
    result["firmware"] = info.get("firmware_version")
    result["coverage"] = captured.coverage.bars.as_dict()
    return Solved(raw, result, solve)


def write_and_verify(
    s: Session, camera: dict[str, Any], info: dict[str, Any], pose: Pose | None
) -> tuple[dict[str, Any], bytes]:
    """Writes the calibration (with the work plane's pose, if any) as the
    camera's next sequence, reads it back and compares; the "flash" entry and
    the record's bytes."""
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
    }, record
