"""Pixel locking: the detector's noise-free centre error must not follow the dots' subpixel phase.

A frontal board (r = 16 px dots) is moved by fractions of a pixel along v, and along the
diagonal u = v, and rendered sharp (blur 0: only the pixel area blurs the edges, the case
where the log-parabola vertex of the subpixel stage is most biased, by up to 0.022 px
along an axis). The board-mean error of the detected centres against the renderer's
contour centres is the systematic part that no averaging over frames removes: before the
pixel-locking correction of firmware/vision/subpixel_unlock.c (dc_subpixel_unlock) it swung by
+-0.0020 px along v and +-0.0015 px along the diagonal with the phase; with it, 0.0007
and 0.0004 px.
"""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path

import numpy as np
import pytest
from dotcal import _native, sim

TARGET = "dots:8x6:24:d9.6"
CAMERA = sim.Camera(1280, 960, 1000.0, 1000.0, 639.5, 479.5, 0.0, ())
Z_MM = 300.0
PHASES = np.arange(0.0, 1.0, 0.125)


def board_errors(shift_u_px: float, shift_v_px: float) -> np.ndarray:
    """Detected minus true contour centres (N x 2, px) of the board moved by the given shift."""
    middle = np.array([84.0, 60.0, 0.0])
    tvec = (
        np.array([shift_u_px * Z_MM / 1000.0, shift_v_px * Z_MM / 1000.0, Z_MM])
        - middle
    )
    view = sim.render_view(
        CAMERA, TARGET, sim.Pose(np.zeros(3), tvec), noise=0.0, blur=0.0, light=0.0
    )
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
    errors = [
        (
            d["u"] - truth[(d["row"], d["col"])][0],
            d["v"] - truth[(d["row"], d["col"])][1],
        )
        for d in found["dots"]
    ]
    assert len(errors) == 48
    return np.array(errors)


@pytest.mark.parametrize(
    ("direction", "mean_bound", "rms_bound"),
    [
        ((0.0, 1.0), 0.0011, 0.0008),  # before the correction: 0.0020 and 0.0013 px
        ((1.0, 1.0), 0.0009, 0.0008),  # before: 0.0015 and 0.0014 px
    ],
)
def test_centre_error_does_not_follow_the_subpixel_phase(
    direction: tuple[float, float], mean_bound: float, rms_bound: float
) -> None:
    per_phase = [board_errors(direction[0] * p, direction[1] * p) for p in PHASES]
    board_means = np.array([e.mean(axis=0) for e in per_phase])
    # the systematic error the phase drives: the board-mean error, worst over the phases
    assert np.abs(board_means).max() < mean_bound
    # and every dot's error, RMS over the dots and phases (2-D)
    all_errors = np.concatenate(per_phase)
    assert float(np.sqrt(np.mean(np.sum(all_errors**2, axis=1)))) < rms_bound
    # the sweep does move the edges across the pixels: the shift is seen
    assert np.ptp(board_means[:, 1]) > 0.0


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
        body = re.search(
            rf"{name}\[\d+\]\[BIAS_T_NODES\] = \{{(.*?)\n\}};", source, re.DOTALL
        )
        assert body is not None
        stored = np.array(
            [
                [int(v) for v in row.split(",")]
                for row in re.findall(r"\{([-\d, ]+)\}", body[1])
            ]
        )
        assert stored.shape == rows.shape
        assert np.abs(stored - np.round(rows * 65536)).max() <= 1
        # the corrections are what the detector should apply: never beyond 0.05 step
        assert np.abs(stored).max() < 0.05 * 65536
