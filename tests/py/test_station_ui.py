"""`dotcal ui` in a real browser (Debian's chromium, driven by Playwright) with two
emulated cameras: live previews that follow the board with the dots drawn where the
camera saw them, views captured and deleted, Calibrate and its results page, Accept
and Flash with the page's confirmation, the read-back shown, a write-protected camera
shown as refused while the other flashes, a camera unplugged while the other keeps
working; everything pressed from the keyboard alone, with no console error. Each
state's screenshot goes to build/station-shots/."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import numpy as np

from dotcal.camera import model_difference
from dotcal.storage import open_store
from emu_util import TEST_SCENARIO, Emulator, scenario_camera, second_scenario
from station_browser import StationServer, browser_page, press_with_keyboard, shot, wait_drawn_on, wait_state

TARGET = TEST_SCENARIO["target"]
DOTS = 9 * 7
#: The acceptance asks for the drawn dots within 2 preview pixels of the camera's.
OVERLAY_PX = 2.0
#: The page's "small" and "large" previews: (widest, previews per second x 1000).
SMALL = (160, 1000)
LARGE = (640, 5000)
SENSOR = (TEST_SCENARIO["camera"]["width"], TEST_SCENARIO["camera"]["height"])


def wait_drawn(
    page: Any, camera: int, after_frame: int = -1, moved_from: tuple[float, float] | None = None
) -> dict:
    """A preview of `camera` with the whole board drawn on it, later than `after_frame`
    and, given `moved_from`, with the board's mean moved 2 px from there."""
    (drawn,) = wait_drawn_on(
        page,
        [camera],
        """d.frame_id > arg.after && d.centres.length === arg.n && (!arg.from_ || Math.hypot(
            d.centres.reduce((s, p) => s + p[0], 0) / arg.n - arg.from_[0],
            d.centres.reduce((s, p) => s + p[1], 0) / arg.n - arg.from_[1]) > 2)""",
        {"after": after_frame, "n": DOTS, "from_": list(moved_from) if moved_from else None},
    )
    return drawn


def preview_size(sensor: tuple[int, int], max_width: int) -> tuple[int, int]:
    """PROTOCOL.md 3.7: the smallest scale f with floor(W / f) <= max_width (and the height
    within 1024) makes a floor(W / f) x floor(H / f) preview."""
    w, h = sensor
    f = next(f for f in range(1, w + 1) if w // f <= max_width and h // f <= 1024)
    return w // f, h // f


def moving_previews(page: Any, camera: int) -> tuple[dict[str, Any], dict[str, Any]]:
    """Two previews of one size, the board moved between them, each with its overlay checked.
    (On a loaded machine the panel may make its previews smaller to fit the link meanwhile:
    then the pair is looked for again at the new size.)"""
    first = wait_drawn(page, camera)
    while True:
        check_overlay(first)
        later = wait_drawn(
            page, camera, first["frame_id"], moved_from=tuple(np.mean(first["centres"], axis=0))
        )
        check_overlay(later)
        if (later["width"], later["height"]) == (first["width"], first["height"]):
            return first, later
        first = later


def check_drawn_where_reported(d: dict[str, Any]) -> None:
    """Every dot drawn within OVERLAY_PX of where the camera reported it: PROTOCOL.md 3.7 puts
    sensor (u, v) at preview ((u - (f-1)/2) / f, (v - (f-1)/2) / f), whose pixel centres the
    canvas has at +0.5."""
    f = d["scale"]
    drawn = np.array(d["centres"], dtype=float)
    sensor = np.array(d["sensor_dots"], dtype=float)
    assert drawn.shape == sensor.shape and len(drawn) > 0
    worst = float(np.max(np.linalg.norm(drawn - ((sensor - (f - 1) / 2) / f + 0.5), axis=1)))
    assert worst <= OVERLAY_PX, f"a dot drawn {worst:.2f} preview px from where the camera reported it"


def check_overlay(d: dict[str, Any]) -> None:
    """The whole board's dots drawn where the camera reported them, and on the dark dots of
    the preview's own pixels."""
    w, h = d["width"], d["height"]
    drawn = np.array(d["centres"], dtype=float)
    assert drawn.shape == (DOTS, 2)
    check_drawn_where_reported(d)
    image = np.array(d["pixels"], dtype=float).reshape(h, w)
    gaps = np.linalg.norm(drawn[:, None] - drawn[None], axis=2) + np.eye(len(drawn)) * 1e9
    for (x, y), pitch in zip(drawn - 0.5, gaps.min(axis=1), strict=True):
        r = 0.45 * pitch
        x0, x1 = max(0, int(x - r)), min(w, int(x + r) + 2)
        y0, y1 = max(0, int(y - r)), min(h, int(y + r) + 2)
        patch = image[y0:y1, x0:x1]
        dark = np.clip(np.percentile(patch, 90) - patch, 0, None)
        ys, xs = np.mgrid[y0:y1, x0:x1]
        cx, cy = (dark * xs).sum() / dark.sum(), (dark * ys).sum() / dark.sum()
        off = float(np.hypot(cx - x, cy - y))
        assert off <= OVERLAY_PX, (
            f"a dot drawn at ({x:.1f}, {y:.1f}) but the preview's dot is {off:.2f} px away"
        )


def panel_text(page: Any, camera: int, selector: str) -> str:
    return page.inner_text(f"#cam{camera} {selector}")


def flashed_sequence(page: Any, camera: int) -> int:
    text = panel_text(page, camera, ".flash-state.ok")
    found = re.search(r"sequence (\d+)", text)
    assert found and "read back identical" in text, text
    return int(found.group(1))


def flash_all_from_the_keyboard(page: Any, name: str) -> None:
    press_with_keyboard(page, "#flash-all")
    page.wait_for_selector("#confirm[open]")
    assert "Write the accepted calibrations into 2 camera(s)" in page.inner_text("#confirm-text")
    shot(page, name)
    press_with_keyboard(page, "#confirm-flash")


def test_station_two_cameras_from_preview_to_flash(tmp_path: Path) -> None:
    db = tmp_path / "station.db"
    scenarios = [TEST_SCENARIO, second_scenario()]
    with (
        Emulator(tmp_path / "a", tmp_path / "store_a", scenarios[0]) as a,
        Emulator(tmp_path / "b", tmp_path / "store_b", scenarios[1]) as b,
    ):
        server = StationServer(
            ["--port", a.port, "--port", b.port, "--target", TARGET, "--views", "12", "--db", str(db)]
            + ["--accept", "rms<0.05", "--report-dir", str(tmp_path / "reports"), "--operator", "ana"]
        )
        try:
            with browser_page() as (page, errors):
                page.goto(server.hooked_url)
                # the previews follow the board, with the dots on them
                for cam in (0, 1):
                    first, later = moving_previews(page, cam)
                    change = np.abs(np.subtract(later["pixels"], first["pixels"], dtype=float)).mean()
                    assert change > 1.0, f"camera {cam}: the preview did not change as the board moved"
                shot(page, "01-live")
                # the operator picks a smaller preview; the camera sends that size. A preview
                # drawn under the operator's choice (the panel's own halving to fit the link
                # keeps the large preset's 5/s, so it cannot pass for 1/s) and no wider than
                # it asks for: its size is the one PROTOCOL.md gives for the sensor.
                page.select_option("#cam1-preview", label="small (160 px, 1/s)")
                (small,) = wait_drawn_on(
                    page,
                    [1],
                    "d.settings?.max_width === arg[0] && d.settings?.max_rate_mfps === arg[1]"
                    " && d.width <= arg[0]",
                    list(SMALL),
                )
                assert (small["width"], small["height"]) == preview_size(SENSOR, SMALL[0]) == (160, 120)
                said = small["settings"]  # the size the camera said it sends for the request
                assert (said["width"], said["height"]) == (160, 120)
                check_overlay(small)
                # back to the large one: the camera is asked for it and answers with its size
                # (whether a preview that large then crosses the link whole depends on the
                # machine's load: the panel may halve it again, which only ever narrows it)
                page.select_option("#cam1-preview", label="large (640 px, 5/s)")
                large = wait_state(
                    page,
                    1,
                    "s.preview?.max_width === arg[0] && s.preview?.max_rate_mfps === arg[1]",
                    list(LARGE),
                )["preview"]
                assert (large["width"], large["height"]) == preview_size(SENSOR, LARGE[0]) == (400, 300)

                # views are captured, with thumbnails; one is deleted from the keyboard
                page.wait_for_function(
                    "() => [0, 1].every(c => [...document.querySelectorAll(`#cam${c} ol.thumbs img`)]"
                    ".filter(i => i.complete && i.naturalWidth > 0).length >= 10)"
                )
                doomed = page.get_attribute("#cam0 ol.thumbs button", "data-view")
                press_with_keyboard(page, f'#cam0 ol.thumbs button[data-view="{doomed}"]')
                page.wait_for_function(
                    "v => !document.querySelector(`#cam0 button[data-view='${v}']`)", arg=doomed
                )
                # the focus stays in the strip, on the view that took its place
                assert page.evaluate("() => document.activeElement.closest('#cam0 ol.thumbs') !== null")
                shot(page, "02-views")

                # Calibrate solves off the request path: the results page, with the report's figures
                press_with_keyboard(page, "#calibrate-all")
                page.wait_for_selector("#cam0 .results .spinner, #cam0 .results .verdict")
                page.wait_for_function(
                    "() => [0, 1].every(c => document.querySelector(`#cam${c} .results .verdict.pass`))"
                )
                page.wait_for_function(
                    "() => [0, 1].every(c => {"
                    " const imgs = [...document.querySelectorAll(`#cam${c} .figures img`)];"
                    " return imgs.length >= 4 && imgs.every(i => i.complete && i.naturalWidth > 0); })"
                )
                for cam in (0, 1):
                    assert "rms<0.05" in panel_text(page, cam, ".results table")
                    assert page.locator(f"#cam{cam} .results .figures img[alt='uncertainty']").count() == 1
                shot(page, "03-results")
                # from now on the live dots carry their residual under the new calibration,
                # which the renderer's camera keeps small
                for cam, d in enumerate(wait_drawn_on(page, [0, 1], "d.residuals?.length === arg", DOTS)):
                    assert float(np.median(d["residuals"])) < 0.1, (cam, d["residuals"])

                # Accept each, Flash both after the page's confirmation; the read-back is shown
                for cam in (0, 1):
                    press_with_keyboard(page, f"#cam{cam} button[data-action=accept]")
                page.wait_for_function("() => !document.querySelector('#flash-all').disabled")
                flash_all_from_the_keyboard(page, "04-confirm")
                page.wait_for_function(
                    "() => [0, 1].every(c => document.querySelector(`#cam${c} .flash-state.ok`))"
                )
                first_sequences = [flashed_sequence(page, cam) for cam in (0, 1)]
                shot(page, "05-flashed")

                # the camera holds what was flashed: its verify reads it back and passes
                press_with_keyboard(page, "#cam0 button[data-action=verify]")
                page.wait_for_function(
                    "() => /verify of stored/.test(document.querySelector('#cam0 .verify').textContent)"
                )
                verify = panel_text(page, 0, ".verify")
                assert f"sequence {first_sequences[0]}: PASS" in verify, verify

                # a write-protected camera is shown as refused; the other flashes all the same
                b.set_write_protect(True)
                flash_all_from_the_keyboard(page, "06-confirm-again")
                page.wait_for_selector("#cam1 .flash-state.failed")
                page.wait_for_function(
                    f"() => /sequence {first_sequences[0] + 1}/.test("
                    "document.querySelector('#cam0 .flash-state.ok')?.textContent ?? '')"
                )
                refusal = panel_text(page, 1, ".flash-state.failed")
                assert "did not take" in refusal and "WRITE_PROTECTED" in refusal, refusal
                assert panel_text(page, 1, ".status") == "flash failed"
                shot(page, "07-write-protected")

                # a camera unplugged mid-preview: its panel says so, the other keeps going
                a.kill()
                page.wait_for_function(
                    "() => document.querySelector('#cam0 .status').textContent === 'disconnected'"
                )
                seen = wait_drawn(page, 1)["frame_id"]
                for _ in range(3):
                    seen = wait_drawn(page, 1, seen)["frame_id"]
                assert "disconnected" in page.inner_text("#cam0 .banner")
                shot(page, "08-unplugged")
                # the station log: both calibrations, the verify, and the three flashes that took
                press_with_keyboard(page, "#history-refresh")
                page.wait_for_function("() => document.querySelectorAll('#history tbody tr').length >= 6")
                rows = [r.split("\t") for r in page.inner_text("#history tbody").splitlines()]
                assert sorted((r[1], r[2]) for r in rows) == [
                    ("calibrate", "EMU-TEST-42"),
                    ("calibrate", "EMU-TEST-43"),
                    ("flash", "EMU-TEST-42"),
                    ("flash", "EMU-TEST-42"),
                    ("flash", "EMU-TEST-43"),
                    ("verify", "EMU-TEST-42"),
                ], rows
                assert errors == [], errors
        finally:
            assert server.stop() == 0, server.stderr

    with open_store(db) as log:
        calibrations = log.records(kind="calibrate")
        assert sorted(r["serial"] for r in calibrations) == ["EMU-TEST-42", "EMU-TEST-43"]
        assert all(r["result"] == "PASS" and r["operator"] == "ana" for r in calibrations)
        assert [f["sequence"] for f in log.flashes("EMU-TEST-42")] == [
            first_sequences[0],
            first_sequences[0] + 1,
        ]
        assert [f["sequence"] for f in log.flashes("EMU-TEST-43")] == [first_sequences[1]]
    for r, sc in zip(sorted(calibrations, key=lambda r: r["serial"]), scenarios, strict=True):
        camera = {k: r[k] for k in ("width", "height", "fx", "fy", "cx", "cy", "dist")} | {"skew": 0.0}
        assert model_difference(scenario_camera(sc), camera).rms_px < 0.1, r["serial"]
