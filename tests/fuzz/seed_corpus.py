#!/usr/bin/env python3
"""Writes the fuzz targets' seed inputs into tests/fuzz/corpus/<target>/.

The seeds come from the golden vectors in tests/vectors/ (every message
type and the calibration record), wrapped in each target's input format
(see the comment at the top of each tests/fuzz/fuzz_*.c), plus target
specs from DESIGN.md and small drawn dot boards for the detector. Seeds
are named seed-*; the fuzzer's own additions (merged back by `make fuzz`)
keep libFuzzer's hash names. Standard library only.

    python3 tests/fuzz/seed_corpus.py
"""

from __future__ import annotations

import struct
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
VECTORS = ROOT / "tests" / "vectors"
CORPUS = Path(__file__).resolve().parent / "corpus"

SPECS = [
    "dots:8x6:24:d9.6",
    "dots:10x10:25.4:marker",
    "adots:4x11:20",
    "adots:4x11:20:d7.5",
    "dots:2x2:0.001",
    "dots:100x20:1000:d999.999",
    "dots:7x5:12.5:d5:marker",
    "dots:8x6:24:marker:d9.6",
    "dots:8x6",
    "dots:8x6:24:d30",
    "adots:4x11:20:marker",
]


def cobs_decode(block: bytes) -> bytes:
    out = bytearray()
    i = 0
    while i < len(block):
        code = block[i]
        i += 1
        out += block[i : i + code - 1]
        i += code - 1
        if code != 0xFF and i < len(block):
            out.append(0)
    return bytes(out)


def frame_parts(wire: bytes) -> tuple[int, int, bytes]:
    """(type, seq, payload) of one golden frame, delimiters included."""
    body = cobs_decode(wire.strip(b"\x00"))
    _version, mtype, seq, length = struct.unpack_from("<BBHI", body)
    return mtype, seq, body[8 : 8 + length]


def write(target: str, name: str, data: bytes) -> None:
    folder = CORPUS / target
    folder.mkdir(parents=True, exist_ok=True)
    (folder / f"seed-{name}").write_bytes(data)


def seed_protocol() -> None:
    frames = sorted(p for p in VECTORS.glob("*.bin") if p.name != "calib_record.bin")
    stream = b""
    for path in frames:
        wire = path.read_bytes()
        mtype, seq, payload = frame_parts(wire)
        stream += wire
        # frame target: full buffer, two chunkings, and the round-trip mode
        write("frame", f"{path.stem}", b"\x00\x00\x07" + wire)
        write("frame", f"{path.stem}-bytewise", b"\x00\x00\x00" + wire)
        write(
            "frame",
            f"{path.stem}-encode",
            b"\x00\x00\x85" + struct.pack("<BH", mtype, seq) + payload,
        )
        # wire target: type, options, payload; records also sealed
        write("wire", path.stem, bytes([mtype, 0]) + payload)
        if mtype in (0x08, 0x0A):
            write("wire", f"{path.stem}-sealed", bytes([mtype, 1]) + payload)
        if mtype == 0x07:
            write(
                "wire",
                f"{path.stem}-small-array",
                bytes([mtype, 2 | (2 << 2)]) + payload,
            )
    # every frame back to back, once with noise in between, once with a tight buffer
    write("frame", "all", b"\x00\x00\x13" + stream)
    write(
        "frame",
        "all-noise",
        b"\x00\x00\x3f" + stream.replace(b"\x00\x00", b"\x00\x01\x02\x00"),
    )
    write("frame", "all-tight", struct.pack("<H", 40) + b"\x05" + stream)


def seed_calib() -> None:
    record = (VECTORS / "calib_record.bin").read_bytes()
    write("calib", "record", b"\x00" + record)
    write("calib", "record-sealed", b"\x01" + record)
    corners = b"".join(struct.pack("<ii", u << 16, v << 16) for u, v in [(0, 0), (639, 479), (-50, 700)])
    write("calib", "record-points", bytes([3 << 2]) + record + corners)
    # built records (options bit 1): step, nodes, size, pose + field kind, seed, field parameters
    for i, field in enumerate([0, 2, 4, 6]):
        params = bytes([i, 16, 12, 255, 200, 1 | field, 1, 2, 3, 4, 150, 90])
        write("calib", f"built{i}", bytes([2 | (3 << 2)]) + params + corners)
    write("calib", "short", b"\x01" + record[:164])


def seed_target() -> None:
    for i, spec in enumerate(SPECS):
        write("target", f"spec{i:02d}", bytes([64 + i]) + spec.encode())


def dot_board(width: int, height: int, cols: int, rows: int, pitch: int, radius: float, dark: bool) -> bytes:
    """A plain drawn board (anti-aliased by 4 x 4 supersampling)."""
    ink, paper = (30, 220) if dark else (220, 30)
    x0 = (width - (cols - 1) * pitch) / 2
    y0 = (height - (rows - 1) * pitch) / 2
    pixels = bytearray()
    for y in range(height):
        for x in range(width):
            inside = 0
            for sy in range(4):
                for sx in range(4):
                    px, py = x - 0.375 + sx / 4, y - 0.375 + sy / 4
                    cx = x0 + round((px - x0) / pitch) * pitch
                    cy = y0 + round((py - y0) / pitch) * pitch
                    col, row = round((cx - x0) / pitch), round((cy - y0) / pitch)
                    if 0 <= col < cols and 0 <= row < rows and (px - cx) ** 2 + (py - cy) ** 2 <= radius**2:
                        inside += 1
            pixels.append(round(paper + (ink - paper) * inside / 16))
    return bytes(pixels)


def seed_detect() -> None:
    boards = [
        # width, height, cols, rows, pitch, radius, dark, target byte, pitch byte, params
        (48, 40, 3, 2, 14, 4.5, True, 0x01, 0xAD, 0x01),
        (64, 64, 4, 4, 14, 4.0, True, 0x0A, 0x9D, 0x04),
        (64, 64, 3, 3, 18, 5.0, True, 0x05, 0x9F, 0x00),
        (64, 56, 4, 3, 15, 4.5, False, 0x06, 0x9F, 0x02),
        (64, 64, 5, 5, 12, 3.5, True, 0x0F, 0x9B, 0x00),
        (40, 40, 2, 2, 16, 5.0, False, 0x00, 0x9F, 0x02),
        (64, 48, 4, 3, 14, 4.5, True, 0x26, 0x9D, 0x00),
    ]
    for i, (w, h, cols, rows, pitch, radius, dark, tbyte, pbyte, params) in enumerate(boards):
        header = bytes([w - 1, h - 1, 0x32 if i % 2 else 0x00, tbyte, pbyte, params])
        write(
            "detect",
            f"board{i}",
            header + dot_board(w, h, cols, rows, pitch, radius, dark),
        )
    write("detect", "blank", bytes([15, 15, 0, 0, 0, 0]) + bytes(256))


def seed_pgm() -> None:
    write("pgm", "small", b"P5\n4 3\n255\n" + bytes(range(12)))
    write("pgm", "comments", b"P5 # a comment\n# another\n16\t2 255\n" + bytes(32))
    write("pgm", "ascii", b"P2\n2 2\n255\n0 1 2 3\n")
    write("pgm", "16bit", b"P5\n2 2\n65535\n" + bytes(8))
    write("pgm", "header-only", b"P5\n8192 8192\n255\n")


def seed_board_conf() -> None:
    for conf in sorted((ROOT / "boards").glob("*/board.conf")):
        write("board_conf", conf.parent.name, b"\x3f" + conf.read_bytes())
    write("board_conf", "tiny-err", b"\x05width = 0\n")


def main() -> None:
    seed_protocol()
    seed_calib()
    seed_target()
    seed_detect()
    seed_pgm()
    seed_board_conf()
    for folder in sorted(CORPUS.iterdir()):
        files = list(folder.iterdir())
        print(f"{folder.name:8} {len(files):4} files {sum(f.stat().st_size for f in files):8} bytes")


if __name__ == "__main__":
    main()
