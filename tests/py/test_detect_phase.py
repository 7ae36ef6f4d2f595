"""Pixel locking: the detector's noise-free centre error must not follow the dots' subpixel phase.

A frontal board is moved by fractions of a pixel along v or along the diagonal u = v and
rendered sharp (blur 0: only the pixel area blurs the edges, the case where the
log-parabola vertex of the subpixel stage is most biased, by up to 0.022 px along an
axis). Its pitch is a whole number of pixels, so every dot sits at the same subpixel
phase and the board-mean error against the renderer's contour centres is the
systematic part that no averaging over frames or dots removes; the dot radius
(pitch / 5) sets how the biases of a dot's opposite edges combine.

Where the bounds come from (board-mean error over 8 phases; "swing" = its peak-to-peak
along each axis the sweep moves, "mean" = its largest |component|, "RMS" = every dot's
2-D error over the phases), measured with the shipped detector and with a scratch build
of it that skips dc_subpixel_unlock (firmware/vision/subpixel_unlock.c):

- 71 boards with whole-pixel pitches of 60 to 101 px (radius 12-20 px) at random
  subpixel offsets, swept along v and the diagonal (31 of them also along u), and 24
  boards of random fractional pitch: with the correction the swing was at most
  0.0023 px, the mean 0.0014 px and the RMS 0.0010 px. Without it (the 31 boards) up to
  0.0089, 0.0048 and 0.0043 px, though at some radii (14.4, 18.4 px) a dot's two edges'
  biases cancel and it is no larger than with the correction.
- The bounds are about 1.5x the corrected worst: swing 0.0035, mean 0.0022, RMS
  0.0015 px.
- The boards tested are ones where the uncorrected detector misses every bound, so the
  test fails if the correction is lost or turned the wrong way (swing / mean / RMS, px):

  | pitch px (radius) | offset u, v px | sweep | uncorrected              | corrected                |
  | 61 (12.2)         | 0.14, 0.95     | v     | 0.0087 / 0.0043 / 0.0044 | 0.0020 / 0.0011 / 0.0010 |
  | 71 (14.2)         | 0.13, 0.40     | diag  | 0.0072 / 0.0042 / 0.0035 | 0.0010 / 0.0007 / 0.0005 |
  | 81 (16.2)         | 0.52, 0.12     | v     | 0.0057 / 0.0031 / 0.0021 | 0.0008 / 0.0004 / 0.0004 |
  | 81 (16.2)         | 0.52, 0.12     | diag  | 0.0065 / 0.0034 / 0.0032 | 0.0012 / 0.0006 / 0.0004 |

  (The board of the earlier version of this test, pitch 80 px at offset 0, 0, is a weak
  case: uncorrected 0.0031 / 0.0016 / 0.0010 px along v, corrected 0.0012 / 0.0006 /
  0.0004 px.)

detect() does not expose the uncorrected vertex, so the direct comparison of the
corrected and the uncorrected vertex on the same edge is in tests/c/vision/test_subpixel.c
(unlock_removes_the_pixel_locking_of_sharp_edges).
"""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path

import numpy as np
import pytest

import sim
from dotcal import _native

TARGET = "dots:8x6:24:d9.6"
CAMERA = sim.Camera(1280, 960, 1000.0, 1000.0, 639.5, 479.5, 0.0, ())
PHASES = np.arange(0.0, 1.0, 0.125)
SWING_PX = 0.0035
MEAN_PX = 0.0022
RMS_PX = 0.0015


def board_errors(
    pitch_px: int, offset_px: tuple[float, float], shift_px: tuple[float, float]
) -> tuple[np.ndarray, np.ndarray]:
    """(detected minus true contour centres, true contour centres), N x 2 px each, of the
    board at the given pitch moved by offset + shift."""
    z_mm = 24.0 * CAMERA.fx / pitch_px
    middle = np.array([84.0, 60.0, 0.0])
    u, v = offset_px[0] + shift_px[0], offset_px[1] + shift_px[1]
    tvec = np.array([u * z_mm / CAMERA.fx, v * z_mm / CAMERA.fy, z_mm]) - middle
    view = sim.render_view(CAMERA, TARGET, sim.Pose(np.zeros(3), tvec), noise=0.0, blur=0.0, light=0.0)
    found = _native.detect(view.image, TARGET)
    assert found["found"]
    truth = {
        (int(r), int(c)): (u, v)
        for r, c, u, v in zip(
            view.truth["row"],
            view.truth["col"],
            view.truth["u_contour"],
            view.truth["v_contour"],
            strict=True,
        )
    }
    assert len(found["dots"]) == 48
    true_uv = np.array([truth[(d["row"], d["col"])] for d in found["dots"]])
    detected = np.array([(d["u"], d["v"]) for d in found["dots"]])
    return detected - true_uv, true_uv


@pytest.mark.parametrize(
    ("pitch_px", "offset_px", "direction"),
    [
        (61, (0.14, 0.95), (0.0, 1.0)),
        (71, (0.13, 0.40), (1.0, 1.0)),
        (81, (0.52, 0.12), (0.0, 1.0)),
        (81, (0.52, 0.12), (1.0, 1.0)),
    ],
)
def test_centre_error_does_not_follow_the_subpixel_phase(
    pitch_px: int, offset_px: tuple[float, float], direction: tuple[float, float]
) -> None:
    sweep = [board_errors(pitch_px, offset_px, (direction[0] * p, direction[1] * p)) for p in PHASES]
    # the sweep is what it claims: the truth moves by the commanded subpixel shift
    start = sweep[0][1].mean(axis=0)
    for p, (_, true_uv) in zip(PHASES, sweep, strict=True):
        moved = true_uv.mean(axis=0) - start
        assert np.abs(moved - np.asarray(direction) * p).max() < 1e-6
    board_means = np.array([errors.mean(axis=0) for errors, _ in sweep])
    # the phase-driven swing of the systematic error, along each axis the sweep moves
    for axis in (0, 1):
        if direction[axis]:
            assert np.ptp(board_means[:, axis]) < SWING_PX, board_means[:, axis]
    assert np.abs(board_means).max() < MEAN_PX
    # and every dot's error, RMS over the dots and phases (2-D)
    all_errors = np.concatenate([errors for errors, _ in sweep])
    assert float(np.sqrt(np.mean(np.sum(all_errors**2, axis=1)))) < RMS_PX


def test_correction_tables_match_their_generator() -> None:
    """subpixel_unlock.c's tables are what tests/bench/gen_subpixel_bias.py derives (within rounding)."""
    root = Path(__file__).resolve().parents[2]
    spec = importlib.util.spec_from_file_location(
        "gen_subpixel_bias", root / "tests/bench/gen_subpixel_bias.py"
    )
    assert spec is not None and spec.loader is not None
    gen = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(gen)
    source = (root / "firmware/vision/subpixel_unlock.c").read_text()
    layout = {
        m[1]: (int(m[2]), int(m[3]), int(m[4]))
        for m in re.finditer(r"\{(bias_\w+), (\d+), (\d+), (\d+)\}", source)
    }
    assert len(layout) == len(gen.TABLES)
    for kind, reach, label, diagonal, shift, sigma_max in gen.TABLES:
        name = f"bias_{label}_{'diag' if diagonal else 'axis'}"
        first, rows = gen.table(kind, diagonal, reach, shift, sigma_max)
        assert layout[name] == (first, shift, len(rows))
        body = re.search(rf"{name}\[\d+\]\[BIAS_T_NODES\] = \{{(.*?)\n\}};", source, re.DOTALL)
        assert body is not None
        stored = np.array(
            [[int(v) for v in row.split(",")] for row in re.findall(r"\{([-\d, ]+)\}", body[1])]
        )
        assert stored.shape == rows.shape
        assert np.abs(stored - np.round(rows * 65536)).max() <= 1
        # the corrections are what the detector should apply: never beyond 0.05 step
        assert np.abs(stored).max() < 0.05 * 65536
