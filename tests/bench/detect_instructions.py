"""Instructions the detector spends on a fixed set of bench-detect's renders,
counted by callgrind: a speed figure that a loaded machine's clock cannot
blur (bench-detect's times swing by more than the 5 % a change may cost).

  detect_instructions.py            render once into --cache, then run the
                                    detector under callgrind and print its Ir
  detect_instructions.py --detect   (what callgrind runs) detect every cached view

Only dc_detector_run is counted (--toggle-collect), so rendering, loading
and Python add nothing. The views are the first --count of bench-detect's
1280x960 poses (seed 2024): every target kind of detect_views.TARGETS.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "py"))

from detect_views import make_views, render
from dotcal import _native


def cached_views(cache: Path, count: int) -> list[tuple[str, np.ndarray]]:
    cache.mkdir(parents=True, exist_ok=True)
    out = []
    for i, v in enumerate(make_views(1280, 960, count, 2024)):
        path = cache / f"view-{i}.npz"
        if not path.is_file():
            np.savez_compressed(path, image=render(v)[0], target=v.target)
        out.append((str(path), v.target))
    return out


def detect_all(cache: Path) -> int:
    found = 0
    for path in sorted(cache.glob("view-*.npz")):
        data = np.load(path)
        found += _native.detect(data["image"], str(data["target"]))["found"]
    print(f"{found} found")
    return 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cache", type=Path, default=Path("build/detect-instructions-cache"))
    ap.add_argument("--count", type=int, default=14)
    ap.add_argument("--detect", action="store_true", help="detect the cached views (run under callgrind)")
    args = ap.parse_args()
    if args.detect:
        return detect_all(args.cache)
    cached_views(args.cache, args.count)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "callgrind.out"
        cmd = [
            "valgrind",
            "--tool=callgrind",
            "--collect-atstart=no",
            "--toggle-collect=dc_detector_run",
            f"--callgrind-out-file={out}",
            sys.executable,
            __file__,
            "--detect",
            "--cache",
            str(args.cache),
        ]
        run = subprocess.run(cmd, capture_output=True, text=True, check=True)
        total = re.search(r"Collected\s*:\s*(\d+)", run.stderr)
        if total is None:
            print(run.stderr, file=sys.stderr)
            return 1
        print(run.stdout.strip())
        print(f"{args.count} views: {int(total.group(1)):,} instructions (Ir) in dc_detector_run")
    return 0


if __name__ == "__main__":
    sys.exit(main())
