"""`dotcal verify --port PORT --target SPEC`: is the stored calibration still right?

Reads the calibration the camera holds (READ_CALIB), streams until the board
has been held still in view, estimates the board's pose from that view with
the stored model (Camera.board_pose: normalised DLT, Levenberg-Marquardt,
contour centre correction), and reports how well the stored model explains the view:
the reprojection error in px and the dots back-projected onto the board plane
against their true positions in mm. A lens knocked out of focus, a shifted
sensor or a wrong calibration shows as an error far above the detection noise.
"""

from __future__ import annotations

import json
import math
import time
from typing import Any

import click
import numpy as np
from rich.console import Console
from rich.table import Table

from dotcal import _native, protocol
from dotcal.accept import AcceptError, evaluate, parse_accept
from dotcal.camera import Camera
from dotcal.cli_options import db_option, port_option, station_option
from dotcal.link import LinkError, NakError, Session
from dotcal.live import AutoCapture, LiveView
from dotcal.protocol import NakCode
from dotcal.station import StationError, log_verification, station_db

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
) -> list[LiveView]:
    """The first `count` distinct still views of the stream, each the mean of its still
    spell (AutoCapture.average_frames) as a calibration's views are."""
    auto = AutoCapture(target, width, height)
    session.set_target(target)
    session.start_stream("free_run")
    deadline = time.monotonic() + timeout_s
    try:
        while len(auto.views) < count or auto.settling:
            if time.monotonic() > deadline:
                if len(auto.views) >= count:
                    break  # only the last view's averaging was left
                raise LinkError(
                    f"{session.port}: no still view of the whole board {target} within {timeout_s:.0f} s "
                    "(is the board in view, the right target given, and held still?)"
                )
            try:
                msg = session.next_dots(timeout=5.0)
            except LinkError:
                if len(auto.views) < count:
                    raise
                break  # the camera went quiet while the last view averaged: keep what it has
            auto.offer(msg)
        auto.close()
    finally:
        session.stop_stream()
    return auto.views


def stored_camera(calib: dict[str, Any]) -> dict[str, Any]:
    keys = ("width", "height", "fx", "fy", "cx", "cy", "skew", "dist")
    return {k: calib[k] for k in keys}


def verify_port(port: str, target: str, views: int, timeout_s: float) -> dict[str, Any]:
    with Session(port) as s:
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


def verify_thresholds(accept: str | None, station: str, db_path: str | None) -> str:
    """--accept, else the station's verify_* thresholds, else the default."""
    if accept is not None and accept.strip():
        return accept
    with station_db(db_path) as db:
        stored = parse_accept(db.resolve_thresholds(station, None))
    terms = [str(t) for t in stored if t.metric.startswith("verify_")]
    return ",".join(terms) or DEFAULT_VERIFY_ACCEPT


@click.command("verify", short_help="Check a camera's stored calibration against a fresh view of the board.")
@port_option
@click.option("--target", required=True, help="Target spec of the board in view, e.g. dots:8x6:24:d9.6 (mm).")
@click.option(
    "--views",
    type=click.IntRange(1, 20),
    default=1,
    show_default=True,
    help="Still views of the board to judge (move the board between them).",
)
@click.option(
    "--accept",
    "accept_text",
    default=None,
    help="PASS/FAIL thresholds, e.g. 'verify_rms<0.15,verify_mean_mm<0.05' (px, mm); default: the "
    f"station's verify_* thresholds, else {DEFAULT_VERIFY_ACCEPT}.",
)
@station_option
@db_option
@click.option("--timeout", default=60.0, show_default=True, help="Seconds to wait for a still board.")
@click.option("--json", "as_json", is_flag=True, help="Print the JSON result instead of a table.")
def verify_command(
    port: str,
    target: str,
    views: int,
    accept_text: str | None,
    station: str,
    db_path: str | None,
    timeout: float,
    as_json: bool,
) -> None:
    """Check that the calibration stored in a camera still fits.

    The board's pose is estimated from one still view with the stored model;
    the error that remains, in px on the image and in mm on the board plane,
    is judged PASS or FAIL by the thresholds. Exits with status 1 on FAIL.
    Every run that reaches a verdict is logged in the station database
    (`dotcal history --kind verify` lists them).
    """
    try:
        thresholds = verify_thresholds(accept_text, station, db_path)
        parsed = parse_accept(thresholds)
    except AcceptError as exc:
        raise click.BadParameter(str(exc), param_hint="--accept") from exc
    except StationError as exc:
        raise click.ClickException(str(exc)) from exc
    try:
        result = verify_port(port, target, views, timeout)
    except (ValueError, LinkError, OSError) as exc:
        raise click.ClickException(str(exc)) from exc
    verdict = evaluate(parsed, result)
    result["acceptance"] = {"passed": verdict.passed, "thresholds": thresholds, "failures": verdict.failures}
    try:
        record = log_verification(
            result, station=station, thresholds=thresholds, verdict=verdict, db_path=db_path
        )
    except StationError as exc:
        raise click.ClickException(
            f"{exc} (the verify result was {'PASS' if verdict.passed else 'FAIL'})"
        ) from exc
    result["station_log"] = {"station": station, "record": record}
    if as_json:
        click.echo(json.dumps(result, indent=1))
    else:
        _print(Console(), result)
    if not verdict.passed:
        raise SystemExit(1)


def _print(console: Console, r: dict[str, Any]) -> None:
    c = r["calibration"]
    title = f"verify {r['port']}: camera {r['camera_serial']}, calibration {c['sequence']} ({c['crc']})"
    t = Table(title=title)
    t.add_column("frame", justify="right")
    for col in ("dots", "RMS px", "max px", "mean mm", "max mm", "distance mm", "tilt deg"):
        t.add_column(col, justify="right")
    for v in r["views"]:
        t.add_row(
            str(v["frame_id"]),
            str(v["dots"]),
            f"{v['rms_px']:.4f}",
            f"{v['max_px']:.4f}",
            f"{v['mean_mm']:.4f}",
            f"{v['max_mm']:.4f}",
            f"{v['distance_mm']:.1f}",
            f"{v['tilt_deg']:.1f}",
        )
    console.print(t)
    acc = r["acceptance"]
    if acc["passed"]:
        console.print(f"[green]PASS[/green] ({acc['thresholds']})")
    else:
        console.print("[red]FAIL[/red]: " + "; ".join(acc["failures"]))
