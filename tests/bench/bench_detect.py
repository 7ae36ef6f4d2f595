"""`make bench-detect`: dotcal's detector against OpenCV on the same images in
the same run, single-threaded.

Image sets: renders at 1280x960 and 2592x1944 (noise 2, blur 0.8,
uneven light, dot radius 8-40 px, tilts to 50 degrees, k1 = -0.3), the same
poses with coded boards (whole), coded boards larger than the frame at close
range (partial views, dotcal alone: OpenCV has no partial grids), and the
real photographs in tests/data/real. Methods:
  dotcal       _native.detect (time of the native call alone)
  findCircles  cv2.findCirclesGrid, blob detector with maxArea raised
  cannyEllipse cv2.Canny + findContours + fitEllipse (no grid, no ordering)
Precision is the distance from each method's centre to the renderer's ideal
contour centre (the ellipse fitted to the exact projected dot boundary).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import cv2
import numpy as np
from rich.console import Console
from rich.table import Table

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "py"))

from detect_views import TARGETS, board_symmetries, make_views, match_to_truth, render, render_pose
from dotcal import _native
from dotcal.images import load_grey

REAL = Path(__file__).resolve().parents[1] / "data" / "real"
REAL_SETS = (
    ("boofcv-hx5v-dots-10x8", "*.jpg", "dots:10x8:25:d15"),
    ("rct-modified-grid-10x10", "*.png", "dots:10x10:25.4:marker"),
)
REPEATS = 3


def timed(fn, repeats: int = REPEATS):
    """(result of the last call, median wall ms over repeats)."""
    times = []
    out = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append((time.perf_counter() - t0) * 1e3)
    return out, statistics.median(times)


def blob_detector(image: np.ndarray) -> cv2.SimpleBlobDetector:
    p = cv2.SimpleBlobDetector_Params()
    p.minArea = 10
    p.maxArea = float(image.shape[0] * image.shape[1]) / 8  # raised: dots up to ~150 px radius
    p.minDistBetweenBlobs = 2
    return cv2.SimpleBlobDetector_create(p)


def find_circles(image: np.ndarray, spec: str):
    board = _native.parse_target(spec)
    flags = cv2.CALIB_CB_ASYMMETRIC_GRID if board["kind"] == "adots" else cv2.CALIB_CB_SYMMETRIC_GRID
    detector = blob_detector(image)
    ok, centres = cv2.findCirclesGrid(
        image, (board["cols"], board["rows"]), flags=flags, blobDetector=detector
    )
    return (centres.reshape(-1, 2) if ok and centres is not None else None), board["cols"] * board["rows"]


def canny_ellipses(image: np.ndarray) -> np.ndarray:
    """Centres of ellipses fitted to Canny contours (thresholds from Otsu)."""
    otsu, _ = cv2.threshold(image, 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    edges = cv2.Canny(image, 0.5 * otsu, otsu)
    contours, _ = cv2.findContours(edges, cv2.RETR_LIST, cv2.CHAIN_APPROX_NONE)
    centres = []
    for c in contours:
        if len(c) < 12:
            continue
        (u, v), (a, b), _ = cv2.fitEllipse(c)
        if min(a, b) < 4 or max(a, b) > 400 or min(a, b) < 0.2 * max(a, b):
            continue
        centres.append((u, v))
    return np.array(centres, float).reshape(-1, 2)


def errors_to_truth(points: np.ndarray | None, truth: dict, max_px: float = 2.0) -> np.ndarray:
    """For each true dot the distance to the nearest reported centre (NaN if
    none within max_px)."""
    tu, tv = np.asarray(truth["u_contour"]), np.asarray(truth["v_contour"])
    out = np.full(len(tu), np.nan)
    if points is None or len(points) == 0:
        return out
    for i in range(len(tu)):
        d = np.hypot(points[:, 0] - tu[i], points[:, 1] - tv[i])
        j = int(np.argmin(d))
        if d[j] <= max_px:
            out[i] = d[j]
    return out


def ordered_like_truth(dots: list[dict], truth: dict, spec: str) -> bool:
    """Every dot at a true dot, with the renderer's (row, col) under one of
    the board's proper symmetries (exactly, when the board fixes orientation)."""
    board = _native.parse_target(spec)
    idx = match_to_truth(dots, truth)
    if (idx < 0).any():
        return False
    truth_rc = [(int(truth["row"][j]), int(truth["col"][j])) for j in idx]
    got_rc = [(d["row"], d["col"]) for d in dots]
    syms = board_symmetries(board["cols"], board["rows"], board["kind"])
    if board["marker"]:
        syms = syms[:1]
    return any(all(sym(*t) == g for t, g in zip(truth_rc, got_rc, strict=True)) for sym in syms)


class Stats:
    def __init__(self) -> None:
        self.ms: list[float] = []
        self.found = 0
        self.images = 0
        self.errors: list[float] = []
        self.peak: list[int] = []
        self.ordered: int | None = None

    def row(self, name: str, base_ms: float | None, memory: str) -> list[str]:
        ms = statistics.mean(self.ms) if self.ms else float("nan")
        ratio = "1.0x" if base_ms is None else f"{ms / base_ms:.1f}x"
        if self.errors:
            e = np.asarray(self.errors)
            rms, mx = f"{np.sqrt(np.mean(e**2)):.4f}", f"{e.max():.4f}"
        else:
            rms = mx = "n/a"
        return [
            name,
            f"{ms:.2f}",
            ratio,
            f"{self.found}/{self.images}",
            "n/a" if self.ordered is None else f"{self.ordered}/{self.images}",
            rms,
            mx,
            memory,
        ]


def bench_images(images: list[tuple[np.ndarray, str, dict | None]]) -> dict[str, Stats]:
    stats = {name: Stats() for name in ("dotcal", "findCirclesGrid", "Canny+fitEllipse")}
    for image, spec, truth in images:
        n_dots = _native.parse_target(spec)["cols"] * _native.parse_target(spec)["rows"]
        # dotcal: the native call's own time (binding overhead excluded)
        runs = [_native.detect(image, spec) for _ in range(REPEATS)]
        result = runs[-1]
        s = stats["dotcal"]
        s.images += 1
        s.ms.append(statistics.median(r["detect_ms"] for r in runs))
        s.peak.append(int(result["arena_peak"]))
        if result["found"]:
            s.found += 1
            if truth is not None:
                s.ordered = (s.ordered or 0) + int(ordered_like_truth(result["dots"], truth, spec))
                pts = np.array([(d["u"], d["v"]) for d in result["dots"]])
                s.errors += [e for e in errors_to_truth(pts, truth) if np.isfinite(e)]

        (centres, _), ms = timed(lambda image=image, spec=spec: find_circles(image, spec))
        s = stats["findCirclesGrid"]
        s.images += 1
        s.ms.append(ms)
        if centres is not None:
            s.found += 1
            if truth is not None:
                s.errors += [e for e in errors_to_truth(centres, truth) if np.isfinite(e)]

        ellipses, ms = timed(lambda image=image: canny_ellipses(image))
        s = stats["Canny+fitEllipse"]
        s.images += 1
        s.ms.append(ms)
        if truth is not None:
            err = errors_to_truth(ellipses, truth)
            s.found += int(np.isfinite(err).all())
            s.errors += [e for e in err if np.isfinite(e)]
        else:
            s.found += int(len(ellipses) >= n_dots)
    return stats


def print_table(
    console: Console,
    title: str,
    stats: dict[str, Stats],
    width: int,
    height: int,
    has_truth: bool = True,
) -> None:
    table = Table(title=title, title_justify="left")
    for col in (
        "method",
        "ms/frame",
        "vs dotcal",
        "found",
        "ordered ok",
        "RMS px",
        "max px",
        "peak working memory",
    ):
        table.add_column(col, justify="right" if col != "method" else "left")
    base = statistics.mean(stats["dotcal"].ms)
    peak = max(stats["dotcal"].peak) if stats["dotcal"].peak else 0
    frame = width * height
    table.add_row(
        *stats["dotcal"].row(
            "dotcal",
            None,
            f"{peak / 2**20:.2f} MiB arena + {frame / 2**20:.2f} MiB frame",
        )
    )
    table.add_row(*stats["findCirclesGrid"].row("cv2.findCirclesGrid", base, "n/a"))
    table.add_row(*stats["Canny+fitEllipse"].row("cv2 Canny+findContours+fitEllipse", base, "n/a"))
    console.print(table)
    fc, ce = (
        statistics.mean(stats["findCirclesGrid"].ms),
        statistics.mean(stats["Canny+fitEllipse"].ms),
    )
    console.print(
        f"  speed-up: {fc / base:.1f}x over findCirclesGrid, {ce / base:.1f}x over Canny+fitEllipse; "
        + (
            "Canny+fitEllipse 'found' = every true dot has an ellipse within 2 px (it orders nothing)\n"
            if has_truth
            else "Canny+fitEllipse 'found' = at least as many ellipses as board dots (it orders nothing)\n"
        )
    )


def coded_spec(spec: str) -> str | None:
    """The coded board with the plain board's size and pitch (diameter cut
    to 0.45 pitch, under coded v1's 7/15), or None for kinds without one."""
    board = _native.parse_target(spec)
    if board["kind"] != "dots" or board["marker"] or min(board["cols"], board["rows"]) < 4:
        return None
    pitch = board["pitch_mm"]
    d = min(board["diameter_mm"] or pitch / 2, round(0.45 * pitch, 3))
    return f"dots:{board['cols']}x{board['rows']}:{pitch:g}:d{d:g}:coded"


def bench_coded(console: Console, width: int, height: int, seed: int, count: int) -> None:
    """Whole coded boards against plain boards of the same size, diameter and
    pose, and partial views of a coded board larger than the frame."""
    plain_specs = [s for s, _ in TARGETS if coded_spec(s) is not None]
    views = [v for v in make_views(width, height, count, seed) if v.target in plain_specs]
    table = Table(
        title=(
            f"coded boards {width}x{height}: whole ({len(views)} poses of the symmetric boards) and partial"
        ),
        title_justify="left",
    )
    for col in (
        "board",
        "method",
        "ms/frame",
        "vs dotcal plain",
        "found",
        "indices ok",
        "RMS px",
    ):
        table.add_column(col, justify="right" if col not in ("board", "method") else "left")
    rows = {}
    for kind in ("plain", "coded"):
        d_ms, f_ms, found, f_found, exact, errs = [], [], 0, 0, 0, []
        for v in views:
            cspec = coded_spec(v.target)
            plain = cspec.replace(":coded", "")
            spec = cspec if kind == "coded" else plain
            image, truth = render_pose(v.camera, spec, v.rvec, v.tvec, v.seed)
            runs = [_native.detect(image, spec) for _ in range(REPEATS)]
            d_ms.append(statistics.median(r["detect_ms"] for r in runs))
            res = runs[-1]
            if res["found"]:
                found += 1
                idx = match_to_truth(res["dots"], truth)
                if kind == "coded":
                    exact += int(
                        (idx >= 0).all()
                        and all(
                            (d["row"], d["col"]) == (int(truth["row"][j]), int(truth["col"][j]))
                            for d, j in zip(res["dots"], idx, strict=True)
                        )
                    )
                else:
                    exact += int(ordered_like_truth(res["dots"], truth, spec))
                pts = np.array([(d["u"], d["v"]) for d in res["dots"]])
                errs += [e for e in errors_to_truth(pts, truth) if np.isfinite(e)]
            (centres, _), ms = timed(lambda image=image, spec=spec: find_circles(image, spec))
            f_ms.append(ms)
            f_found += centres is not None
        rows[kind] = (
            statistics.mean(d_ms),
            statistics.mean(f_ms),
            found,
            f_found,
            exact,
            errs,
        )
    base = rows["plain"][0]
    for kind in ("plain", "coded"):
        ms, fms, found, f_found, exact, errs = rows[kind]
        rms = f"{np.sqrt(np.mean(np.square(errs))):.4f}" if errs else "n/a"
        n = len(views)
        table.add_row(
            kind,
            "dotcal",
            f"{ms:.2f}",
            f"{ms / base:.2f}x",
            f"{found}/{n}",
            f"{exact}/{n}",
            rms,
        )
        table.add_row(
            kind,
            "cv2.findCirclesGrid",
            f"{fms:.2f}",
            f"{fms / base:.1f}x",
            f"{f_found}/{n}",
            "n/a",
            "n/a",
        )
    # partial views: the corner rig of tests/py/test_detect_coded.py
    import test_detect_coded as coded

    if (width, height) == (coded.W, coded.H):
        ms, located, wrong, dots, errs = [], 0, 0, 0, []
        corner = coded.corner_views(count, seed)
        for v in corner:
            image, truth = coded.render_view(v)
            runs = [_native.detect(image, coded.SPEC, allow_partial=True) for _ in range(REPEATS)]
            ms.append(statistics.median(r["detect_ms"] for r in runs))
            res = runs[-1]
            located += res["status"] != "not_found"
            wrong += len(coded.wrong_indices(res["dots"], truth))
            dots += len(res["dots"])
            idx = coded.truth_of(res["dots"], truth)
            errs += [
                float(np.hypot(d["u"] - truth["u_contour"][j], d["v"] - truth["v_contour"][j]))
                for d, j in zip(res["dots"], idx, strict=True)
                if j >= 0
            ]
        rms = f"{np.sqrt(np.mean(np.square(errs))):.4f}" if errs else "n/a"
        table.add_row(
            f"{coded.SPEC} partial",
            "dotcal",
            f"{statistics.mean(ms):.2f}",
            f"{statistics.mean(ms) / base:.2f}x",
            f"{located}/{len(corner)}",
            f"{dots - wrong}/{dots} dots",
            rms,
        )
    console.print(table)
    console.print(
        f"  coded whole boards: {rows['coded'][0] / base:.2f}x the plain boards' time; "
        f"{rows['coded'][1] / rows['coded'][0]:.1f}x faster than findCirclesGrid on them, "
        f"{rows['plain'][1] / base:.1f}x on the plain ones\n"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--views", type=int, default=20, help="rendered views per image size")
    args = ap.parse_args()
    cv2.setNumThreads(1)
    console = Console(width=150)
    console.print(
        f"dotcal detector benchmark: single thread (cv2.setNumThreads(1)), OpenCV {cv2.__version__}, "
        f"median of {REPEATS} runs per image"
    )
    for width, height, seed in ((1280, 960, 2024), (2592, 1944, 77)):
        views = make_views(width, height, args.views, seed)
        images = []
        for v in views:
            image, truth = render(v)
            images.append((image, v.target, truth))
        stats = bench_images(images)
        title = (
            f"renders {width}x{height}: {len(views)} views, noise 2, blur 0.8, uneven light, "
            "radius 8-40 px, tilt <= 50 deg, k1 -0.3; precision vs ideal contour centres"
        )
        print_table(console, title, stats, width, height)
        bench_coded(console, width, height, seed, args.views)
    # the lead's shared detector rig (mild distortion, tilts to 45 deg), for cross-reference
    try:
        import sim
    except ImportError:
        sim = None
    if sim is not None and hasattr(sim, "detector_rig"):
        for width, height in ((1280, 960), (2592, 1944)):
            rig = sim.detector_rig(width, height, n_views=10, seed=3)
            images = []
            for i, pose in enumerate(rig.poses):
                view = sim.render_view(rig.camera, rig.target, pose, seed=i + 1)
                images.append((view.image, rig.target, view.truth))
            stats = bench_images(images)
            title = f"sim.detector_rig {width}x{height}: {len(images)} views of {rig.target}"
            print_table(console, title, stats, width, height)
    for folder, pattern, spec in REAL_SETS:
        files = sorted((REAL / folder).glob(pattern))
        if not files:
            console.print(f"real photos {folder}: not found under {REAL}")
            continue
        images = [(load_grey(f), spec, None) for f in files]
        h, w = images[0][0].shape
        stats = bench_images(images)
        print_table(
            console,
            f"real photos {folder} ({w}x{h}, {spec}): no truth, precision n/a",
            stats,
            w,
            h,
            has_truth=False,
        )


if __name__ == "__main__":
    main()
