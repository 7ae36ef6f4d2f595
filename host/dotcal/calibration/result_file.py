"""Loading and checking a calibration result file (what `dotcal calibrate --out` writes).

A result may have been edited by hand, copied between machines or cut short,
so everything that exports, reports or logs it goes through `validate_result`
first: a wrong file stops with an error that names the field, instead of an
exception deep inside a plot or a YAML writer.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

#: Distortion coefficients per camera model (OpenCV order k1 k2 p1 p2 k3 [k4 k5 k6]).
from dotcal.errors import DotcalError

DIST_LENGTHS = {"opencv5": 5, "rational8": 8}
DIST_NAMES = ("k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6")


class ResultFileError(DotcalError, ValueError):
    """The calibration result is unreadable or inconsistent; the message names the field."""


def _number(value: Any, where: str, *, positive: bool = False, allow_none: bool = False) -> float | None:
    if value is None and allow_none:
        return None
    # bool is an int in Python, but `true` is no focal length.
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ResultFileError(f"{where}: expected a number, got {json.dumps(value)}")
    if not math.isfinite(value):
        raise ResultFileError(f"{where}: expected a finite number, got {value}")
    if positive and value <= 0:
        raise ResultFileError(f"{where}: must be greater than 0, got {value}")
    return float(value)


def _integer(value: Any, where: str, *, minimum: int = 1) -> int:
    if isinstance(value, bool) or not isinstance(value, int | float) or value != int(value):
        raise ResultFileError(f"{where}: expected a whole number, got {json.dumps(value)}")
    if value < minimum:
        raise ResultFileError(f"{where}: must be at least {minimum}, got {value}")
    return int(value)


def _mapping(value: Any, where: str) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise ResultFileError(f"{where}: expected an object, got {type(value).__name__}")
    return value


def _validate_camera(cam: dict[str, Any]) -> None:
    for key in ("model", "width", "height", "fx", "fy", "cx", "cy", "dist"):
        if key not in cam:
            raise ResultFileError(f"camera.{key}: missing")
    model = cam["model"]
    if model not in DIST_LENGTHS:
        raise ResultFileError(f"camera.model: unknown model {json.dumps(model)} (known: opencv5, rational8)")
    _integer(cam["width"], "camera.width")
    _integer(cam["height"], "camera.height")
    for key in ("fx", "fy"):
        _number(cam[key], f"camera.{key}", positive=True)
    for key in ("cx", "cy"):
        _number(cam[key], f"camera.{key}")
    _number(cam.get("skew", 0.0), "camera.skew")
    dist = cam["dist"]
    if not isinstance(dist, list):
        raise ResultFileError(f"camera.dist: expected a list of numbers, got {json.dumps(dist)}")
    want = DIST_LENGTHS[model]
    if len(dist) != want:
        raise ResultFileError(f"camera.dist: model {model} has {want} coefficients, the file has {len(dist)}")
    for i, value in enumerate(dist):
        _number(value, f"camera.dist[{i}] ({DIST_NAMES[i]})")


def _validate_std(std: dict[str, Any], dist_len: int) -> None:
    # A parameter held fixed has no uncertainty: null (or 0) is allowed, nonsense is not.
    for key in ("fx", "fy", "cx", "cy", "skew"):
        if key in std:
            value = _number(std[key], f"std.{key}", allow_none=True)
            if value is not None and value < 0:
                raise ResultFileError(f"std.{key}: a standard deviation cannot be negative, got {value}")
    if "dist" in std:
        dist = std["dist"]
        if not isinstance(dist, list) or len(dist) != dist_len:
            raise ResultFileError(f"std.dist: expected a list of {dist_len} numbers, got {json.dumps(dist)}")
        for i, value in enumerate(dist):
            checked = _number(value, f"std.dist[{i}]", allow_none=True)
            if checked is not None and checked < 0:
                raise ResultFileError(
                    f"std.dist[{i}]: a standard deviation cannot be negative, got {checked}"
                )


_DOT_NUMBERS = ("u", "v")
_DOT_OPTIONAL = (
    "u_corrected",
    "v_corrected",
    "radius_px",
    "radius_mm",
    "x_mm",
    "y_mm",
    "residual_px",
    "residual_u",
    "residual_v",
    "offset_u",
    "offset_v",
)


def _validate_views(views: Any) -> None:
    if not isinstance(views, list):
        raise ResultFileError("views: expected a list")
    for i, view in enumerate(views):
        view = _mapping(view, f"views[{i}]")
        if not isinstance(view.get("used", True), bool):
            raise ResultFileError(f"views[{i}].used: expected true or false")
        if view.get("used", True):
            _number(view.get("rms_px"), f"views[{i}].rms_px", allow_none=True)
        for key in ("rvec", "tvec"):
            vec = view.get(key)
            if vec is None:
                continue
            if not isinstance(vec, list) or len(vec) != 3:
                raise ResultFileError(f"views[{i}].{key}: expected 3 numbers, got {json.dumps(vec)}")
            for j, value in enumerate(vec):
                _number(value, f"views[{i}].{key}[{j}]")


def _validate_dots(dots: Any, n_views: int) -> None:
    if not isinstance(dots, list):
        raise ResultFileError("dots: expected a list")
    for i, dot in enumerate(dots):
        dot = _mapping(dot, f"dots[{i}]")
        for key in ("view", "row", "col"):
            if key not in dot:
                raise ResultFileError(f"dots[{i}].{key}: missing")
            _integer(dot[key], f"dots[{i}].{key}", minimum=0)
        if n_views and dot["view"] >= n_views:
            raise ResultFileError(f"dots[{i}].view: {dot['view']} but the file has {n_views} views")
        for key in _DOT_NUMBERS:
            if key not in dot:
                raise ResultFileError(f"dots[{i}].{key}: missing")
            _number(dot[key], f"dots[{i}].{key}")
        # The solver writes null where a value could not be computed (a dot it could not back-project).
        for key in _DOT_OPTIONAL:
            if key in dot:
                _number(dot[key], f"dots[{i}].{key}", allow_none=True)


def validate_result(result: Any) -> dict[str, Any]:
    """Checks a calibration result dict; returns it unchanged or raises ResultFileError naming the field."""
    result = _mapping(result, "the file")
    if "camera" not in result:
        raise ResultFileError("camera: missing (is this a dotcal calibration result?)")
    cam = _mapping(result["camera"], "camera")
    _validate_camera(cam)
    _validate_std(_mapping(result.get("std", {}), "std"), len(cam["dist"]))
    for key in ("rms_px", "rms_raw_px", "radius_std_px", "radius_std_mm", "distortion_pct"):
        if key in result:
            value = _number(result[key], key, allow_none=True)
            if value is not None and value < 0 and key != "distortion_pct":
                raise ResultFileError(f"{key}: cannot be negative, got {value}")
    if "physical_error_mm" in result:
        phys = _mapping(result["physical_error_mm"], "physical_error_mm")
        for key in ("mean", "rms", "max"):
            if key in phys:
                _number(phys[key], f"physical_error_mm.{key}", allow_none=True)
    views = result.get("views", [])
    _validate_views(views)
    _validate_dots(result.get("dots", []), len(views))
    for key in ("serial", "firmware"):
        if key in result and result[key] is not None and not isinstance(result[key], str):
            raise ResultFileError(f"{key}: expected text, got {json.dumps(result[key])}")
    return result


def load_result(path: str | Path) -> dict[str, Any]:
    """Reads and validates a calibration result JSON file."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ResultFileError(f"{path}: cannot read: {exc.strerror or exc}") from exc

    try:
        # Python's json reads NaN and Infinity (no other JSON reader does); validation then names the field.
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ResultFileError(
            f"{path}: not valid JSON (line {exc.lineno}, column {exc.colno}: {exc.msg})"
        ) from exc
    try:
        return validate_result(data)
    except ResultFileError as exc:
        raise ResultFileError(f"{path}: {exc}") from exc
