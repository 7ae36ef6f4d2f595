"""dotcamd on a board file: with the libcamera runtime but no camera,
a missing serial device or a missing GPIO chip it stops at once with a message
that names the device and what to check; and the hal/linux unit tests
(board.conf, PGM, termios on a pty, libgpiod against a fake chip) pass."""

from __future__ import annotations

import os
import select
import subprocess
import tty
from pathlib import Path

import numpy as np
import pytest

from dotcal.device.protocol import MessageType
from emu_util import DOTCAMD, EVENT_TIMEOUT_S, ROOT, built
from test_dotcamd import MasterLink

UNIT_TEST_DIR = ROOT / "build" / "native" / "tests" / "linux"
UNIT_TESTS = sorted(p for p in UNIT_TEST_DIR.glob("test_*") if p.suffix == "")


def run_dotcamd(*args: str) -> subprocess.CompletedProcess[str]:
    # A hang is a failure too: the timeout raises.
    return subprocess.run(
        [built(DOTCAMD), *args],
        check=False,
        capture_output=True,
        text=True,
        timeout=EVENT_TIMEOUT_S,
        cwd=ROOT,
    )


def board_file(tmp_path: Path, **changes: str) -> Path:
    """boards/rpi5-imx708/board.conf with some keys replaced."""
    lines = []
    for line in (ROOT / "boards/rpi5-imx708/board.conf").read_text().splitlines():
        key = line.split("=")[0].strip()
        lines.append(f"{key} = {changes.pop(key)}" if key in changes else line)
    lines += [f"{k} = {v}" for k, v in changes.items()]
    path = tmp_path / "board.conf"
    path.write_text("\n".join(lines) + "\n")
    return path


def pgm_folder(tmp_path: Path) -> Path:
    images = tmp_path / "images"
    images.mkdir()
    img = np.full((48, 64), 128, np.uint8)
    (images / "f0.pgm").write_bytes(b"P5\n64 48\n255\n" + img.tobytes())
    return images


@pytest.mark.parametrize("board", ["rpi5-imx708", "rpi4-imx477"])
def test_shipped_board_without_camera_names_the_camera(board: str) -> None:
    r = run_dotcamd("--board", f"boards/{board}/board.conf")
    assert r.returncode != 0
    assert "dotcamd: camera: no camera found by libcamera" in r.stderr
    assert "ribbon cable" in r.stderr and "--list-cameras" in r.stderr


def test_camera_id_not_found_names_it(tmp_path: Path) -> None:
    r = run_dotcamd("--board", str(board_file(tmp_path, camera_id="imx999")))
    assert r.returncode != 0 and "imx999" in r.stderr


def test_missing_serial_device_is_named(tmp_path: Path) -> None:
    conf = board_file(
        tmp_path,
        camera="files",
        images=str(pgm_folder(tmp_path)),
        serial_device="/dev/ttyGS7",
        serial="T-1",
    )
    r = run_dotcamd("--board", str(conf))
    assert r.returncode != 0
    assert "serial device /dev/ttyGS7 cannot be opened" in r.stderr
    assert "usb-gadget.sh" in r.stderr


def test_missing_gpio_chip_is_named(tmp_path: Path) -> None:
    conf = board_file(
        tmp_path,
        camera="files",
        images=str(pgm_folder(tmp_path)),
        serial_device="/dev/ptmx",  # always there: the next check is the chip
        gpio_chip="pinctrl-nosuch",
        serial="T-1",
        store=str(tmp_path / "store"),
    )
    r = run_dotcamd("--board", str(conf))
    assert r.returncode != 0
    assert "dotcamd: gpio: GPIO chip 'pinctrl-nosuch' not found" in r.stderr
    assert "gpiodetect" in r.stderr
    assert not (tmp_path / "store").exists()  # stopped before touching the store


def test_bad_board_file_names_line_and_key(tmp_path: Path) -> None:
    r = run_dotcamd("--board", str(board_file(tmp_path, baud="fast")))
    assert r.returncode == 2
    assert "board.conf:" in r.stderr and "key 'baud'" in r.stderr
    r = run_dotcamd("--board", str(tmp_path / "none.conf"))
    assert r.returncode == 2 and "cannot open board file" in r.stderr


def test_hal_linux_unit_tests_pass() -> None:
    names = {p.name for p in UNIT_TESTS}
    want = {"test_board_conf", "test_camera_file", "test_gpiod_v2", "test_grey_frame", "test_link_termios"}
    # The 1.6 back-end's tests build where the host's libgpiod is 1.6.
    gpiod = subprocess.run(
        ["pkg-config", "--modversion", "libgpiod"], capture_output=True, text=True, check=False
    )
    if gpiod.stdout.startswith("1."):
        want.add("test_gpiod_v1")
    assert want <= names, f"{sorted(want - names)} missing from {UNIT_TEST_DIR}: run `make firmware`"
    for prog in UNIT_TESTS:
        r = subprocess.run(
            [str(prog)],
            check=False,
            capture_output=True,
            text=True,
            timeout=EVENT_TIMEOUT_S,
            cwd=ROOT,
        )
        assert r.returncode == 0, f"{prog.name}:\n{r.stdout}\n{r.stderr}"


def test_board_file_runs_the_app_over_a_pty(tmp_path: Path) -> None:
    """A board file with the file camera and a pty as its serial device: the
    host sees the board's name, the mode of the images and the serial."""
    dotcamd = built(DOTCAMD)
    master, slave = os.openpty()
    tty.setraw(slave)
    conf = board_file(
        tmp_path,
        camera="files",
        images=str(pgm_folder(tmp_path)),
        serial_device=os.ttyname(slave),
        serial="PI-42",
        gpio_chip="",
        trigger_line="",
        strobe_line="",
        write_protect_line="",
        store=str(tmp_path / "store"),
        baud="1000000",
    )
    proc = subprocess.Popen([dotcamd, "--board", str(conf)], stderr=subprocess.PIPE, cwd=ROOT)
    try:
        assert proc.stderr is not None
        assert select.select([proc.stderr], [], [], EVENT_TIMEOUT_S)[0]
        assert b"dotcamd: PI-42 on /dev/pts/" in proc.stderr.readline()
        info = MasterLink(master).request(MessageType.HELLO, {"host_version": "t"})
        assert info.fields["board"] == "rpi5-imx708"
        assert info.fields["serial"] == "PI-42"
        assert (info.fields["width"], info.fields["height"]) == (64, 48)
        assert (tmp_path / "store").is_dir()
    finally:
        proc.terminate()
        assert proc.wait(timeout=EVENT_TIMEOUT_S) == 0  # SIGTERM: a clean exit
        if proc.stderr is not None:
            proc.stderr.close()
        os.close(master)
        os.close(slave)


@pytest.mark.parametrize(
    ("option", "value", "says"),
    [
        ("--fps", "fast", "0.1 to 1000"),
        ("--fps", "0", "0.1 to 1000"),
        ("--baud", "12x", "50 to 20000000"),
        ("--baud", "-9600", "50 to 20000000"),
    ],
)
def test_bad_numbers_on_the_command_line_are_refused(option: str, value: str, says: str) -> None:
    r = run_dotcamd(option, value, "--port", "/dev/null")
    assert r.returncode == 2
    assert f"{option} '{value}'" in r.stderr and says in r.stderr
