"""The accuracy cost of the virtual camera's JPEG frames against the file
camera's lossless PGMs, measured on rendered views (known truth); shared by
tests/bench/bench_jpeg.py (the table) and tests/py/test_jpeg_cost.py (the
bound on the quality the scenario writer uses).

Each rig's views are calibrated from the PGMs as rendered and from the JPEGs
at each quality decoded back to their luma plane (virtual_camera.decode_y,
what reaches dotcamd's NV12 buffer), written as the PGMs camera_file would
serve; detection and solve are `dotcal calibrate --images`'s."""

from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import sim
import virtual_camera as vc
from dotcal.calibration.detect import Detection
from dotcal.calibration.solve import calibrate_images
from dotcal.camera import model_difference

QUALITIES = (75, 90, 95, 100)


@dataclass
class Cost:
    """One source's figures for one rig."""

    kib_per_view: float
    luma_rms: float  # grey levels, decoded luma against the render
    views_used: int
    reproj_rms_px: float
    rot_rms_px: float
    rot_max_px: float
    plain_rms_px: float
    dot_shift_px: float  # RMS distance of each dot's centre from the PGM's


def _centres(d: Detection) -> dict[tuple[int, int], np.ndarray]:
    if d.view is None:
        return {}
    v = d.view
    rows = zip(v["row"], v["col"], v["u"], v["v"], strict=True)
    return {(int(r), int(c)): np.array([u, w]) for r, c, u, w in rows}


def dot_shift(a: list[Detection], b: list[Detection]) -> float:
    """RMS distance between the same dots' centres in two detections of the same views."""
    d2 = []
    for da, db in zip(a, b, strict=True):
        ca, cb = _centres(da), _centres(db)
        d2 += [float(np.sum((ca[k] - cb[k]) ** 2)) for k in ca.keys() & cb.keys()]
    return float(np.sqrt(np.mean(d2))) if d2 else float("nan")


def calibrate(folder: Path, rig: sim.Rig) -> tuple[list[Detection], dict]:
    run = calibrate_images(sorted(folder.glob("*.pgm")), rig.target)
    return run.detections, run.result


def _cost(rig: sim.Rig, result: dict, size: float, luma: float, shift: float) -> Cost:
    d = model_difference(rig.camera, result["camera"])
    used = sum(1 for v in result["views"] if v["used"])
    return Cost(size / 1024, luma, used, float(result["rms_px"]), d.rms_rotation_compensated_px,
                d.max_rotation_compensated_px, d.rms_px, shift)  # fmt: skip


def rig_costs(rig: sim.Rig, qualities: tuple[int, ...], work: Path) -> dict[str, Cost]:
    """The PGM's and each quality's figures for one rig, keyed "pgm" and "q<quality>"."""
    views = vc.render(rig)
    pgm = work / "pgm"
    pgm.mkdir()
    for k, v in enumerate(views):
        vc.write_pgm(pgm / f"{k:03d}.pgm", v.image)
    ref, result = calibrate(pgm, rig)
    out = {"pgm": _cost(rig, result, float(np.mean([v.image.size for v in views])), 0.0, 0.0)}
    for q in qualities:
        folder = work / f"q{q}"
        folder.mkdir()
        sizes, sq = [], []
        for k, v in enumerate(views):
            data = vc.encode_jpeg(v.image, q)
            y = vc.decode_y(data)
            sizes.append(len(data))
            sq.append(np.mean((y.astype(float) - v.image.astype(float)) ** 2))
            vc.write_pgm(folder / f"{k:03d}.pgm", y)
        dets, result = calibrate(folder, rig)
        luma = float(np.sqrt(np.mean(sq)))
        out[f"q{q}"] = _cost(rig, result, float(np.mean(sizes)), luma, dot_shift(ref, dets))
    return out


def jpeg_costs(n_views: int, seeds: tuple[int, ...], qualities: tuple[int, ...]) -> dict[str, list[Cost]]:
    """Every source's figures, one per seed."""
    table: dict[str, list[Cost]] = {}
    for seed in seeds:
        with tempfile.TemporaryDirectory(prefix="dotcal-jpeg-") as tmp:
            for key, cost in rig_costs(vc.rig(n_views, seed), qualities, Path(tmp)).items():
                table.setdefault(key, []).append(cost)
    return table


def mean(costs: list[Cost], field: str) -> float:
    return float(np.mean([getattr(c, field) for c in costs]))
