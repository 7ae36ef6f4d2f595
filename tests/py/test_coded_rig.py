"""Acceptance 1, the coded board on renders: tests/py/coded_rig.py's wide-angle rig
(1280x960, k1 -0.30, tilts to 50 degrees, 30 views of dots:24x16:20:d9:coded, 14 of them
close and partial, aimed at the image corners), rendered and detected by dotcal's detector.

What it asserts, on three pose seeds:
- every view is located, with no dot at a wrong (row, col) and none off the truth;
- at least 10 views are partial, and their located dots reach every corner of the image
  (within 10 % of its width and height);
- the camera from all 30 views is within 0.01 px RMS and 0.05 px max of the renderer's,
  rotation-compensated, over the whole image (every 16 px and the last row and column,
  corners included): the acceptance's own figures.

Where the margins come from: `python tests/bench/bench_coded.py --seeds 30` (the seeds
here are among them). Over pose seeds 1-30 every view was located with no wrong index and
14-15 views were partial, reaching every corner; from all views the rot-comp error was at
most 0.0030 px RMS (seed 23) and 0.018 px max (seed 11), so the acceptance's bounds hold
with a 3x margin on the seeds worst on each figure, not on a lucky draw. (The same views
less the partial ones: at most 0.0050 px RMS and 0.038 px max; bench-coded prints both in
one table.)

The partial views against the whole views alone, at the image corners: not per seed, pooled.
Per seed the partial views do not always lower the corners' error: on seed 3 they raise it
from 0.0008-0.0064 px to 0.0075-0.0115. That is the whole views being lucky, not the partial
views doing harm: the whole-only solve reports 0.023-0.033 px of expected error at the corners
there (where it extrapolates) and lands 5-30x inside it; and the partial views' 0.01 px comes
from their detector errors not being independent noise (close, oblique, big dots): the
same views at the renderer's true contour centres plus independent noise of the same RMS put
the corners at 0.0010-0.0020 px. So the claim is pooled over seeds, on seeds none of the
bounds here came from (1-30 set those): over pose seeds 31-38 the corners' pooled RMS was
0.0053 px with the partial views against 0.0133 without (0.40x), though whole-only won on 2
of the 8 (34, 37); every pool of 6 of those 8 seeds gave 0.26-0.80x. The test pools six more
unseen seeds, HELD_OUT, and asserts that the partial views lower the corners' pooled error
(measured when written: 0.0063 px with them against 0.0317 without, 0.20x; whole-only won on
2 of the 6, seeds 39 and 42).
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

import coded_rig as cr

SEEDS = (3, 11, 23)
#: Pose seeds neither the bounds above (1-30) nor the pooled comparison's margin (31-38) came from.
HELD_OUT = (39, 40, 41, 42, 43, 44)
MAX_ROT_RMS_PX = 0.01
MAX_ROT_MAX_PX = 0.05
MIN_PARTIAL = 10


@functools.cache
def rig(seed: int) -> tuple[list[cr.Detected], cr.ErrorMap, cr.ErrorMap]:
    cam = cr.camera()
    dets = [cr.detect(v, cam) for v in cr.views(seed)]
    with_partial = cr.error_map(cam, cr.solve(dets, cam)["camera"])
    without = cr.error_map(cam, cr.solve(cr.without_partial(dets), cam)["camera"])
    return dets, with_partial, without


@pytest.mark.parametrize("seed", SEEDS)
def test_every_view_located_with_true_indices(seed: int) -> None:
    dets, _, _ = rig(seed)
    assert len(dets) == cr.WHOLE_VIEWS + cr.CLOSE_VIEWS == 30
    assert [d.status for d in dets if d.status not in ("found", "partial")] == []
    assert sum(d.wrong for d in dets) == 0
    assert sum(d.unmatched for d in dets) == 0


@pytest.mark.parametrize("seed", SEEDS)
def test_partial_views_reach_every_corner(seed: int) -> None:
    dets, _, _ = rig(seed)
    partial = [d for d in dets if d.status == "partial"]
    assert len(partial) >= MIN_PARTIAL
    assert cr.dots_near_corners(partial, cr.camera()) == (True, True, True, True)


@pytest.mark.parametrize("seed", SEEDS)
def test_model_error_over_the_whole_image(seed: int) -> None:
    _, em, _ = rig(seed)
    assert em.rms_rot <= MAX_ROT_RMS_PX
    assert em.max_rot <= MAX_ROT_MAX_PX
    assert max(em.corners_rot) <= MAX_ROT_MAX_PX


def test_partial_views_lower_the_corners_error_pooled_over_unseen_seeds() -> None:
    with_partial, without = [], []
    for seed in HELD_OUT:
        _, em, em_without = rig(seed)
        with_partial += em.corners_rot
        without += em_without.corners_rot
    pooled = float(np.sqrt(np.mean(np.square(with_partial)))), float(np.sqrt(np.mean(np.square(without))))
    assert pooled[0] < pooled[1], (pooled, with_partial, without)
