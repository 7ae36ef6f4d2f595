"""`make bench-emu`: how fast dotcam-emu runs, rendering included.

Runs build/bin/dotcam-emu on the default scenario (boards/emulator: the seed
paper's 2592x1944 camera, 8x6 board), once as configured (sensor capped at
its scenario rate) and once uncapped, streams over the pty for a few
seconds and prints what the camera's STATS report: frame rate, detection
time, drops. For comparison, in the same run: the time OpenCV's
cv2.findCirclesGrid takes on frames rendered with the same camera, board and
render settings, and the time of the renderer alone (dotcal._native).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np
from rich.console import Console
from rich.table import Table

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "py"))

from dotcal import _native, _render
from dotcal.device.link import Session
from emu_util import DEFAULT_SCENARIO, EMU, Emulator


def run_emulator(scenario: dict, seconds: float, workdir: Path) -> dict:
    with Emulator(workdir, workdir / "store", scenario) as emu, Session(emu.port) as s:
        s.set_target(scenario["target"])
        s.start_stream()
        s.drain(1.0)  # first frames build the renderer's ray cache
        start = s.stats()
        t0 = time.monotonic()
        s.drain(seconds)
        end = s.stats()
        wall = time.monotonic() - t0
        found = sum(1 for d in s.dots if d.fields["status"] == 0)
        s.stop_stream()
    frames = end["frames"] - start["frames"]
    return {
        "frames": frames,
        "fps_wall": frames / wall,
        "fps_stats": end["rate_mfps"] / 1000.0,
        "detect_mean_ms": end["detect_mean_us"] / 1000.0,
        "detect_max_ms": end["detect_max_us"] / 1000.0,
        "dropped": end["dropped"],
        "found_of_kept": f"{found}/{len(s.dots)}",
    }


def opencv_baseline(scenario: dict, n: int) -> dict:
    cam = scenario["camera"]
    camera = {k: cam[k] for k in ("width", "height", "fx", "fy", "cx", "cy")} | {
        "skew": 0.0,
        "dist": cam["dist"],
    }
    r = scenario["render"]
    cols, rows = (int(v) for v in scenario["target"].split(":")[1].split("x"))
    pitch = float(scenario["target"].split(":")[2])
    rng = np.random.default_rng(2)
    render_ms, cv_ms, ours_ms, cv_found = [], [], [], 0
    params = cv2.SimpleBlobDetector_Params()
    params.maxArea = 1e6
    blob = cv2.SimpleBlobDetector_create(params)
    for k in range(n):
        z = rng.uniform(*scenario["motion"]["distance_mm"])
        rvec = rng.normal(0, 0.3, 3)
        tvec = [-(cols - 1) * pitch / 2, -(rows - 1) * pitch / 2, z]
        t0 = time.perf_counter()
        img, _ = _render.render_board(
            camera,
            scenario["target"],
            rvec,
            tvec,
            noise=r["noise"],
            blur=r["blur"],
            seed=k,
        )
        render_ms.append((time.perf_counter() - t0) * 1e3)
        t0 = time.perf_counter()
        ok, _ = cv2.findCirclesGrid(img, (cols, rows), flags=cv2.CALIB_CB_SYMMETRIC_GRID, blobDetector=blob)
        cv_ms.append((time.perf_counter() - t0) * 1e3)
        cv_found += int(ok)
        ours_ms.append(float(_native.detect(img, scenario["target"])["detect_ms"]))
    return {
        "render_ms": statistics.median(render_ms),
        "cv_ms": statistics.median(cv_ms),
        "ours_ms": statistics.median(ours_ms),
        "cv_found": f"{cv_found}/{n}",
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seconds", type=float, default=4.0)
    ap.add_argument("--scenario", type=Path, default=DEFAULT_SCENARIO)
    args = ap.parse_args()
    if not EMU.exists():
        sys.exit(f"{EMU} is not built: run `make firmware`")
    scenario = json.loads(args.scenario.read_text())
    uncapped = json.loads(json.dumps(scenario))
    uncapped["camera"]["fps"] = 1000
    console = Console()
    cv2.setNumThreads(1)
    with tempfile.TemporaryDirectory() as tmp:
        rows = [
            (
                "as configured",
                scenario["camera"]["fps"],
                run_emulator(scenario, args.seconds, Path(tmp) / "a"),
            ),
            ("uncapped", 1000, run_emulator(uncapped, args.seconds, Path(tmp) / "b")),
        ]
    cam = scenario["camera"]
    t = Table(title=f"dotcam-emu, {cam['width']}x{cam['height']}, {scenario['target']}, rendering included")
    for col in (
        "run",
        "sensor cap",
        "frames",
        "fps (wall)",
        "fps (STATS)",
        "detect mean/max ms",
        "dropped",
    ):
        t.add_column(col, justify="right")
    for name, cap, r in rows:
        t.add_row(
            name,
            f"{cap} fps",
            str(r["frames"]),
            f"{r['fps_wall']:.1f}",
            f"{r['fps_stats']:.1f}",
            f"{r['detect_mean_ms']:.1f} / {r['detect_max_ms']:.1f}",
            str(r["dropped"]),
        )
    console.print(t)
    b = opencv_baseline(scenario, 6)
    t2 = Table(title="the same kind of frames, in this process (median ms per frame)")
    for col in ("renderer", "dotcal detect", "cv2.findCirclesGrid", "cv2 found"):
        t2.add_column(col, justify="right")
    t2.add_row(
        f"{b['render_ms']:.1f}",
        f"{b['ours_ms']:.1f}",
        f"{b['cv_ms']:.1f}",
        b["cv_found"],
    )
    console.print(t2)


if __name__ == "__main__":
    main()
