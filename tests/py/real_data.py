"""The real photographs the tests read: the repository's own copy under
tests/data/real/ (see its README for source, licence and reference values).

The file names are listed here rather than globbed, so a photo that is
missing from a clone fails the test that needs it, by name, instead of
quietly shrinking a parametrised test to nothing."""

from __future__ import annotations

from pathlib import Path

REAL = Path(__file__).resolve().parents[1] / "data" / "real"
BOOFCV = REAL / "boofcv-hx5v-dots-10x8"
RCT = REAL / "rct-modified-grid-10x10"
BOOFCV_SPEC = "dots:10x8:25:d15"
RCT_SPEC = "dots:10x10:25.4:marker"
BOOFCV_FILES = [BOOFCV / f"image{i:05d}.jpg" for i in range(6)]
RCT_FILES = [RCT / f"{i}.png" for i in range(15)]


def require(paths: list[Path]) -> list[Path]:
    """The paths, in order; raises naming every one that is missing."""
    missing = [str(p.relative_to(REAL.parents[2])) for p in paths if not p.is_file()]
    if missing:
        raise FileNotFoundError("real photographs missing from the repository: " + ", ".join(missing))
    return paths
