"""Is the calibration a camera stores still right? (the engine of `dotcal verify`)

Reads the calibration the camera holds (READ_CALIB), streams until the board
has been held still in view, estimates the board's pose from that view with
the stored model (Camera.board_pose: normalised DLT, Levenberg-Marquardt,
contour centre correction), and reports how well the stored model explains the view:
the reprojection error in px and the dots back-projected onto the board plane
against their true positions in mm. A lens knocked out of focus, a shifted
sensor or a wrong calibration shows as an error far above the detection noise.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from dotcal import _native
from dotcal.calibration.accept import evaluate, parse_accept
from dotcal.camera import Camera
from dotcal.device import protocol
from dotcal.device.link import LinkError, NakError, Session
from dotcal.device.protocol import NakCode
from dotcal.live.capture import LiveView, TooFewViewsError, collect_views
from dotcal.storage.station import StationError, StationLog

#: Applied when neither --accept nor the station gives verify_* thresholds.
#: The detector's noise on a sharp board is a few hundredths of a pixel; a
#: focal length off by 1 % shows as several tenths on a tilted board.
DEFAULT_VERIFY_ACCEPT = "verify_rms<0.15"


def view_errors(camera: dict[str, Any], target: str, dots: dict[str, np.ndarray]) -> dict[str, Any]:
    """The stored model against one view: pose, px and board-plane mm errors.

    The pose comes from the native solver with the stored model, each detected contour
    centre corrected for its dot's tilt; what is left is the model's error on this view."""
    pose = Camera.from_dict(camera).board_pose(target, dots)
    pts = {(int(r), int(c)): (x, y) for r, c, x, y in _native.target_object_points(target)}
    obj = np.array([pts[(int(r), int(c))] for r, c in zip(dots["row"], dots["col"], strict=True)])
    px = np.linalg.norm(pose.residuals, axis=1)
    mm = np.linalg.norm(pose.board_mm - obj, axis=1)
    rot, t = pose.rotation, pose.translation
    return {
        "dots": len(obj),
        "rms_px": float(math.sqrt(np.mean(px**2))),
        "max_px": float(px.max()),
        "mean_mm": float(mm.mean()),
        "max_mm": float(mm.max()),
        "distance_mm": float(np.linalg.norm(t)),
        "tilt_deg": float(math.degrees(math.acos(min(1.0, abs(rot[2, 2]))))),
    }


def capture_views(
    session: Session, target: str, width: int, height: int, count: int, timeout_s: float
) -> tuple[LiveView, ...]:
    """The first `count` distinct still views of the stream (partial ones too: a coded
    board's parts, a plain board with a few dots lost), each the mean of its still spell as
    a calibration's views are."""
    try:
        auto = collect_views(
            session, target, count, width=width, height=height, timeout_s=timeout_s, min_views=count
        )
    except TooFewViewsError:
        raise LinkError(
            f"{session.port}: fewer than {count} still views of the board {target} (whole, or a part "
            f"the camera placed) within {timeout_s:.0f} s (is the board in view, the right target given, "
            "and held still?)"
        ) from None
    return auto.views


def stored_camera(calib: dict[str, Any]) -> dict[str, Any]:
    keys = ("width", "height", "fx", "fy", "cx", "cy", "skew", "dist")
    return {k: calib[k] for k in keys}


def verify_port(port: str, target: str, views: int, timeout_s: float) -> dict[str, Any]:
    with Session(port) as s:
        return verify_session(s, target, views, timeout_s)


def verify_session(s: Session, target: str, views: int, timeout_s: float) -> dict[str, Any]:
    """verify_port on a link already open (a front end that keeps its camera's port)."""
    port = s.port
    info = s.hello()
    try:
        record = bytes(s.read_calib()["record"])
    except NakError as exc:
        if exc.code == NakCode.NO_CALIB:
            raise LinkError(
                f"{port}: camera {info['serial']} holds no calibration; "
                "run `dotcal calibrate --port ... --flash` first"
            ) from None
        raise
    calib = protocol.decode_calib(record)
    camera = stored_camera(calib)
    if (camera["width"], camera["height"]) != (info["width"], info["height"]):
        raise LinkError(
            f"{port}: the stored calibration is for {camera['width']}x{camera['height']} but the "
            f"camera streams {info['width']}x{info['height']}; calibrate again"
        )
    captured = capture_views(s, target, info["width"], info["height"], views, timeout_s)
    per_view = [view_errors(camera, target, v.dots) | {"frame_id": v.frame_id} for v in captured]
    rms = math.sqrt(sum(v["rms_px"] ** 2 * v["dots"] for v in per_view) / sum(v["dots"] for v in per_view))
    return {
        "port": port,
        "camera_serial": info["serial"],
        "firmware": info.get("firmware_version"),
        "target": target,
        "calibration": {
            "sequence": calib["sequence"],
            "crc": f"{calib['crc']:08x}",
            "model": calib.get("model"),
            **camera,
        },
        "views": per_view,
        "verify_rms_px": rms,
        "verify_max_px": max(v["max_px"] for v in per_view),
        "verify_mean_mm": float(np.mean([v["mean_mm"] for v in per_view])),
        "verify_max_mm": max(v["max_mm"] for v in per_view),
    }


def verify_thresholds(accept: str | None, log: StationLog) -> str:
    """--accept, else the station's verify_* thresholds, else the default."""
    if accept is not None and accept.strip():
        return accept
    stored = parse_accept(log.thresholds_to_judge_by())
    terms = [str(t) for t in stored if t.metric.startswith("verify_")]
    return ",".join(terms) or DEFAULT_VERIFY_ACCEPT


def verify_and_log(
    port: str,
    target: str,
    views: int,
    timeout_s: float,
    accept: str | None,
    log: StationLog,
    session: Session | None = None,
) -> dict[str, Any]:
    """The whole verify run (on `session` when the caller keeps the port open):
    thresholds (raises AcceptError or StationError before the camera is touched), the
    views, the verdict in result["acceptance"] and the station log row in result["station_log"]."""
    thresholds = verify_thresholds(accept, log)
    parsed = parse_accept(thresholds)
    if session is None:
        result = verify_port(port, target, views, timeout_s)
    else:
        result = verify_session(session, target, views, timeout_s)
    verdict = evaluate(parsed, result)
    result["acceptance"] = {"passed": verdict.passed, "thresholds": thresholds, "failures": verdict.failures}
    try:
        record = log.verified(result, thresholds, verdict)
    except StationError as exc:
        raise StationError(f"{exc} (the verify result was {'PASS' if verdict.passed else 'FAIL'})") from exc
    result["station_log"] = {"station": log.station, "record": record}
    return result
