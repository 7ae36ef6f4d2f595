"""Printable boards: any target spec drawn at true scale, as SVG or PDF.

The drawing is the same in both formats: a white page holding the dots, one
pitch of blank paper beyond the outermost rims, and below them the canonical
spec and a 100 mm scale bar, so a print can be checked with a ruler before it
is used. Lengths are millimetres on the page, y down, as in SVG.

- SVG: the page is `width="Wmm" height="Hmm"` with a viewBox in millimetres, so
  one user unit is one millimetre, and every dot is an exact `<circle>`.
- PDF: points at 72/25.4 per millimetre, written here (PDF 1.4, one page,
  uncompressed). PDF has no circle operator: each dot is 8 cubic Bezier arcs,
  whose largest radial error is 4e-6 of the radius (under 0.1 um for a 20 mm dot),
  far below any printer's resolution.

Each dot's diameter is the target's own (`_native.target_dots`, common/target.c:
a coded board's big dots are 1.5x DIAMETER). Two dots have no size in the spec
and take the renderer's convention instead (firmware/hal/emu/render/README.md):
a spec without dDIAMETER draws dots of half the pitch, and a `marker` board's
dot (0, 0) is enlarged to 1.6x its diameter, capped at 0.9x the pitch. The
detector finds that marker by area (at least 1.6x its neighbours'), and the
solver measures its size from the image rather than assuming it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from dotcal import _native

PT_PER_MM = 72.0 / 25.4
SCALE_BAR_MM = 100.0
MARKER_SCALE = 1.6  # the renderer's enlarged marker dot, capped at MARKER_MAX_PITCH pitches
MARKER_MAX_PITCH = 0.9
_LABEL_MARGIN_MM = 10.0  # left edge of the label and the scale bar
_STRIP_MM = 24.0  # height of the strip under the board that holds them
_FONT_MM = 4.0
_BEZIER_ARCS = 8


@dataclass(frozen=True)
class Dot:
    row: int
    col: int
    x_mm: float  # on the board, from dot (0, 0)
    y_mm: float
    diameter_mm: float  # as printed
    big: bool  # a coded board's big dot


@dataclass(frozen=True)
class Layout:
    """Where everything goes on the page, mm, y down."""

    spec: str  # canonical
    dots: tuple[Dot, ...]
    width_mm: float
    height_mm: float
    origin_mm: tuple[float, float]  # page position of dot (0, 0)
    label_mm: tuple[float, float]  # baseline start of the spec text
    font_mm: float
    bar_mm: tuple[float, float, float, float]  # scale bar x, y, length, height

    def page_position(self, dot: Dot) -> tuple[float, float]:
        return self.origin_mm[0] + dot.x_mm, self.origin_mm[1] + dot.y_mm


def board_dots(spec: str) -> tuple[dict[str, Any], tuple[Dot, ...]]:
    """The parsed target and every dot as printed (module docstring for the two conventions)."""
    board = _native.parse_target(spec)
    pitch = board["pitch_mm"]
    default = pitch / 2.0
    dots = []
    for d in _native.target_dots(spec):
        diameter = d["diameter_mm"] if d["diameter_mm"] is not None else default
        if board["marker"] and d["row"] == 0 and d["col"] == 0:
            diameter = max(diameter, min(MARKER_SCALE * diameter, MARKER_MAX_PITCH * pitch))
        dots.append(Dot(d["row"], d["col"], d["x_mm"], d["y_mm"], diameter, bool(d["big"])))
    return board, tuple(dots)


def layout(spec: str) -> Layout:
    """The page for a target spec: the dots with one pitch of paper beyond their rims, then the
    label strip; at least wide enough for the scale bar. Raises ValueError for a bad spec."""
    board, dots = board_dots(spec)
    pitch = board["pitch_mm"]
    r_max = max(d.diameter_mm for d in dots) / 2.0
    x_lo = min(d.x_mm for d in dots) - r_max - pitch
    x_hi = max(d.x_mm for d in dots) + r_max + pitch
    y_lo = min(d.y_mm for d in dots) - r_max - pitch
    y_hi = max(d.y_mm for d in dots) + r_max + pitch
    board_w = x_hi - x_lo
    width = max(board_w, SCALE_BAR_MM + 2 * _LABEL_MARGIN_MM)
    origin = ((width - board_w) / 2.0 - x_lo, -y_lo)
    strip_top = y_hi - y_lo
    height = strip_top + _STRIP_MM
    text = board["spec"]
    # Helvetica's glyphs here are at most ~0.6 em wide on average: shrink the text to fit.
    font = min(_FONT_MM, (width - 2 * _LABEL_MARGIN_MM) / (0.6 * len(text)))
    return Layout(
        spec=text,
        dots=dots,
        width_mm=width,
        height_mm=height,
        origin_mm=origin,
        label_mm=(_LABEL_MARGIN_MM, strip_top + 6.0),
        font_mm=font,
        bar_mm=(_LABEL_MARGIN_MM, strip_top + 10.0, SCALE_BAR_MM, 3.0),
    )


def _fmt(x: float) -> str:
    """A length with 4 decimals (0.1 um in mm, 0.035 um in pt), trailing zeros dropped."""
    s = f"{x:.4f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


def _bar_segments(lay: Layout) -> list[tuple[float, float, float, float]]:
    """The scale bar's black segments: every other 10 mm."""
    x, y, length, h = lay.bar_mm
    step = length / 10.0
    return [(x + k * step, y, step, h) for k in range(0, 10, 2)]


def _bar_text(lay: Layout) -> list[tuple[float, float, str]]:
    x, y, length, h = lay.bar_mm
    base = y + h + 4.5
    return [(x, base, "0"), (x + length / 2.0, base, "50"), (x + length, base, "100 mm")]


def svg_text(spec: str) -> str:
    """The board as an SVG document, millimetres as user units."""
    lay = layout(spec)
    w, h = _fmt(lay.width_mm), _fmt(lay.height_mm)
    out = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<svg xmlns="http://www.w3.org/2000/svg" version="1.1" width="{w}mm" height="{h}mm" '
        f'viewBox="0 0 {w} {h}">',
        f"<title>dotcal target {lay.spec}</title>",
        f'<rect x="0" y="0" width="{w}" height="{h}" fill="#ffffff"/>',
        '<g fill="#000000" stroke="none">',
    ]
    for d in lay.dots:
        cx, cy = lay.page_position(d)
        out.append(f'<circle cx="{_fmt(cx)}" cy="{_fmt(cy)}" r="{_fmt(d.diameter_mm / 2.0)}"/>')
    out.append("</g>")
    x, y, length, bh = lay.bar_mm
    out.append('<g fill="#000000" stroke="none">')
    for sx, sy, sw, sh in _bar_segments(lay):
        out.append(f'<rect x="{_fmt(sx)}" y="{_fmt(sy)}" width="{_fmt(sw)}" height="{_fmt(sh)}"/>')
    out.append("</g>")
    out.append(
        f'<rect x="{_fmt(x)}" y="{_fmt(y)}" width="{_fmt(length)}" height="{_fmt(bh)}" '
        'fill="none" stroke="#000000" stroke-width="0.2"/>'
    )
    font = 'font-family="Helvetica, Arial, sans-serif" fill="#000000"'
    lx, ly = lay.label_mm
    out.append(
        f'<text x="{_fmt(lx)}" y="{_fmt(ly)}" font-size="{_fmt(lay.font_mm)}" {font}>{lay.spec}</text>'
    )
    for tx, ty, s in _bar_text(lay):
        anchor = "start" if s == "0" else "middle" if s == "50" else "end"
        out.append(
            f'<text x="{_fmt(tx)}" y="{_fmt(ty)}" font-size="3" text-anchor="{anchor}" {font}>{s}</text>'
        )
    out.append("</svg>")
    return "\n".join(out) + "\n"


def _circle_path(cx: float, cy: float, r: float) -> str:
    """A closed path of _BEZIER_ARCS cubic arcs through the circle, in points (y up)."""
    step = 2.0 * math.pi / _BEZIER_ARCS
    k = 4.0 / 3.0 * math.tan(step / 4.0) * r  # tangent length that puts each arc's middle on the circle
    parts = [f"{_fmt(cx + r)} {_fmt(cy)} m"]
    for i in range(_BEZIER_ARCS):
        a0, a1 = i * step, (i + 1) * step
        p0 = (cx + r * math.cos(a0), cy + r * math.sin(a0))
        p3 = (cx + r * math.cos(a1), cy + r * math.sin(a1))
        c1 = (p0[0] - k * math.sin(a0), p0[1] + k * math.cos(a0))
        c2 = (p3[0] + k * math.sin(a1), p3[1] - k * math.cos(a1))
        parts.append(" ".join(_fmt(v) for v in (*c1, *c2, *p3)) + " c")
    parts.append("h f")
    return "\n".join(parts)


def _pdf_string(s: str) -> str:
    return "(" + s.replace("\\", "\\\\").replace("(", "\\(").replace(")", "\\)") + ")"


def pdf_bytes(spec: str) -> bytes:
    """The board as a one-page PDF, page size = the drawing's, 72/25.4 points per mm."""
    lay = layout(spec)
    h_pt = lay.height_mm * PT_PER_MM

    def pt(x_mm: float, y_mm: float) -> tuple[float, float]:
        return x_mm * PT_PER_MM, h_pt - y_mm * PT_PER_MM  # PDF's y runs up from the page's bottom

    ops = ["1 g", f"0 0 {_fmt(lay.width_mm * PT_PER_MM)} {_fmt(h_pt)} re f", "0 g"]
    for d in lay.dots:
        cx, cy = pt(*lay.page_position(d))
        ops.append(_circle_path(cx, cy, d.diameter_mm / 2.0 * PT_PER_MM))
    for sx, sy, sw, sh in _bar_segments(lay):
        x0, y0 = pt(sx, sy + sh)
        ops.append(f"{_fmt(x0)} {_fmt(y0)} {_fmt(sw * PT_PER_MM)} {_fmt(sh * PT_PER_MM)} re f")
    x, y, length, bh = lay.bar_mm
    x0, y0 = pt(x, y + bh)
    ops.append(f"{_fmt(0.2 * PT_PER_MM)} w")
    ops.append(f"{_fmt(x0)} {_fmt(y0)} {_fmt(length * PT_PER_MM)} {_fmt(bh * PT_PER_MM)} re S")
    texts = [(*lay.label_mm, lay.spec, lay.font_mm, "start")]
    texts += [
        (tx, ty, s, 3.0, "start" if s == "0" else "middle" if s == "50" else "end")
        for tx, ty, s in _bar_text(lay)
    ]
    for tx, ty, s, size, anchor in texts:
        # Helvetica digits are 0.556 em; the anchors only need to be about right.
        shift = {"start": 0.0, "middle": 0.5, "end": 1.0}[anchor] * 0.556 * size * len(s)
        bx, by = pt(tx - shift, ty)
        ops.append(f"BT /F1 {_fmt(size * PT_PER_MM)} Tf {_fmt(bx)} {_fmt(by)} Td {_pdf_string(s)} Tj ET")
    content = ("\n".join(ops) + "\n").encode("ascii")

    w_pt = _fmt(lay.width_mm * PT_PER_MM)
    objects = [
        b"<< /Type /Catalog /Pages 2 0 R >>",
        b"<< /Type /Pages /Kids [3 0 R] /Count 1 >>",
        (
            f"<< /Type /Page /Parent 2 0 R /MediaBox [0 0 {w_pt} {_fmt(h_pt)}] "
            "/Resources << /Font << /F1 5 0 R >> >> /Contents 4 0 R >>"
        ).encode("ascii"),
        b"<< /Length " + str(len(content)).encode("ascii") + b" >>\nstream\n" + content + b"endstream",
        b"<< /Type /Font /Subtype /Type1 /BaseFont /Helvetica /Encoding /WinAnsiEncoding >>",
        f"<< /Title {_pdf_string('dotcal target ' + lay.spec)} /Producer (dotcal) >>".encode("ascii"),
    ]
    out = bytearray(b"%PDF-1.4\n%\xe2\xe3\xcf\xd3\n")
    offsets = []
    for i, body in enumerate(objects, start=1):
        offsets.append(len(out))
        out += f"{i} 0 obj\n".encode("ascii") + body + b"\nendobj\n"
    xref = len(out)
    out += f"xref\n0 {len(objects) + 1}\n0000000000 65535 f \n".encode("ascii")
    for off in offsets:
        out += f"{off:010d} 00000 n \n".encode("ascii")
    out += (
        f"trailer\n<< /Size {len(objects) + 1} /Root 1 0 R /Info 6 0 R >>\nstartxref\n{xref}\n%%EOF\n"
    ).encode("ascii")
    return bytes(out)


def write_svg(spec: str, path: str | Path) -> Layout:
    Path(path).write_text(svg_text(spec), encoding="utf-8")
    return layout(spec)


def write_pdf(spec: str, path: str | Path) -> Layout:
    Path(path).write_bytes(pdf_bytes(spec))
    return layout(spec)
