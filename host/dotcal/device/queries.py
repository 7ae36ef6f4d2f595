"""What the host asks a camera about itself: identity and counters, and the stored calibration."""

from __future__ import annotations

from typing import Any

from dotcal.device import protocol
from dotcal.device.link import NakError, Session
from dotcal.device.protocol import Capability, NakCode


def camera_info(port: str, timeout: float) -> dict[str, Any]:
    """INFO and STATS of the camera on port, as one JSON-ready dict."""
    with Session(port, timeout=timeout) as s:
        info = s.hello()
        stats = s.stats()
    caps = Capability(info["capabilities"])
    return {
        "port": port,
        "serial": info["serial"],
        "firmware_version": info["firmware_version"],
        "protocol_version": info["protocol_version"],
        "board": info["board"],
        "sensor": info["sensor"],
        "width": info["width"],
        "height": info["height"],
        "max_fps": info["max_rate_mfps"] / 1000.0,
        "capabilities": [c.name.lower() for c in Capability if c in caps],
        "calibration": {
            "present": bool(info["calib_present"]),
            "sequence": info["calib_sequence"] if info["calib_present"] else None,
            "crc": f"{info['calib_crc']:08x}" if info["calib_present"] else None,
        },
        "stats": {
            "frames": stats["frames"],
            "dropped": stats["dropped"],
            "fps": stats["rate_mfps"] / 1000.0,
            "detect_mean_ms": stats["detect_mean_us"] / 1000.0,
            "detect_max_ms": stats["detect_max_us"] / 1000.0,
            "uptime_s": stats["uptime_ms"] / 1000.0,
            "link": dict(stats["link"]),
        },
    }


def read_calibration(port: str, timeout: float) -> dict[str, Any] | None:
    """The stored record decoded (plus slot, crc and length), None when none is stored."""
    with Session(port, timeout=timeout) as s:
        try:
            answer = s.read_calib()
        except NakError as exc:
            if exc.code == NakCode.NO_CALIB:
                return None
            raise
    record: bytes = answer["record"]
    calib = protocol.decode_calib(record)
    calib["crc"] = f"{calib['crc']:08x}"
    calib["slot"] = "AB"[answer["slot"]]
    calib["record_bytes"] = len(record)
    if calib.get("table"):
        t = calib["table"]
        calib["table"] = {k: t[k] for k in ("step_px", "nodes_x", "nodes_y")}
    return calib
