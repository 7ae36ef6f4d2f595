"""What the virtual camera's JPEG step costs in accuracy.

libcamera's virtual camera reads its frames from JPEG files; the file camera
(firmware/hal/linux/camera_file.c) serves lossless PGMs. The same rendered
views (tests/py/virtual_camera.py's rig, known truth) are calibrated from
each: the PGMs as rendered, and the JPEGs at several qualities decoded back
to their luma plane (what reaches dotcamd's NV12 buffer) and written as the
PGMs camera_file would serve. Detection and solve are `dotcal calibrate
--images`'s (dotcal.calibration.solve.calibrate_images), the code the camera
runs on the same bytes. The model error is against the renders' true camera:
rotation-compensated (DESIGN.md's "model error") and plain, RMS and max over
the whole image, each the mean over several rigs (seeds) because one rig's
figure moves by more than JPEG's effect from one set of poses to the next.
"dot shift" is how far JPEG moved the detected centres from the PGM's, the
direct cost before the solver averages it down.

Run: .venv/bin/python tests/bench/bench_jpeg.py [--views N] [--seeds N] [--qualities 75,90,95,100]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from rich.console import Console
from rich.table import Table

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "py"))

import virtual_camera as vc
from jpeg_cost import QUALITIES, jpeg_costs, mean


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--views", type=int, default=12)
    ap.add_argument("--seeds", type=int, default=4, help="rigs (pose sets) averaged over")
    ap.add_argument("--qualities", default=",".join(str(q) for q in QUALITIES))
    args = ap.parse_args()
    qualities = tuple(int(q) for q in args.qualities.split(","))
    seeds = tuple(range(3, 3 + args.seeds))
    table = jpeg_costs(args.views, seeds, qualities)
    t = Table(
        title=f"JPEG cost: {args.seeds} rigs x {args.views} rendered views {vc.WIDTH}x{vc.HEIGHT}, "
        "means over the rigs; model error against the true camera, px"
    )
    cols = ("source", "KiB/view", "luma RMS (grey)", "views", "dot shift vs PGM", "reproj RMS",
            "rot-comp RMS", "rot-comp max", "plain RMS", "rot-comp RMS - PGM's (worst rig)")  # fmt: skip
    for col in cols:
        t.add_column(col, justify="left" if col == "source" else "right")
    ref = table["pgm"]
    for key, costs in table.items():
        worst = max(c.rot_rms_px - r.rot_rms_px for c, r in zip(costs, ref, strict=True))
        name = "PGM (camera_file)" if key == "pgm" else f"JPEG {key}"
        t.add_row(name, f"{mean(costs, 'kib_per_view'):.0f}",
                  f"{mean(costs, 'luma_rms'):.2f}", f"{mean(costs, 'views_used'):.0f}",
                  f"{mean(costs, 'dot_shift_px'):.4f}", f"{mean(costs, 'reproj_rms_px'):.4f}",
                  f"{mean(costs, 'rot_rms_px'):.4f}", f"{mean(costs, 'rot_max_px'):.4f}",
                  f"{mean(costs, 'plain_rms_px'):.4f}", "-" if key == "pgm" else f"{worst:+.4f}")  # fmt: skip
    Console(width=200).print(t)
    print(f"scenario writer's quality (tests/py/virtual_camera.py QUALITY): {vc.QUALITY}")


if __name__ == "__main__":
    main()
