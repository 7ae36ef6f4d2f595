"""`dotcal calibrate --images` with a coded board: the part-views are located and solved.

The images are tests/py/coded_rig.py's 30 renders of one pose seed (16 whole views, 14
close ones that show part of the board); the CLI must use all 30, the partial ones with
every dot the detector reported, and reach the rig's accuracy (test_coded_rig.py's bounds:
the acceptance's 0.01 px RMS and 0.05 px max over the whole image, rotation-compensated;
this seed's own figures are about 3x below them).
"""

from __future__ import annotations

import json

import numpy as np
from click.testing import CliRunner
from PIL import Image

import coded_rig as cr
from dotcal.cli import main

SEED = 3


def test_calibrate_images_uses_the_partial_views(tmp_path) -> None:
    cam = cr.camera()
    paths, dots = [], 0
    for i, view in enumerate(cr.views(SEED)):
        rendered = cr.render(view, cam)
        path = tmp_path / f"view{i:02d}.png"
        Image.fromarray(rendered.image).save(path)
        paths.append(str(path))
        dots += len(cr.detect(view, cam).dots)
    res = CliRunner().invoke(main, ["calibrate", "--images", *paths, "--target", cr.TARGET, "--json"])
    assert res.exit_code == 0, res.output
    printed = json.loads(res.output)
    assert [v["used"] for v in printed["views"]] == [True] * len(paths)
    assert len(printed["dots"]) == dots
    em = cr.error_map(cam, printed["camera"])
    assert em.rms_rot <= 0.01
    assert em.max_rot <= 0.05


def test_detect_reports_a_part_of_a_coded_board_with_its_true_indices(tmp_path) -> None:
    cam = cr.camera()
    close = next(v for v in cr.views(SEED) if v.close)
    rendered = cr.render(close, cam)
    path = tmp_path / "part.png"
    Image.fromarray(rendered.image).save(path)
    res = CliRunner().invoke(main, ["detect", "--target", cr.TARGET, "--json", str(path)])
    assert res.exit_code == 0, res.output
    record = json.loads(res.output)["images"][0]
    assert record["found"] and record["partial"]
    whole = len(rendered.truth["row"])
    assert 20 <= len(record["dots"]) < whole
    truth = rendered.truth
    for d in record["dots"]:
        j = int(np.nanargmin(np.hypot(truth["u_contour"] - d["u"], truth["v_contour"] - d["v"])))
        assert (d["row"], d["col"]) == (int(truth["row"][j]), int(truth["col"][j]))
        assert np.hypot(truth["u_contour"][j] - d["u"], truth["v_contour"][j] - d["v"]) < 0.5
    table = CliRunner().invoke(main, ["detect", "--target", cr.TARGET, str(path)], env={"COLUMNS": "300"})
    assert table.exit_code == 0 and "part of the board" in table.output
