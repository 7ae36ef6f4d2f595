"""The calibration report: report.html with matplotlib PNGs beside it.

`write_report(result, out_dir)` takes a calibration result (the JSON of
`dotcal calibrate`, validated by result_file.validate_result) and writes:

- coverage.png: where on the sensor the dots used in the solve fell;
- residuals_raw.png / residuals_corrected.png: residual vectors over the image,
  with contour centres taken as dot centres (raw) and after the circle-centre
  bias correction;
- residual_hist.png: the distribution of residual lengths, raw and corrected;
- view_rms.png: RMS per view, the worst views named;
- distortion.png: the magnitude of the lens distortion over the image (contours);
- report.html: the summary, the pictures, the views and the seed paper's per-dot
  table (radius px and mm, centre u/v px, centre X/Y mm) with the mean error and
  the standard deviations.

The plots use matplotlib's Figure objects directly (Agg canvas), never pyplot,
so that a report written inside a live session leaves no global state behind.
"""

from __future__ import annotations

import html
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from dotcal.calibration.accept import Verdict
from dotcal.calibration.result_file import DIST_NAMES, validate_result
from dotcal.camera import Camera
from dotcal.geometry import rotation_matrix
from dotcal.report.maps import corner_note, plot_uncertainty

WORST_VIEWS = 3
PLOT_FILES = (
    "coverage.png",
    "residuals_raw.png",
    "residuals_corrected.png",
    "residual_hist.png",
    "view_rms.png",
    "distortion.png",
)


# -- camera model (the native model, through dotcal.camera) ---------------------------------------


def _points(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    return np.column_stack([np.ravel(x), np.ravel(y)])


def distort_normalised(cam: dict[str, Any], x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Ideal normalised coordinates -> distorted ones (k1 k2 p1 p2 k3 [k4 k5 k6])."""
    d = Camera.from_dict(cam).distort(_points(x, y))
    return d[:, 0].reshape(np.shape(x)), d[:, 1].reshape(np.shape(x))


def to_pixels(cam: dict[str, Any], x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Normalised distorted coordinates -> pixels (K alone)."""
    pts = _points(x, y)
    uv = Camera.from_dict(cam).without_distortion().project(np.column_stack([pts, np.ones(len(pts))]))
    return uv[:, 0].reshape(np.shape(x)), uv[:, 1].reshape(np.shape(x))


def from_pixels(cam: dict[str, Any], u: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pixels -> normalised distorted coordinates (K's inverse)."""
    xy = Camera.from_dict(cam).without_distortion().unproject(_points(u, v))[0]
    return xy[:, 0].reshape(np.shape(u)), xy[:, 1].reshape(np.shape(u))


def project_board(
    cam: dict[str, Any], rvec: Sequence[float], tvec: Sequence[float], xy_mm: np.ndarray
) -> np.ndarray:
    """Board points (N x 2, mm, z = 0) -> pixels (N x 2) through the result's camera."""
    pts = np.column_stack([xy_mm, np.zeros(len(xy_mm))]) @ rotation_matrix(rvec).T + np.asarray(
        tvec, dtype=float
    )
    return Camera.from_dict(cam).project(pts)


# -- the per-dot data ------------------------------------------------------------------------------


def _column(dots: Sequence[dict[str, Any]], key: str) -> np.ndarray:
    return np.array([np.nan if d.get(key) is None else float(d[key]) for d in dots], dtype=float)


@dataclass
class DotArrays:
    u: np.ndarray
    v: np.ndarray
    raw: np.ndarray | None  # N x 2 residual vectors, px (observed contour centre - projected centre)
    corrected: np.ndarray | None  # N x 2, after the bias correction
    outlier: np.ndarray
    view: np.ndarray
    error_mm: np.ndarray  # per-dot physical error on the board (NaN where unknown)


def dot_arrays(result: dict[str, Any]) -> DotArrays:
    dots = result.get("dots", [])
    u, v = _column(dots, "u"), _column(dots, "v")
    outlier = np.array([bool(d.get("outlier", False)) for d in dots], dtype=bool)
    view = np.array([int(d["view"]) for d in dots], dtype=int)
    corrected = raw = None
    if dots and all("residual_u" in d and "residual_v" in d for d in dots):
        corrected = np.column_stack([_column(dots, "residual_u"), _column(dots, "residual_v")])
        if all("offset_u" in d for d in dots):
            offset = np.column_stack([_column(dots, "offset_u"), _column(dots, "offset_v")])
        elif all(d.get("u_corrected") is not None for d in dots):
            offset = np.column_stack([u - _column(dots, "u_corrected"), v - _column(dots, "v_corrected")])
        else:
            offset = np.zeros_like(corrected)
        raw = corrected + offset
    elif dots:
        raw, corrected = _residuals_by_projection(result, u, v)
    nominal = ("x_nominal_mm", "y_nominal_mm")
    if dots and all(d.get(k) is not None for d in dots for k in nominal):
        dx = _column(dots, "x_mm") - _column(dots, "x_nominal_mm")
        dy = _column(dots, "y_mm") - _column(dots, "y_nominal_mm")
        error_mm = np.hypot(dx, dy)
    else:
        error_mm = np.full(len(dots), np.nan)
    return DotArrays(u, v, raw, corrected, outlier, view, error_mm)


def _residuals_by_projection(
    result: dict[str, Any], u: np.ndarray, v: np.ndarray
) -> tuple[np.ndarray | None, np.ndarray | None]:
    """Residual vectors for a result that stores only positions: project each dot's board point."""
    cam, views, dots = result["camera"], result.get("views", []), result["dots"]
    xk, yk = ("x_nominal_mm", "y_nominal_mm") if "x_nominal_mm" in dots[0] else ("x_mm", "y_mm")
    proj = np.full((len(dots), 2), np.nan)
    for i, d in enumerate(dots):
        view = views[d["view"]] if d["view"] < len(views) else {}
        if view.get("rvec") is None or view.get("tvec") is None or d.get(xk) is None:
            return None, None
        proj[i] = project_board(cam, view["rvec"], view["tvec"], np.array([[d[xk], d[yk]]]))[0]
    observed = np.column_stack([u, v])
    raw = observed - proj
    if all(d.get("u_corrected") is not None for d in dots):
        corrected_pos = np.column_stack([_column(dots, "u_corrected"), _column(dots, "v_corrected")])
        return raw, corrected_pos - proj
    return raw, None


# -- plots ----------------------------------------------------------------------------------------


def _figure(width_in: float = 8.0, height_in: float = 6.0) -> Figure:
    fig = Figure(figsize=(width_in, height_in), dpi=100, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _image_axes(fig: Figure, cam: dict[str, Any], title: str) -> Any:
    ax = fig.add_subplot()
    ax.set_xlim(-0.5, cam["width"] - 0.5)
    ax.set_ylim(cam["height"] - 0.5, -0.5)  # image rows grow downwards
    ax.set_aspect("equal")
    ax.set_xlabel("u (px)")
    ax.set_ylabel("v (px)")
    ax.set_title(title)
    return ax


def coverage_grid(
    cam: dict[str, Any], u: np.ndarray, v: np.ndarray, cells_x: int = 16
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Dots per image cell: counts (rows x cols, row 0 at the top) and the cell edges in u and v (px).

    Cells are about square; dots outside the image or not finite are not counted.
    """
    cells_y = max(2, round(cells_x * cam["height"] / cam["width"]))
    ok = np.isfinite(u) & np.isfinite(v)
    counts, u_edges, v_edges = np.histogram2d(
        u[ok],
        v[ok],
        bins=(cells_x, cells_y),
        range=((-0.5, cam["width"] - 0.5), (-0.5, cam["height"] - 0.5)),
    )
    return counts.T.astype(int), u_edges, v_edges


def plot_coverage(path: Path, cam: dict[str, Any], dots: DotArrays) -> None:
    fig = _figure()
    ax = _image_axes(fig, cam, "Image coverage: dots used per cell")
    counts, u_edges, v_edges = coverage_grid(cam, dots.u[~dots.outlier], dots.v[~dots.outlier])
    mesh = ax.pcolormesh(u_edges, v_edges, counts, cmap="viridis", shading="flat")
    fig.colorbar(mesh, ax=ax, label="dots per cell")
    corner_note(
        ax, f"{int(counts.sum())} dots; {int((counts == 0).sum())} of {counts.size} cells empty", "white"
    )
    fig.savefig(path)


def _arrow_scale(vectors: Sequence[np.ndarray | None], cam: dict[str, Any]) -> float:
    """One factor for both residual plots, so raw and corrected compare at a glance."""
    lengths = np.concatenate([np.hypot(vec[:, 0], vec[:, 1]) for vec in vectors if vec is not None])
    lengths = lengths[np.isfinite(lengths)]
    typical = float(np.percentile(lengths, 95)) if lengths.size else 0.0
    if typical <= 0.0:
        return 1.0
    # The 95th-percentile arrow spans about 4 % of the image width; round to 1, 2 or 5 x 10^k.
    raw = 0.04 * cam["width"] / typical
    exponent = math.floor(math.log10(raw))
    mantissa = raw / 10**exponent
    step = 1 if mantissa < 2 else 2 if mantissa < 5 else 5
    return float(step * 10**exponent)


def plot_residuals(
    path: Path, cam: dict[str, Any], dots: DotArrays, vectors: np.ndarray | None, title: str, scale: float
) -> None:
    fig = _figure()
    ax = _image_axes(fig, cam, title)
    if vectors is None:
        ax.text(0.5, 0.5, "not available in this result", transform=ax.transAxes, ha="center")
    else:
        keep = ~dots.outlier & np.all(np.isfinite(vectors), axis=1)
        ax.quiver(
            dots.u[keep],
            dots.v[keep],
            vectors[keep, 0] * scale,
            vectors[keep, 1] * scale,
            angles="xy",
            scale_units="xy",
            scale=1.0,
            width=0.0022,
            color="tab:blue",
        )
        if dots.outlier.any():
            ax.plot(dots.u[dots.outlier], dots.v[dots.outlier], "x", color="tab:red", label="outlier")
            ax.legend(loc="upper right")
        rms = float(np.sqrt(np.mean(np.sum(vectors[keep] ** 2, axis=1)))) if keep.any() else float("nan")
        corner_note(ax, f"arrows x{scale:g}; RMS {rms:.4f} px")
    fig.savefig(path)


def plot_histogram(path: Path, dots: DotArrays) -> None:
    fig = _figure(8.0, 4.5)
    ax = fig.add_subplot()
    series = [("bias-corrected", dots.corrected, "tab:blue"), ("raw", dots.raw, "tab:orange")]
    lengths = {
        name: np.hypot(vec[:, 0], vec[:, 1])[~dots.outlier] for name, vec, _ in series if vec is not None
    }
    finite = np.concatenate([x[np.isfinite(x)] for x in lengths.values()]) if lengths else np.array([])
    if finite.size:
        bins = np.linspace(0.0, float(np.percentile(finite, 99.5)) * 1.05 + 1e-12, 40)
        for name, _, colour in series:
            if name in lengths:
                x = lengths[name][np.isfinite(lengths[name])]
                ax.hist(
                    np.clip(x, 0, bins[-1]), bins=bins, alpha=0.55, color=colour, label=f"{name} (n={x.size})"
                )
        ax.legend()
    else:
        ax.text(0.5, 0.5, "no residuals in this result", transform=ax.transAxes, ha="center")
    ax.set_xlabel("residual length (px)")
    ax.set_ylabel("dots")
    ax.set_title("Residual histogram")
    fig.savefig(path)


def worst_views(result: dict[str, Any], count: int = WORST_VIEWS) -> list[tuple[int, str, float]]:
    """(index, name, RMS px) of the used views with the largest RMS, worst first."""
    rows = [
        (i, view_name(v, i), float(v["rms_px"]))
        for i, v in enumerate(result.get("views", []))
        if v.get("used", True) and isinstance(v.get("rms_px"), int | float)
    ]
    return sorted(rows, key=lambda r: -r[2])[:count]


def view_name(view: dict[str, Any], index: int) -> str:
    file = view.get("file")
    return Path(str(file)).name if file else f"view {index}"


def plot_view_rms(path: Path, result: dict[str, Any]) -> None:
    views = [
        (i, v) for i, v in enumerate(result.get("views", [])) if isinstance(v.get("rms_px"), int | float)
    ]
    fig = _figure(max(6.0, min(16.0, 0.35 * len(views) + 3.0)), 4.5)
    ax = fig.add_subplot()
    worst = {i for i, _, _ in worst_views(result)}
    if views:
        x = np.arange(len(views))
        rms = [float(v["rms_px"]) for _, v in views]
        colours = ["tab:red" if i in worst else "tab:blue" for i, _ in views]
        ax.bar(x, rms, color=colours)
        ax.set_xticks(x, [view_name(v, i) for i, v in views], rotation=60, ha="right", fontsize=7)
        for xi, (i, v) in zip(x, views, strict=True):
            if i in worst:
                ax.annotate(
                    view_name(v, i),
                    (xi, float(v["rms_px"])),
                    ha="center",
                    va="bottom",
                    fontsize=8,
                    color="tab:red",
                )
        if isinstance(result.get("rms_px"), int | float):
            ax.axhline(
                result["rms_px"], color="k", lw=0.8, ls="--", label=f"overall {result['rms_px']:.4f} px"
            )
            ax.legend()
    ax.set_ylabel("RMS residual (px)")
    ax.set_title(f"RMS per view (the {len(worst)} worst in red)")
    fig.savefig(path)


def distortion_field(cam: dict[str, Any], step_px: float = 16.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Grid u, v and |distorted - ideal| in px, for each ideal pixel position."""
    us = np.arange(0.0, cam["width"] + step_px, step_px) - 0.5
    vs = np.arange(0.0, cam["height"] + step_px, step_px) - 0.5
    u, v = np.meshgrid(us, vs)
    x, y = from_pixels(cam, u, v)
    ud, vd = to_pixels(cam, *distort_normalised(cam, x, y))
    return u, v, np.hypot(ud - u, vd - v)


def plot_distortion(path: Path, cam: dict[str, Any]) -> None:
    fig = _figure()
    ax = _image_axes(fig, cam, "Distortion: displacement of each image point (px)")
    u, v, mag = distortion_field(cam)
    top = float(np.nanmax(mag)) if np.isfinite(mag).any() else 0.0
    if top > 0:
        levels = np.unique(np.linspace(0.0, top, 12)[1:])
        filled = ax.contourf(u, v, mag, levels=np.concatenate([[0.0], levels]), cmap="magma_r", alpha=0.8)
        lines = ax.contour(u, v, mag, levels=levels, colors="k", linewidths=0.5)
        ax.clabel(lines, fmt="%.3g", fontsize=7)
        fig.colorbar(filled, ax=ax, label="px")
    else:
        ax.text(0.5, 0.5, "no distortion", transform=ax.transAxes, ha="center")
    ax.plot([cam["cx"]], [cam["cy"]], "+", color="tab:blue", ms=12, label="principal point")
    ax.legend(loc="upper right")
    fig.savefig(path)


# -- HTML -----------------------------------------------------------------------------------------


def _num(x: Any, digits: int = 4) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    if isinstance(x, int) and not isinstance(x, bool):
        return str(x)
    return f"{float(x):.{digits}f}"


def _pm(value: Any, std: Any, digits: int = 4) -> str:
    if std is None or not isinstance(std, int | float) or std == 0:
        return _num(value, digits)
    return f"{_num(value, digits)} &plusmn; {_num(std, digits)}"


def _table(head: Sequence[str], rows: Sequence[Sequence[str]], css: str = "") -> str:
    h = "".join(f"<th>{c}</th>" for c in head)
    body = "\n".join("<tr>" + "".join(f"<td>{c}</td>" for c in r) + "</tr>" for r in rows)
    return f'<table class="{css}"><thead><tr>{h}</tr></thead><tbody>\n{body}\n</tbody></table>'


@dataclass
class DotTableSummary:
    mean_error_mm: float | None
    error_std_mm: float | None
    radius_std_px: float | None
    radius_std_mm: float | None
    rows: int


def _stats(x: np.ndarray) -> tuple[float | None, float | None]:
    x = x[np.isfinite(x)]
    if not x.size:
        return None, None
    return float(x.mean()), float(x.std(ddof=1)) if x.size > 1 else 0.0


def has_marker(result: dict[str, Any]) -> bool:
    """Whether dot (0, 0) is the enlarged orientation marker.

    The target spec says so when the result carries it; otherwise the dots do:
    a marker is drawn at least 1.3 times the diameter of the others (the
    ROS-Industrial board: about 1.6 times).
    """
    target = result.get("target")
    if isinstance(target, dict):
        return bool(target.get("marker"))
    if isinstance(target, str):
        return target.rstrip().endswith(":marker")
    rows = result.get("dots", [])
    origin = [d.get("radius_mm") for d in rows if d["row"] == 0 and d["col"] == 0]
    others = [d.get("radius_mm") for d in rows if not (d["row"] == 0 and d["col"] == 0)]
    origin = [r for r in origin if isinstance(r, int | float) and math.isfinite(r)]
    others = [r for r in others if isinstance(r, int | float) and math.isfinite(r)]
    if not origin or not others:
        return False
    return float(np.median(origin)) > 1.3 * float(np.median(others))


def dot_table_summary(result: dict[str, Any], dots: DotArrays) -> DotTableSummary:
    """The footer figures of the per-dot table, computed from its rows.

    As the solver defines them: the physical error's mean is over every dot
    (an unmeasurable dot counts as a row, not as an error); the radius spread
    leaves out the enlarged marker dot, which is no sample of the dot size.
    """
    rows = result.get("dots", [])
    finite = dots.error_mm[np.isfinite(dots.error_mm)]
    mean = float(finite.sum() / len(rows)) if finite.size else None
    _, err_std = _stats(dots.error_mm)
    marker = has_marker(result)
    keep = np.array([not (marker and d["row"] == 0 and d["col"] == 0) for d in rows], dtype=bool)
    _, r_px = _stats(_column(rows, "radius_px")[keep] if rows else np.array([]))
    _, r_mm = _stats(_column(rows, "radius_mm")[keep] if rows else np.array([]))
    return DotTableSummary(mean, err_std, r_px, r_mm, len(rows))


def _dot_rows(result: dict[str, Any], dots: DotArrays) -> list[list[str]]:
    views = result.get("views", [])
    out = []
    corrected = dots.corrected
    for i, d in enumerate(result.get("dots", [])):
        name = view_name(views[d["view"]], d["view"]) if d["view"] < len(views) else str(d["view"])
        res = d.get("residual_px")
        if res is None and corrected is not None:
            res = float(np.hypot(*corrected[i]))
        out.append(
            [
                html.escape(name),
                str(d["row"]),
                str(d["col"]),
                _num(d.get("radius_px")),
                _num(d.get("radius_mm")),
                _num(d.get("u")),
                _num(d.get("v")),
                _num(d.get("x_mm")),
                _num(d.get("y_mm")),
                _num(None if not math.isfinite(dots.error_mm[i]) else float(dots.error_mm[i]), 5),
                _num(res),
                "outlier" if d.get("outlier") else "",
            ]
        )
    return out


_CSS = """
body { font-family: sans-serif; margin: 2em; color: #222; max-width: 1200px; }
table { border-collapse: collapse; margin: 0.5em 0 1.5em 0; }
th, td { border: 1px solid #bbb; padding: 2px 8px; text-align: right; font-size: 13px; }
th { background: #eee; }
td:first-child { text-align: left; }
img { max-width: 100%; border: 1px solid #ddd; margin: 0.5em 0; }
.pass { color: #070; font-weight: bold; } .fail { color: #b00; font-weight: bold; }
.dots { font-family: monospace; }
.note { color: #850; }
"""


def _summary_html(result: dict[str, Any], table: DotTableSummary, verdict: Verdict | None) -> str:
    cam, std = result["camera"], result.get("std", {})
    parts = []
    if verdict is not None:
        css = "pass" if verdict.passed else "fail"
        parts.append(f'<p>Acceptance: <span class="{css}" id="verdict">{verdict.label}</span></p>')
        if verdict.failures:
            parts.append("<ul>" + "".join(f"<li>{html.escape(f)}</li>" for f in verdict.failures) + "</ul>")
    rows = [[k, _pm(cam[k], std.get(k))] for k in ("fx", "fy", "cx", "cy")]
    rows.append(["skew", _pm(cam.get("skew", 0.0), std.get("skew"))])
    std_dist = std.get("dist") or [None] * len(cam["dist"])
    for name, value, s in zip(DIST_NAMES, cam["dist"], std_dist, strict=False):
        rows.append([name, _pm(value, s, 6)])
    focal = result.get("focal_length_mm")
    if isinstance(focal, dict):
        pitch = f" at {result['pixel_um']:g} um pixels" if result.get("pixel_um") else ""
        rows.append([f"focal length (mm){pitch}", f"{_num(focal.get('x'))} (x), {_num(focal.get('y'))} (y)"])
    parts.append("<h2>Camera</h2>")
    parts.append(
        f"<p>Model {html.escape(str(cam['model']))}, {cam['width']} x {cam['height']} px. "
        "Values in px except the distortion coefficients (unitless); &plusmn; one standard deviation.</p>"
    )
    parts.append(_table(["parameter", "value"], rows))
    phys = result.get("physical_error_mm") or {}
    figures = [
        ["RMS residual, bias-corrected (px)", _num(result.get("rms_px"))],
        ["RMS residual, raw (px)", _num(result.get("rms_raw_px"))],
        [
            "physical error mean / RMS / max (mm)",
            f"{_num(phys.get('mean'), 5)} / {_num(phys.get('rms'), 5)} / {_num(phys.get('max'), 5)}",
        ],
        [
            "dot radius std (px / mm)",
            f"{_num(result.get('radius_std_px'))} / {_num(result.get('radius_std_mm'))}",
        ],
        ["distortion, largest radial (%)", _num(result.get("distortion_pct"))],
        [
            "views used",
            f"{sum(1 for v in result.get('views', []) if v.get('used', True))}"
            f" of {len(result.get('views', []))}",
        ],
        ["dots", f"{table.rows} ({sum(1 for d in result.get('dots', []) if d.get('outlier'))} outliers)"],
    ]
    figures += _uncertainty_rows(result)
    parts.append("<h2>Fit</h2>")
    parts.append(_table(["figure", "value"], figures))
    worst = worst_views(result)
    if worst:
        names = ", ".join(f"<b>{html.escape(n)}</b> ({r:.4f} px)" for _, n, r in worst)
        parts.append(f'<p id="worst-views">Worst views: {names}.</p>')
    for note in result.get("notes") or []:
        parts.append(f'<p class="note">Note: {html.escape(str(note))}</p>')
    return "\n".join(parts)


def _uncertainty_rows(result: dict[str, Any]) -> list[list[str]]:
    """What the result says of its own accuracy: the expected model error over the image, and
    over the part of it no dot was near."""
    unc = result.get("model_uncertainty_px") or {}
    if unc.get("rms") is None:
        return []

    def pair(u: dict[str, Any]) -> str:
        return (
            f"{_num(u.get('rms'))} / {_num(u.get('max'))} "
            f"({_num(u.get('rms_rotation_compensated'))} / {_num(u.get('max_rotation_compensated'))})"
        )

    rows = [["expected model error over the image, RMS / max (rotation removed), px", pair(unc)]]
    extra = result.get("uncertainty") or {}
    if extra.get("extrapolated_fraction") is not None:
        rows.append(
            [
                "image with no dot near (extrapolated)",
                f"{extra['extrapolated_fraction']:.1%}, expected error there "
                + pair(extra.get("extrapolated_model_uncertainty_px") or {}),
            ]
        )
    return rows


def _views_html(result: dict[str, Any]) -> str:
    rows = []
    for i, v in enumerate(result.get("views", [])):
        rows.append(
            [
                html.escape(view_name(v, i)),
                "yes" if v.get("used", True) else f"no: {html.escape(str(v.get('reason') or ''))}",
                str(v.get("dots", "")),
                _num(v.get("rms_px")),
                _num(v.get("rms_raw_px")),
            ]
        )
    return _table(["view", "used", "dots", "RMS (px)", "raw RMS (px)"], rows)


def _dot_table_html(result: dict[str, Any], dots: DotArrays, table: DotTableSummary) -> str:
    head = [
        "view",
        "row",
        "col",
        "radius (px)",
        "radius (mm)",
        "u (px)",
        "v (px)",
        "X (mm)",
        "Y (mm)",
        "error (mm)",
        "residual (px)",
        "",
    ]
    foot = [
        ["mean physical error (mm)", f'<span id="mean-error-mm">{_num(table.mean_error_mm, 6)}</span>'],
        ["std of the physical error (mm)", _num(table.error_std_mm, 6)],
        ["std of the radius (px)", f'<span id="radius-std-px">{_num(table.radius_std_px, 6)}</span>'],
        ["std of the radius (mm)", f'<span id="radius-std-mm">{_num(table.radius_std_mm, 6)}</span>'],
    ]
    parts = [
        "<h2>Per-dot table</h2>",
        "<p>As in the seed paper: each dot's radius (px, and mm on the board), "
        "its centre in the image (u, v px) and on the board (X, Y mm, back-projected through the "
        "calibration), the error against the board's nominal position (mm) and the bias-corrected "
        "residual (px).</p>",
        _table(["figure", "value"], foot),
    ]
    stated = (result.get("physical_error_mm") or {}).get("mean")
    if (
        table.mean_error_mm is not None
        and isinstance(stated, int | float)
        and abs(table.mean_error_mm - stated) > 1e-6 * max(1.0, abs(stated))
    ):
        parts.append(
            f'<p class="note">The result file states a mean physical error of {stated:.6f} mm; '
            "the table's rows give the value above.</p>"
        )
    parts.append(_table(head, _dot_rows(result, dots), "dots"))
    return "\n".join(parts)


def write_report(
    result: dict[str, Any],
    out_dir: Path,
    *,
    verdict: Verdict | None = None,
    title: str | None = None,
    pixel_um: float | None = None,
) -> Path:
    """Writes report.html and its PNGs into out_dir (created if needed); returns the HTML's path.

    verdict: the acceptance decision to show; pixel_um: the pixel pitch (micrometres), to state
    the effective focal length in mm (as the seed paper does) when the result does not already.
    """
    result = validate_result(result)
    if pixel_um is not None:
        if not (math.isfinite(pixel_um) and pixel_um > 0):
            raise ValueError(f"pixel pitch must be a positive number of micrometres, got {pixel_um}")
        cam = result["camera"]
        focal = {"x": cam["fx"] * pixel_um / 1000.0, "y": cam["fy"] * pixel_um / 1000.0}
        result = result | {"focal_length_mm": focal, "pixel_um": pixel_um}
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    cam = result["camera"]
    dots = dot_arrays(result)
    plot_coverage(out_dir / "coverage.png", cam, dots)
    scale = _arrow_scale([dots.raw, dots.corrected], cam) if dots.raw is not None else 1.0
    plot_residuals(
        out_dir / "residuals_raw.png",
        cam,
        dots,
        dots.raw,
        "Residuals, raw (contour centre taken as dot centre)",
        scale,
    )
    plot_residuals(
        out_dir / "residuals_corrected.png", cam, dots, dots.corrected, "Residuals, bias-corrected", scale
    )
    plot_histogram(out_dir / "residual_hist.png", dots)
    plot_view_rms(out_dir / "view_rms.png", result)
    plot_distortion(out_dir / "distortion.png", cam)
    plots = list(PLOT_FILES)
    if plot_uncertainty(out_dir / "uncertainty.png", result):
        plots.append("uncertainty.png")

    table = dot_table_summary(result, dots)
    heading = title or "dotcal calibration report" + (f": {result['serial']}" if result.get("serial") else "")
    captions = {
        "coverage.png": "Image coverage of the dots used. Empty cells are regions the calibration knows "
        "little about; add views with the board there.",
        "residuals_raw.png": "Residual vectors, raw: observed contour centre minus projected dot centre.",
        "residuals_corrected.png": "Residual vectors after the circle-centre bias correction (same scale).",
        "residual_hist.png": "Residual lengths, raw and bias-corrected.",
        "view_rms.png": "RMS residual per view; the worst views are named.",
        "distortion.png": "How far the lens moves each image point (px), from the calibrated distortion.",
        "uncertainty.png": "Expected model error over the image (px), plain and with the camera-frame "
        "rotation removed, from the larger of the independent and per-view noise models; the dots "
        "used are drawn, and the hatched region had no dot near it (the model is extrapolated there).",
    }
    figures = "\n".join(
        f'<figure><img src="{name}" alt="{name}">'
        f"<figcaption>{html.escape(captions[name])}</figcaption></figure>"
        for name in plots
    )
    meta = [
        f"{html.escape(k)}: {html.escape(str(result[k]))}"
        for k in ("serial", "firmware", "station", "target", "time_utc")
        if result.get(k) is not None
    ]
    page = f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{html.escape(heading)}</title>
<style>{_CSS}</style></head>
<body>
<h1>{html.escape(heading)}</h1>
<p>{"<br>".join(meta)}</p>
{_summary_html(result, table, verdict)}
<h2>Plots</h2>
{figures}
<h2>Views</h2>
{_views_html(result)}
{_dot_table_html(result, dots, table)}
</body></html>
"""
    path = out_dir / "report.html"
    path.write_text(page)
    return path
