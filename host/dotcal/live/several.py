"""Calibrating one or several cameras live, each judged, logged and flashed on
its own: the engine behind `dotcal calibrate --port ...` (and any other front
end, which supplies its own display and its own way of asking the operator).

Several cameras run one thread and one Session each. A `cancel` event (set on
Ctrl-C) makes every camera still collecting stop its stream and close its port
at its next frame; none is flashed after that, and one already flashing
finishes (within FLASH_GRACE_S).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from dotcal.calibration.accept import Verdict
from dotcal.errors import DotcalError
from dotcal.live.calibrate import Display, calibrate_over_port
from dotcal.live.capture import Interrupted
from dotcal.storage.station import report_folder_name, verdict_of

#: After a cancel, how long to wait for a camera that is not flashing to stop (it
#: looks at the cancel event at least every dotcal.live.capture.CANCEL_POLL_S), and for
#: one that is flashing to finish its write and read-back.
STOP_GRACE_S = 2.0
FLASH_GRACE_S = 20.0

#: (result, camera serial, firmware version) -> the verdict, logged in the station log.
Judge = Callable[[dict[str, Any], str, str | None], Verdict]
#: (judged result, the record written into the camera and read back identical) -> None:
#: logs what the camera now carries.
Flashed = Callable[[dict[str, Any], bytes], None]
#: (question, port) -> whether the operator agrees to the flash.
Ask = Callable[[str, str], bool]


@dataclass(frozen=True)
class LiveJob:
    """What every camera of one live run is asked to do."""

    target: str
    views: int
    average_frames: int
    flash: bool
    yes: bool
    force: bool
    model: str
    fix: list[str]
    bias: bool
    judge: Judge
    flashed: Flashed | None = None
    cross_validate: bool = False


def calibrate_camera(
    port: str,
    job: LiveJob,
    *,
    ask: Ask | None = None,
    display: Display | None = None,
    cancel: threading.Event | None = None,
) -> dict[str, Any]:
    """One camera, judged (and logged) whether or not it is flashed. A calibration
    that FAILs is flashed only with job.force; one that may be flashed is, with
    job.yes or when `ask` agrees (no `ask`: not flashed). Raises Interrupted once
    `cancel` is set, unless the flash has begun."""

    def decide(question: str, result: dict[str, Any]) -> bool:
        verdict = job.judge(result, result.get("camera_serial", "unknown"), result.get("firmware"))
        if not verdict.passed and not job.force:
            result["flash"] = {"written": False, "reason": "FAIL: " + "; ".join(verdict.failures)}
            return False
        if job.yes:
            return True
        return ask is not None and ask(question, port)

    result = calibrate_over_port(
        port,
        job.target,
        job.views,
        flash=job.flash,
        confirm=decide,
        flashed=job.flashed,
        model=job.model,
        fix=job.fix,
        bias_correction=job.bias,
        average_frames=job.average_frames,
        display=display,
        cancel=cancel,
        cross_validate=job.cross_validate,
    )
    result["target"] = job.target
    if "acceptance" not in result:  # not flashing: judge and log all the same
        job.judge(result, result.get("camera_serial", "unknown"), result.get("firmware"))
    return result


class _Tracked:
    """Forwards to the shared display and remembers each camera's last state,
    so that after a cancel the cameras that are flashing can be waited for."""

    def __init__(self, display: Display) -> None:
        self.display = display
        self.states: dict[str, str] = {}

    def frame(self, port: str, guidance: Any, captured: bool) -> None:
        self.display.frame(port, guidance, captured)

    def state(self, port: str, text: str) -> None:
        self.states[port] = text
        self.display.state(port, text)


def calibrate_several(
    ports: Sequence[str], job: LiveJob, display: Display, cancel: threading.Event
) -> list[dict[str, Any]]:
    """Every camera at once; one result per port, in the order given. A camera that
    failed has {"port", "error"}, one that was stopped {"port", "interrupted"} (both
    with "acceptance": None); one camera's fault never loses the others' results."""
    results: dict[str, dict[str, Any]] = {}
    tracked = _Tracked(display)

    def one(port: str) -> None:
        try:
            result = calibrate_camera(port, job, display=tracked, cancel=cancel)
        except Interrupted as exc:
            tracked.state(port, "interrupted")
            results[port] = {
                "port": port,
                "interrupted": str(exc).removeprefix(f"{port}: "),
                "acceptance": None,
            }
            return
        except (DotcalError, ValueError, OSError) as exc:
            tracked.state(port, f"error: {exc}")
            results[port] = {"port": port, "error": str(exc), "acceptance": None}
            return
        except Exception as exc:  # one camera's fault must not lose the others' results
            text = f"{port}: {type(exc).__name__}: {exc}"
            tracked.state(port, f"error: {text}")
            results[port] = {"port": port, "error": text, "acceptance": None}
            return
        tracked.state(port, "PASS" if result["acceptance"]["passed"] else "FAIL")
        results[port] = result

    # daemon threads: after a cancel, one stuck in a camera's timeout must not hold the exit
    threads = [threading.Thread(target=one, args=(p,), daemon=True, name=p) for p in ports]
    for t in threads:
        t.start()
    _join(threads, cancel, tracked)
    for p in ports:
        if p not in results:  # did not stop within the grace time
            results[p] = {
                "port": p,
                "interrupted": f"still {tracked.states.get(p, 'busy')}",
                "acceptance": None,
            }
    return [results[p] for p in ports]


def _join(threads: list[threading.Thread], cancel: threading.Event, display: _Tracked) -> None:
    """Waits for the camera threads; once cancelled, only so long (STOP_GRACE_S, or
    FLASH_GRACE_S for a camera that is flashing)."""
    stop_by: float | None = None
    while any(t.is_alive() for t in threads):
        if cancel.is_set() and stop_by is None:
            stop_by = time.monotonic() + STOP_GRACE_S
        if stop_by is not None:
            busy = [t for t in threads if t.is_alive()]
            flashing = [t for t in busy if display.states.get(t.name) == "flashing"]
            limit = stop_by + (FLASH_GRACE_S - STOP_GRACE_S if flashing else 0.0)
            if time.monotonic() > limit:
                return
        for t in threads:
            t.join(0.05)


def write_reports(results: Sequence[dict[str, Any]], report_dir: str, pixel_um: float | None) -> None:
    """One report folder per judged camera, named by its serial; sets result["report"]."""
    from dotcal.report.html import write_report

    for r in results:
        if r.get("acceptance") is None:
            continue
        name = report_folder_name(r.get("camera_serial", r["port"]))
        r["report"] = str(write_report(r, Path(report_dir) / name, verdict=verdict_of(r), pixel_um=pixel_um))


def interrupt_summary(results: Sequence[dict[str, Any]], had_reports: bool) -> str:
    """Which cameras had finished (and how) and which were interrupted, on one line."""
    finished, stopped = [], []
    for r in results:
        if "interrupted" in r:
            stopped.append(f"{r['port']} ({r['interrupted']})")
        elif "error" in r:
            finished.append(f"{r['port']} (error)")
        else:
            verdict = "PASS" if r["acceptance"]["passed"] else "FAIL"
            flashed = ", flashed" if (r.get("flash") or {}).get("written") else ""
            finished.append(f"{r['port']} ({verdict}{flashed})")
    parts = [
        "finished: " + (", ".join(finished) or "none"),
        "interrupted: " + (", ".join(stopped) or "none"),
        "nothing flashed after the interrupt",
    ]
    if had_reports:
        parts.append("no reports written")
    return "; ".join(parts)
