"""Calibration from images: detect each image's dots with the camera's own
detector (through the native module), solve, and shape the result as the
JSON of `dotcal calibrate --json`.

The JSON shape (stable; add keys, never rename):

    {"camera": {"model", "width", "height", "fx", "fy", "cx", "cy", "skew", "dist"},
     "std": {"fx", "fy", "cx", "cy", "skew", "dist"},
     "rms_px", "rms_raw_px",
     "views": [{"file", "used", "rms_px", "rvec", "tvec", ...}],
     "physical_error_mm": {"mean", "rms", "max"},
     "radius_std_px", "radius_std_mm", "distortion_pct",
     "model_uncertainty_px": {"rms", "max", "rms_rotation_compensated", "max_rotation_compensated"},
     "uncertainty": {"extrapolated_fraction", "extrapolated_spacing_px",
                     "extrapolated_model_uncertainty_px": {...}, "noise_model": {...}},
     "covariance": {"free_parameters", "independent", "per_view"},
     "dots": [{"view", "row", "col", "u", "v", "u_corrected", "v_corrected", "radius_px",
               "radius_mm", "x_mm", "y_mm", "residual_px", ...}]}
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from dotcal import _native
from dotcal.calibration.detect import Detection, detect_images
from dotcal.calibration.uncertainty import honest_map, honest_summary, used_dots
from dotcal.errors import CalibrationError

FIX_CHOICES = ("aspect", "skew", "principal", "tangential", "k3")
MODELS = ("opencv5", "rational8")


@dataclass
class CalibrationRun:
    detections: list[Detection]
    result: dict[str, Any]
    worst_views: list[tuple[str, float]] = field(default_factory=list)


def _finite(x: Any) -> Any:
    """JSON has no NaN: None instead."""
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def dots_table(dots: dict[str, np.ndarray]) -> list[dict[str, Any]]:
    """The native result's dict of arrays -> one dict per dot."""
    ints = ("view", "row", "col")
    keys = [k for k in dots if k != "outlier"]
    n = len(dots["u"])
    rows = []
    for i in range(n):
        row: dict[str, Any] = {k: int(dots[k][i]) if k in ints else _finite(float(dots[k][i])) for k in keys}
        row["outlier"] = bool(dots["outlier"][i])
        rows.append(row)
    return rows


def worst_views(result: dict[str, Any], files: Sequence[str], count: int = 3) -> list[tuple[str, float]]:
    used = [(files[i], v["rms_px"]) for i, v in enumerate(result["views"]) if v["used"]]
    return sorted(used, key=lambda t: -t[1])[:count]


def to_json(result: dict[str, Any], files: Sequence[str]) -> dict:
    """The result JSON (module docstring) from the native result; files name the solver's views in order."""
    views = []
    for name, view in zip(files, result["views"], strict=True):
        views.append(
            {
                "file": name,
                "used": view["used"],
                "rms_px": view["rms_px"],
                "rms_raw_px": view["rms_raw_px"],
                "rvec": view["rvec"] if view["used"] else None,
                "tvec": view["tvec"] if view["used"] else None,
                "rotation_std_deg": [_finite(x) for x in view["rotation_std_deg"]] if view["used"] else None,
                "tvec_std_mm": [_finite(x) for x in view["tvec_std_mm"]] if view["used"] else None,
                "dots": view["dots"],
                "reason": view["reason"] or None,
            }
        )
    cam = result["camera"]
    std = result["std"]
    out = {
        "camera": {k: cam[k] for k in ("model", "width", "height", "fx", "fy", "cx", "cy", "skew", "dist")},
        "std": {k: _finite(std[k]) for k in ("fx", "fy", "cx", "cy", "skew")}
        | {"dist": [_finite(x) for x in std["dist"]]},
        "rms_px": result["rms_px"],
        "rms_raw_px": result["rms_raw_px"],
        "sigma_px": _finite(result["sigma_px"]),
        "bias_corrected": result["bias_corrected"],
        "diameter_mm": result["diameter_mm"],
        "free_parameters": result["free_parameters"],
        "views": views,
        "worst_views": [{"file": f, "rms_px": r} for f, r in worst_views(result, files)],
        "physical_error_mm": result["physical_error_mm"],
        "radius_mean_px": _finite(result["radius_mean_px"]),
        "radius_std_px": _finite(result["radius_std_px"]),
        "radius_mean_mm": _finite(result["radius_mean_mm"]),
        "radius_std_mm": _finite(result["radius_std_mm"]),
        "distortion_pct": result["distortion_pct"],
        "notes": list(result["notes"]),
        "solve_ms": result["solve_ms"],
        "dots": dots_table(result["dots"]),
    }
    for d in out["dots"]:
        d["file"] = files[d["view"]]
    # what the result says of its own accuracy (dotcal.calibration.uncertainty)
    observed, dot_views = used_dots(out["dots"])
    honest = honest_summary(
        honest_map(
            cam,
            result["free_parameters"],
            result["covariance"],
            result.get("covariance_views"),
            observed,
            dot_views,
        )
    )
    out["model_uncertainty_px"] = {k: _finite(v) for k, v in honest["model_uncertainty_px"].items()}
    if "extrapolated" in honest:
        out["uncertainty"] = {
            "extrapolated_fraction": honest["extrapolated"]["fraction"],
            "extrapolated_spacing_px": _finite(honest["extrapolated"]["spacing_px"]),
            "extrapolated_model_uncertainty_px": {
                k: _finite(v) for k, v in honest["extrapolated"]["model_uncertainty_px"].items()
            },
            "noise_model": {k: _finite(v) for k, v in honest["noise_model"].items()},
        }
    out["notes"] += honest["notes"]
    out["covariance"] = {
        "free_parameters": list(result["free_parameters"]),
        "independent": _matrix(result["covariance"]),
        "per_view": _matrix(result.get("covariance_views")),
    }
    return out


def _matrix(m: Any) -> list[list[float]] | None:
    if m is None:
        return None
    a = np.asarray(m, dtype=float)
    return None if a.size == 0 or not np.all(np.isfinite(a)) else a.tolist()


def solve_detections(
    detections: Sequence[Detection],
    target: str,
    model: str = "opencv5",
    fix: Sequence[str] = ("skew",),
    bias_correction: bool = True,
    robust: str | None = None,
    robust_px: float = 1.0,
) -> dict[str, Any]:
    """Solve from the views where the board was found; returns the result JSON."""
    found = [d for d in detections if d.found and d.view is not None]
    if not detections:
        raise CalibrationError("no images given")
    sizes = {(d.width, d.height) for d in detections}
    if len(sizes) != 1:
        first = {}
        for d in detections:
            first.setdefault((d.width, d.height), Path(d.file).name)
        listed = ", ".join(f"{w}x{h} ({name})" for (w, h), name in sorted(first.items()))
        raise CalibrationError(
            f"images of different sizes: {listed}; one calibration set needs one camera mode"
        )
    width, height = sizes.pop()
    if len(found) < 3:
        missing = "; ".join(f"{Path(d.file).name}: {d.reason}" for d in detections if not d.found)
        raise CalibrationError(
            f"fewer than 3 usable views: the board was found in {len(found)} of {len(detections)} images"
            + (f" ({missing})" if missing else "")
        )
    result = _native.calibrate(
        [d.view for d in found],
        target,
        width,
        height,
        model=model,
        fix=list(fix),
        bias_correction=bias_correction,
        robust=robust,
        robust_px=robust_px,
    )
    out = to_json(result, [d.file for d in found])
    # Back to the order of the images given; dots name their image's index.
    solved = iter(out["views"])
    original = [i for i, d in enumerate(detections) if d.found and d.view is not None]
    views = []
    for d in detections:
        if d.found and d.view is not None:
            views.append(next(solved))
        else:
            reason = f"board not found: {d.reason}"
            views.append(
                {
                    "file": d.file,
                    "used": False,
                    "rms_px": None,
                    "rms_raw_px": None,
                    "rvec": None,
                    "tvec": None,
                    "dots": 0,
                    "reason": reason,
                }
            )
    out["views"] = views
    for dot in out["dots"]:
        dot["view"] = original[dot["view"]]
    return out


def calibrate_images(
    paths: Sequence[str | Path],
    target: str,
    model: str = "opencv5",
    fix: Sequence[str] = ("skew",),
    bias_correction: bool = True,
    robust: str | None = None,
    robust_px: float = 1.0,
    cross_validate: bool = False,
) -> CalibrationRun:
    """Detects, solves, and with cross_validate adds result["cross_validation"]
    (dotcal.calibration.crossval: the halves of the found views solved alike)."""
    detections = detect_images(paths, target)
    result = solve_detections(detections, target, model, fix, bias_correction, robust, robust_px)
    if cross_validate:
        from dotcal.calibration.crossval import cross_validate_into

        found = [d for d in detections if d.found and d.view is not None]

        def solve(indices: Sequence[int], lens_model: str) -> dict[str, Any]:
            views = [found[i] for i in indices]
            return solve_detections(views, target, lens_model, fix, bias_correction, robust, robust_px)

        cross_validate_into(result, len(found), solve, model)
    return CalibrationRun(detections, result)
