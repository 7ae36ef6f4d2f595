"""Printable boards: `dotcal target SPEC --svg / --pdf / --json`.

Where every dot must be on the page is worked out here by hand from each spec
string (HAND below), not taken from the writer's own layout: the dots sit at
the spec's object points (DESIGN.md: symmetric dot (row, col) at (col, row)
PITCH, asymmetric dot (i, j) at ((2j + i mod 2) PITCH, i PITCH)); the page, as
the README and report/board.py's docstring define it, holds the dots with one
pitch of paper beyond the rim of the largest dot on every side, then a 24 mm
strip below for the spec and the 100 mm scale bar, and is at least 120 mm wide
(the bar and 10 mm each side of it), the dots centred when they are narrower.
A spec without dDIAMETER prints dots of half the pitch, a coded board's big
dots are 1.5x DIAMETER, a marker's dot (0, 0) 1.6x (at most 0.9 pitch).

The SVG is rasterised at 600 dpi by rsvg-convert (Debian's librsvg2-bin, which
`make deps` installs; an independent SVG renderer) and the raster goes through
`dotcal detect`: every dot must be found within 0.05 mm of its place, with
pixels mapped to millimetres by the dpi alone (pixel (i, j) covers
[i, i + 1] x [j, j + 1] of the page's 600-dpi grid, so its centre is at
(i + 0.5) 25.4 / 600 mm). 0.05 mm is 1.2 px at 600 dpi; a frontal, noise-free
raster of dots 140-240 px across is detected far better than that, while a
wrong scale (1 % is 1.2 mm over a 120 mm board), a wrong dot or a mirrored
layout fails it. The SVG's circles and the PDF's (read back as written, 72/25.4
points per millimetre, y up from the page's bottom) are compared with the
same places and sizes, and the PDF's page size and scale bar with the spec's.
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from dotcal import _native
from dotcal.cli import main

DPI = 600
MM_PER_PX = 25.4 / DPI
PT_PER_MM = 72 / 25.4


@dataclass(frozen=True)
class Page:
    """A board's page, mm, y down: its size, where dot (0, 0) is, and the dots' grid."""

    width: float
    height: float
    origin: tuple[float, float]
    kind: str  # "dots" or "adots"
    cols: int
    rows: int
    pitch: float
    diameter: float  # every dot but the big or marker ones
    big: float | None = None  # a coded board's big dots
    marker: float | None = None  # a marker board's dot (0, 0)


HAND = {
    # 8 x 24 mm columns: x 0..168; 6 rows: y 0..120. Rim 9.6 / 2 = 4.8, a pitch beyond it:
    # 28.8 of margin each side. Width 168 + 57.6 = 225.6 (over 120), the dots' part
    # 120 + 57.6 = 177.6 high, + 24 of strip = 201.6; dot (0, 0) at (28.8, 28.8).
    "dots:8x6:24:d9.6": Page(225.6, 201.6, (28.8, 28.8), "dots", 8, 6, 24, 9.6),
    # no diameter: dots 10 mm (half the pitch), rim 5, margin 25. Dot (i, j) at
    # ((2j + i % 2) 20, 20 i): x 0..140 (j = 3 of an odd row), y 0..200 (i = 10).
    # Width 140 + 50 = 190, height 200 + 50 + 24 = 274, dot (0, 0) at (25, 25).
    "adots:4x11:20": Page(190, 274, (25, 25), "adots", 4, 11, 20, 10),
    "adots:4x11:20:d10": Page(190, 274, (25, 25), "adots", 4, 11, 20, 10),
    # no diameter: 12 mm dots, rim 6, margin 30: 168 + 60 = 228 wide, 120 + 60 + 24 = 204 high.
    "dots:8x6:24": Page(228, 204, (30, 30), "dots", 8, 6, 24, 12),
    # dots 60 mm wide (x 0..60), 10 mm across, margin 25: 110 mm, narrower than the 120 mm
    # the scale bar needs, so centred: dot (0, 0) at x = (120 - 110) / 2 + 25 = 30.
    # Height 40 + 50 + 24 = 114.
    "dots:4x3:20": Page(120, 114, (30, 25), "dots", 4, 3, 20, 10),
    # big dots 1.5 x 6 = 9, rim 4.5, margin 19.5: x 0..105 -> 144 wide; y 0..75 -> 114 + 24 = 138.
    "dots:8x6:15:d6:coded": Page(144, 138, (19.5, 19.5), "dots", 8, 6, 15, 6, big=9),
    # big dots 13.5, rim 6.75, margin 26.75: x 0..580 -> 633.5; y 0..380 -> 433.5 + 24 = 457.5.
    "dots:30x20:20:d9:coded": Page(633.5, 457.5, (26.75, 26.75), "dots", 30, 20, 20, 9, big=13.5),
    # marker 1.6 x 6 = 9.6 (under 0.9 x 16 = 14.4), rim 4.8, margin 20.8:
    # x 0..80 -> 121.6 wide (over 120); y 0..64 -> 105.6 + 24 = 129.6.
    "dots:6x5:16:d6:marker": Page(121.6, 129.6, (20.8, 20.8), "dots", 6, 5, 16, 6, marker=9.6),
    # 12.7 mm dots (half of 25.4); marker 1.6 x 12.7 = 20.32 (under 0.9 x 25.4 = 22.86),
    # rim 10.16, margin 35.56: x and y 0..228.6 -> 299.72; height 299.72 + 24 = 323.72.
    "dots:10x10:25.4:marker": Page(299.72, 323.72, (35.56, 35.56), "dots", 10, 10, 25.4, 12.7, marker=20.32),
}
# the acceptance's three boards, and a marker board (small, so its raster stays small)
RASTER_SPECS = ("dots:8x6:24:d9.6", "adots:4x11:20", "dots:8x6:15:d6:coded", "dots:6x5:16:d6:marker")
ALL_KINDS = (
    *RASTER_SPECS,
    "dots:8x6:24",
    "adots:4x11:20:d10",
    "dots:4x3:20",
    "dots:30x20:20:d9:coded",
    "dots:10x10:25.4:marker",
)


def hand_dots(spec: str) -> dict[tuple[int, int], tuple[float, float, float]]:
    """(row, col) -> (x, y, diameter) on the page, mm, from HAND. Which dots of a coded
    board are big is coded v1's definition (common/coded.h, checked against its generator
    in tests/c/common/test_coded.c); everything else is the spec's arithmetic."""
    page = HAND[spec]
    big = {(d["row"], d["col"]) for d in _native.target_dots(spec) if d["big"]} if page.big else set()
    out = {}
    for r in range(page.rows):
        for c in range(page.cols):
            x = (2 * c + r % 2) * page.pitch if page.kind == "adots" else c * page.pitch
            diameter = page.diameter
            if (r, c) in big:
                diameter = page.big
            if page.marker and (r, c) == (0, 0):
                diameter = page.marker
            out[(r, c)] = (page.origin[0] + x, page.origin[1] + r * page.pitch, diameter)
    return out


def _run(*args: str) -> str:
    result = CliRunner().invoke(main, list(args), catch_exceptions=False)
    assert result.exit_code == 0, result.output
    return result.stdout


def _rasterise(svg: Path, png: Path) -> None:
    exe = shutil.which("rsvg-convert")
    assert exe, "rsvg-convert is missing: Debian's librsvg2-bin, which `make deps` installs"
    subprocess.run(
        [
            exe,
            "--dpi-x",
            str(DPI),
            "--dpi-y",
            str(DPI),
            "--background-color",
            "white",
            "-o",
            str(png),
            str(svg),
        ],
        check=True,
    )


def _labels_match(spec: str, detected: list[tuple[int, int]], nominal: list[tuple[int, int]]) -> bool:
    """A coded, marker or odd-rowed asymmetric board fixes every dot's (row, col); a plain
    symmetric board is labelled up to its half turn."""
    board = _native.parse_target(spec)
    if detected == nominal:
        return True
    if board["coded"] or board["marker"] or board["kind"] == "adots":
        return False
    rows, cols = board["rows"], board["cols"]
    return all((rows - 1 - r, cols - 1 - c) == n for (r, c), n in zip(detected, nominal, strict=True))


@pytest.mark.parametrize("spec", RASTER_SPECS)
def test_svg_rasterised_at_600_dpi_is_detected_at_its_nominal_positions(spec: str, tmp_path: Path) -> None:
    svg, png = tmp_path / "board.svg", tmp_path / "board.png"
    _run("target", spec, "--svg", str(svg))
    _rasterise(svg, png)
    page, hand = HAND[spec], hand_dots(spec)
    out = json.loads(_run("detect", "--target", spec, "--json", str(png)))
    (image,) = out["images"]
    # the raster is the page at 600 dpi
    assert abs(image["width"] - page.width / MM_PER_PX) <= 1
    assert abs(image["height"] - page.height / MM_PER_PX) <= 1
    assert image["found"], image["error"]
    dots = image["dots"]
    assert len(dots) == len(hand)
    keys = list(hand)
    nominal = np.array([hand[k][:2] for k in keys])
    seen = np.array([((d["u"] + 0.5) * MM_PER_PX, (d["v"] + 0.5) * MM_PER_PX) for d in dots])
    dist = np.linalg.norm(seen[:, None, :] - nominal[None, :, :], axis=2)
    nearest = dist.argmin(axis=1)
    assert len(set(nearest.tolist())) == len(dots)  # one detection per printed dot
    errors = dist[np.arange(len(dots)), nearest]
    assert errors.max() <= 0.05, errors.max()
    assert _labels_match(spec, [(d["row"], d["col"]) for d in dots], [keys[j] for j in nearest])
    # the dots' printed sizes come through: big dots are 1.5x (coded), the marker larger
    printed = np.array([hand[keys[j]][2] for j in nearest])
    measured = np.array([np.sqrt(d["major"] * d["minor"]) * MM_PER_PX for d in dots])
    assert np.abs(measured - printed).max() < 0.1


def _svg_circles(text: str) -> list[tuple[float, float, float]]:
    return [
        (float(m.group(1)), float(m.group(2)), float(m.group(3)))
        for m in re.finditer(r'<circle cx="([-\d.]+)" cy="([-\d.]+)" r="([-\d.]+)"/>', text)
    ]


Circle = tuple[float, float, float]


def _same_circles(got: list[Circle], want: list[Circle], tol: float) -> None:
    """As many circles (x, y, radius) drawn as wanted (x, y, diameter), and one drawn within tol
    of each wanted centre, of its radius within tol."""
    assert len(got) == len(want)
    g = np.array(got)
    for x, y, diameter in want:
        d = np.hypot(g[:, 0] - x, g[:, 1] - y)
        j = int(d.argmin())
        assert d[j] <= tol, f"no dot drawn at ({x}, {y}): nearest {d[j]:.4f} away"
        assert g[j, 2] == pytest.approx(diameter / 2, abs=tol), (x, y)


def _pdf_page(data: bytes) -> tuple[list[float], str]:
    media = re.search(rb"/MediaBox \[([-\d. ]+)\]", data)
    assert media, "no MediaBox"
    stream = re.search(rb"stream\n(.*?)endstream", data, re.S)
    assert stream, "no content stream"
    return [float(x) for x in media.group(1).split()], stream.group(1).decode("ascii")


def _pdf_circles(content: str) -> list[tuple[float, float, float]]:
    """(x, y, r) in points of every closed path of Bezier arcs: the arcs' end points lie on
    the circle, so their mean is the centre and their distance the radius."""
    circles = []
    for block in re.finditer(r"([-\d.]+) ([-\d.]+) m\n((?:(?:[-\d.]+ ){6}c\n)+)h f", content):
        ends = [(float(p[4]), float(p[5])) for p in (line.split() for line in block.group(3).splitlines())]
        pts = np.array(ends)
        centre = pts.mean(axis=0)
        radius = np.linalg.norm(pts - centre, axis=1)
        assert radius.max() - radius.min() < 1e-3  # every arc ends on one circle
        circles.append((float(centre[0]), float(centre[1]), float(radius.mean())))
    return circles


@pytest.mark.parametrize("spec", ALL_KINDS)
def test_pdf_and_svg_draw_every_dot_where_the_spec_puts_it(spec: str, tmp_path: Path) -> None:
    pdf, svg = tmp_path / "board.pdf", tmp_path / "board.svg"
    _run("target", spec, "--pdf", str(pdf), "--svg", str(svg))
    page, hand = HAND[spec], hand_dots(spec).values()
    # the SVG: one user unit per millimetre, y down
    head = svg.read_text()
    m = re.search(r'width="([\d.]+)mm" height="([\d.]+)mm" viewBox="0 0 ([\d.]+) ([\d.]+)"', head)
    assert m, "SVG page size"
    assert float(m.group(1)) == pytest.approx(page.width, abs=1e-3) == float(m.group(3))
    assert float(m.group(2)) == pytest.approx(page.height, abs=1e-3) == float(m.group(4))
    _same_circles(_svg_circles(head), list(hand), 1e-3)
    # the PDF: points, y up from the page's bottom
    data = pdf.read_bytes()
    assert data.startswith(b"%PDF-1.")
    assert data.rstrip().endswith(b"%%EOF")
    box, content = _pdf_page(data)
    assert box == pytest.approx([0, 0, page.width * PT_PER_MM, page.height * PT_PER_MM], abs=1e-3)
    in_points = [(x * PT_PER_MM, (page.height - y) * PT_PER_MM, d * PT_PER_MM) for x, y, d in hand]
    _same_circles(_pdf_circles(content), in_points, 1e-3)
    # a 100 mm scale bar
    rects = [
        [float(v) for v in g.split()]
        for g in re.findall(r"^([-\d.]+ [-\d.]+ [-\d.]+ [-\d.]+) re S$", content, re.M)
    ]
    assert any(abs(r[2] - 100 * PT_PER_MM) < 1e-3 for r in rects), rects
    assert f"({_native.parse_target(spec)['spec']}) Tj" in content


def test_json_lists_every_dot_with_its_diameter() -> None:
    spec = "dots:12x8:20:d9:coded"
    board = json.loads(_run("target", spec, "--json"))
    assert board["coded"] is True and board["spec"] == spec
    assert len(board["dots"]) == 96
    native = _native.target_dots(spec)
    for d, n in zip(board["dots"], native, strict=True):
        assert (d["row"], d["col"]) == (n["row"], n["col"])
        assert (d["x_mm"], d["y_mm"]) == (20 * d["col"], 20 * d["row"])  # the pitch, from dot (0, 0)
        assert d["diameter_mm"] == pytest.approx(13.5 if n["big"] else 9.0)
        assert d["big"] == n["big"]
    assert 0 < sum(d["big"] for d in board["dots"]) < 96
    # the spec gives no diameter: the printed half pitch; a marker's enlarged dot
    plain = json.loads(_run("target", "dots:4x3:20", "--json"))
    assert {d["diameter_mm"] for d in plain["dots"]} == {10.0}
    marker = json.loads(_run("target", "dots:5x4:20:d8:marker", "--json"))
    sizes = {(d["row"], d["col"]): d["diameter_mm"] for d in marker["dots"]}
    assert sizes.pop((0, 0)) == pytest.approx(12.8)
    assert set(sizes.values()) == {8.0}


def test_a_bad_spec_writes_nothing(tmp_path: Path) -> None:
    svg = tmp_path / "board.svg"
    result = CliRunner().invoke(main, ["target", "dots:31x6:20:d9:coded", "--svg", str(svg)])
    assert result.exit_code == 2
    assert "at most 30x20" in result.output
    assert not svg.exists()
