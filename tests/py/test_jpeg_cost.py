"""The virtual camera's JPEG quality (virtual_camera.QUALITY) costs next to
nothing against the lossless PGMs: on four rigs of rendered views, the
rotation-compensated model error against the true camera from the JPEG
frames is within BOUND_PX of the PGMs' on every rig, and the detected dot
centres move by at most SHIFT_PX RMS. Quality 90 fails both (+0.016 px
model error on one rig, 0.0033 px shift), 75 by more; tests/bench/bench_jpeg.py
prints the whole table."""

from __future__ import annotations

import pytest

import virtual_camera as vc
from jpeg_cost import jpeg_costs

BOUND_PX = 0.005  # model error, JPEG minus PGM, on any rig
SHIFT_PX = 0.003  # RMS movement of the dot centres
SEEDS = (3, 4, 5, 6)


def test_the_scenarios_jpeg_quality_keeps_the_pgms_accuracy() -> None:
    costs = jpeg_costs(12, SEEDS, (vc.QUALITY,))
    pgm, jpeg = costs["pgm"], costs[f"q{vc.QUALITY}"]
    for p, j in zip(pgm, jpeg, strict=True):
        assert p.views_used == j.views_used == 12
        assert p.rot_rms_px < 0.03  # the PGMs themselves calibrate to the truth
        assert j.rot_rms_px <= p.rot_rms_px + BOUND_PX
        assert j.dot_shift_px <= SHIFT_PX
    assert max(j.dot_shift_px for j in jpeg) > 0  # it is JPEG that was measured, not the PGMs again
    assert jpeg[0].kib_per_view < pgm[0].kib_per_view / 2 == pytest.approx(600)
