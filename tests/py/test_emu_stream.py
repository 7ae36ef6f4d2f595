"""End to end against dotcam-emu over its pty: identity, DOTS against the
renderer's truth, trigger mode, and the link troubles the camera must ride
through while it keeps detecting."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from dotcal.cli import main
from dotcal.device.link import LinkError, NakError, Session
from dotcal.device.protocol import DetectStatus, NakCode
from emu_util import EVENT_TIMEOUT_S, TEST_SCENARIO, Emulator, wait_for

TARGET = TEST_SCENARIO["target"]


@pytest.fixture
def emu(tmp_path: Path):
    with Emulator(tmp_path / "emu", tmp_path / "store") as e:
        yield e


def test_first_line_and_link(emu: Emulator) -> None:
    assert emu.first_line.startswith("serial port: /dev/pts/")
    assert os.path.realpath(emu.port) == emu.pts


def test_info_fields(emu: Emulator) -> None:
    with Session(emu.port) as s:
        info = s.hello()
    cam = TEST_SCENARIO["camera"]
    assert info["serial"] == TEST_SCENARIO["serial"]
    assert info["board"] == TEST_SCENARIO["board"]
    assert info["sensor"] == cam["sensor"]
    assert (info["width"], info["height"]) == (cam["width"], cam["height"])
    assert info["protocol_version"] == 1
    assert info["calib_present"] is False and info["calib_crc"] == 0
    assert info["max_rate_mfps"] == cam["fps"] * 1000


def test_dots_match_renderer_truth(emu: Emulator) -> None:
    with Session(emu.port) as s:
        s.set_target(TARGET)
        rate = s.start_stream()
        assert rate == TEST_SCENARIO["camera"]["fps"] * 1000
        frames = [s.next_dots(timeout=5.0) for _ in range(14)]
        s.stop_stream()
    truth = emu.truth()
    ids = [f.fields["frame_id"] for f in frames]
    assert ids == sorted(ids) and len(set(ids)) == len(ids)
    errors: list[float] = []
    found = 0
    for f in frames:
        d = f.fields
        assert (d["width"], d["height"]) == (800, 600)
        t = truth[d["frame_id"]]
        if not t["still"]:
            continue  # a moving board may be cut by the image border
        assert d["status"] == DetectStatus.FOUND, (
            f"still frame {d['frame_id']} not found: reason {d['reason']}"
        )
        found += 1
        by_pos = {(r[0], r[1]): r for r in t["dots"]}
        assert len(d["dots"]) == 63
        for dot in d["dots"]:
            r = by_pos[(dot["row"], dot["col"])]
            assert r[8] == 1  # visible
            errors.append(float(np.hypot(dot["u"] - r[2], dot["v"] - r[3])))
    assert found >= 6
    errors_a = np.array(errors)
    print(
        f"\nDOTS vs renderer truth, {len(errors_a)} dots on {found} still frames: "
        f"median {np.median(errors_a):.4f} px, RMS {np.sqrt(np.mean(errors_a**2)):.4f},"
        f" max {errors_a.max():.4f}"
    )
    # The detector's centres against the renderer's contour ellipses.
    assert np.median(errors_a) < 0.05, np.median(errors_a)
    assert errors_a.max() < 0.3, errors_a.max()


def test_trigger_mode_one_frame_per_edge(emu: Emulator) -> None:
    with Session(emu.port) as s:
        s.set_target(TARGET)
        s.start_stream("trigger")
        # Requests the camera has answered are passes of its loop it has made:
        # without an edge none of them captured a frame.
        for _ in range(5):
            s.hello()
        assert s.stats()["frames"] == 0 and not s.dots
        ids = []
        for _ in range(3):
            # The next edge only after this one's frame: signals that arrive
            # together would be one edge.
            emu.trigger()
            ids.append(s.next_dots(timeout=EVENT_TIMEOUT_S).fields["frame_id"])
        stats = s.stats()
        # the STATS answer comes after every DOTS frame sent before it
        assert stats["frames"] == 3 and stats["dropped"] == 0
        assert not s.dots and len(set(ids)) == 3
        assert emu.frames_rendered() == 3


def test_commands_in_the_wrong_state(emu: Emulator) -> None:
    with Session(emu.port) as s:
        with pytest.raises(NakError) as e:
            s.start_stream()
        assert e.value.code == NakCode.NO_TARGET
        with pytest.raises(NakError) as e:
            s.read_calib()
        assert e.value.code == NakCode.NO_CALIB
        s.set_target(TARGET)
        s.start_stream()
        with pytest.raises(NakError) as e:
            s.capture()
        assert e.value.code == NakCode.BAD_STATE
        s.start_stream("single")
        s.capture()
        d = s.next_dots(timeout=3.0)
        assert d.fields["frame_id"] >= 1


def test_garbage_bytes_do_not_stop_detection(emu: Emulator) -> None:
    rng = np.random.default_rng(5)
    with Session(emu.port) as s:
        s.set_target(TARGET)
        s.start_stream()
        before = s.stats()
        for _ in range(20):
            s.send_raw(rng.integers(0, 256, 300, dtype=np.uint8).tobytes())
            s.send_raw(b"\x00\x05\x01\x02\x03\x00")  # a short chunk between delimiters
        info = s.hello()  # still answers, after judging all the noise before it
        assert info["serial"] == TEST_SCENARIO["serial"]
        s.dots.clear()
        # frames detected after the noise
        after_noise = [s.next_dots(timeout=EVENT_TIMEOUT_S) for _ in range(6)]
        after = s.stats()
    bad = sum(v for k, v in after["link"].items() if k != "frames")
    assert bad >= 20
    assert len({m.fields["frame_id"] for m in after_noise}) == 6
    assert after["frames"] >= before["frames"] + 6
    assert after["link"]["frames"] > before["link"]["frames"]


def test_host_disconnects_and_reconnects(emu: Emulator) -> None:
    s = Session(emu.port)
    s.set_target(TARGET)
    s.start_stream()
    s.next_dots(timeout=EVENT_TIMEOUT_S)
    frames_before = s.stats()["frames"]
    s.close()  # gone mid-stream, without STOP_STREAM
    # it keeps capturing while nobody listens (its truth file says so)
    assert wait_for(lambda: emu.frames_rendered() >= frames_before + 5, timeout=EVENT_TIMEOUT_S), (
        emu.frames_rendered()
    )
    with Session(emu.port) as s2:
        d = s2.next_dots(timeout=EVENT_TIMEOUT_S)  # the stream never stopped
        stats = s2.stats()
    assert stats["frames"] >= frames_before + 5  # ... and detecting
    assert d.fields["frame_id"] > frames_before


def test_host_that_never_reads(tmp_path: Path) -> None:
    # Many dots per frame and a high rate, so the pty's buffer fills quickly.
    scenario = json.loads(json.dumps(TEST_SCENARIO))
    scenario["camera"].update({"width": 640, "height": 480, "fx": 560.0, "fy": 560.0, "cx": 320, "cy": 240})
    scenario["camera"]["fps"] = 60
    scenario["target"] = "dots:20x14:10:d4"
    with (
        Emulator(tmp_path / "emu", tmp_path / "store", scenario) as emu,
        Session(emu.port) as s,
    ):
        s.set_target(scenario["target"])
        s.start_stream()
        # Reading nothing at all while the camera captures 40 frames of about
        # 9 kB each: far more than the pty and the camera's outbox hold.
        assert wait_for(lambda: emu.frames_rendered() >= 40, timeout=EVENT_TIMEOUT_S)
        first = s.stats()
        # the camera keeps capturing, and detecting, after the stall
        rendered = emu.frames_rendered()
        assert wait_for(lambda: emu.frames_rendered() >= rendered + 5, timeout=EVENT_TIMEOUT_S)
        second = s.stats()
    assert first["dropped"] > 0
    assert first["frames"] >= 40
    assert second["frames"] >= first["frames"] + 5


CAP_FPS = 5


def test_cli_info_json(emu: Emulator) -> None:
    with Session(emu.port) as s:
        s.set_target(TARGET)
        # a cap well below what this camera renders (about 30 fps), so that a
        # camera ignoring it would show
        assert s.start_stream(max_rate_mfps=CAP_FPS * 1000) == CAP_FPS * 1000
        for _ in range(8):
            s.next_dots(timeout=EVENT_TIMEOUT_S)
        s.stop_stream()
    result = CliRunner().invoke(main, ["info", "--port", emu.port, "--json"])
    assert result.exit_code == 0, result.output
    r = json.loads(result.output)
    assert r["serial"] == TEST_SCENARIO["serial"]
    assert (r["width"], r["height"]) == (800, 600)
    assert r["calibration"]["present"] is False
    assert r["stats"]["frames"] >= 8
    # The rate is measured over the last frames, so a late first frame reads
    # a little above the cap: a generous margin, never a window.
    assert 0.0 < r["stats"]["fps"] <= 2 * CAP_FPS
    table = CliRunner().invoke(main, ["info", "--port", emu.port])
    assert table.exit_code == 0 and "frame rate" in table.output and "EMU-TEST-42" in table.output


def test_link_errors_name_the_port(tmp_path: Path) -> None:
    missing = str(tmp_path / "no-such-tty")
    with pytest.raises(LinkError, match="no-such-tty: no such port"):
        Session(missing)
    result = CliRunner().invoke(main, ["info", "--port", missing])
    assert result.exit_code != 0 and "no such port" in result.output
    # A device that talks, but not dotcal.
    master, slave = os.openpty()
    try:
        os.write(master, b"AT+OK\r\nlogin: " * 20)
        with Session(os.ttyname(slave), timeout=1.0) as s:
            os.write(master, b"AT+OK\r\nlogin: " * 20)
            with pytest.raises(LinkError, match="does not speak the dotcal protocol"):
                s.hello()
    finally:
        os.close(master)
        os.close(slave)


def test_busy_port(emu: Emulator) -> None:
    with Session(emu.port), pytest.raises(LinkError, match="busy"):
        Session(emu.port)


def test_bad_scenarios_are_refused(tmp_path: Path) -> None:
    cases = [
        ({"camra": {}}, "unknown key 'camra'"),
        ({"camera": {"fx": -3}}, "camera.fx"),
        ({"camera": {"dist": [0.1, 0.2, 0.3]}}, "camera.dist"),
        ({"target": "dots:9x"}, "target"),
        ({"motion": {"distance_mm": [500, 100]}}, "motion.distance_mm"),
        ({"motion": {"corner_views": 2, "corner_distance_mm": [0, 100]}}, "motion.corner_distance_mm"),
        (
            {"motion": {"corner_distance_mm": [100, 200]}},
            "motion.corner_distance_mm (line 1): given without corner_views",
        ),
        # a board too small to put 30 whole dots into a corner
        (
            {"target": "dots:5x4:20:d8:coded", "motion": {"corner_views": 1}},
            "cannot put 30 whole dots into image corner",
        ),
        # a board that is not found from part of it
        (
            {"target": "dots:9x7:20:d8", "motion": {"corner_views": 1}},
            "motion.corner_views needs a coded target",
        ),
        ({"render": {"noise": "a lot"}}, "render.noise (line 1): expected a number"),
    ]
    for k, (scenario, message) in enumerate(cases):
        with pytest.raises(RuntimeError, match="exited") as e:
            Emulator(tmp_path / f"bad{k}", tmp_path / "store", scenario)
        assert message in str(e.value), (message, str(e.value))
