"""Calibration records made up for the tests: valid records (the camera and the
storage layer decode them) of a given serial, sequence and focal length."""

from __future__ import annotations

from collections.abc import Sequence

from dotcal.device import protocol

DIST = (-0.22, 0.08, 0.0005, -0.0003, -0.01)


def calib_record(
    serial: str,
    sequence: int,
    *,
    fx: float = 701.25,
    width: int = 800,
    dist: Sequence[float] = DIST,
) -> bytes:
    """The record of an 800x600 (or `width` wide) opencv5 camera; only what is given varies."""
    return protocol.encode_calib(
        {
            "sequence": sequence,
            "serial": serial,
            "width": width,
            "height": 600,
            "model": "opencv5",
            "fx": fx,
            "fy": 704.5,
            "cx": 405.0,
            "cy": 297.5,
            "skew": 0.0,
            "dist": list(dist),
            "pose": None,
            "table": None,
        }
    )
