"""Maps over the image: a calibration's expected model error (its uncertainty), and
the difference between two calibrations (`dotcal compare`).

The uncertainty map draws, side by side, the expected error plain and with the
camera-frame rotation removed (dotcal.calibration.uncertainty: the larger of the
independent and per-view noise models at each pixel), the dots the solve used on
top, and hatches the region no dot was near, where the figure is an
extrapolation of the lens model.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from dotcal.calibration.uncertainty import HONEST_STEP_PX, honest_map_of
from dotcal.camera import CameraLike, as_camera

STEP_PX = HONEST_STEP_PX


def corner_note(ax: Any, text: str, color: str = "black", fontsize: int = 9) -> None:
    """A plot's note in its lower-left corner."""
    ax.text(0.01, 0.01, text, transform=ax.transAxes, color=color, fontsize=fontsize, va="bottom")


def _grid_shape(pixels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return np.unique(pixels[:, 0]), np.unique(pixels[:, 1])


def _on_grid(pixels: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Scattered grid values (some pixels may be missing where the model folds) as a masked 2-D array."""
    us, vs = _grid_shape(pixels)
    grid = np.full((len(vs), len(us)), np.nan)
    grid[np.searchsorted(vs, pixels[:, 1]), np.searchsorted(us, pixels[:, 0])] = values
    return us, vs, np.ma.masked_invalid(grid)


def _axes(fig: Figure, where: int, cam: Any, title: str) -> Any:
    ax = fig.add_subplot(1, 2, where)
    ax.set_xlim(-0.5, cam.width - 0.5)
    ax.set_ylim(cam.height - 0.5, -0.5)
    ax.set_aspect("equal")
    ax.set_xlabel("u (px)")
    ax.set_ylabel("v (px)")
    ax.set_title(title)
    return ax


def _panel(fig: Figure, where: int, cam: Any, pixels: np.ndarray, values: np.ndarray, title: str) -> Any:
    ax = _axes(fig, where, cam, title)
    us, vs, grid = _on_grid(pixels, values)
    mesh = ax.pcolormesh(us, vs, grid, cmap="magma", shading="nearest")
    levels = np.quantile(values[np.isfinite(values)], [0.5, 0.9]) if np.isfinite(values).any() else []
    if len(levels) and levels[0] < levels[-1]:
        ax.contour(us, vs, grid, levels=sorted(set(levels)), colors="white", linewidths=0.6)
    fig.colorbar(mesh, ax=ax, label="px", shrink=0.8)
    return ax


def _new_figure() -> Figure:
    fig = Figure(figsize=(13.0, 5.0), dpi=100, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def plot_uncertainty(path: Path, result: dict[str, Any]) -> bool:
    """uncertainty.png from a result with its covariance; False (nothing written) without one.
    The map and its hatched region are the ones the result's own figures were taken from."""
    honest = honest_map_of(result)
    if honest is None:
        return False
    cam = as_camera(result["camera"])
    m, observed, outside = honest.map, honest.observed, honest.extrapolated
    fig = _new_figure()
    for where, values, title in (
        (1, m.plain, "expected model error, plain"),
        (2, m.rotation_compensated, "expected model error, rotation removed"),
    ):
        ax = _panel(fig, where, cam, m.pixels, values, title)
        if len(observed):
            ax.plot(observed[:, 0], observed[:, 1], ".", color="#4fc3f7", markersize=1.5, alpha=0.7)
        us, vs, hatch = _on_grid(m.pixels, np.where(outside, 1.0, np.nan))
        if outside.any():
            ax.contourf(us, vs, hatch.filled(0.0), levels=[0.5, 1.5], colors="none", hatches=["///"])
        corner_note(ax, f"hatched: no dot near ({outside.mean():.0%} of the image, extrapolated)", "white", 8)
    fig.savefig(path)
    return True


def difference_map(reference: CameraLike, other: CameraLike, step: int = STEP_PX) -> dict[str, Any]:
    """Per pixel of the reference's image: how far `other` puts the reference's ray, plain and with
    the best rotation removed (camera.model_difference's figures, pixel by pixel)."""
    return as_camera(reference).difference(as_camera(other), step, per_pixel=True)


def plot_difference(
    path: Path, reference: CameraLike, other: CameraLike, labels: tuple[str, str], step: int = STEP_PX
) -> None:
    d = difference_map(reference, other, step)
    cam = as_camera(reference)
    fig = _new_figure()
    _panel(fig, 1, cam, d["pixels"], d["plain_px"], f"{labels[1]} vs {labels[0]}: plain")
    _panel(fig, 2, cam, d["pixels"], d["rotation_compensated_px"], "rotation removed")
    fig.savefig(path)
