"""`dotcal ui` with a coded board (boards/emulator/scenario-coded.json): the page asks for
each image corner in turn, drawn on the preview; the board run off the image there is
found from the part seen, shown with its outline, and kept as a partial view; with every
corner filled the calibration of the whole image, partial views among its views, PASSes
and is as good as the scenario promises."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from dotcal import _native
from dotcal.camera import model_difference
from dotcal.device.protocol import DetectStatus
from dotcal.live.coverage import IMAGE_CORNER_FRAC
from dotcal.storage import open_store
from emu_util import ROOT, Emulator, scenario_camera
from station_browser import StationServer, browser_page, press_with_keyboard, shot, wait_drawn_on
from test_station_ui import check_drawn_where_reported

CODED_SCENARIO = ROOT / "boards" / "emulator" / "scenario-coded.json"
VIEWS = 28
#: The camera's PARTIAL status needs at least this many dots (common/PROTOCOL.md).
PARTIAL_MIN_DOTS = 20
#: Partial views the scenario's corner poses give at the least (as test_emu_coded_live asks).
PARTIAL_VIEWS = 4


def check_corner_drawn(page: Any) -> None:
    """The corner the hint names is outlined on the preview where that corner's square
    (IMAGE_CORNER_FRAC of the image's shorter side) lies, and the image regions with dots are tinted."""
    page.wait_for_function("() => window.dotcalStation.drawn[0]?.last_targeted?.here")
    drawn = page.evaluate("() => window.dotcalStation.drawn[0].last_targeted.here")  # with its guidance
    corner = drawn["guidance"]["next_image_corner"]["name"]
    width, height = drawn["sensor"]
    side = IMAGE_CORNER_FRAC * min(width, height)
    left = 0.0 if corner.endswith("left") else width - side
    top = 0.0 if corner.startswith("top") else height - side
    sx, sy = drawn["width"] / width, drawn["height"] / height
    box = drawn["target"]
    assert np.allclose(
        [box["x"], box["y"], box["w"], box["h"]], [left * sx, top * sy, side * sx, side * sy], atol=1.0
    )
    assert drawn["tinted"] == int(np.count_nonzero(drawn["guidance"]["grid"])) > 0


def test_station_with_a_coded_board_fills_the_image_corners(tmp_path: Path) -> None:
    scenario = json.loads(CODED_SCENARIO.read_text())
    target = scenario["target"]
    whole = len(_native.target_dots(target))
    db = tmp_path / "station.db"
    with Emulator(tmp_path / "emu", tmp_path / "store", CODED_SCENARIO) as emu:
        server = StationServer(
            ["--port", emu.port, "--target", target, "--views", str(VIEWS), "--db", str(db)]
            + ["--report-dir", str(tmp_path / "reports")]
        )
        try:
            with browser_page() as (page, errors):
                page.goto(server.hooked_url)
                # once the centre has dots, the page asks for a corner, outlined on the preview
                page.wait_for_function(
                    "() => /move the board into the .* corner/"
                    ".test(document.querySelector('#cam0 .hint')?.textContent)"
                )
                shot(page, "10-coded-corner-asked")
                check_corner_drawn(page)
                # a part of the board, found from its codes, drawn with its outline
                (part,) = wait_drawn_on(
                    page,
                    [0],
                    "d.status === arg[0] && d.outline.length === 4 && d.centres.length >= arg[1]"
                    " && d.centres.length < arg[2]",
                    [int(DetectStatus.PARTIAL), PARTIAL_MIN_DOTS, whole],
                )
                check_drawn_where_reported(part)
                shot(page, "11-coded-partial")
                # every image corner gets dots, and the page stops asking for them
                page.wait_for_function(
                    "() => { const s = document.querySelector('#cam0 .image-corners');"
                    " return s && s.textContent && !/ 0(,| ·)/.test(s.textContent); }"
                )
                page.wait_for_function(
                    f"() => document.querySelectorAll('#cam0 ol.thumbs li').length >= {VIEWS - 4}"
                )
                press_with_keyboard(page, "#cam0 button[data-action=calibrate]")
                page.wait_for_selector("#cam0 .results .verdict")
                shot(page, "12-coded-results")
                verdict = page.inner_text("#cam0 .results .verdict")
                assert verdict == "PASS", verdict
                assert page.locator("#cam0 .results .verdict.pass").count() == 1
                # the views solved: whole ones and parts of the board, as many as the page says
                result = page.evaluate("() => window.dotcalStation.state(0).result")
                parts = [n for n in result["view_dots"] if n < whole]
                assert len(parts) >= PARTIAL_VIEWS and min(parts) >= PARTIAL_MIN_DOTS, result["view_dots"]
                assert f"{len(result['view_dots'])} ({len(parts)} partial)" in page.inner_text(
                    "#cam0 .results table"
                )
                assert errors == [], errors
        finally:
            assert server.stop() == 0, server.stderr
    with open_store(db) as log:
        (run,) = log.records(kind="calibrate")
    assert run["result"] == "PASS" and run["views"] == len(result["view_dots"]), run
    camera = {k: run[k] for k in ("width", "height", "fx", "fy", "cx", "cy", "dist")} | {"skew": 0.0}
    diff = model_difference(scenario_camera(scenario), camera)
    # the product's promise for a coded board live, corners included (README "Targets")
    assert diff.rms_rotation_compensated_px <= 0.01, diff.as_dict()
