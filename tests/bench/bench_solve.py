"""`make bench-solve`: dotcal's solver against cv2.calibrateCamera on the same points.

For the two rigs of the acceptance (sim.wide_angle_rig: 1280x960, k1 -0.3,
tilts to 50 deg, 20 views x 63 dots; sim.seed_rig: the seed paper's 2592x1944
camera, 12 views) it renders noisy views, detects the dots with dotcal's
detector and prints:

- solve time, median of repeats, single thread (cv2.setNumThreads(1)): dotcal
  (bias correction and uncertainty included) and cv2.calibrateCamera with the
  same 5-coefficient model on the same points, and their ratio;
- accuracy against the renderer's camera (dotcal.camera.model_difference; plain, and with the
  best-fitting rotation removed) for dotcal with and without bias correction,
  cv2.calibrateCamera on dotcal's points, OpenCV's own pipeline
  (findCirclesGrid + calibrateCamera), and the solver floor on perfect
  observations;
- the seed paper's report figures on the seed replica;
- the same accuracy over several pose/noise seeds of each rig (mean +- sd and
  worst), next to the error the solver's covariance predicts
  (dotcal.calibration.uncertainty), for dotcal plain, dotcal with per-dot weights
  (dotcal.calibration.detect.detection_weights) and cv2.calibrateCamera on the same points;
- the information limit of the renders (tests/bench/crb.py): the Cramér-Rao
  bound on each dot's centre from the noise-free render itself, next to the
  detector's error, and the model error the solver reaches when fed the truth
  centres plus noise drawn from each dot's bound (the best any unbiased
  detector could do on these images), on the default views and in the seed table.

`python tests/bench/bench_solve.py --seeds N` sets the number of seeds (default 6; 0 skips),
`--crb-draws N` the noise draws at the bound on the default views (default 32; 0 skips the bound).
The seed table also gives each seed's error as a multiple of its own prediction and the
residuals against the detector's true error, the figures tests/py/test_solver_accuracy.py
sets its bounds from (`--seeds 40 --crb-draws 0` for those).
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
sys.path.insert(0, str(Path(__file__).resolve().parent))

import crb
import sim
from dotcal import _native
from dotcal.calibration.detect import detection_to_view, detection_weights
from dotcal.calibration.uncertainty import model_uncertainty
from dotcal.camera import model_difference

REPEATS = 11


def cv_camera(k: np.ndarray, d: np.ndarray, cam: dict) -> dict:
    return {
        "width": cam["width"],
        "height": cam["height"],
        "fx": float(k[0, 0]),
        "fy": float(k[1, 1]),
        "cx": float(k[0, 2]),
        "cy": float(k[1, 2]),
        "skew": float(k[0, 1]),
        "dist": [float(x) for x in np.ravel(d)[:5]],
    }


def object_points(target: str, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
    pts = {(int(r), int(c)): (x, y) for r, c, x, y in _native.target_object_points(target)}
    return np.array(
        [[*pts[(int(r), int(c))], 0.0] for r, c in zip(rows, cols, strict=True)],
        np.float32,
    )


def opencv_pipeline(rig, renders) -> tuple[dict | None, int]:
    """findCirclesGrid + calibrateCamera, as a stock OpenCV user would run it."""
    spec = _native.parse_target(rig.target)
    params = cv2.SimpleBlobDetector_Params()
    params.maxArea = 1e6
    params.minArea = 10
    detector = cv2.SimpleBlobDetector_create(params)
    grid = np.array(
        [
            [c * spec["pitch_mm"], r * spec["pitch_mm"], 0.0]
            for r in range(spec["rows"])
            for c in range(spec["cols"])
        ],
        np.float32,
    )
    obj, img = [], []
    for view in renders:
        ok, centres = cv2.findCirclesGrid(
            view.image,
            (spec["cols"], spec["rows"]),
            flags=cv2.CALIB_CB_SYMMETRIC_GRID,
            blobDetector=detector,
        )
        if ok:
            obj.append(grid)
            img.append(centres.reshape(-1, 2).astype(np.float32))
    if len(obj) < 3:
        return None, len(obj)
    cam = rig.camera.to_dict()
    _, k, d, _, _ = cv2.calibrateCamera(obj, img, (cam["width"], cam["height"]), None, None)
    return cv_camera(k, d, cam), len(obj)


def timed_pair(fn_a, fn_b, repeats: int = REPEATS) -> tuple[float, object, float, object]:
    """Median wall times of two solvers, run alternately so both see the same machine load."""
    times_a, times_b, out_a, out_b = [], [], None, None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out_a = fn_a()
        t1 = time.perf_counter()
        out_b = fn_b()
        t2 = time.perf_counter()
        times_a.append((t1 - t0) * 1e3)
        times_b.append((t2 - t1) * 1e3)
    return statistics.median(times_a), out_a, statistics.median(times_b), out_b


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=6, help="pose/noise seeds per rig (0: skip)")
    parser.add_argument(
        "--crb-draws",
        type=int,
        default=32,
        help="noise draws at the Cramér-Rao bound (0: skip the bound)",
    )
    args = parser.parse_args()
    seeds = max(0, args.seeds)
    kept: dict[str, tuple] = {}
    cv2.setNumThreads(1)
    console = Console(width=170)
    speed = Table(title=f"solve time on the same points (median of {REPEATS}, single thread)")
    for col in (
        "rig",
        "views x dots",
        "dotcal ms",
        "cv2.calibrateCamera ms",
        "ratio dotcal/cv2",
        "reprojection RMS px dotcal (raw) / cv2",
    ):
        speed.add_column(col, justify="right")
    acc = Table(
        title="model error against the renderer's camera, px (plain RMS / max | rotation-compensated)"
    )
    for col in (
        "rig",
        "pipeline",
        "views",
        "RMS",
        "max",
        "rot-comp RMS",
        "rot-comp max",
        "fx",
    ):
        acc.add_column(col, justify="right")
    report = Table(title="the seed paper's figures (dotcal, bias-corrected)")
    for col in (
        "rig",
        "mean phys. error mm",
        "RMS / max mm",
        "radius px (sigma)",
        "radius mm (sigma)",
        "distortion %",
        "RMS px raw / corrected",
    ):
        report.add_column(col, justify="right")

    for name, make in (
        ("wide-angle", sim.wide_angle_rig),
        ("seed replica", sim.seed_rig),
    ):
        rig = make()
        cam = rig.camera.to_dict()
        renders = sim.render_rig(rig)
        dets = [_native.detect(v.image, rig.target) for v in renders]
        views = [detection_to_view(d) for d in dets if d["found"]]
        n_dots = sum(len(v["u"]) for v in views)
        w, h = cam["width"], cam["height"]

        def dotcal_solve(bias: bool = True, views=views, rig=rig, w=w, h=h):
            return _native.calibrate(views, rig.target, w, h, bias_correction=bias)

        obj = [object_points(rig.target, v["row"], v["col"]) for v in views]
        img = [np.stack([v["u"], v["v"]], 1).astype(np.float32) for v in views]

        def cv_solve(obj=obj, img=img, w=w, h=h):
            return cv2.calibrateCamera(obj, img, (w, h), None, None)

        dotcal_ms, r_bias, cv_ms, cv_out = timed_pair(dotcal_solve, cv_solve)
        speed.add_row(
            name,
            f"{len(views)} x {n_dots // max(1, len(views))}",
            f"{dotcal_ms:.2f}",
            f"{cv_ms:.2f}",
            f"{dotcal_ms / cv_ms:.3f}",
            f"{r_bias['rms_px']:.4f} ({r_bias['rms_raw_px']:.4f}) / {cv_out[0]:.4f}",
        )

        rows = []
        r_raw = dotcal_solve(False)
        rows.append(("dotcal detector + dotcal, bias-corrected", len(views), r_bias["camera"]))
        found = [d for d in dets if d["found"]]
        weighted = [v | {"weight": detection_weights(d)} for v, d in zip(views, found, strict=True)]
        rows.append(
            (
                "dotcal detector + dotcal, bias-corrected, per-dot weights",
                len(views),
                _native.calibrate(weighted, rig.target, w, h)["camera"],
            )
        )
        rows.append(
            (
                "dotcal detector + dotcal, no bias correction",
                len(views),
                r_raw["camera"],
            )
        )
        rows.append(
            (
                "dotcal detector + cv2.calibrateCamera",
                len(views),
                cv_camera(cv_out[1], cv_out[2], cam),
            )
        )
        guess = r_raw["camera"]
        k0 = np.array([[guess["fx"], 0, guess["cx"]], [0, guess["fy"], guess["cy"]], [0, 0, 1.0]])
        _, k_g, d_g, _, _ = cv2.calibrateCamera(
            obj,
            img,
            (w, h),
            k0,
            np.array(guess["dist"]),
            flags=cv2.CALIB_USE_INTRINSIC_GUESS,
        )
        rows.append(
            (
                "dotcal detector + cv2.calibrateCamera from dotcal's guess",
                len(views),
                cv_camera(k_g, d_g, cam),
            )
        )
        ocv_cam, ocv_views = opencv_pipeline(rig, renders)
        rows.append(("cv2.findCirclesGrid + cv2.calibrateCamera", ocv_views, ocv_cam))
        floor_c = _native.calibrate(sim.truth_views(rig, "contour"), rig.target, w, h)
        floor_p = _native.calibrate(sim.truth_views(rig, "centre"), rig.target, w, h, bias_correction=False)
        rows.append(
            (
                "floor: ideal contour centres, bias-corrected",
                len(rig.poses),
                floor_c["camera"],
            )
        )
        rows.append(
            (
                "floor: centre projections, no correction",
                len(rig.poses),
                floor_p["camera"],
            )
        )
        expected = model_uncertainty(r_bias["camera"], r_bias["free_parameters"], r_bias["covariance"])
        acc.add_row(
            name,
            "expected (dotcal's covariance, bias-corrected solve)",
            str(len(views)),
            f"{expected['rms']:.4f}",
            f"{expected['max']:.4f}",
            f"{expected['rms_rotation_compensated']:.4f}",
            f"{expected['max_rotation_compensated']:.4f}",
            "-",
        )
        for label, nv, est in rows:
            if est is None:
                acc.add_row(name, label, str(nv), "-", "-", "-", "-", "-")
                continue
            d = model_difference(cam, est)
            fmt = "{:.2e}" if label.startswith("floor") else "{:.4f}"
            acc.add_row(
                name,
                label,
                str(nv),
                fmt.format(d.rms_px),
                fmt.format(d.max_px),
                fmt.format(d.rms_rotation_compensated_px),
                fmt.format(d.max_rotation_compensated_px),
                f"{est['fx']:.3f}",
            )
        phys = r_bias["physical_error_mm"]
        report.add_row(
            name,
            f"{phys['mean']:.5f}",
            f"{phys['rms']:.5f} / {phys['max']:.5f}",
            f"{r_bias['radius_mean_px']:.3f} ({r_bias['radius_std_px']:.4f})",
            f"{r_bias['radius_mean_mm']:.4f} ({r_bias['radius_std_mm']:.5f})",
            f"{r_bias['distortion_pct']:.4f}",
            f"{r_bias['rms_raw_px']:.4f} / {r_bias['rms_px']:.4f}",
        )
        console.print(
            f"[dim]{name}: true fx {cam['fx']}, {len(views)} of {len(renders)} views detected[/dim]"
        )
        kept[name] = (rig, dets, model_difference(cam, r_bias["camera"]))

    console.print(speed)
    console.print(acc)
    console.print(report)
    console.print(
        "Acceptance uses the plain figures (same camera frame); rotation-compensated removes the best "
        "small rotation between the frames first, as mrcal does. 'expected' is the first-order "
        "prediction from the solve's covariance: RMS over the image, and the worst pixel's RMS."
    )
    if args.crb_draws > 0:
        for table in crb_tables(kept, args.crb_draws):
            console.print(table)
        console.print(
            "CRB: F = sum over a dot's pixels of g g^T / sigma^2, g the noise-free render's derivative "
            "for a shift of the dot (principal-point shifts of +-0.05 px; blur and light included, "
            "radius, contrast and blur known, 8-bit rounding ignored: a lower bound for any unbiased "
            "detector). Centre errors are RMS over dots of the 2-D distance, against sqrt(trace(F^-1)). "
            "'noise part': noisy minus noise-free detection of the same dot; 'noise-free': the "
            "detector's error on the noise-free render (its bias). Model error at the bound: the "
            "truth contour centres and ellipses plus N(0, F^-1) per dot, bias-corrected solve; "
            "'predicted' is dotcal.calibration.uncertainty on those solves."
        )
    if seeds > 0:
        console.print(seed_table(seeds, with_crb=args.crb_draws > 0))


SEEDS = (7, 101, 202, 303, 404, 505, 606, 707, 808, 909, 1010, 1111)


def pose_seeds(count: int) -> tuple[int, ...]:
    """The first count pose seeds: SEEDS, then on in steps of 101 (1212, 1313, ...)."""
    extra = tuple(SEEDS[-1] + 101 * k for k in range(1, max(0, count - len(SEEDS)) + 1))
    return (SEEDS + extra)[:count]


def crb_tables(kept: dict[str, tuple], draws: int) -> list[Table]:
    """Centre precision against the Cramér-Rao bound, and the model error at the bound."""
    centres = Table(title="dot centres against the Cramér-Rao bound of the renders (noise 2, blur 0.8), px")
    for col in (
        "rig",
        "dots",
        "CRB sqrt(tr F^-1): RMS (min - max)",
        "dotcal detector RMS",
        "noise part",
        "noise-free (bias)",
        "detector / CRB",
        "noise part / CRB",
    ):
        centres.add_column(col, justify="right")
    models = Table(title=f"model error at the Cramér-Rao bound ({draws} noise draws), px: mean +- sd (worst)")
    for col in (
        "rig",
        "observations",
        "plain RMS",
        "rot-comp RMS",
        "predicted plain RMS",
        "draws with plain RMS <= 0.01",
    ):
        models.add_column(col, justify="right")
    for name, (rig, dets, dotcal_diff) in kept.items():
        bound = crb.rig_crb(rig)
        sd = crb.crb_sd(bound)
        clean = [
            _native.detect(
                sim.render_view(rig.camera, rig.target, pose, noise=0.0, seed=k + 1).image,
                rig.target,
            )
            for k, pose in enumerate(rig.poses)
        ]
        total = crb.rms(crb.detector_errors(rig, dets))
        noise_part = crb.rms(crb.detector_noise_errors(rig, dets, clean))
        centres.add_row(
            name,
            str(len(sd)),
            f"{crb.rms(sd):.4f} ({sd.min():.4f} - {sd.max():.4f})",
            f"{total:.4f}",
            f"{noise_part:.4f}",
            f"{crb.rms(crb.detector_errors(rig, clean)):.4f}",
            f"{total / crb.rms(sd):.2f}",
            f"{noise_part / crb.rms(sd):.2f}",
        )
        for label, weighted in (
            ("truth + CRB noise", False),
            ("truth + CRB noise, weights 1/tr(F^-1)", True),
        ):
            a = crb.model_error_at_crb(rig, bound, draws, weighted=weighted)
            sd_of = [a[:, i].std(ddof=1) if len(a) > 1 else 0.0 for i in range(3)]
            models.add_row(
                name,
                label,
                f"{a[:, 0].mean():.4f} +- {sd_of[0]:.4f} ({a[:, 0].max():.4f})",
                f"{a[:, 1].mean():.4f} +- {sd_of[1]:.4f} ({a[:, 1].max():.4f})",
                f"{a[:, 2].mean():.4f}",
                f"{int((a[:, 0] <= 0.01).sum())} of {len(a)}",
            )
        models.add_row(
            name,
            "dotcal detector (this render)",
            f"{dotcal_diff.rms_px:.4f}",
            f"{dotcal_diff.rms_rotation_compensated_px:.4f}",
            "-",
            "-",
        )
    return [centres, models]


def seed_table(count: int, with_crb: bool = False) -> Table:
    """Model error over pose/noise seeds: mean +- sd (worst), next to the prediction;
    with_crb adds the solve on the truth plus one draw of noise at each seed's Cramér-Rao bound."""
    table = Table(title=f"model error over {count} pose/noise seeds, px: mean +- sd (worst)")
    for col in ("rig", "pipeline", "RMS", "max", "rot-comp RMS", "rot-comp max"):
        table.add_column(col, justify="right")
    for name, make in (
        ("wide-angle", sim.wide_angle_rig),
        ("seed replica", sim.seed_rig),
    ):
        figures: dict[str, list[tuple[float, ...]]] = {}
        ratios: dict[str, list[tuple[float, ...]]] = {}
        for s in pose_seeds(count):
            rig = make(seed=s)
            cam = rig.camera.to_dict()
            w, h = cam["width"], cam["height"]
            render_seed = 1000 * s + 1
            all_dets = [_native.detect(v.image, rig.target) for v in sim.render_rig(rig, seed=render_seed)]
            dets = [d for d in all_dets if d["found"]]
            views = [detection_to_view(d) for d in dets]
            r = _native.calibrate(views, rig.target, w, h)
            e = model_uncertainty(r["camera"], r["free_parameters"], r["covariance"])
            weighted = [v | {"weight": detection_weights(d)} for v, d in zip(views, dets, strict=True)]
            obj = [object_points(rig.target, v["row"], v["col"]) for v in views]
            img = [np.stack([v["u"], v["v"]], 1).astype(np.float32) for v in views]
            _, k, d, _, _ = cv2.calibrateCamera(obj, img, (w, h), None, None)
            cams = {
                "dotcal, bias-corrected": r["camera"],
                "dotcal, bias-corrected, per-dot weights": _native.calibrate(weighted, rig.target, w, h)[
                    "camera"
                ],
                "dotcal, no bias correction": _native.calibrate(
                    views, rig.target, w, h, bias_correction=False
                )["camera"],
                "cv2.calibrateCamera on dotcal's points": cv_camera(k, d, cam),
            }
            if with_crb:
                bound = crb.rig_crb(rig, seeds=[render_seed + j for j in range(len(rig.poses))])
                cams["truth + noise at the Cramér-Rao bound (1 draw)"] = _native.calibrate(
                    crb.crb_views(bound, np.random.default_rng(s)),
                    rig.target,
                    w,
                    h,
                )["camera"]
            for label, est in cams.items():
                m = model_difference(cam, est)
                figures.setdefault(label, []).append(
                    (
                        m.rms_px,
                        m.max_px,
                        m.rms_rotation_compensated_px,
                        m.max_rotation_compensated_px,
                    )
                )
            expected = (
                e["rms"],
                e["max"],
                e["rms_rotation_compensated"],
                e["max_rotation_compensated"],
            )
            figures.setdefault("expected (dotcal's covariance)", []).append(expected)
            # each seed against its own prediction, with and without the bias correction
            for label in ("dotcal, bias-corrected", "dotcal, no bias correction"):
                actual = figures[label][-1]
                ratios.setdefault(f"{label} / expected", []).append(
                    tuple(a / x for a, x in zip(actual, expected, strict=True))
                )
            # the corrected solve's residual RMS against the detector's true error
            truth = crb.rms(crb.detector_errors(rig, all_dets))
            nan = float("nan")
            ratios.setdefault("corrected residual RMS / true detector error RMS (RMS column)", []).append(
                (r["rms_px"] / truth, nan, nan, nan)
            )
        for label, values in figures.items():
            a = np.array(values)
            cells = [
                f"{a[:, i].mean():.4f} +- {a[:, i].std(ddof=1) if len(a) > 1 else 0.0:.4f}"
                f" ({a[:, i].max():.4f})"
                for i in range(4)
            ]
            table.add_row(name, label, *cells)
        for label, values in ratios.items():
            a = np.array(values)
            cells = [
                "-"
                if np.isnan(a[:, i]).all()
                else f"{a[:, i].mean():.2f} +- {a[:, i].std(ddof=1) if len(a) > 1 else 0.0:.2f} "
                f"({a[:, i].min():.2f} - {a[:, i].max():.2f})"
                for i in range(4)
            ]
            table.add_row(name, f"ratio: {label}", *cells)
    return table


if __name__ == "__main__":
    main()
