"""A coded board calibrated live on dotcam-emu (boards/emulator/scenario-coded.json): the
operator's script pushes the board into each image corner, where it runs off the image; the
camera reports those views as partial, the host captures them, solves and flashes.

Where the bounds come from: 0.01 px RMS rotation-compensated over the whole image, corners
included, is the product's promise for a coded board live (README "Targets"); partial views
reaching all four corners is what the scenario is for.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from click.testing import CliRunner

from dotcal import _native
from dotcal.camera import model_difference
from dotcal.cli import main
from dotcal.live.coverage import image_corner_counts
from emu_util import ROOT, Emulator, cli_stdout, scenario_camera

CODED_SCENARIO = ROOT / "boards" / "emulator" / "scenario-coded.json"


def test_live_calibration_with_partial_views_reaches_the_corners(tmp_path: Path) -> None:
    scenario = json.loads(CODED_SCENARIO.read_text())
    target = scenario["target"]
    whole = len(_native.target_dots(target))
    with Emulator(tmp_path / "emu", tmp_path / "store", CODED_SCENARIO) as emu:
        args = ["calibrate", "--port", emu.port, "--target", target, "--views", "28", "--flash", "--yes"]
        res = CliRunner().invoke(main, [*args, "--json", "--cross-validate"])
        assert res.exit_code == 0, res.output
        result = json.loads(cli_stdout(res))
        truth = emu.truth()
    used = [v for v in result["views"] if v["used"]]
    partial = [v for v in used if v["dots"] < whole]
    assert len(partial) >= 4, [v["dots"] for v in used]
    # Every captured frame was a still pose of the script, none twice.
    frames = [int(v["file"].removeprefix("frame ")) for v in result["views"]]
    assert all(truth[f]["still"] for f in frames)
    assert len({truth[f]["view"] for f in frames}) == len(frames)
    # The partial views put dots into every corner of the image.
    cam = scenario["camera"]
    by_view: dict[int, list[dict]] = {}
    for d in result["dots"]:
        by_view.setdefault(d["view"], []).append(d)
    partial_dots = [
        {"u": [d["u"] for d in dots], "v": [d["v"] for d in dots]}
        for i, dots in by_view.items()
        if result["views"][i]["dots"] < whole
    ]
    assert all(n > 0 for n in image_corner_counts(partial_dots, cam["width"], cam["height"]).values())
    diff = model_difference(scenario_camera(scenario), result["camera"])
    assert diff.rms_rotation_compensated_px <= 0.01, diff.as_dict()
    flashed = result["flash"]
    assert flashed["written"] and flashed["verified"]
    # The halves of the live views, solved before the flash: the emulator's lens is opencv5.
    cv = result["cross_validation"]
    assert len(cv["splits"]) == 4 and cv["cause"] != "lens model", cv["verdict"]


@pytest.mark.xfail(
    strict=True,
    raises=AssertionError,
    reason="open: on the live coded run the halves agree 6x better than their uncertainty says "
    "(median ratio 0.155 over the four splits, the full set's measured/reported error 0.36) with the "
    "default 8-frame averaging; with --average 1 the same run gives 0.56 and 0.62",
)
def test_live_coded_cross_validation_ratio_is_honest(tmp_path: Path) -> None:
    """The live coded views' two halves differ by what independent detector noise predicts,
    0.5x to 2x (the product's promise for a lens the model follows, README "Accuracy and
    uncertainty"): the emulator's lens is opencv5 and its noise independent per frame."""
    scenario = json.loads(CODED_SCENARIO.read_text())
    with Emulator(tmp_path / "emu", tmp_path / "store", CODED_SCENARIO) as emu:
        args = ["calibrate", "--port", emu.port, "--target", scenario["target"], "--views", "28"]
        res = CliRunner().invoke(main, [*args, "--json", "--cross-validate"])
        assert res.exit_code == 0, res.output
    cv = json.loads(cli_stdout(res))["cross_validation"]
    assert 0.5 <= cv["ratio"] <= 2.0, cv["splits"]
