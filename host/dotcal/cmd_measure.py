"""`dotcal measure --port PORT`: the camera measures a board on its work plane.

The camera (measure mode) reports each dot's centre and radius in mm on the
work plane, in integer arithmetic. This prints the seed paper's Table 5-1
(object, radius px and mm, centre u v px, centre X Y mm) and the mean
physical error: the distance of each measured centre from the board's
nominal grid, after the grid is placed on the measurements by the best
rigid motion in the plane (the board may lie anywhere on it).
"""

from __future__ import annotations

import json
from typing import Any

import click
import numpy as np
from rich import box
from rich.console import Console
from rich.table import Table

from dotcal import _native, protocol
from dotcal.cli_options import answer_timeout_option, json_table_option, port_option
from dotcal.link import LinkError, NakError, Session
from dotcal.protocol import DetectStatus, NakCode


def rigid_fit(nominal: np.ndarray, measured: np.ndarray) -> np.ndarray:
    """nominal points moved onto measured by the least-squares rotation + translation."""
    cn, cm = nominal.mean(0), measured.mean(0)
    u, _, vt = np.linalg.svd((nominal - cn).T @ (measured - cm))
    d = np.sign(np.linalg.det(u @ vt))
    rot = u @ np.diag([1.0, d]) @ vt
    return (nominal - cn) @ rot + cm


def measure(port: str, target: str | None, tries: int, timeout: float) -> dict[str, Any]:
    """Captures until the whole board is found (at most `tries` frames) and measures it."""
    with Session(port, timeout=timeout) as s:
        try:
            calib = protocol.decode_calib(bytes(s.read_calib()["record"]))
        except NakError as exc:
            if exc.code == NakCode.NO_CALIB:
                raise LinkError(f"{port}: no calibration stored; flash one with a work plane first") from None
            raise
        if calib.get("pose") is None or calib.get("table") is None:
            raise LinkError(f"{port}: the stored calibration has no work plane (pose and table)")
        if target is not None:
            s.set_target(target)
        try:
            s.start_stream("single", measure=True)
        except NakError as exc:
            if exc.code == NakCode.NO_TARGET:
                raise LinkError(f"{port}: the camera has no board set; pass --target SPEC") from None
            raise
        shots = []
        for _ in range(tries):
            s.capture()
            shots.append(s.next_dots(timeout=max(timeout, 10.0)).fields)
            if shots[-1]["status"] == DetectStatus.FOUND:
                break
        s.stop_stream()
    found = [f for f in shots if f["status"] == DetectStatus.FOUND]
    if not found:
        reasons = {protocol.DetectReason(f["reason"]).name.lower() for f in shots}
        raise LinkError(f"{port}: the board was not found ({', '.join(sorted(reasons))})")
    last = found[-1]
    spec = target  # the nominal grid, for the error; INFO does not say which board the camera looks for
    dots = last["dots"]
    rows = [
        {
            "object": k + 1,
            "row": d["row"],
            "col": d["col"],
            "radius_px": (d["major"] + d["minor"]) / 4.0,
            "radius_mm": d["radius_mm"],
            "u_px": d["u"],
            "v_px": d["v"],
            "x_mm": d["x_mm"],
            "y_mm": d["y_mm"],
        }
        for k, d in enumerate(dots)
    ]
    out: dict[str, Any] = {"port": port, "frame_id": last["frame_id"], "dots": rows}
    measured = np.array([[r["x_mm"], r["y_mm"]] for r in rows])
    if spec:
        pts = {(int(r), int(c)): (x, y) for r, c, x, y in _native.target_object_points(spec)}
        nominal = np.array([pts[(r["row"], r["col"])] for r in rows])
        err = np.linalg.norm(measured - rigid_fit(nominal, measured), axis=1)
        for r, e in zip(rows, err, strict=True):
            r["error_mm"] = float(e)
        out["mean_error_mm"] = float(err.mean())
        out["max_error_mm"] = float(err.max())
    out["radius_std_px"] = float(np.std([r["radius_px"] for r in rows]))
    out["radius_std_mm"] = float(np.std([r["radius_mm"] for r in rows]))
    out["frames"] = len(shots)
    out["found"] = len(found)
    return out


def _print(console: Console, r: dict[str, Any]) -> None:
    t = Table(
        box=box.SIMPLE_HEAD, title=f"measure mode, {r['port']}, frame {r['frame_id']}", title_justify="left"
    )
    for col in ("object", "radius px", "radius mm", "u px", "v px", "X mm", "Y mm", "error mm"):
        t.add_column(col, justify="right")
    for d in r["dots"]:
        t.add_row(
            str(d["object"]),
            f"{d['radius_px']:.4f}",
            f"{d['radius_mm']:.4f}",
            f"{d['u_px']:.4f}",
            f"{d['v_px']:.4f}",
            f"{d['x_mm']:.4f}",
            f"{d['y_mm']:.4f}",
            f"{d['error_mm']:.4f}" if "error_mm" in d else "-",
        )
    console.print(t)
    if "mean_error_mm" in r:
        console.print(f"mean error {r['mean_error_mm']:.4f} mm (max {r['max_error_mm']:.4f} mm)")
    console.print(f"radius standard deviation {r['radius_std_px']:.4f} px, {r['radius_std_mm']:.4f} mm")


@click.command("measure", short_help="Measure dots in mm on the camera's work plane.")
@port_option
@click.option("--target", default=None, help="Board spec, when the camera has none set yet.")
@click.option("--tries", default=3, show_default=True, type=click.IntRange(1, 100), help="Captures to try.")
@json_table_option
@answer_timeout_option
def measure_command(port: str, target: str | None, tries: int, as_json: bool, timeout: float) -> None:
    """Measure the board on the camera's work plane (the seed paper's Table 5-1)."""
    try:
        record = measure(port, target, tries, timeout)
    except LinkError as exc:
        raise click.ClickException(str(exc)) from None
    if as_json:
        click.echo(json.dumps(record, indent=2))
    else:
        _print(Console(), record)
