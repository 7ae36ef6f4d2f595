"""Measure mode from the host: the camera reports each dot's centre and radius
in mm on its work plane, in integer arithmetic; the host compares them with the
board's nominal grid, placed on the measurements by the best rigid motion in the
plane (the board may lie anywhere on it), for the mean physical error.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from dotcal import _native
from dotcal.device import protocol
from dotcal.device.link import LinkError, NakError, Session
from dotcal.device.protocol import DetectStatus, NakCode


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
