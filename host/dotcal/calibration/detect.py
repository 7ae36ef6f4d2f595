"""Image files through the camera's own dot detector (compiled into the native
module), so a laptop finds exactly the centres the camera would: one file's JSON
record for `dotcal detect`, and the views the solver takes."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from dotcal import _native
from dotcal.images import ImageLoadError, load_grey

DOT_KEYS = ("row", "col", "u", "v", "major", "minor", "angle_deg", "contrast", "residual")


@dataclass
class Detection:
    file: str
    width: int
    height: int
    found: bool
    reason: str | None
    view: dict[str, np.ndarray] | None  # row, col, u, v, major, minor
    detect_ms: float = 0.0


def detection_to_view(detection: dict[str, Any]) -> dict[str, np.ndarray]:
    """_native.detect's dict -> the solver's view (1-D arrays)."""
    dots = detection["dots"]
    return {
        key: np.array([d[key] for d in dots], dtype=float)
        for key in ("row", "col", "u", "v", "major", "minor")
    }


def detection_weights(detection: dict[str, Any]) -> np.ndarray:
    """Relative inverse variance of each detected dot's centre, from the detection's own quantities.

    A fitted ellipse's centre error shrinks with the edge points it rests on and
    with the edge contrast (an edge point's noise is image noise / gradient), so
    sigma^2 ~ 1 / (edge_points * contrast^2). On the two acceptance rigs this
    model matches the detector's error against the renderer's truth within
    +-10 % over its quintiles (sigma 0.0075 to 0.0035 px on the wide rig). Passing
    these as the views' "weight" lowers the predicted model error by ~25 %, but
    the actual error over 12 seeds did not change measurably (the detector's errors
    share a per-view part that weights cannot average out), so it is opt-in.
    """
    edge = np.array([d["edge_points"] for d in detection["dots"]], dtype=float)
    contrast = np.array([d["contrast"] for d in detection["dots"]], dtype=float)
    return np.maximum(edge, 1.0) * np.maximum(contrast, 1.0) ** 2


#: Partial views are asked for on every board: the detector reports one only where its
#: place on the board is unambiguous (a coded board's part read by its code; a plain board
#: with a few dots missing whose lattice still reaches every row and column, oriented by its
#: own rule; a marker board's part that holds the marker), and each dot then carries its
#: true (row, col), so it is a view like any other.
ALLOW_PARTIAL = True


def detect_images(paths: Sequence[str | Path], target: str, polarity: str = "any") -> list[Detection]:
    out = []
    for path in paths:
        image = load_grey(path)
        det = _native.detect(image, target, polarity=polarity, allow_partial=ALLOW_PARTIAL)
        height, width = image.shape[:2]
        found = det["status"] in ("found", "partial")
        view = detection_to_view(det) if found else None
        out.append(Detection(str(path), width, height, found, det.get("reason"), view, det["detect_ms"]))
    return out


def detect_file(path: str, target: str, polarity: str) -> dict[str, Any]:
    """Detects the board in one image file; its record in `dotcal detect --json`."""
    record: dict[str, Any] = {
        "file": path,
        "width": None,
        "height": None,
        "found": False,
        "detect_ms": None,
        "partial": False,
        "dots": [],
        "error": None,
    }
    try:
        grey = load_grey(path)
    except ImageLoadError as exc:
        record["error"] = str(exc)
        return record
    record["height"], record["width"] = (int(n) for n in grey.shape)
    try:
        result = _native.detect(grey, target, polarity=polarity, allow_partial=ALLOW_PARTIAL)
    except ValueError as exc:  # e.g. a frame over the detector's size limit
        record["error"] = f"{path}: {exc}"
        return record
    record["found"] = result["status"] in ("found", "partial")
    record["partial"] = result["status"] == "partial"
    record["detect_ms"] = round(float(result["detect_ms"]), 3)
    if record["found"]:
        record["dots"] = [_dot_record(d) for d in result["dots"]]
    else:
        record["error"] = f"board not found: {result['reason']}"
    return record


def _dot_record(d: dict[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key in DOT_KEYS:
        value = d[key]
        out[key] = round(float(value), 5) if isinstance(value, float) else int(value)
    return out
