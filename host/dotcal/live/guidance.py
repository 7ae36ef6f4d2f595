"""Operator guidance while views are collected: which sensor regions have had
dots, which tilts the board has shown, how sharp the last view was, and one
hint on what to do next.

Everything here works on image-space geometry only (the captured views'
dots and corner quadrilaterals), so it is cheap enough to run on every frame
and can be tested on synthetic views without a camera.

Tilt is read from the corner quadrilateral in image space: the side of the
board nearer the camera looks longer. "Tilt the board left" means: bring its
left edge nearer the camera (turn it about the vertical axis), so the left
side of its image grows.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from dotcal.live.capture import AutoCapture, Coverage

GRID_COLS = 4
GRID_ROWS = 3
#: A side this much longer than its opposite counts as a tilt (about 12 deg).
TILT_MIN = 0.08
#: Coverage bars below this are worth a hint.
BAR_LEVEL = 0.7

_ROW_NAMES = ("top", "middle", "bottom")
_COL_NAMES_4 = ("far left", "left", "right", "far right")


def coverage_grid(
    views: Sequence[dict[str, np.ndarray]],
    width: int,
    height: int,
    cols: int = GRID_COLS,
    rows: int = GRID_ROWS,
) -> np.ndarray:
    """Dots seen per image cell (rows x cols), summed over the views."""
    grid = np.zeros((rows, cols), dtype=int)
    for dots in views:
        u = np.asarray(dots["u"], dtype=float)
        v = np.asarray(dots["v"], dtype=float)
        inside = (u >= -0.5) & (u < width - 0.5) & (v >= -0.5) & (v < height - 0.5)
        ci = np.clip(((u[inside] + 0.5) * cols / width).astype(int), 0, cols - 1)
        ri = np.clip(((v[inside] + 0.5) * rows / height).astype(int), 0, rows - 1)
        np.add.at(grid, (ri, ci), 1)
    return grid


def cell_name(row: int, col: int, rows: int = GRID_ROWS, cols: int = GRID_COLS) -> str:
    """A region's name for a hint: 'top-right corner', 'left edge', 'centre'."""
    vert = "top" if row == 0 else "bottom" if row == rows - 1 else ""
    horiz = "left" if col == 0 else "right" if col == cols - 1 else ""
    if vert and horiz:
        return f"{vert}-{horiz} corner"
    if vert or horiz:
        side = vert or horiz
        if cols == 4 and not horiz and vert:
            return f"{vert} edge, {'left' if col < cols / 2 else 'right'} of centre"
        return f"{side} edge"
    if cols == 4:
        return f"centre, {'left' if col < cols / 2 else 'right'}"
    return "centre"


def view_tilt(corners: np.ndarray) -> tuple[float, float]:
    """(horizontal, vertical) tilt of one view from its 4 image corners.

    horizontal > 0: the right side of the board's image is longer (right edge
    nearer the camera); vertical > 0: the bottom side is longer. Each is the
    relative length difference of the two opposite sides."""
    c = np.asarray(corners, dtype=float)
    by_u = c[np.argsort(c[:, 0])]
    by_v = c[np.argsort(c[:, 1])]
    left = float(np.linalg.norm(by_u[0] - by_u[1]))
    right = float(np.linalg.norm(by_u[2] - by_u[3]))
    top = float(np.linalg.norm(by_v[0] - by_v[1]))
    bottom = float(np.linalg.norm(by_v[2] - by_v[3]))
    return (right - left) / max(left, right, 1e-9), (bottom - top) / max(top, bottom, 1e-9)


@dataclass
class Sharpness:
    """The last DOTS frame's quality: edge contrast (grey levels) and fit residual (px)."""

    contrast: float
    residual_px: float
    dots: int

    @property
    def quality(self) -> str:
        if self.dots == 0:
            return "no dots"
        if self.contrast < 20 or self.residual_px > 0.3:
            return "poor (blurred or dim: hold still, add light, refocus)"
        if self.contrast < 40 or self.residual_px > 0.12:
            return "fair"
        return "good"


def frame_sharpness(fields: dict[str, Any]) -> Sharpness:
    """From a DOTS message's per-dot contrast and ellipse-fit residual."""
    dots = fields.get("dots") or []
    if not dots:
        return Sharpness(0.0, 0.0, 0)
    contrast = float(np.mean([d["contrast"] for d in dots]))
    residual = float(np.median([d["residual"] for d in dots]))
    return Sharpness(contrast, residual, len(dots))


def next_hint(
    views: Sequence[dict[str, np.ndarray]],
    corners: Sequence[np.ndarray],
    coverage: Coverage,
    width: int,
    height: int,
) -> str:
    """What the operator should do next, from what coverage is missing.

    Order: get a first view; fill an empty image region (corners matter
    most for distortion); show a tilt direction not yet seen; vary the size;
    then the emptiest region; else the coverage is complete."""
    if not views:
        return "show the whole board to the camera and hold it still"
    grid = coverage_grid(views, width, height)
    rows, cols = grid.shape
    empty = [(r, c) for r in range(rows) for c in range(cols) if grid[r, c] == 0]
    if empty:
        # Corners first: they hold the distortion; then edges, then the
        # centre; among equals the one farthest from where the dots have been.
        ys, xs = np.nonzero(grid)
        weights = grid[ys, xs]
        mean_r, mean_c = (rows - 1) / 2.0, (cols - 1) / 2.0
        if weights.sum() > 0:
            mean_r, mean_c = float(np.average(ys, weights=weights)), float(np.average(xs, weights=weights))

        def rank(rc: tuple[int, int]) -> tuple[int, float, int, int]:
            r, c = rc
            border = int(r in (0, rows - 1)) + int(c in (0, cols - 1))
            return (-border, -round(np.hypot(r - mean_r, c - mean_c), 6), r, c)

        r, c = sorted(empty, key=rank)[0]
        return f"move the board towards the {cell_name(r, c, rows, cols)} of the image (no dots there yet)"
    tilts = [view_tilt(c) for c in corners]
    h = [t[0] for t in tilts]
    v = [t[1] for t in tilts]
    missing = []
    if min(h) > -TILT_MIN:
        missing.append((min(h), "tilt the board left (left edge towards the camera)"))
    if max(h) < TILT_MIN:
        missing.append((-max(h), "tilt the board right (right edge towards the camera)"))
    if min(v) > -TILT_MIN:
        missing.append((min(v), "tilt the board up (top edge towards the camera)"))
    if max(v) < TILT_MIN:
        missing.append((-max(v), "tilt the board down (bottom edge towards the camera)"))
    if missing:
        return sorted(missing)[-1][1]  # the direction furthest from having been shown
    if coverage.size < BAR_LEVEL:
        sizes = [_size(c, width, height) for c in corners]
        if max(sizes) < 0.4:
            return "move the board closer to the camera (fill more of the image)"
        return "move the board farther from the camera"
    weakest = np.unravel_index(int(np.argmin(grid)), grid.shape)
    if grid[weakest] < 0.25 * grid.mean():
        name = cell_name(int(weakest[0]), int(weakest[1]), rows, cols)
        return f"move the board towards the {name} of the image (few dots there)"
    if coverage.x < BAR_LEVEL or coverage.y < BAR_LEVEL:
        axis = "left and right" if coverage.x <= coverage.y else "up and down"
        return f"move the board {axis} across the image"
    return "coverage is good: a few more varied views, or wait for the solve"


def _size(corners: np.ndarray, width: int, height: int) -> float:
    c = np.asarray(corners, dtype=float)
    d1, d2 = c[2] - c[0], c[3] - c[1]
    area = 0.5 * abs(float(d1[0] * d2[1] - d1[1] * d2[0]))
    return float(np.sqrt(area) / np.hypot(width, height))


def block_map(grid: np.ndarray) -> list[str]:
    """The coverage grid as lines of blocks: ' ' none, then light to full."""
    shades = " ░▒▓█"
    peak = max(int(grid.max()), 1)
    lines = []
    for row in grid:
        cells = []
        for n in row:
            level = 0 if n == 0 else 1 + min(3, int(3 * n / peak))
            cells.append(shades[level] * 3)
        lines.append("|" + "".join(cells) + "|")
    return lines


@dataclass
class Guidance:
    """The state one camera's display shows."""

    views: int
    target_views: int
    coverage: Coverage
    grid: np.ndarray
    sharpness: Sharpness
    found: bool
    hint: str


def guidance_for(auto: AutoCapture, fields: dict[str, Any], target_views: int) -> Guidance:
    dots = [v.dots for v in auto.views]
    corners = [v.corners for v in auto.views]
    cov = auto.coverage()
    return Guidance(
        views=len(auto.views),
        target_views=target_views,
        coverage=cov,
        grid=coverage_grid(dots, auto.width, auto.height),
        sharpness=frame_sharpness(fields),
        found=len(fields.get("dots") or []) == auto.count,
        hint=next_hint(dots, corners, cov, auto.width, auto.height),
    )


def bar(fraction: float, width: int = 20) -> str:
    n = int(round(max(0.0, min(1.0, fraction)) * width))
    return "#" * n + "-" * (width - n)


def progress_line(port: str, g: Guidance) -> str:
    """The plain line printed per captured view when stderr is not a terminal."""
    c = g.coverage
    s = g.sharpness
    return (
        f"{port}: view {g.views}/{g.target_views}  x {c.x:.0%} y {c.y:.0%} size {c.size:.0%} "
        f"skew {c.skew:.0%}  contrast {s.contrast:.0f} residual {s.residual_px:.3f} px  next: {g.hint}"
    )
