"""dotcamd against libcamera 0.4's virtual camera, in the Debian 13 root.

The views of tests/py/virtual_camera.py's rig are rendered (known truth) and
written as the virtual camera's JPEG frames with the virtual.yaml that
declares it, in build/virtual-camera/share/libcamera/pipeline/virtual/, which
a read-only overlay lays over the root's /usr/share for this command only
(the runner's private mount namespace): the root itself is never changed,
and the test needs no file of libcamera-ipa's (the virtual pipeline handler
is libcamera.so's own; Debian 13 keeps its sample virtual.yaml in
libcamera-ipa, a recommendation a minimal root leaves out). dotcamd, built
in the root (build/trixie/native/bin/dotcamd, `make test-trixie`), is run
there with `camera = libcamera`: it must find the camera through
CameraManager like any other, configure it (NV12, said in one line), say
once that the camera has no exposure or gain control, and, on a machine
without a dma-buf provider (no /dev/udmabuf, no /dev/dma_heap, as here),
stop with the one line that says so and the "cannot start" status, on its
own and in bounded time (the subprocess timeout fails a hang).

Environment: DOTCAL_TRIXIE_ROOT (default build/root-trixie), DOTCAL_IN_ROOT
(the runner, default scripts/in-root.sh), DOTCAL_TRIXIE_DOTCAMD (default
build/trixie/native/bin/dotcamd, relative to the tree). Without the root, the
runner or that dotcamd the test is skipped, unless DOTCAL_TRIXIE_ROOT is set:
then it fails.
"""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pytest

import virtual_camera as vc
from emu_util import ROOT, built_or_skip

EXIT_START = 2  # firmware/programs/program.h DC_PROGRAM_EXIT_START: a back-end did not start
RUN_TIMEOUT_S = 120.0  # the root's start-up included; dotcamd itself needs about a second
WORK = ROOT / "build" / "virtual-camera"  # inside the tree: the root sees it at /src/build/virtual-camera


def _root() -> Path:
    return built_or_skip(
        "DOTCAL_TRIXIE_ROOT", "build/root-trixie", "usr/bin/env", "make root-trixie", "Debian 13 root"
    )


def _inside(path: Path) -> str:
    return "/src/" + str(path.resolve().relative_to(ROOT.resolve()))


def _scenario() -> tuple[Path, Path]:
    """The frames, virtual.yaml and board.conf under WORK; returns (the share folder, board.conf)."""
    frames = WORK / "frames"
    share = WORK / "share"
    pipeline = share / "libcamera" / "pipeline" / "virtual"
    for d in (frames, pipeline):
        d.mkdir(parents=True, exist_ok=True)
        for old in d.iterdir():
            old.unlink()
    views = vc.render(vc.rig(4))
    vc.write_frames(frames, views)
    (pipeline / "virtual.yaml").write_text(vc.virtual_yaml(_inside(frames) + "/"))
    conf = vc.board_conf(WORK / "board.conf", serial_device="/dev/null", store="/tmp/dotcal-virtual-store")
    return share, conf


def test_dotcamd_finds_configures_and_explains_the_virtual_camera() -> None:
    root = _root()
    if Path("/dev/udmabuf").exists() or Path("/dev/dma_heap").exists():
        pytest.skip("this machine has a dma-buf provider: live capture is the qemu board's test")
    runner = Path(os.environ.get("DOTCAL_IN_ROOT", ROOT / "scripts" / "in-root.sh"))
    dotcamd = Path(os.environ.get("DOTCAL_TRIXIE_DOTCAMD", ROOT / "build/trixie/native/bin/dotcamd"))
    dotcamd = dotcamd if dotcamd.is_absolute() else ROOT / dotcamd
    missing = [str(p) for p in (runner, dotcamd) if not p.exists()]
    if missing and "DOTCAL_TRIXIE_ROOT" not in os.environ:
        pytest.skip(f"not built for the Debian 13 root: {', '.join(missing)} (make test-trixie)")
    assert not missing, f"{', '.join(missing)} missing: make test-trixie builds dotcamd in the root"
    share, conf = _scenario()
    frames = sorted((WORK / "frames").iterdir())
    assert [p.name for p in frames] == ["0.jpg", "1.jpg", "2.jpg", "3.jpg"]
    script = (
        f"mount -t overlay overlay -o ro,lowerdir={_inside(share)}:/usr/share /usr/share && "
        f"exec {_inside(dotcamd)} --board {_inside(conf)}"
    )
    r = subprocess.run(
        [str(runner), "--as-root", str(root), "env", "LIBCAMERA_LOG_LEVELS=*:WARN", "sh", "-c", script],
        check=False,
        capture_output=True,
        text=True,
        timeout=RUN_TIMEOUT_S,
        cwd=ROOT,
        env={**os.environ, "DOTCAL_SRC": str(ROOT)},
    )
    said = [line for line in r.stderr.splitlines() if line.startswith("dotcamd:")]
    print(r.stderr)
    # Found through CameraManager and configured: the format line names the camera and its mode.
    assert (
        f"dotcamd: camera: {vc.CAMERA_ID}: {vc.WIDTH}x{vc.HEIGHT} NV12, stride {vc.WIDTH}, "
        "grey = Y plane, read in place "
        "(asked in order: R8, YUV420, NV12, NV21, YVU420, YUYV, YVYU, UYVY, VYUY)"
    ) in said
    # The board's exposure and gain: not controls this camera has, said once, not refused.
    lacks = [line for line in said if "control: not applied" in line]
    assert lacks == [
        f"dotcamd: camera: {vc.CAMERA_ID} has no ExposureTime (exposure_us = 8000), "
        "AnalogueGain (gain_milli = 2000) control: not applied, the camera sets its own"
    ]
    # No frames without buffers: one line that says why, and the "cannot start" status.
    assert said[-1] == (
        f"dotcamd: camera: camera {vc.CAMERA_ID}: cannot allocate frame buffers: no dma-buf provider: "
        "/dev/udmabuf or /dev/dma_heap missing (a kernel with CONFIG_UDMABUF or CONFIG_DMABUF_HEAPS, "
        "and access to the device)"
    )
    assert len(said) == 3
    assert r.returncode == EXIT_START
