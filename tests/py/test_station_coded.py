"""`dotcal ui` with a coded board (boards/emulator/scenario-coded.json): the page asks for
each image corner in turn, drawn on the preview; the board run off the image there is
found from the part seen, shown with its outline, and kept as a partial view; with every
corner filled the calibration of the whole image is as good as the scenario promises."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from dotcal import _native
from dotcal.camera import model_difference
from dotcal.device.protocol import DetectStatus
from dotcal.live.capture import CORNER_FRAC
from dotcal.storage import open_store
from emu_util import ROOT, Emulator, scenario_camera
from station_browser import StationServer, browser_page, press_with_keyboard, shot
from test_station_ui import check_drawn_where_reported, snapshot

CODED_SCENARIO = ROOT / "boards" / "emulator" / "scenario-coded.json"
VIEWS = 28


def check_corner_drawn(page: Any) -> None:
    """The corner the hint names is outlined on the preview where that corner's square
    (CORNER_FRAC of the image's shorter side) lies, and the image regions with dots are tinted."""
    page.wait_for_function("() => window.dotcalStation.drawn[0]?.last_targeted?.here")
    drawn = page.evaluate("() => window.dotcalStation.drawn[0].last_targeted.here")  # with its guidance
    corner = drawn["guidance"]["next_corner"]
    width, height = drawn["sensor"]
    side = CORNER_FRAC * min(width, height)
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
                page.goto(server.url)
                # once the centre has dots, the page asks for a corner, outlined on the preview
                page.wait_for_function(
                    "() => /move the board into the .* corner/"
                    ".test(document.querySelector('#cam0 .hint')?.textContent)"
                )
                shot(page, "10-coded-corner-asked")
                check_corner_drawn(page)
                # a part of the board, found from its codes, drawn with its outline
                page.wait_for_function(
                    "([partial, whole]) => { const d = window.dotcalStation.drawn[0];"
                    " return d && d.status === partial && d.outline.length === 4"
                    " && d.centres.length >= 20 && d.centres.length < whole; }",
                    arg=[int(DetectStatus.PARTIAL), whole],
                )
                check_drawn_where_reported(snapshot(page, 0))
                shot(page, "11-coded-partial")
                # every image corner gets dots, and the page stops asking for them
                page.wait_for_function(
                    "() => { const s = document.querySelector('#cam0 .corners');"
                    " return s && s.textContent && !/ 0(,| ·)/.test(s.textContent); }"
                )
                page.wait_for_function(
                    f"() => document.querySelectorAll('#cam0 ol.thumbs li').length >= {VIEWS - 4}"
                )
                press_with_keyboard(page, "#cam0 button[data-action=calibrate]")
                page.wait_for_selector("#cam0 .results .verdict")
                shot(page, "12-coded-results")
                assert errors == [], errors
        finally:
            assert server.stop() == 0, server.stderr
    with open_store(db) as log:
        (run,) = log.records(kind="calibrate")
    camera = {k: run[k] for k in ("width", "height", "fx", "fy", "cx", "cy", "dist")} | {"skew": 0.0}
    diff = model_difference(scenario_camera(scenario), camera)
    # the product's promise for a coded board live, corners included (README "Targets")
    assert diff.rms_rotation_compensated_px <= 0.01, diff.as_dict()
