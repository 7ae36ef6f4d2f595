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

A second table does the same for the steep rig (coded_rig.steep_views: nothing drawn again,
close views at up to 70 degrees to the line of sight at the corners): views located and
refused by obliquity, wrong indices, misread and thin dots, reported centres against the
truth, and the model error from every view located.

`python tests/bench/bench_coded.py --seeds N` runs pose seeds 1..N (default 10).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "py"))

import numpy as np  # noqa: E402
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
    steep(args.seeds, cam)


def steep(seeds: int, cam: cr.Camera) -> None:
    """The steep rig (coded_rig.steep_views): views located and refused by the obliquity of
    the board in view, reported centres against the truth, thin dots left out, model error."""
    bins = (0.0, 50.0, 60.0, 70.0, 75.0, 90.0)
    names = [f"{a:.0f}-{b:.0f}" for a, b in zip(bins[:-1], bins[1:], strict=True)]
    table = Table(
        title=f"steep coded rig, {cr.WHOLE_VIEWS} whole + {cr.STEEP_VIEWS} close views, errors in px"
    )
    for col in (
        "seed",
        *(f"{n} deg" for n in names),
        "refused",
        "wrong",
        "misread",
        "thin",
        "centre RMS",
        "centre max",
        "rot RMS",
        "rot max",
    ):
        table.add_column(col, justify="right")
    for seed in range(1, seeds + 1):
        dets = [cr.detect(v, cam) for v in cr.steep_views(seed)]
        cells = []
        for lo, hi in zip(bins[:-1], bins[1:], strict=True):
            inside = [d for d in dets if lo <= d.obliquity < hi]
            cells.append(f"{sum(d.status != 'not_found' for d in inside)}/{len(inside)}")
        located = [d for d in dets if d.status != "not_found"]
        error = np.concatenate([np.hypot(*d.error.T) for d in located])
        em = cr.error_map(cam, cr.solve(dets, cam)["camera"])
        table.add_row(
            str(seed),
            *cells,
            str(len(dets) - len(located)),
            str(sum(d.wrong + d.unmatched for d in dets)),
            str(sum(d.coded["misread"] for d in located)),
            str(sum(d.coded["thin"] for d in located)),
            f"{np.sqrt(np.mean(error**2)):.4f}",
            f"{error.max():.3f}",
            f"{em.rms_rot:.4f}",
            f"{em.max_rot:.4f}",
        )
    Console(width=200).print(table)
    print(
        "N deg: views located / views whose board in view is seen that many degrees from its normal at most"
    )


if __name__ == "__main__":
    main()
