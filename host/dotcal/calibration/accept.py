"""Acceptance thresholds: `--accept 'rms<0.1,fx_std<0.5'` decides PASS or FAIL.

A threshold names a metric of the calibration result, a comparison and a
number in the metric's unit. A metric the result cannot provide (a parameter
held fixed has no standard deviation, say) fails its term: an unchecked
threshold is no evidence that the camera is good.
"""

from __future__ import annotations

import math
import operator
import re
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

from dotcal.calibration.result_file import DIST_NAMES
from dotcal.errors import DotcalError


class AcceptError(DotcalError, ValueError):
    """A threshold string that cannot be understood; the message names the bad part."""


def _get(*path: str) -> Callable[[dict[str, Any]], Any]:
    def read(result: dict[str, Any]) -> Any:
        node: Any = result
        for key in path:
            if not isinstance(node, dict) or key not in node:
                return None
            node = node[key]
        return node

    return read


def _std_dist(index: int) -> Callable[[dict[str, Any]], Any]:
    def read(result: dict[str, Any]) -> Any:
        dist = result.get("std", {}).get("dist") or []
        return dist[index] if index < len(dist) else None

    return read


def _worst_view_rms(result: dict[str, Any]) -> Any:
    values = [v.get("rms_px") for v in result.get("views", []) if v.get("used", True)]
    values = [v for v in values if isinstance(v, int | float)]
    return max(values) if values else None


def _views_used(result: dict[str, Any]) -> Any:
    views = result.get("views")
    return None if views is None else sum(1 for v in views if v.get("used", True))


def _dots_used(result: dict[str, Any]) -> Any:
    dots = result.get("dots")
    return None if dots is None else sum(1 for d in dots if not d.get("outlier", False))


def _outliers(result: dict[str, Any]) -> Any:
    dots = result.get("dots")
    return None if dots is None else sum(1 for d in dots if d.get("outlier", False))


@dataclass(frozen=True)
class Metric:
    name: str
    unit: str
    meaning: str
    read: Callable[[dict[str, Any]], Any]


def _metrics() -> dict[str, Metric]:
    items = [
        Metric("rms", "px", "RMS reprojection residual, bias-corrected", _get("rms_px")),
        Metric("rms_raw", "px", "RMS residual with contour centres taken as dot centres", _get("rms_raw_px")),
        Metric("sigma", "px", "estimated per-coordinate noise of the dot centres", _get("sigma_px")),
    ]
    for key in ("fx", "fy", "cx", "cy", "skew"):
        items.append(Metric(f"{key}_std", "px", f"standard deviation of {key}", _get("std", key)))
    for i, name in enumerate(DIST_NAMES):
        items.append(Metric(f"{name}_std", "1", f"standard deviation of {name}", _std_dist(i)))
    items += [
        Metric(
            "physical_error_mean_mm",
            "mm",
            "mean error of the dots back-projected onto the board",
            _get("physical_error_mm", "mean"),
        ),
        Metric("physical_error_rms_mm", "mm", "RMS of that error", _get("physical_error_mm", "rms")),
        Metric("physical_error_max_mm", "mm", "largest of that error", _get("physical_error_mm", "max")),
        Metric(
            "radius_std_px",
            "px",
            "standard deviation of the dot radius (the seed paper's figure)",
            _get("radius_std_px"),
        ),
        Metric("radius_std_mm", "mm", "the same on the board", _get("radius_std_mm")),
        Metric("distortion_pct", "%", "largest radial distortion in the image", _get("distortion_pct")),
        Metric("worst_view_rms", "px", "RMS residual of the worst view used", _worst_view_rms),
        Metric("views", "count", "views used in the solve", _views_used),
        Metric("dots", "count", "dots used (outliers excluded)", _dots_used),
        Metric("outliers", "count", "dots flagged as outliers", _outliers),
        # `dotcal verify`: the stored model against a fresh view of the board
        Metric("verify_rms", "px", "verify: RMS reprojection error of the fresh view", _get("verify_rms_px")),
        Metric("verify_max_px", "px", "verify: largest reprojection error", _get("verify_max_px")),
        Metric("verify_mean_mm", "mm", "verify: mean error on the board plane", _get("verify_mean_mm")),
        Metric("verify_max_mm", "mm", "verify: largest error on the board", _get("verify_max_mm")),
    ]
    return {m.name: m for m in items}


METRICS: dict[str, Metric] = _metrics()

_OPERATORS: dict[str, Callable[[float, float], bool]] = {
    "<=": operator.le,
    ">=": operator.ge,
    "<": operator.lt,
    ">": operator.gt,
}
_TERM = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_]*)\s*(<=|>=|<|>)\s*(\S+)\s*$")


@dataclass(frozen=True)
class Threshold:
    metric: str
    op: str
    limit: float

    def __str__(self) -> str:
        return f"{self.metric}{self.op}{self.limit:g}"


@dataclass
class Verdict:
    passed: bool
    failures: list[str] = field(default_factory=list)  # one readable line per failing term
    values: dict[str, float | None] = field(default_factory=dict)  # the metrics that were checked

    @property
    def label(self) -> str:
        return "PASS" if self.passed else "FAIL"


def known_metrics_text() -> str:
    return ", ".join(f"{m.name} [{m.unit}]" for m in METRICS.values())


def parse_accept(text: str) -> list[Threshold]:
    """'rms<0.1, fx_std<=0.5' -> thresholds. Raises AcceptError naming the bad term."""
    if text is None or not text.strip():
        return []
    out: list[Threshold] = []
    for raw in text.split(","):
        term = raw.strip()
        if not term:
            raise AcceptError(f"empty term in {text!r} (two commas in a row, or a trailing comma?)")
        match = _TERM.match(term)
        if not match:
            raise AcceptError(
                f"cannot read {term!r}: write METRIC<NUMBER (or <=, >, >=), e.g. rms<0.1. "
                f"Known metrics: {known_metrics_text()}"
            )
        name, op, number = match.groups()
        if name not in METRICS:
            raise AcceptError(f"unknown metric {name!r} in {term!r}. Known metrics: {known_metrics_text()}")
        try:
            limit = float(number)
        except ValueError:
            raise AcceptError(f"{term!r}: {number!r} is not a number") from None
        if not math.isfinite(limit):
            raise AcceptError(f"{term!r}: the limit must be a finite number")
        out.append(Threshold(name, op, limit))
    return out


def format_accept(thresholds: Iterable[Threshold]) -> str:
    """The canonical text of thresholds; parse_accept reads it back."""
    return ",".join(str(t) for t in thresholds)


def metric_value(result: dict[str, Any], name: str) -> float | None:
    value = METRICS[name].read(result)
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        return None
    return float(value)


def evaluate(thresholds: Iterable[Threshold], result: dict[str, Any]) -> Verdict:
    """PASS when every term holds; each failing term is named with the measured value."""
    verdict = Verdict(passed=True)
    is_verify = "verify_rms_px" in result
    for t in thresholds:
        if t.metric.startswith("verify_") and not is_verify:
            continue  # a station's drift-check terms are judged by `dotcal verify`, not by calibrate
        unit = METRICS[t.metric].unit
        value = metric_value(result, t.metric)
        verdict.values[t.metric] = value
        if value is None:
            verdict.passed = False
            verdict.failures.append(f"{t}: {t.metric} is not available in this result")
        elif not _OPERATORS[t.op](value, t.limit):
            verdict.passed = False
            verdict.failures.append(f"{t}: measured {value:.6g} {unit}")
    return verdict
