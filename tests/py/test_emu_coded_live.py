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

import numpy as np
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


#: The parameter error of an honest covariance, whitened, is chi-square with one degree of
#: freedom a free parameter (9 for opencv5 with skew fixed); its 0.1 % and 99.9 % points.
CHI2_9_LOW, CHI2_9_HIGH = 1.152, 27.877


def test_live_coded_uncertainty_is_honest(tmp_path: Path) -> None:
    """The live coded views' (8-frame averaged) covariance is neither far too cautious nor
    optimistic against the emulator's true camera: the full set's error in its free parameters,
    whitened by the independent-noise covariance it reports, is chi-square with 9 degrees of
    freedom (the emulator's lens is opencv5 and its noise fresh per frame); and the halves of the
    four splits differ by no more than 2x what that noise predicts (README "Accuracy and
    uncertainty").

    One run's cross-validation ratio is not held to 0.5x from below: it is the image RMS of a
    difference that one or two directions of the model carry, so one noise draw spreads it
    widely. On this scenario's 12 live poses with independent noise of the live sigma, a third
    of 46 draws gave a median ratio below 0.5 (lowest 0.23, highest 1.66); the scenario's own
    run gives 0.155 with a whitened error of 6.1, an ordinary draw of chi-square (9). Live runs
    of seeds 7, 11 and 23, with 8 frames and with 1, gave 4.4 to 7.9."""
    scenario = json.loads(CODED_SCENARIO.read_text())
    with Emulator(tmp_path / "emu", tmp_path / "store", CODED_SCENARIO) as emu:
        args = ["calibrate", "--port", emu.port, "--target", scenario["target"], "--views", "28"]
        res = CliRunner().invoke(main, [*args, "--json", "--cross-validate"])
        assert res.exit_code == 0, res.output
    result = json.loads(cli_stdout(res))
    assert all(v["frames_averaged"] == 8 for v in result["views"])
    free = result["covariance"]["free_parameters"]
    assert free == ["fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3"]
    # The opencv5 coefficients are stored k1 k2 p1 p2 k3, the free parameters' order.
    true_cam, cam = scenario["camera"], result["camera"]
    error = np.array([cam[k] - true_cam[k] for k in ("fx", "fy", "cx", "cy")])
    error = np.concatenate([error, np.subtract(cam["dist"], true_cam["dist"])])
    cov = np.array(result["covariance"]["independent"])
    chi2 = float(error @ np.linalg.solve(cov, error))
    assert CHI2_9_LOW <= chi2 <= CHI2_9_HIGH, (chi2, (error / np.sqrt(np.diag(cov))).round(2).tolist())
    cv = result["cross_validation"]
    assert cv["ratio"] <= 2.0, cv["splits"]
