"""What the captured views cover, worked out once each time the views change.

Three different things are called corners in live capture, and each has its own name:

- a view's *corner dots*: the dots at the extremes of row + col and col - row of the part
  of the board seen (for a whole board, its four corners; `corner_dots`);
- its *quad*: the quadrilateral through those dots' image positions (`board_quad`), from
  which the size, skew and tilt of the view are read;
- the *image corners*: the four squares of IMAGE_CORNER_FRAC of the image's shorter side
  at the corners of the sensor, where a lens model goes wrong first and which the
  operator is asked to fill with dots (`IMAGE_CORNERS`).

The bars follow ROS camera_calibration's: X and Y (where the quads' centres have been,
across the image), size (how large a quad has looked) and skew (how unequal its opposite
sides); each is the fraction of its useful range the views span.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

#: Each image corner's square: this fraction of the image's shorter side.
IMAGE_CORNER_FRAC = 0.15
#: The image corners as (name, (right?, bottom?)), in the order guidance names them among
#: equals (clockwise from the top left); every position of a corner is worked out from this.
IMAGE_CORNERS: tuple[tuple[str, tuple[int, int]], ...] = (
    ("top-left", (0, 0)),
    ("top-right", (1, 0)),
    ("bottom-right", (1, 1)),
    ("bottom-left", (0, 1)),
)
IMAGE_CORNER_NAMES = tuple(name for name, _ in IMAGE_CORNERS)
#: The coverage grid's cells across and down the image.
GRID_COLS = 4
GRID_ROWS = 3

Dots = dict[str, np.ndarray]


def corner_dots(dots: Dots) -> np.ndarray:
    """Indices of the 4 corner dots of the part of the board seen, in the board's order
    (0,0), (0,last), (last,last), (last,0): the extremes of row + col and col - row."""
    row, col = np.asarray(dots["row"]), np.asarray(dots["col"])
    diagonal, anti = row + col, col - row
    # Ties (a part seen as a diamond, whose sides run along the diagonals) are broken
    # each towards the next corner clockwise, so that no two corners are one dot;
    # lexsort's last key is the primary one.
    return np.array(
        [
            np.lexsort((row, diagonal))[0],  # least row + col, then least row
            np.lexsort((-col, -anti))[0],  # most col - row, then most col
            np.lexsort((-row, -diagonal))[0],  # most row + col, then most row
            np.lexsort((col, anti))[0],  # least col - row, then least col
        ]
    )


def board_quad(dots: Dots) -> np.ndarray:
    """The view's quad (4 x 2, image px): its corner dots' positions, in the board's order."""
    picks = corner_dots(dots)
    return np.column_stack([np.asarray(dots["u"])[picks], np.asarray(dots["v"])[picks]]).astype(float)


def quad_size(quad: np.ndarray, width: int, height: int) -> float:
    """The square root of the quad's area over the image diagonal."""
    d1, d2 = quad[2] - quad[0], quad[3] - quad[1]
    area = 0.5 * abs(float(d1[0] * d2[1] - d1[1] * d2[0]))
    return math.sqrt(area) / math.hypot(width, height)


def quad_skew(quad: np.ndarray) -> float:
    """How unequal the quad's opposite sides are (0 frontal): tilt shows as one side longer."""
    top, bottom = np.linalg.norm(quad[1] - quad[0]), np.linalg.norm(quad[2] - quad[3])
    left, right = np.linalg.norm(quad[3] - quad[0]), np.linalg.norm(quad[2] - quad[1])
    return float(max(abs(top - bottom) / max(top, bottom), abs(left - right) / max(left, right)))


def quad_tilt(quad: np.ndarray) -> tuple[float, float]:
    """(horizontal, vertical) tilt of one view from its quad.

    horizontal > 0: the right side of the board's image is longer (right edge
    nearer the camera); vertical > 0: the bottom side is longer. Each is the
    relative length difference of the two opposite sides."""
    c = np.asarray(quad, dtype=float)
    by_u = c[np.argsort(c[:, 0])]
    by_v = c[np.argsort(c[:, 1])]
    left = float(np.linalg.norm(by_u[0] - by_u[1]))
    right = float(np.linalg.norm(by_u[2] - by_u[3]))
    top = float(np.linalg.norm(by_v[0] - by_v[1]))
    bottom = float(np.linalg.norm(by_v[2] - by_v[3]))
    return (right - left) / max(left, right, 1e-9), (bottom - top) / max(top, bottom, 1e-9)


def image_corner_box(name: str, width: int, height: int) -> tuple[float, float, float]:
    """An image corner's square as (x, y, side) in image coordinates whose pixel edges are
    whole numbers (the image spans 0..width): what the page draws, scaled to its preview."""
    right, bottom = dict(IMAGE_CORNERS)[name]
    side = IMAGE_CORNER_FRAC * min(width, height)
    return right * (width - side), bottom * (height - side), side


def image_corner_counts(views: Sequence[Dots], width: int, height: int) -> dict[str, int]:
    """Dots seen inside each image corner's square, summed over the views."""
    side = IMAGE_CORNER_FRAC * min(width, height)
    counts = dict.fromkeys(IMAGE_CORNER_NAMES, 0)
    for dots in views:
        u = np.asarray(dots["u"], dtype=float)
        v = np.asarray(dots["v"], dtype=float)
        # pixel centres: the square of a left corner ends at side - 0.5, a right one starts
        # at width - 0.5 - side
        near_u = (u < side - 0.5, u > width - 0.5 - side)
        near_v = (v < side - 0.5, v > height - 0.5 - side)
        for name, (right, bottom) in IMAGE_CORNERS:
            counts[name] += int(np.count_nonzero(near_u[right] & near_v[bottom]))
    return counts


def coverage_grid(
    views: Sequence[Dots], width: int, height: int, cols: int = GRID_COLS, rows: int = GRID_ROWS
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


def image_corner_cell(name: str, grid: np.ndarray) -> tuple[int, int]:
    """The coverage-grid cell (row, col) an image corner lies in."""
    right, bottom = dict(IMAGE_CORNERS)[name]
    rows, cols = grid.shape
    return bottom * (rows - 1), right * (cols - 1)


@dataclass(frozen=True)
class Bars:
    """ROS camera_calibration's coverage bars, each 0..1."""

    x: float
    y: float
    size: float
    skew: float

    def as_dict(self) -> dict[str, float]:
        return {"x": self.x, "y": self.y, "size": self.size, "skew": self.skew}

    def sufficient(self, level: float = 0.7) -> bool:
        return min(self.x, self.y, self.size, self.skew) >= level


NO_BARS = Bars(0.0, 0.0, 0.0, 0.0)


def _span(values: Sequence[float], lo: float, hi: float) -> float:
    return float(min(1.0, (max(values) - min(values)) / (hi - lo)))


@dataclass(frozen=True)
class Coverage:
    """What a set of views covers (Coverage.of): made again only when a view is added,
    averaged or deleted, and read by the guidance, the display and the station for every
    frame in between."""

    width: int
    height: int
    views: int
    grid: np.ndarray  # dots seen per cell, GRID_ROWS x GRID_COLS
    image_corners: dict[str, int]  # dots seen inside each image corner's square
    bars: Bars
    sizes: tuple[float, ...]  # quad_size of each view
    tilts: tuple[tuple[float, float], ...]  # quad_tilt of each view
    next_image_corner: str | None  # the image corner to fill next, if any
    next_cell: tuple[int, int] | None  # else the empty grid cell to fill next, if any

    @classmethod
    def of(cls, dots: Sequence[Dots], quads: Sequence[np.ndarray], width: int, height: int) -> Coverage:
        """The coverage of the views whose dots and quads are given (one of each a view)."""
        grid = coverage_grid(dots, width, height)
        counts = image_corner_counts(dots, width, height)
        corner = _image_corner_to_fill(dots, grid, counts, width, height)
        sizes = tuple(quad_size(q, width, height) for q in quads)
        return cls(
            width=width,
            height=height,
            views=len(dots),
            grid=grid,
            image_corners=counts,
            bars=_bars(quads, sizes, width, height),
            sizes=sizes,
            tilts=tuple(quad_tilt(q) for q in quads),
            next_image_corner=corner,
            next_cell=next_empty_cell(grid) if corner is None and dots else None,
        )

    def image_corners_filled(self) -> bool:
        """Whether dots have been seen in every image corner's square."""
        return all(n > 0 for n in self.image_corners.values())


def _bars(quads: Sequence[np.ndarray], sizes: Sequence[float], width: int, height: int) -> Bars:
    if not quads:
        return NO_BARS
    xs = [float(q[:, 0].mean()) / width for q in quads]
    ys = [float(q[:, 1].mean()) / height for q in quads]
    skews = [quad_skew(q) for q in quads]
    # Useful ranges: centres over the middle 60 % of the image, sizes from
    # a quarter to a half of the diagonal, skew up to 0.3 (about 35 deg).
    return Bars(
        _span(xs, 0.2, 0.8), _span(ys, 0.2, 0.8), _span(sizes, 0.15, 0.45), min(1.0, max(skews) / 0.3)
    )


def _image_corner_to_fill(
    dots: Sequence[Dots], grid: np.ndarray, counts: dict[str, int], width: int, height: int
) -> str | None:
    """The image corner the operator should fill next: None until the centre of the image
    (the middle cells of the coverage grid) has dots, and once every corner has them; else
    the empty corner farthest from the mean of the dots seen."""
    rows, cols = grid.shape
    middle = grid[(rows - 1) // 2 : rows // 2 + 1, (cols - 1) // 2 : cols // 2 + 1]
    empty = [name for name in IMAGE_CORNER_NAMES if counts[name] == 0]
    if not empty or not (middle > 0).all():
        return None
    u = np.concatenate([np.asarray(d["u"], dtype=float) for d in dots])
    v = np.concatenate([np.asarray(d["v"], dtype=float) for d in dots])
    mean = (float(u.mean()), float(v.mean()))
    at = {name: (right * (width - 1.0), bottom * (height - 1.0)) for name, (right, bottom) in IMAGE_CORNERS}
    return max(
        empty,
        key=lambda name: (
            round(float(np.hypot(*np.subtract(at[name], mean))), 6),
            -IMAGE_CORNER_NAMES.index(name),
        ),
    )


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
