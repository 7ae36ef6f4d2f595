"""Operator guidance while views are collected: which sensor regions have had
dots, which tilts the board has shown, how sharp the last view was, and one
hint on what to do next.

Everything here works on image-space geometry only (the captured views'
dots and corner quadrilaterals), so it is cheap enough to run on every frame
and can be tested on synthetic views without a camera.

The image corners hold most of what a lens model can get wrong, and a board
whose dots must all be in view rarely reaches them. Once the centre of the
image has dots, the hint asks for the corners one by one (BoofCV's corner
"magnets"): each corner is a square of capture.CORNER_FRAC of the image's shorter
side, covered only when dots have been seen inside it (capture.corner_counts). A coded board can run
off the image there; a whole-board-only target is asked to go as far in as it
can while it stays whole.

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

from dotcal.live.capture import CORNER_NAMES, AutoCapture, Coverage, corner_counts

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


def corner_to_fill(views: Sequence[dict[str, np.ndarray]], width: int, height: int) -> str | None:
    """The corner the operator should fill next: None until the centre of the image (its
    middle cells of the coverage grid) has dots, and once every corner has them; else the
    empty corner farthest from the mean of the dots seen."""
    grid = coverage_grid(views, width, height)
    rows, cols = grid.shape
    middle = grid[(rows - 1) // 2 : rows // 2 + 1, (cols - 1) // 2 : cols // 2 + 1]
    counts = corner_counts(views, width, height)
    empty = [name for name in CORNER_NAMES if counts[name] == 0]
    if not empty or not (middle > 0).all():
        return None
    u = np.concatenate([np.asarray(d["u"], dtype=float) for d in views])
    v = np.concatenate([np.asarray(d["v"], dtype=float) for d in views])
    at = {
        "top-left": (0.0, 0.0),
        "top-right": (width - 1.0, 0.0),
        "bottom-right": (width - 1.0, height - 1.0),
        "bottom-left": (0.0, height - 1.0),
    }
    mean = (float(u.mean()), float(v.mean()))
    return max(
        empty,
        key=lambda name: (round(float(np.hypot(*np.subtract(at[name], mean))), 6), -CORNER_NAMES.index(name)),
    )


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


def next_empty_cell(grid: np.ndarray) -> tuple[int, int] | None:
    """The coverage-grid cell (row, col) to fill next, or None when none is empty.
    Corners first (they hold the distortion), then edges, then the centre; among equals
    the one farthest from where the dots have been."""
    rows, cols = grid.shape
    empty = [(r, c) for r in range(rows) for c in range(cols) if grid[r, c] == 0]
    if not empty:
        return None
    ys, xs = np.nonzero(grid)
    weights = grid[ys, xs]
    mean_r, mean_c = (rows - 1) / 2.0, (cols - 1) / 2.0
    if weights.sum() > 0:
        mean_r, mean_c = float(np.average(ys, weights=weights)), float(np.average(xs, weights=weights))

    def rank(rc: tuple[int, int]) -> tuple[int, float, int, int]:
        r, c = rc
        border = int(r in (0, rows - 1)) + int(c in (0, cols - 1))
        return (-border, -round(np.hypot(r - mean_r, c - mean_c), 6), r, c)

    return sorted(empty, key=rank)[0]


def next_hint(
    views: Sequence[dict[str, np.ndarray]],
    corners: Sequence[np.ndarray],
    coverage: Coverage,
    width: int,
    height: int,
    partial: bool = False,
) -> str:
    """What the operator should do next, from what coverage is missing.

    Order: get a first view; once the centre has dots, each image corner
    (corner_to_fill); fill an empty image region (corners first); show a tilt
    direction not yet seen; vary the size; then the emptiest region; else the
    coverage is complete. partial: the board is coded, and may run off the
    image."""
    if not views:
        return "show the whole board to the camera and hold it still"
    grid = coverage_grid(views, width, height)
    rows, cols = grid.shape
    corner = corner_to_fill(views, width, height)
    if corner is not None:
        how = (
            "let the board run off the image there (a coded board is found from any part of it)"
            if partial
            else "as far in as the whole board stays in view"
        )
        return f"move the board into the {corner} corner of the image, {how}: no dots there yet"
    cell = next_empty_cell(grid)
    if cell is not None:
        return f"move the board towards the {cell_name(*cell, rows, cols)} of the image (no dots there yet)"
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


def block_map(grid: np.ndarray, next_corner: str | None = None) -> list[str]:
    """The coverage grid as lines of blocks: ' ' none, then light to full; the corner to fill
    next (corner_to_fill) is marked with a ◎ at its outer side."""
    shades = " ░▒▓█"
    peak = max(int(grid.max()), 1)
    rows, cols = grid.shape
    marked = {
        "top-left": (0, 0),
        "top-right": (0, cols - 1),
        "bottom-right": (rows - 1, cols - 1),
        "bottom-left": (rows - 1, 0),
    }.get(next_corner or "")
    lines = []
    for r, row in enumerate(grid):
        cells = []
        for c, n in enumerate(row):
            level = 0 if n == 0 else 1 + min(3, int(3 * n / peak))
            cell = shades[level] * 3
            if (r, c) == marked:
                cell = "◎" + cell[1:] if c == 0 else cell[:-1] + "◎"
            cells.append(cell)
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
    corners: dict[str, int]  # dots seen in each image corner's square
    next_corner: str | None  # the corner the hint asks for, if any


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
        found=auto.usable(fields),
        hint=next_hint(dots, corners, cov, auto.width, auto.height, auto.partial),
        corners=corner_counts(dots, auto.width, auto.height),
        next_corner=corner_to_fill(dots, auto.width, auto.height),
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
