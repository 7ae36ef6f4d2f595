"""Printable boards: `dotcal target SPEC --svg / --pdf / --json`.

The SVG is rasterised at 600 dpi by rsvg-convert (Debian's librsvg2-bin, which
`make deps` installs; an independent SVG renderer) and the raster goes through
`dotcal detect`: every dot must be found within 0.05 mm of its nominal place,
with pixels mapped to millimetres by the dpi alone (pixel (i, j) covers
[i, i + 1] x [j, j + 1] of the page's 600-dpi grid, so its centre is at
(i + 0.5) 25.4 / 600 mm). 0.05 mm is 1.2 px at 600 dpi; a frontal, noise-free
raster of dots 140-240 px across is detected far better than that, while a
wrong scale (1 % is 1.2 mm over a 120 mm board), a wrong dot or a mirrored
layout fails it. The PDF is read back as written, and its page size, dot
centres, dot sizes and scale bar are compared with the spec in points at 72/25.4
per millimetre.
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from dotcal import _native
from dotcal.cli import main
from dotcal.report.board import PT_PER_MM, layout

DPI = 600
MM_PER_PX = 25.4 / DPI
# the acceptance's three boards, and a marker board (small, so its raster stays small)
RASTER_SPECS = ("dots:8x6:24:d9.6", "adots:4x11:20", "dots:8x6:15:d6:coded", "dots:6x5:16:d6:marker")
ALL_KINDS = (
    *RASTER_SPECS,
    "dots:8x6:24",
    "adots:4x11:20:d10",
    "dots:30x20:20:d9:coded",
    "dots:10x10:25.4:marker",
)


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
    lay = layout(spec)
    out = json.loads(_run("detect", "--target", spec, "--json", str(png)))
    (image,) = out["images"]
    # the raster is the page at 600 dpi
    assert abs(image["width"] - lay.width_mm / MM_PER_PX) <= 1
    assert abs(image["height"] - lay.height_mm / MM_PER_PX) <= 1
    assert image["found"], image["error"]
    dots = image["dots"]
    assert len(dots) == len(lay.dots)
    page = np.array([lay.page_position(d) for d in lay.dots])
    seen = np.array([((d["u"] + 0.5) * MM_PER_PX, (d["v"] + 0.5) * MM_PER_PX) for d in dots])
    dist = np.linalg.norm(seen[:, None, :] - page[None, :, :], axis=2)
    nearest = dist.argmin(axis=1)
    assert len(set(nearest.tolist())) == len(dots)  # one detection per printed dot
    errors = dist[np.arange(len(dots)), nearest]
    assert errors.max() <= 0.05, errors.max()
    nominal = [(lay.dots[j].row, lay.dots[j].col) for j in nearest]
    assert _labels_match(spec, [(d["row"], d["col"]) for d in dots], nominal)
    # the dots' printed sizes come through: big dots are 1.5x (coded), the marker larger
    printed = np.array([lay.dots[j].diameter_mm for j in nearest])
    measured = np.array([np.sqrt(d["major"] * d["minor"]) * MM_PER_PX for d in dots])
    assert np.abs(measured - printed).max() < 0.1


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
def test_pdf_has_the_page_size_and_scale_the_spec_implies(spec: str, tmp_path: Path) -> None:
    pdf, svg = tmp_path / "board.pdf", tmp_path / "board.svg"
    _run("target", spec, "--pdf", str(pdf), "--svg", str(svg))
    data = pdf.read_bytes()
    assert data.startswith(b"%PDF-1.")
    assert data.rstrip().endswith(b"%%EOF")
    box, content = _pdf_page(data)
    board = _native.parse_target(spec)
    pitch = board["pitch_mm"]
    dots = _native.target_dots(spec)
    # the page fits the board with a pitch of paper round the rims, plus the label strip
    w_mm, h_mm = box[2] / PT_PER_MM, box[3] / PT_PER_MM
    span_x = max(d["x_mm"] for d in dots)
    span_y = max(d["y_mm"] for d in dots)
    assert box[:2] == [0.0, 0.0]
    assert span_x + 2 * pitch < w_mm <= max(span_x + 4 * pitch, 120.0) + 30.0
    assert span_y + 2 * pitch + 15.0 < h_mm <= span_y + 4 * pitch + 30.0
    # the SVG has the same page, one user unit per millimetre
    head = svg.read_text()
    m = re.search(r'width="([\d.]+)mm" height="([\d.]+)mm" viewBox="0 0 ([\d.]+) ([\d.]+)"', head)
    assert m, "SVG page size"
    assert float(m.group(1)) == pytest.approx(w_mm, abs=1e-3) == float(m.group(3))
    assert float(m.group(2)) == pytest.approx(h_mm, abs=1e-3) == float(m.group(4))
    # every dot at its place and size in points: pitch x 72/25.4 apart, y up the page
    circles = _pdf_circles(content)
    assert len(circles) == len(dots)
    x0, y0 = circles[0][0], circles[0][1]  # dot (0, 0) comes first
    for d, (x, y, r) in zip(dots, circles, strict=True):
        assert x - x0 == pytest.approx(d["x_mm"] * PT_PER_MM, abs=1e-3)
        assert y0 - y == pytest.approx(d["y_mm"] * PT_PER_MM, abs=1e-3)
        nominal = d["diameter_mm"] if d["diameter_mm"] is not None else pitch / 2
        if board["marker"] and (d["row"], d["col"]) == (0, 0):
            assert 2 * r > 1.25 * nominal * PT_PER_MM  # the detector's marker: 1.6x the area at least
        else:
            assert 2 * r == pytest.approx(nominal * PT_PER_MM, abs=1e-3)
    # a 100 mm scale bar
    rects = [
        [float(v) for v in g.split()]
        for g in re.findall(r"^([-\d.]+ [-\d.]+ [-\d.]+ [-\d.]+) re S$", content, re.M)
    ]
    assert any(abs(r[2] - 100 * PT_PER_MM) < 1e-3 for r in rects), rects
    assert f"({board['spec']}) Tj" in content


def test_json_lists_every_dot_with_its_diameter() -> None:
    spec = "dots:12x8:20:d9:coded"
    board = json.loads(_run("target", spec, "--json"))
    assert board["coded"] is True and board["spec"] == spec
    assert len(board["dots"]) == 96
    native = _native.target_dots(spec)
    for d, n in zip(board["dots"], native, strict=True):
        assert (d["row"], d["col"]) == (n["row"], n["col"])
        assert (d["x_mm"], d["y_mm"]) == (n["x_mm"], n["y_mm"])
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
