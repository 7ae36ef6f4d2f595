"""`make demo` (scripts/demo.sh): the main job on the emulator, end to end, no prompt.

Starts build/bin/dotcam-emu on the default scenario (the seed paper's
camera and board), calibrates over the pty from live views with flash and
read-back, puts a fresh still view of the board on the work plane, runs
measure mode on the next frames, prints the summary and where the report
is, and stops the emulator. The emulator's scenario is the truth the
summary compares with.
"""

from __future__ import annotations

import json
import math
import select
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from rich.console import Console
from rich.table import Table

from dotcal.camera import model_difference
from dotcal.device.flash import flash_and_verify
from dotcal.device.link import Session
from dotcal.device.measure import measure
from dotcal.device.protocol import DetectStatus
from dotcal.device.queries import read_calibration
from dotcal.device.record import calibration_record, plane_pose
from dotcal.live.calibrate import calibrate_over_port

ROOT = Path(__file__).resolve().parents[1]


def _start_emulator(workdir: Path, scenario: Path) -> tuple[subprocess.Popen[bytes], str]:
    emu = ROOT / "build" / "bin" / "dotcam-emu"
    store = workdir / "store"
    # every demo starts from an empty camera: no calibration, no station key
    shutil.rmtree(store, ignore_errors=True)
    args = [str(emu), "--scenario", str(scenario), "--store", str(store), "--link", str(workdir / "port")]
    proc = subprocess.Popen(args, stdout=subprocess.PIPE)
    assert proc.stdout is not None
    if not select.select([proc.stdout], [], [], 30.0)[0]:
        proc.kill()
        raise SystemExit("demo: dotcam-emu did not start")
    line = proc.stdout.readline().decode().strip()
    if not line.startswith("serial port: "):
        raise SystemExit(f"demo: dotcam-emu said '{line}'")
    return proc, str(workdir / "port")


def _work_plane_view(port: str, target: str, tries: int = 60) -> dict[str, np.ndarray]:
    """Steps frame by frame to the start of a still spell (two frames agreeing),
    as an operator would lay the board down; returns its dots."""
    with Session(port) as s:
        s.set_target(target)
        s.start_stream("single")
        prev = None
        for _ in range(tries):
            s.capture()
            f = s.next_dots(timeout=10.0).fields
            if f["status"] != DetectStatus.FOUND:
                prev = None
                continue
            dots = {k: np.array([d[k] for d in f["dots"]], dtype=float) for k in ("row", "col", "u", "v")}
            if prev is not None and np.max(np.hypot(dots["u"] - prev["u"], dots["v"] - prev["v"])) < 0.5:
                s.stop_stream()
                return dots
            prev = dots
    raise SystemExit("demo: the board never held still")


def _same_place(plane_dots: dict[str, np.ndarray], measured: dict[str, Any], tol_px: float = 0.5) -> bool:
    """Whether the measured frame shows the board where the work-plane view did."""
    at = {
        (int(r), int(c)): (u, v)
        for r, c, u, v in zip(*(plane_dots[k] for k in ("row", "col", "u", "v")), strict=True)
    }
    moved = [
        math.hypot(d["u_px"] - at[d["row"], d["col"]][0], d["v_px"] - at[d["row"], d["col"]][1])
        for d in measured["dots"]
        if (d["row"], d["col"]) in at
    ]
    return len(moved) == len(at) and max(moved) < tol_px


def _model_text(c: dict[str, Any]) -> str:
    return f"fx {c['fx']:.2f} fy {c['fy']:.2f} cx {c['cx']:.2f} cy {c['cy']:.2f} k1 {c['dist'][0]:.5f}"


def main() -> None:
    console = Console()
    workdir = ROOT / "build" / "demo"
    workdir.mkdir(parents=True, exist_ok=True)
    scenario_path = ROOT / "boards" / "emulator" / "scenario.json"
    scenario = json.loads(scenario_path.read_text())
    target = scenario["target"]
    cam = scenario["camera"]
    truth = {k: cam[k] for k in ("width", "height", "fx", "fy", "cx", "cy")} | {
        "skew": 0.0,
        "dist": cam["dist"],
    }
    t0 = time.monotonic()
    proc, port = _start_emulator(workdir, scenario_path)
    try:
        console.print(
            f"[bold]demo[/bold]: dotcam-emu on {port}, {cam['width']}x{cam['height']}, board {target}"
        )
        result = calibrate_over_port(port, target, scenario["motion"]["views"], flash=True, plane_view=False)
        diff = model_difference(truth, result["camera"])
        stored = read_calibration(port, 3.0)
        assert stored is not None
        readback_ok = stored["crc"] == result["flash"]["crc"]

        # The work plane: a fresh still view of the board, then measure mode
        # on the board lying where it was. The simulated operator keeps
        # moving on the emulator's clock, so on a slow machine the board may
        # have moved before the measurement: then lay it down again.
        for _ in range(5):
            plane_dots = _work_plane_view(port, target)
            pose = plane_pose(result["camera"], target, plane_dots)
            with Session(port) as s:
                seq = s.hello()["calib_sequence"] + 1
                record = calibration_record(result["camera"], result["camera_serial"], seq, pose=pose)
                flash_and_verify(s, record)
            measured = measure(port, target, 3, 3.0)
            if _same_place(plane_dots, measured):
                break
        else:
            raise SystemExit("demo: the board moved between the work-plane view and the measurement, 5 times")
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=10)
    report = workdir / "report.json"
    report.write_text(
        json.dumps(
            {
                "calibration": result,
                "model_difference": diff.as_dict(),
                "stored": stored,
                "measure": measured,
            },
            indent=1,
        )
        + "\n"
    )
    t = Table(title="dotcal demo: calibration over the pty, flash, measure mode", show_header=False)
    t.add_column("what", style="bold")
    t.add_column("result")
    c = result["camera"]
    frames = sorted({v.get("frames_averaged", 1) for v in result["views"]})
    spread = f"{frames[0]}" if len(frames) == 1 else f"{frames[0]}-{frames[-1]}"
    t.add_row(
        "views",
        f"{len(result['views'])} captured live (no duplicates), each the mean of "
        f"{spread} still frames; reprojection {result['rms_px']:.4f} px",
    )
    t.add_row("recovered", _model_text(c))
    t.add_row("scenario", _model_text(truth))
    t.add_row(
        "model error",
        f"{diff.rms_px:.4f} px RMS over the image ({diff.max_px:.4f} max); "
        f"{diff.rms_rotation_compensated_px:.4f} px with the frame rotation removed",
    )
    expected = result.get("model_uncertainty_px")
    if expected and expected.get("rms") is not None:
        # the solver's own covariance: what the error should be at this noise
        t.add_row(
            "expected error",
            f"{expected['rms']:.4f} px RMS ({expected['rms_rotation_compensated']:.4f} rotation removed), "
            "from the solver's covariance",
        )
    t.add_row(
        "flash", f"sequence {stored['sequence']}, CRC {stored['crc']}, read back identical: {readback_ok}"
    )
    t.add_row(
        "measure mode",
        f"{len(measured['dots'])} dots, mean error {measured['mean_error_mm']:.4f} mm "
        f"(max {measured['max_error_mm']:.4f}); radius std {measured['radius_std_px']:.4f} px, "
        f"{measured['radius_std_mm']:.4f} mm  (paper: 0.0329 mm; 0.1563 px, 0.0215 mm)",
    )
    t.add_row("report", str(report.relative_to(ROOT)))
    t.add_row("time", f"{time.monotonic() - t0:.0f} s")
    console.print(t)
    if not readback_ok:
        sys.exit(1)


if __name__ == "__main__":
    main()
