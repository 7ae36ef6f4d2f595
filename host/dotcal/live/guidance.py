"""Operator guidance while views are collected: which sensor regions have had
dots, which tilts the board has shown, how sharp the last view was, and one
hint on what to do next.

Everything here reads the views' Coverage (dotcal.live.coverage), which the capture
works out only when its views change, and the last frame's own quality, so it is cheap
enough for every frame and can be tested on synthetic views without a camera.

The image corners hold most of what a lens model can get wrong, and a board
whose dots must all be in view rarely reaches them. Once the centre of the
image has dots, the hint asks for the image corners one by one (BoofCV's corner
"magnets"): each is a square of coverage.IMAGE_CORNER_FRAC of the image's shorter
side, covered only when dots have been seen inside it. A coded board can run
off the image there; a whole-board-only target is asked to go as far in as it
can while it stays whole.

Tilt is read from each view's quad in image space: the side of the
board nearer the camera looks longer. "Tilt the board left" means: bring its
left edge nearer the camera (turn it about the vertical axis), so the left
side of its image grows.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from dotcal.live.capture import AutoCapture
from dotcal.live.coverage import GRID_COLS, GRID_ROWS, Coverage, image_corner_cell

#: A side this much longer than its opposite counts as a tilt (about 12 deg).
TILT_MIN = 0.08
#: Coverage bars below this are worth a hint.
BAR_LEVEL = 0.7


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


def next_hint(coverage: Coverage, partial: bool = False) -> str:
    """What the operator should do next, from what coverage is missing.

    Order: get a first view; once the centre has dots, each image corner
    (coverage.next_image_corner); fill an empty image region (corners first); show a tilt
    direction not yet seen; vary the size; then the emptiest region; else the
    coverage is complete. partial: the board is coded, and may run off the
    image."""
    if not coverage.views:
        return "show the whole board to the camera and hold it still"
    grid, bars = coverage.grid, coverage.bars
    rows, cols = grid.shape
    if coverage.next_image_corner is not None:
        how = (
            "let the board run off the image there (a coded board is found from any part of it)"
            if partial
            else "as far in as the whole board stays in view"
        )
        corner = coverage.next_image_corner
        return f"move the board into the {corner} corner of the image, {how}: no dots there yet"
    if coverage.next_cell is not None:
        name = cell_name(*coverage.next_cell, rows, cols)
        return f"move the board towards the {name} of the image (no dots there yet)"
    h = [t[0] for t in coverage.tilts]
    v = [t[1] for t in coverage.tilts]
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
    if bars.size < BAR_LEVEL:
        if max(coverage.sizes) < 0.4:
            return "move the board closer to the camera (fill more of the image)"
        return "move the board farther from the camera"
    weakest = np.unravel_index(int(np.argmin(grid)), grid.shape)
    if grid[weakest] < 0.25 * grid.mean():
        name = cell_name(int(weakest[0]), int(weakest[1]), rows, cols)
        return f"move the board towards the {name} of the image (few dots there)"
    if bars.x < BAR_LEVEL or bars.y < BAR_LEVEL:
        axis = "left and right" if bars.x <= bars.y else "up and down"
        return f"move the board {axis} across the image"
    return "coverage is good: a few more varied views, or wait for the solve"


def block_map(grid: np.ndarray, next_image_corner: str | None = None) -> list[str]:
    """The coverage grid as lines of blocks: ' ' none, then light to full; the image corner
    to fill next is marked with a ◎ at its outer side."""
    shades = " ░▒▓█"
    peak = max(int(grid.max()), 1)
    marked = image_corner_cell(next_image_corner, grid) if next_image_corner else None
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
    sharpness: Sharpness
    found: bool
    hint: str


def guidance_for(auto: AutoCapture, fields: dict[str, Any], target_views: int) -> Guidance:
    """The guidance after a frame: the capture's coverage as it stands, this frame's quality."""
    return Guidance(
        views=len(auto.views),
        target_views=target_views,
        coverage=auto.coverage,
        sharpness=frame_sharpness(fields),
        found=auto.usable(fields),
        hint=next_hint(auto.coverage, auto.coded),
    )


def bar(fraction: float, width: int = 20) -> str:
    n = int(round(max(0.0, min(1.0, fraction)) * width))
    return "#" * n + "-" * (width - n)


def progress_line(port: str, g: Guidance) -> str:
    """The plain line printed per captured view when stderr is not a terminal."""
    c = g.coverage.bars
    s = g.sharpness
    return (
        f"{port}: view {g.views}/{g.target_views}  x {c.x:.0%} y {c.y:.0%} size {c.size:.0%} "
        f"skew {c.skew:.0%}  contrast {s.contrast:.0f} residual {s.residual_px:.3f} px  next: {g.hint}"
    )
