"""Dots up to the frame's edge, beside OpenCV (make bench-border).

Renders of tests/py/border_views.py: each target kind pushed against each
of the four borders until its closest dot's true outline is 0.5 to 6 px
from the frame, or cut by 0.5, 1.5 or 4 px (gap -0.5, -1.5, -4), 640x480,
noise 2, blur 0.8 px, k1 = -0.3. Per kind and gap, over the four sides:

  located     views dotcal.detect places (found, or partial with allow_partial)
  whole dots  whole true dots (outline >= 0.5 px inside) dotcal.detect reports,
              and those the candidate stage (find_blobs) finds, of all whole
  cut dots    true dots cut by >= 0.5 px that detect / find_blobs report
  RMS, max    centre error of the whole dots found, against the ideal
              contour centre (the candidate stage's ellipses, which detect
              reports unchanged)
  cv2         views cv2.findCirclesGrid locates, and its centre error
"""

from __future__ import annotations

import sys
from pathlib import Path

import cv2
import numpy as np
from rich.console import Console
from rich.table import Table

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "py"))

from bench_detect import errors_to_truth, find_circles
from border_views import CUTS, GAPS, KINDS, SIDES, border_view, min_gap
from detect_views import nearest
from dotcal import _native


def _match(dots: list[dict], truth: dict) -> np.ndarray:
    tu = np.nan_to_num(np.asarray(truth["u_contour"]), nan=1e9)
    tv = np.nan_to_num(np.asarray(truth["v_contour"]), nan=1e9)
    return nearest(dots, tu, tv, 0.25 * float(np.nanmin(truth["minor"])))


def _rms_max(e: list[float]) -> tuple[str, str]:
    if not e:
        return "n/a", "n/a"
    a = np.asarray(e)
    return f"{np.sqrt(np.mean(a**2)):.4f}", f"{a.max():.4f}"


def main() -> int:
    cv2.setNumThreads(1)
    console = Console()
    if not console.is_terminal:  # a log keeps every column
        console = Console(width=170)
    table = Table(
        title="Dots by the frame's edge: 640x480, 4 sides per row, noise 2, blur 0.8, k1 -0.3 "
        f"(OpenCV {cv2.__version__})",
        title_justify="left",
    )
    for col in (
        "kind",
        "gap px",
        "located",
        "whole: detect",
        "whole: blobs",
        "cut reported",
        "RMS px",
        "max px",
        "cv2 located",
        "cv2 RMS",
        "cv2 max",
    ):
        table.add_column(col, justify="left" if col == "kind" else "right")
    totals = {"whole": 0, "seen": 0, "cut_bad": 0}
    for kind, spec, _ in KINDS:
        for gap in (*GAPS, *(-c for c in CUTS)):
            located = cv_located = whole = whole_detect = whole_blobs = cut_detect = cut_blobs = 0
            errors: list[float] = []
            cv_errors: list[float] = []
            for side in SIDES:
                view = border_view(kind, side, gap)
                gaps = min_gap(view.truth)
                res = _native.detect(view.image, spec, allow_partial=True)
                located += res["status"] in ("found", "partial")
                idx = _match(res["dots"], view.truth)
                got = idx[idx >= 0]
                whole += int((gaps >= 0.5).sum())
                whole_detect += int((gaps[got] >= 0.5).sum())
                cut_detect += int((gaps[got] <= -0.5).sum())
                blobs = _native.find_blobs(view.image)
                bidx = _match(blobs, view.truth)
                for b, j in zip(blobs, bidx, strict=True):
                    if j < 0:
                        continue
                    if gaps[j] >= 0.5:
                        whole_blobs += 1
                        du = b["u"] - view.truth["u_contour"][j]
                        errors.append(float(np.hypot(du, b["v"] - view.truth["v_contour"][j])))
                    elif gaps[j] <= -0.5:
                        cut_blobs += 1
                centres, _ = find_circles(view.image, spec)
                if centres is not None:
                    cv_located += 1
                    cv_errors += [e for e in errors_to_truth(centres, view.truth) if np.isfinite(e)]
            totals["whole"] += whole
            totals["seen"] += whole_blobs
            totals["cut_bad"] += cut_blobs + cut_detect
            table.add_row(
                kind,
                f"{gap:g}",
                f"{located}/4",
                f"{whole_detect}/{whole}",
                f"{whole_blobs}/{whole}",
                f"{cut_detect} / {cut_blobs}",
                *_rms_max(errors),
                f"{cv_located}/4",
                *_rms_max(cv_errors),
            )
        table.add_section()
    console.print(table)
    console.print(
        f"whole dots found by the candidate stage: {totals['seen']}/{totals['whole']}; "
        f"cut dots reported (detect + candidates): {totals['cut_bad']}. "
        "'cut reported' is detect / find_blobs; where the frame cuts dots a view is located as "
        "partial (allow_partial), and a marker board whose marker is cut is not located."
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
