"""The model-difference metric the accuracy figures use."""

from __future__ import annotations

import numpy as np
import pytest

from dotcal.camera import as_camera, model_difference

NARROW = {
    "width": 2592,
    "height": 1944,
    "fx": 5246.0,
    "fy": 5200.0,
    "cx": 1296.0,
    "cy": 972.0,
    "dist": [-0.01],
}
WIDE = {
    "width": 1280,
    "height": 960,
    "fx": 640.0,
    "fy": 642.0,
    "cx": 645.3,
    "cy": 478.6,
    "dist": [-0.3, 0.095],
}


@pytest.mark.parametrize("cam", [NARROW, WIDE])
def test_unproject_inverts_project(cam) -> None:
    px = np.array([[0.0, 0.0], [cam["width"] - 1.0, cam["height"] - 1.0], [100.5, 700.25]])
    xy = as_camera(cam).unproject(px)[0]
    back = as_camera(cam).project(np.concatenate([xy, np.ones((3, 1))], axis=1))
    assert np.abs(back - px).max() < 1e-9
    assert np.abs(as_camera(cam).distort(xy)[:, 0] * cam["fx"] + cam["cx"] - px[:, 0]).max() < 1e-9


def test_identical_models_differ_by_nothing() -> None:
    d = model_difference(WIDE, dict(WIDE))
    assert d.max_px < 1e-9 and d.max_rotation_compensated_px < 1e-9


def test_principal_point_shift_counts_plainly_but_is_a_rotation_for_a_narrow_lens() -> None:
    shifted = dict(NARROW, cx=NARROW["cx"] + 1.0)
    d = model_difference(NARROW, shifted)
    assert d.rms_px == pytest.approx(1.0, rel=0.01)
    assert d.rms_rotation_compensated_px < 0.05
    assert d.rotation_deg == pytest.approx(np.degrees(1.0 / NARROW["fx"]), rel=0.05)


def test_focal_length_change_is_not_a_rotation() -> None:
    d = model_difference(WIDE, dict(WIDE, fx=WIDE["fx"] * 1.001, fy=WIDE["fy"] * 1.001))
    # 0.1 % of the distance from the centre: ~0.8 px at the corners
    assert 0.5 < d.max_px < 1.5
    assert d.max_rotation_compensated_px > 0.3
