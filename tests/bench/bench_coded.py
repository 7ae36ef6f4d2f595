"""`make bench-coded`: the coded board's whole-image rig, with and without its partial views.

The rig is tests/py/coded_rig.py's (sim.wide_angle_rig's 1280x960 camera, k1 -0.30, a
dots:24x16:20:d9:coded board larger than the field at close range; 16 whole views at
450-700 mm and 14 close views aimed at the image corners, tilts to 50 degrees). Every view
is rendered and detected by dotcal's detector with partial views allowed, every dot's
(row, col) checked against the renderer's truth, and the camera solved twice: from all 30
views, and from the same views less the partial ones (the "before"). For each seed and each solve it prints
the views located, the wrong indices, the model error against the renderer's camera over the
whole image (every 16 px and the last row and column, corners included) plain and
rotation-compensated, RMS and max, and the rotation-compensated error at the four corners;
then the worst of each column over the seeds.

`python tests/bench/bench_coded.py --seeds N` runs pose seeds 1..N (default 10).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "py"))

from rich.console import Console  # noqa: E402
from rich.table import Table  # noqa: E402

import coded_rig as cr  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10)
    args = parser.parse_args()
    cam = cr.camera()
    table = Table(title=f"coded rig {cr.TARGET}, {cam.width}x{cam.height}, errors in px")
    for col in (
        "seed",
        "views",
        "located",
        "partial",
        "wrong",
        "corners",
        "RMS",
        "max",
        "rot RMS",
        "rot max",
        "rot TL TR BL BR",
        "residual",
    ):
        table.add_column(col, justify="right")
    worst: dict[str, list[float]] = {"all": [0.0] * 4, "no partial": [0.0] * 4}
    for seed in range(1, args.seeds + 1):
        dets = [cr.detect(v, cam) for v in cr.views(seed)]
        for name, sub in (("all", dets), ("no partial", cr.without_partial(dets))):
            located = [d for d in sub if d.status in ("found", "partial")]
            partial = [d for d in located if d.status == "partial"]
            result = cr.solve(sub, cam)
            em = cr.error_map(cam, result["camera"])
            corners = cr.dots_near_corners(partial, cam)
            figures = (em.rms, em.max, em.rms_rot, em.max_rot)
            worst[name] = [max(a, b) for a, b in zip(worst[name], figures, strict=True)]
            table.add_row(
                str(seed),
                name,
                f"{len(located)}/{len(sub)}",
                str(len(partial)),
                str(sum(d.wrong + d.unmatched for d in sub)),
                "".join("x" if c else "." for c in corners),
                *(f"{x:.4f}" for x in figures),
                " ".join(f"{x:.4f}" for x in em.corners_rot),
                f"{result['rms_px']:.4f}",
            )
    for name, figures in worst.items():
        table.add_row("worst", name, "", "", "", "", *(f"{x:.4f}" for x in figures), "", "")
    Console(width=200).print(table)
    print("corners: x where a located dot of a partial view lies within 10 % of the width and height")


if __name__ == "__main__":
    main()
