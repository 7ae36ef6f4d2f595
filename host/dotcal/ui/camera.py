"""One camera of the browser station: a thread that owns the camera's port.

The thread streams DOTS with previews and drives the capture core that `calibrate --port`
and `verify` drive (dotcal.live.capture.feed_stream and AutoCapture), shows its guidance,
and runs what the page asks for (an Action: delete a view, calibrate, flash, verify,
another preview size) between frames, so the port is only ever used from this one thread.
The solve runs on a thread of its own: the preview keeps moving while it does. A link
that fails leaves the panel "disconnected" and the thread tries the port again every
RECONNECT_S, keeping the views it had; what was asked of the camera while it was away is
dropped, never carried out later.

What the page sees is published as two kinds of event through `publish`: the panel's
state (a JSON-able dict, sent whenever it changes) and each preview with the dots of
its own frame drawn in preview pixels (PreviewEvent).
"""

from __future__ import annotations

import io
import math
import queue
import sys
import threading
import time
import traceback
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
from dotcal.live.capture import AutoCapture, Captured, Fed, LiveView, Step, feed_stream, view_arrays
from dotcal.live.coverage import board_quad, image_corner_box
from dotcal.live.guidance import guidance_for
from dotcal.live.verify import verify_and_log
from dotcal.storage.station import StationLog, report_folder_name, verdict_of
from dotcal.ui.page import MIN_VIEWS, Action, Status

RECONNECT_S = 1.0
THUMB_WIDTH = 160
VERIFY_TIMEOUT_S = 60.0
#: How often the preview's size is judged against what the link carries, and the smallest
#: width it is cut to.
FIT_WINDOW_S = 2.0
SMALLEST_FIT_WIDTH = 160
#: DOTS frames kept to meet their previews (a preview follows its frame's DOTS).
_FRAMES_KEPT = 8
#: How often the panel's state is sent when nothing in it changed (the sharpness, the
#: board found or not).
STATE_EVERY_S = 0.5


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
    preview_width: int | None = None  # None: the default of each port's link
    preview_rate_mfps: int | None = None
    verify_views: int = 3

    def preview_for(self, port: str) -> PreviewSettings:
        """The port's default preview (a UART's is smaller and slower), with what was given."""
        d = defaults_for_port(port)
        return PreviewSettings(
            self.preview_width if self.preview_width is not None else d.max_width,
            self.preview_rate_mfps if self.preview_rate_mfps is not None else d.max_rate_mfps,
            d.max_chunk,
        )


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

    whole: int  # the dots of the whole board: a view with fewer is partial
    solved: Solved | None = None
    result: dict[str, Any] | None = None  # set last: a run with a result is complete
    report: Path | None = None
    accepted: bool = False
    started: float = field(default_factory=time.monotonic)


class CameraPanel:
    """One camera's thread and the state its panel shows; `command` is called from any
    thread (the web server's), the rest runs on the camera's thread, except the solve,
    which only hands back its outcome (under the lock that guards `state`)."""

    def __init__(self, index: int, port: str, job: StationJob, publish: Publish) -> None:
        self.index, self.port, self.job, self._publish = index, port, job, publish
        self.settings = job.preview_for(port)
        self._preview_size = (0, 0)  # what the camera said it sends for self.settings
        self._commands: queue.Queue[tuple[Action, dict[str, Any]]] = queue.Queue()
        self._stop = threading.Event()
        self._lock = threading.Lock()
        # The solve thread's "is my run still the current one, then set its outcome" must not
        # interleave with the page clearing the run, or a cleared panel would show SOLVED.
        self._run_lock = threading.Lock()
        self._thread = threading.Thread(target=self._main, daemon=True, name=f"camera {port}")
        self.info: dict[str, Any] | None = None
        self.auto: AutoCapture | None = None
        self.thumbs: dict[int, bytes] = {}  # view number -> its thumbnail
        self._want_thumb: dict[int, int] = {}  # view number -> the frame it was captured at
        self._frames: OrderedDict[int, tuple[Message, float]] = OrderedDict()  # with when it came (ms)
        self._last_fields: dict[str, Any] = {}
        self._changed = False  # a view or a thumbnail came since the state was last sent
        self._state_at = 0.0
        self._requested_at_ms = 0.0
        self._fit_since: tuple[float, int, int] | None = None  # (when, completed, dropped)
        self.run: _Run | None = None
        self.state: dict[str, Any] = {
            "camera": index,
            "port": port,
            "status": Status.CONNECTING,
            "message": "",
        }
        self._handlers: dict[Action, Callable[..., None]] = {
            Action.CALIBRATE: self._calibrate,
            Action.ACCEPT: self._accept,
            Action.FLASH: self._flash,
            Action.VERIFY: self._verify,
            Action.CLEAR: self._clear,
            Action.DELETE_VIEW: self._delete_view,
            Action.PREVIEW: self._preview,
        }

    # ---- from the web server ------------------------------------------------------------
    def start(self) -> None:
        self._thread.start()

    def stop(self, timeout: float = 5.0) -> None:
        self._stop.set()
        self._thread.join(timeout)

    @property
    def live(self) -> bool:
        return Status(self.state["status"]).live

    def command(self, action: Action, **args: Any) -> None:
        """Queues a request of the page's."""
        self._commands.put((action, args))

    def thumbnail(self, view: int) -> bytes | None:
        return self.thumbs.get(view)

    # ---- the camera's thread --------------------------------------------------------------
    def _main(self) -> None:
        while not self._stop.is_set():
            self._drop_commands()  # asked while the camera was away: not done behind anyone's back
            try:
                with Session(self.port) as s:
                    self._stream(s)
            except (LinkError, OSError) as exc:
                self._set(status=Status.DISCONNECTED, message=str(exc))
            except DotcalError as exc:  # a refusal while starting (a target the camera rejects)
                self._set(status=Status.ERROR, message=str(exc))
            except Exception as exc:  # a defect: said in the panel and on stderr, and tried again
                traceback.print_exc(file=sys.stderr)
                self._set(status=Status.ERROR, message=f"internal error: {type(exc).__name__}: {exc}")
            self._stop.wait(RECONNECT_S)

    def _drop_commands(self) -> None:
        dropped = []
        while True:
            try:
                dropped.append(self._commands.get_nowait()[0])
            except queue.Empty:
                break
        if dropped:
            self._set(message=f"not done while the camera was not connected: {', '.join(dropped)}")

    def _stream(self, s: Session) -> None:
        info = s.hello()
        numbered = self.auto.next_number if self.auto is not None else 1
        if self.info is not None and info["serial"] != self.info["serial"]:
            self._forget_views()  # another camera on this port: the views were of the old one
            with self._run_lock:
                self.auto, self.run = None, None
        self.info = info
        if self.auto is None:
            # Views stop at the target (the solve's time grows with them); deleting one
            # makes room for another. Numbers go on from the last camera's: the page knows
            # a view (and its thumbnail) by its number.
            self.auto = AutoCapture(
                self.job.target,
                info["width"],
                info["height"],
                average_frames=self.job.average_frames,
                limit=self.job.views,
                first_number=numbered,
            )
        self._start(s)
        self._set(status=Status.STREAMING, message="", **self._camera_fields())
        self._state_at = 0.0
        feed_stream(
            s,
            self.auto,
            done=self._stop.is_set,
            on_frame=self._on_frame,
            idle=lambda: self._between_frames(s),
            frame_timeout_s=None,  # a camera that stops sending is seen by its link
        )

    def _on_frame(self, msg: Message, fed: Fed) -> None:
        self._frames[int(msg.fields["frame_id"])] = (msg, time.time() * 1000.0)
        while len(self._frames) > _FRAMES_KEPT:
            self._frames.popitem(last=False)
        if fed.step == Step.CAPTURED and fed.view is not None:
            self._want_thumb[fed.view.number] = fed.view.frame_id
            self._changed = True
        self._last_fields = msg.fields

    def _between_frames(self, s: Session) -> None:
        """The page's requests, the previews that came, and the state when it changed."""
        self._run_commands(s)
        while s.previews:
            self._changed |= self._send_preview(s.previews.popleft())
        now = time.monotonic()
        self._fit_preview_to_link(s, now)
        if self._changed or now - self._state_at > STATE_EVERY_S:
            self._changed, self._state_at = False, now
            self._set(**self._guidance())

    def _fit_preview_to_link(self, s: Session, now: float) -> None:
        """Halves the preview's width when most previews of the last FIT_WINDOW_S broke off
        (the camera drops one the link has not carried before the next is due, so a link
        too slow for the size shows nothing at all): a smaller preview that arrives beats a
        large one that never does. The panel says so; the operator can pick another size."""
        frames = s.preview_frames
        if self._fit_since is None or now - self._fit_since[0] < FIT_WINDOW_S:
            if self._fit_since is None:
                self._fit_since = (now, frames.completed, frames.dropped)
            return
        _, completed0, dropped0 = self._fit_since
        completed, dropped = frames.completed - completed0, frames.dropped - dropped0
        self._fit_since = (now, frames.completed, frames.dropped)
        width = self.settings.max_width
        if dropped >= 2 and completed < dropped and width // 2 >= SMALLEST_FIT_WIDTH:
            self._ask_preview(
                s, PreviewSettings(width // 2, self.settings.max_rate_mfps, self.settings.max_chunk)
            )
            self._set(
                message=f"preview made {width // 2} px wide to fit the link: {completed} of "
                f"{completed + dropped} previews arrived whole in the last {FIT_WINDOW_S:.0f} s",
                **self._camera_fields(),
            )

    def _start(self, s: Session) -> None:
        s.set_target(self.job.target)
        s.start_stream("free_run", partial=self.auto.partial if self.auto else False)
        if self.auto is not None:
            self.auto.close()  # the frames before the stream stopped are no still spell with the next
        self._ask_preview(s, self.settings)
        self._fit_since = None

    def _ask_preview(self, s: Session, settings: PreviewSettings) -> None:
        self.settings = settings
        self._requested_at_ms = time.time() * 1000.0
        self._preview_size = s.request_preview(settings)

    def _camera_fields(self) -> dict[str, Any]:
        info = self.info or {}
        width, height = self._preview_size
        return {
            "serial": info.get("serial"),
            "width": info.get("width"),
            "height": info.get("height"),
            "firmware": info.get("firmware_version"),
            "target": self.job.target,
            "target_views": self.job.views,
            # what was asked for, and the size the camera said it sends for it
            "preview": self.settings.fields() | {"width": width, "height": height},
        }

    def _guidance(self) -> dict[str, Any]:
        auto = self.auto
        assert auto is not None
        g = guidance_for(auto, self._last_fields, self.job.views)
        cov = g.coverage
        corner = cov.next_image_corner
        return {
            "views": [self._view_entry(v, auto) for v in auto.views],
            "guidance": {
                "hint": g.hint,
                "found": g.found,
                "coverage": cov.bars.as_dict(),
                "grid": cov.grid.tolist(),
                "image_corners": cov.image_corners,
                # its square in sensor px (x, y, side; pixel edges at whole numbers)
                "next_image_corner": None
                if corner is None
                else {"name": corner, "box": list(image_corner_box(corner, cov.width, cov.height))},
                "next_cell": list(cov.next_cell) if cov.next_cell is not None else None,
                "sharpness": g.sharpness.quality,
                "rejected_duplicates": auto.rejected_duplicates,
            },
        }

    def _view_entry(self, v: LiveView, auto: AutoCapture) -> dict[str, Any]:
        dots = len(v.dots["u"])
        return {
            "id": v.number,
            "frame_id": v.frame_id,
            "dots": dots,
            "partial": dots < auto.count,
            "frames": v.frames,
            "thumb": v.number in self.thumbs,
        }

    def _forget_views(self) -> None:
        self.thumbs.clear()
        self._want_thumb.clear()

    def _send_preview(self, p: Preview) -> bool:
        """Publishes one preview with its frame's overlay; True when it gave a view its thumbnail."""
        msg, dots_at_ms = self._frames.get(p.frame_id, (None, None))
        dots = (msg.fields.get("dots") or []) if msg is not None else []
        arrays = view_arrays(dots)  # once, for the outline and the residuals
        outline: list[list[float]] = []
        if msg is not None and self.auto is not None and self.auto.usable(msg.fields):
            outline = [list(p.from_sensor(u, v)) for u, v in board_quad(arrays)]
        header = {
            "camera": self.index,
            "frame_id": p.frame_id,
            "width": p.width,
            "height": p.height,
            "scale": p.scale,
            "dots": [list(p.from_sensor(d["u"], d["v"])) for d in dots],
            "sensor_dots": [[d["u"], d["v"]] for d in dots],
            "residuals": self._residuals(arrays),
            "outline": outline,
            "status": msg.fields.get("status") if msg is not None else None,
            # wall-clock times (ms) for the latency bench: the preview asked for, this frame's
            # DOTS taken off the link, this preview handed to the server
            "requested_at_ms": self._requested_at_ms,
            "dots_at_ms": dots_at_ms,
            "sent_at_ms": time.time() * 1000.0,
        }
        # The board is still from a view's capture on: a preview of that frame or a later
        # one shows the view (a camera that restarted counts its frames from 1 again).
        thumbs = [n for n, f in self._want_thumb.items() if f <= p.frame_id or p.frame_id < f - 1000]
        for number in thumbs:
            self.thumbs[number] = _png(p.image, THUMB_WIDTH)
            del self._want_thumb[number]
        self._publish(self.index, PreviewEvent(self.index, header, p.image.tobytes()))
        return bool(thumbs)

    def _residuals(self, view: dict[str, np.ndarray]) -> list[float] | None:
        """Each dot's residual (px) under the calibration just solved, from this frame's own
        board pose; None without a calibration or when the pose cannot be found."""
        run = self.run
        if run is None or run.result is None or run.solved is None or len(view["u"]) < 6:
            return None
        try:
            pose = Camera.from_dict(run.solved.raw["camera"]).board_pose(self.job.target, view)
        except ValueError:
            return None
        return [float(math.hypot(*r)) for r in pose.residuals]

    # ---- what the page asks for -------------------------------------------------------------
    def _run_commands(self, s: Session) -> None:
        while True:
            try:
                action, args = self._commands.get_nowait()
            except queue.Empty:
                return
            try:
                self._handlers[action](s, **args)
            except NakError as exc:  # refused: the link itself is fine
                self._set(status=Status.ERROR, message=str(exc))
            except (DotcalError, ValueError) as exc:
                if isinstance(exc, LinkError) and not self._link_works(s):
                    raise
                self._set(status=Status.ERROR, message=f"{action}: {exc}")

    @staticmethod
    def _link_works(s: Session) -> bool:
        """Whether the camera still answers (a command that failed may have failed on its own)."""
        try:
            s.stats()
        except LinkError:
            return False
        return True

    def _preview(self, s: Session, width: int, rate_mfps: int) -> None:
        self._fit_since = None  # the operator's choice is judged afresh
        self._ask_preview(s, PreviewSettings(width, rate_mfps, self.settings.max_chunk))
        self._set(**self._camera_fields())

    def _delete_view(self, s: Session, view: int) -> None:
        assert self.auto is not None
        if not self.auto.delete(view):
            self._set(message=f"delete_view: there is no view {view}")
            return
        self.thumbs.pop(view, None)
        self._want_thumb.pop(view, None)
        self._set(**self._guidance())

    def _clear(self, s: Session) -> None:
        assert self.auto is not None
        self.auto.clear()
        self._forget_views()
        with self._run_lock:
            self.run = None
            self._set(status=Status.STREAMING, message="", result=None, flash=None, **self._guidance())

    def _calibrate(self, s: Session) -> None:
        auto, info = self.auto, self.info
        assert auto is not None and info is not None
        if self.run is not None and self.run.result is None:
            self._set(message="calibrate: the last solve is still running")
            return
        snapshot = auto.snapshot()
        if len(snapshot.views) < MIN_VIEWS:
            have = len(snapshot.views)
            self._set(message=f"calibrate: {have} views captured, at least {MIN_VIEWS} are needed")
            return
        with self._run_lock:
            self.run = run = _Run(whole=auto.count)
        self._set(
            status=Status.SOLVING,
            message=f"solving with {len(snapshot.views)} views",
            result=None,
            flash=None,
        )
        threading.Thread(target=self._solve, args=(run, snapshot, dict(info)), daemon=True).start()

    def _solve(self, run: _Run, snapshot: Captured, info: dict[str, Any]) -> None:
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
            stamp = time.strftime("%Y%m%dT%H%M%S") + f"-{time.time_ns() // 1000 % 1000000:06d}"
            folder = job.report_dir / f"{report_folder_name(info['serial'])}-{stamp}"
            report = write_report(result, folder, verdict=verdict_of(result))
        except Exception as exc:  # every failure ends the solve: the panel must not stay "solving"
            if not isinstance(exc, (DotcalError, ValueError, OSError)):
                traceback.print_exc(file=sys.stderr)
            with self._run_lock:
                if self.run is run:
                    self.run = None
                    self._set(status=Status.SOLVE_FAILED, message=str(exc))
            return
        with self._run_lock:
            if self.run is not run:  # cleared meanwhile
                return
            run.solved, run.report = solved, report
            run.result = result
            self._set(status=Status.SOLVED, message="", result=self._result_summary(run))

    def _result_summary(self, run: _Run) -> dict[str, Any]:
        r = run.result
        assert r is not None and run.report is not None
        cam = r["camera"]
        acc = r.get("acceptance") or {}
        view_dots = [v["dots"] for v in r["views"]]
        return {
            "views": len(r["views"]),
            "view_dots": view_dots,
            "partial_views": sum(n < run.whole for n in view_dots),
            "rms_px": r.get("rms_px"),
            "camera": {k: cam[k] for k in ("fx", "fy", "cx", "cy")} | {"dist": cam["dist"]},
            "std": r.get("std") or {},
            "passed": acc.get("passed"),
            "failures": acc.get("failures", []),
            "thresholds": acc.get("thresholds"),
            "report": run.report.parent.name,
            "figures": [p.name for p in sorted(run.report.parent.glob("*.png"))],
            "accepted": run.accepted,
            "seconds": round(time.monotonic() - run.started, 1),
            "station_record": (r.get("station_log") or {}).get("record"),
        }

    def _accept(self, s: Session) -> None:
        run = self.run
        if run is None or run.result is None:
            self._set(message="accept: nothing solved yet")
            return
        if not (run.result.get("acceptance") or {}).get("passed"):
            self._set(message="accept: this calibration FAILs the station's thresholds and cannot be flashed")
            return
        run.accepted = True
        self._set(message="", result=self._result_summary(run))

    def _flash(self, s: Session) -> None:
        run = self.run
        if run is None or run.solved is None or run.result is None or not run.accepted:
            self._set(message="flash: accept a calibration first")
            return
        self._set(status=Status.FLASHING, message="", flash=None)
        try:
            s.stop_stream()
            info = s.hello()  # the sequence the camera holds now (it may have been flashed meanwhile)
            last = self.auto.views[-1] if self.auto and self.auto.views else None
            pose = plane_pose(run.solved.raw["camera"], self.job.target, last.dots) if last else None
            flash, record = write_and_verify(s, run.solved.raw["camera"], info, pose)
        except NakError as exc:  # refused: the store is as it was
            self._set(status=Status.FLASH_FAILED, flash={"written": False, "error": str(exc)})
        except LinkError as exc:  # the write may have landed: what the camera holds is not known
            self._set(
                status=Status.FLASH_FAILED,
                flash={
                    "written": False,
                    "unknown": True,
                    "error": f"{exc}; press Verify stored to see what it holds",
                },
            )
            if not self._link_works(s):
                raise
        else:
            run.result["flash"] = flash
            try:
                self.job.log.flashed(run.result, record)
            except DotcalError as exc:  # written and read back, but not logged: say both
                self._set(status=Status.FLASHED, message=str(exc), flash=flash | {"serial": info["serial"]})
            else:
                self._set(status=Status.FLASHED, flash=run.result["flash"] | {"serial": info["serial"]})
        self._start(s)

    def _verify(self, s: Session) -> None:
        self._set(status=Status.VERIFYING, message="", verify=None)
        try:
            s.stop_preview()
            s.stop_stream()
            result = verify_and_log(
                self.port,
                self.job.target,
                self.job.verify_views,
                VERIFY_TIMEOUT_S,
                accept=None,  # the station's verify_* thresholds, else the default (as `dotcal verify`)
                log=self.job.log,
                session=s,
            )
        except DotcalError as exc:
            self._set(status=Status.VERIFY_FAILED, message=str(exc))
            if isinstance(exc, LinkError) and not self._link_works(s):
                raise
        else:
            acc = result["acceptance"]
            self._set(
                status=Status.VERIFIED,
                verify={
                    "passed": acc["passed"],
                    "failures": acc["failures"],
                    "rms_px": result["verify_rms_px"],
                    "mean_mm": result["verify_mean_mm"],
                    "sequence": result["calibration"]["sequence"],
                },
            )
        self._start(s)

    def _set(self, **changes: Any) -> None:
        with self._lock:  # the solve thread sets its outcome too
            self.state = self.state | changes
            status = Status(self.state["status"])
            snapshot = dict(self.state, live=status.live, busy=status.busy)
        self._publish(self.index, snapshot)


def _png(image: np.ndarray, width: int) -> bytes:
    from PIL import Image

    step = max(1, math.ceil(image.shape[1] / width))
    out = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(image[::step, ::step])).save(out, format="PNG")
    return out.getvalue()
