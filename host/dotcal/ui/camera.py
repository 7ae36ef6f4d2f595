"""One camera of the browser station: a thread that owns the camera's port.

The thread streams DOTS with previews, captures views (dotcal.live.capture.AutoCapture,
as `calibrate --port` does), works out the guidance, and runs what the page asks for
(delete a view, calibrate, flash, verify) between frames, so the port is only ever used
from this one thread. The solve runs on a thread of its own: the preview keeps moving
while it does. A link that fails leaves the panel "disconnected" and the thread tries
the port again every RECONNECT_S, with the views it had kept.

What the page sees is published as two kinds of event through `publish`: the panel's
state (a JSON-able dict, sent whenever it changes) and each preview with the dots of
its own frame drawn in preview pixels (PreviewEvent).
"""

from __future__ import annotations

import dataclasses
import io
import math
import queue
import threading
import time
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from dotcal.camera import Camera
from dotcal.device.link import LinkError, NakError, Session
from dotcal.device.preview import Preview, PreviewSettings, defaults_for_port
from dotcal.device.protocol import Message
from dotcal.device.record import plane_pose
from dotcal.errors import DotcalError
from dotcal.live.calibrate import Solved, solve_views, write_and_verify
from dotcal.live.capture import CORNER_FRAC, AutoCapture, LiveView
from dotcal.live.guidance import guidance_for, next_empty_cell
from dotcal.live.several import StationLog, verdict_of
from dotcal.live.verify import verify_and_log

RECONNECT_S = 1.0
#: Views below this make no calibration (the solver needs them for its uncertainty).
MIN_VIEWS = 3
THUMB_WIDTH = 160
#: DOTS frames kept to meet their previews (a preview follows its frame's DOTS).
_FRAMES_KEPT = 8


@dataclass(frozen=True)
class StationJob:
    """What every camera of the station does."""

    target: str
    views: int
    log: StationLog
    report_dir: Path
    model: str = "opencv5"
    fix: tuple[str, ...] = ("skew",)
    bias: bool = True
    average_frames: int = 8
    preview: PreviewSettings | None = None  # None: the default for each port's link
    verify_views: int = 3


@dataclass(frozen=True)
class PreviewEvent:
    """A preview and the overlay of its frame, in preview pixels."""

    camera: int
    header: dict[str, Any]
    pixels: bytes


Publish = Callable[[int, "dict[str, Any] | PreviewEvent"], None]


@dataclass
class _Run:
    """The calibration of the views as they were when Calibrate was pressed."""

    solved: Solved | None = None
    result: dict[str, Any] | None = None
    report: Path | None = None
    accepted: bool = False
    started: float = field(default_factory=time.monotonic)


class CameraPanel:
    """One camera's thread and the state its panel shows; `command` is called from any
    thread (the web server's), the rest runs on the camera's thread."""

    def __init__(self, index: int, port: str, job: StationJob, publish: Publish) -> None:
        self.index, self.port, self.job, self._publish = index, port, job, publish
        self.settings = job.preview or defaults_for_port(port)
        self._commands: queue.Queue[tuple[str, dict[str, Any]]] = queue.Queue()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._main, daemon=True, name=f"camera {port}")
        self.info: dict[str, Any] | None = None
        self.auto: AutoCapture | None = None
        self.thumbs: dict[int, bytes] = {}
        self._want_thumb: set[int] = set()
        self._frames: OrderedDict[int, tuple[Message, float]] = OrderedDict()  # with when it came (ms)
        self._requested_at_ms = 0.0
        self._last_fields: dict[str, Any] = {}
        self.run: _Run | None = None
        self.state: dict[str, Any] = {"camera": index, "port": port, "status": "connecting", "message": ""}
        self.previews_sent = 0

    # ---- from the web server ------------------------------------------------------------
    def start(self) -> None:
        self._thread.start()

    def stop(self, timeout: float = 5.0) -> None:
        self._stop.set()
        self._thread.join(timeout)

    def command(self, name: str, **args: Any) -> None:
        """Queues a request of the page's (delete_view, clear, calibrate, accept, flash, verify)."""
        self._commands.put((name, args))

    def thumbnail(self, frame_id: int) -> bytes | None:
        return self.thumbs.get(frame_id)

    # ---- the camera's thread --------------------------------------------------------------
    def _main(self) -> None:
        while not self._stop.is_set():
            try:
                with Session(self.port) as s:
                    self._stream(s)
            except (LinkError, OSError) as exc:
                self._set(status="disconnected", message=str(exc))
            except DotcalError as exc:  # a refusal while starting (a target the camera rejects)
                self._set(status="error", message=str(exc))
            self._stop.wait(RECONNECT_S)

    def _stream(self, s: Session) -> None:
        info = s.hello()
        if self.info is not None and info["serial"] != self.info["serial"]:
            self.auto = None  # another camera on this port: the views were of the old one
            self.run = None
        self.info = info
        if self.auto is None:
            self.auto = AutoCapture(
                self.job.target, info["width"], info["height"], average_frames=self.job.average_frames
            )
        self._start(s)
        self._set(status="streaming", message="", **self._camera_fields())
        last_state = 0.0
        while not self._stop.is_set():
            self._run_commands(s)
            s.drain(0.02)
            changed = False
            while s.dots:
                msg = s.dots.popleft()
                self._frames[int(msg.fields["frame_id"])] = (msg, time.time() * 1000.0)
                while len(self._frames) > _FRAMES_KEPT:
                    self._frames.popitem(last=False)
                # Views stop at the target (the solve's time grows with them); deleting
                # one makes room for another.
                full = len(self.auto.views) >= self.job.views and not self.auto.settling
                view = None if full else self.auto.offer(msg)
                if view is not None:
                    self._want_thumb.add(view.frame_id)
                    changed = True
                self._last_fields = msg.fields
            while s.previews:
                changed |= self._send_preview(s.previews.popleft())
            now = time.monotonic()
            if changed or now - last_state > 0.5:
                last_state = now
                self._set(**self._guidance())

    def _start(self, s: Session) -> None:
        s.set_target(self.job.target)
        s.start_stream("free_run", partial=self.auto.partial if self.auto else False)
        self._requested_at_ms = time.time() * 1000.0
        s.request_preview(self.settings)

    def _camera_fields(self) -> dict[str, Any]:
        info = self.info or {}
        return {
            "serial": info.get("serial"),
            "width": info.get("width"),
            "height": info.get("height"),
            "firmware": info.get("firmware_version"),
            "target": self.job.target,
            "target_views": self.job.views,
            "corner_frac": CORNER_FRAC,
        }

    def _guidance(self) -> dict[str, Any]:
        auto = self.auto
        assert auto is not None
        g = guidance_for(auto, self._last_fields, self.job.views)
        cell = next_empty_cell(g.grid) if g.next_corner is None and auto.views else None
        return {
            "views": [self._view_entry(v) for v in auto.views],
            "guidance": {
                "hint": g.hint,
                "found": g.found,
                "coverage": g.coverage.as_dict(),
                "grid": g.grid.tolist(),
                "corners": g.corners,
                "next_corner": g.next_corner,
                "next_cell": list(cell) if cell is not None else None,
                "sharpness": g.sharpness.quality,
                "rejected_duplicates": auto.rejected_duplicates,
            },
        }

    def _view_entry(self, v: LiveView) -> dict[str, Any]:
        return {
            "frame_id": v.frame_id,
            "dots": len(v.dots["u"]),
            "frames": v.frames,
            "thumb": v.frame_id in self.thumbs,
        }

    def _send_preview(self, p: Preview) -> bool:
        """Publishes one preview with its frame's overlay; True when it gave a view its thumbnail."""
        msg, dots_at_ms = self._frames.get(p.frame_id, (None, None))
        dots = (msg.fields.get("dots") or []) if msg is not None else []
        overlay = [list(p.from_sensor(d["u"], d["v"])) for d in dots]
        residuals = self._residuals(dots) if msg is not None else None
        outline: list[list[float]] = []
        if msg is not None and self.auto is not None and self.auto.usable(msg.fields):
            arrays = {k: np.array([d[k] for d in dots], dtype=float) for k in ("row", "col", "u", "v")}
            outline = [list(p.from_sensor(u, v)) for u, v in AutoCapture._corners(arrays)]
        header = {
            "camera": self.index,
            "frame_id": p.frame_id,
            "width": p.width,
            "height": p.height,
            "scale": p.scale,
            "dots": overlay,
            "sensor_dots": [[d["u"], d["v"]] for d in dots],
            "residuals": residuals,
            "outline": outline,
            "status": msg.fields.get("status") if msg is not None else None,
            # wall-clock times (ms) for the latency bench: the preview asked for, this frame's
            # DOTS taken off the link, this preview handed to the server
            "requested_at_ms": self._requested_at_ms,
            "dots_at_ms": dots_at_ms,
            "sent_at_ms": time.time() * 1000.0,
        }
        thumbs = [f for f in self._want_thumb if f <= p.frame_id]  # the board is still: it shows the view
        for frame_id in thumbs:
            self.thumbs[frame_id] = _png(p.image, THUMB_WIDTH)
            self._want_thumb.discard(frame_id)
        self.previews_sent += 1
        self._publish(self.index, PreviewEvent(self.index, header, p.image.tobytes()))
        return bool(thumbs)

    def _residuals(self, dots: list[dict[str, Any]]) -> list[float] | None:
        """Each dot's residual (px) under the calibration just solved, from this frame's own
        board pose; None without a calibration or when the pose cannot be found."""
        run = self.run
        if run is None or run.solved is None or len(dots) < 6:
            return None
        view = {
            k: np.array([d[k] for d in dots], dtype=float) for k in ("row", "col", "u", "v", "major", "minor")
        }
        try:
            pose = Camera.from_dict(run.solved.raw["camera"]).board_pose(self.job.target, view)
        except ValueError:
            return None
        return [float(math.hypot(*r)) for r in pose.residuals]

    # ---- what the page asks for -------------------------------------------------------------
    def _run_commands(self, s: Session) -> None:
        while True:
            try:
                name, args = self._commands.get_nowait()
            except queue.Empty:
                return
            try:
                getattr(self, f"_do_{name}")(s, **args)
            except NakError as exc:
                self._refused(name, exc)
            except LinkError:
                if name == "flash" and self.state.get("status") == "flash failed":
                    continue  # shown as failed; the link itself still works
                raise
            except (DotcalError, ValueError) as exc:
                self._set(status="error", message=f"{name}: {exc}")

    def _refused(self, name: str, exc: NakError) -> None:
        if name == "flash":
            self._set(status="flash failed", flash={"written": False, "error": str(exc)})
        else:
            self._set(status="error", message=str(exc))

    def _do_delete_view(self, s: Session, frame_id: int) -> None:
        auto = self.auto
        assert auto is not None
        auto.close()  # a view still averaging is finished before any is removed
        auto.views = [v for v in auto.views if v.frame_id != frame_id]
        self.thumbs.pop(frame_id, None)
        self._set(**self._guidance())

    def _do_clear(self, s: Session) -> None:
        assert self.auto is not None
        self.auto = dataclasses.replace(self.auto, views=[], rejected_duplicates=0)
        self.auto.close()
        self.thumbs.clear()
        self.run = None
        self._set(status="streaming", message="", result=None, flash=None, **self._guidance())

    def _do_calibrate(self, s: Session) -> None:
        auto, info = self.auto, self.info
        assert auto is not None and info is not None
        if self.run is not None and self.run.result is None:
            return  # a solve is already running
        auto.close()
        if len(auto.views) < MIN_VIEWS:
            self._set(message=f"calibrate: {len(auto.views)} views captured, at least {MIN_VIEWS} are needed")
            return
        snapshot = dataclasses.replace(auto, views=list(auto.views))
        self.run = run = _Run()
        self._set(
            status="solving", message=f"solving with {len(snapshot.views)} views", result=None, flash=None
        )
        threading.Thread(target=self._solve, args=(run, snapshot, dict(info)), daemon=True).start()

    def _solve(self, run: _Run, snapshot: AutoCapture, info: dict[str, Any]) -> None:
        """The solve, the verdict and its station-log row, and the report's figures."""
        from dotcal.report.html import write_report

        try:
            job = self.job
            solved = solve_views(
                snapshot, job.target, info, self.port, model=job.model, fix=job.fix, bias_correction=job.bias
            )
            result = solved.result
            result["target"] = job.target
            job.log.judge(result, info["serial"], info.get("firmware_version"))
            stamp = time.strftime("%Y%m%dT%H%M%S")
            safe = "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in info["serial"])
            report = write_report(result, job.report_dir / f"{safe}-{stamp}", verdict=verdict_of(result))
        except (DotcalError, ValueError, OSError) as exc:
            if self.run is run:
                self.run = None
                self._set(status="solve failed", message=str(exc))
            return
        if self.run is not run:  # cleared meanwhile
            return
        run.solved, run.result, run.report = solved, result, report
        self._set(status="solved", message="", result=self._result_summary(run))

    def _result_summary(self, run: _Run) -> dict[str, Any]:
        r = run.result
        assert r is not None and run.report is not None
        cam = r["camera"]
        acc = r.get("acceptance") or {}
        figures = [p.name for p in sorted(run.report.parent.glob("*.png"))]
        return {
            "views": len(r["views"]),
            "rms_px": r.get("rms_px"),
            "camera": {k: cam[k] for k in ("fx", "fy", "cx", "cy")} | {"dist": cam["dist"]},
            "std": r.get("std") or {},
            "passed": acc.get("passed"),
            "failures": acc.get("failures", []),
            "thresholds": acc.get("thresholds"),
            "report": run.report.parent.name,
            "figures": figures,
            "accepted": run.accepted,
            "seconds": round(time.monotonic() - run.started, 1),
            "station_record": (r.get("station_log") or {}).get("record"),
        }

    def _do_accept(self, s: Session) -> None:
        run = self.run
        if run is None or run.result is None:
            self._set(message="accept: nothing solved yet")
            return
        if not (run.result.get("acceptance") or {}).get("passed"):
            self._set(message="accept: this calibration FAILs the station's thresholds and cannot be flashed")
            return
        run.accepted = True
        self._set(result=self._result_summary(run))

    def _do_flash(self, s: Session) -> None:
        run = self.run
        if run is None or run.solved is None or run.result is None or not run.accepted:
            self._set(message="flash: accept a calibration first")
            return
        self._set(status="flashing", flash=None)
        s.stop_stream()
        try:
            info = s.hello()  # the sequence the camera holds now (it may have been flashed meanwhile)
            views = run.solved.result["views"]
            last = self.auto.views[-1] if self.auto and self.auto.views else None
            pose = (
                plane_pose(run.solved.raw["camera"], self.job.target, last.dots) if last and views else None
            )
            try:
                flash, record = write_and_verify(s, run.solved.raw["camera"], info, pose)
            except LinkError as exc:  # refused, or not read back identical: never shown as written
                self._set(status="flash failed", flash={"written": False, "error": str(exc)})
                raise
            run.result["flash"] = flash
            self._set(status="flashed", flash=flash | {"serial": info["serial"]})
            self.job.log.flashed(run.result, record)
            self._set(flash=run.result["flash"] | {"serial": info["serial"]})
        finally:
            self._start(s)

    def _do_verify(self, s: Session) -> None:
        log = self.job.log
        self._set(status="verifying", verify=None)
        s.stop_preview()
        s.stop_stream()
        try:
            result = verify_and_log(
                self.port,
                self.job.target,
                self.job.verify_views,
                60.0,
                None,  # the station's verify thresholds, else the default
                log.station,
                log.db,
                log.operator,
                session=s,
            )
            acc = result["acceptance"]
            self._set(
                status="verified",
                verify={
                    "passed": acc["passed"],
                    "failures": acc["failures"],
                    "rms_px": result["verify_rms_px"],
                    "mean_mm": result["verify_mean_mm"],
                    "sequence": result["calibration"]["sequence"],
                },
            )
        finally:
            self._start(s)

    def _set(self, **changes: Any) -> None:
        self.state = self.state | changes
        self._publish(self.index, dict(self.state))


def _png(image: np.ndarray, width: int) -> bytes:
    from PIL import Image

    step = max(1, math.ceil(image.shape[1] / width))
    out = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(image[::step, ::step])).save(out, format="PNG")
    return out.getvalue()
