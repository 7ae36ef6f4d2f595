"""A camera that fails mid-stream, end to end: dotcamd's file camera loses its
images while the host streams. The host's own link (dotcal.device.link.Session)
hears the camera's reason in an error LOG, its DOTS wait fails naming that
reason instead of a bare timeout, what it had received stays, the session
still answers, and the stream comes back with the images; dotcamd's log has
the failure once and the recovery once."""

from __future__ import annotations

import os
import re
import select
import subprocess
import threading
import tty
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from dotcal import _render
from dotcal.device.link import LinkError, Session
from dotcal.device.protocol import DetectStatus, LogLevel
from emu_util import DOTCAMD, EVENT_TIMEOUT_S, built
from test_dotcamd import CAMERA, TARGET


def _relay(a: int, b: int, stop: threading.Event) -> None:
    """Copies bytes both ways between two pty masters until stop is set."""
    while not stop.is_set():
        ready = select.select([a, b], [], [], 0.05)[0]
        for src in ready:
            try:
                data = os.read(src, 65536)
            except OSError:
                return
            os.write(b if src == a else a, data)


@pytest.fixture
def camera_and_host(tmp_path: Path) -> Iterator[tuple[subprocess.Popen[bytes], str, Path]]:
    """dotcamd on one pty, the host's port on another, a relay between."""
    images = tmp_path / "images"
    images.mkdir()
    for k, (rx, z) in enumerate([(0.1, 420.0), (-0.2, 380.0)]):
        img, _ = _render.render_board(CAMERA, TARGET, [rx, 0.1, 0.05], [-60.0, -40.0, z], seed=k)
        pgm = b"P5\n640 480\n255\n" + np.ascontiguousarray(img).tobytes()
        (images / f"frame{k:02d}.pgm").write_bytes(pgm)
    cam_master, cam_slave = os.openpty()
    host_master, host_slave = os.openpty()
    for fd in (cam_slave, host_slave):
        tty.setraw(fd)
    stop = threading.Event()
    relay = threading.Thread(target=_relay, args=(cam_master, host_master, stop), daemon=True)
    relay.start()
    proc = subprocess.Popen(
        [built(DOTCAMD), "--port", os.ttyname(cam_slave), "--store", str(tmp_path / "store"),
         "--images", str(images), "--serial", "FAIL-1", "--fps", "20"],
        stderr=subprocess.PIPE,
    )  # fmt: skip
    try:
        assert proc.stderr is not None
        assert select.select([proc.stderr], [], [], EVENT_TIMEOUT_S)[0]
        assert b"dotcamd: FAIL-1" in proc.stderr.readline()
        yield proc, os.ttyname(host_slave), images
    finally:
        proc.terminate()
        proc.wait(timeout=EVENT_TIMEOUT_S)
        stop.set()
        relay.join(timeout=EVENT_TIMEOUT_S)
        for fd in (cam_master, cam_slave, host_master, host_slave):
            os.close(fd)


def test_camera_failing_mid_stream_reaches_the_host_and_the_log(
    camera_and_host: tuple[subprocess.Popen[bytes], str, Path],
) -> None:
    proc, port, images = camera_and_host
    hidden = images.parent / "hidden"
    with Session(port, timeout=EVENT_TIMEOUT_S) as s:
        s.hello()
        s.set_target(TARGET)
        s.start_stream("free_run")
        before = [s.next_dots() for _ in range(3)]
        assert all(m.fields["status"] == DetectStatus.FOUND for m in before)
        images.rename(hidden)  # the camera's source is gone: every capture fails
        with pytest.raises(LinkError) as failed:
            while True:  # the frames already on their way, then the camera's silence
                s.next_dots(timeout=2.0)
        errors = [m.fields["text"] for m in s.logs if m.fields["level"] == LogLevel.ERROR]
        assert len(errors) == 1  # once, not once a frame
        assert re.fullmatch(r"camera: image frame0[01]\.pgm: cannot be opened", errors[0])
        assert "no DOTS frame" in str(failed.value)
        assert f"the camera reported: {errors[0]}" in str(failed.value)
        # what the host had is kept, and the camera still answers
        assert [m.fields["frame_id"] for m in before] == sorted(m.fields["frame_id"] for m in before)
        assert s.stats()["frames"] >= 3
        hidden.rename(images)
        again = s.next_dots(timeout=EVENT_TIMEOUT_S)
        assert again.fields["frame_id"] > before[-1].fields["frame_id"]
        assert s.camera_error() is None  # a DOTS since: nothing stands
        infos = [m.fields["text"] for m in s.logs if m.fields["level"] == LogLevel.INFO]
        assert any(t.startswith("camera: frames again after ") for t in infos)
        s.stop_stream()
    proc.terminate()
    assert proc.wait(timeout=EVENT_TIMEOUT_S) == 0
    assert proc.stderr is not None
    log = proc.stderr.read().decode()
    assert log.count(f"dotcamd: {errors[0]}\n") == 1
    assert log.count("dotcamd: camera: frames again") == 1
