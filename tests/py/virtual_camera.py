"""libcamera's virtual camera fed with rendered boards (known truth).

libcamera 0.4's virtual pipeline handler (src/libcamera/pipeline/virtual/)
registers one camera per top-level key of
`<datadir>/share/libcamera/pipeline/virtual/virtual.yaml`; a camera's
`frames: {path: DIR/}` names a folder whose regular files are its images,
taken in strverscmp order (0.jpg, 1.jpg, ... 10.jpg), each decoded as JPEG
(libyuv MJPGToNV12) and scaled to the configured size; every image is
served for 4 frames, round and round. `supported_formats` lists the sizes
(width even) with `frame_rates` [low, high] or [rate]. The camera offers
NV12 only.

So the views are written as JPEG: grey as R = G = B, whose luma is the grey
itself, chroma 4:2:0 as a UVC camera's MJPEG. `decode_y` reads back the luma
plane as libyuv hands it to the NV12 buffer (no colour conversion), which is
what dotcamd's grey would be. The accuracy this costs is
tests/bench/bench_jpeg.py's table; `QUALITY` is chosen from it.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
from PIL import Image

import sim

#: JPEG quality of the scenario's images, chosen by tests/bench/bench_jpeg.py:
#: at 95 the model error stays within a few thousandths of a pixel of the
#: lossless PGMs' (see the benchmark's table in firmware/hal/linux/README.md).
QUALITY = 95
#: The size and rate the virtual camera is declared with, and board.conf asks for.
WIDTH, HEIGHT = 1280, 960
FPS = 10
CAMERA_ID = "dotcal-rendered"
#: Where the virtual pipeline handler of a Debian package looks for its file.
YAML_IN_ROOT = Path("usr/share/libcamera/pipeline/virtual/virtual.yaml")


def rig(n_views: int = 12, seed: int = 3) -> sim.Rig:
    """The scenario's camera and poses: the detector rig at WIDTH x HEIGHT."""
    return sim.detector_rig(WIDTH, HEIGHT, n_views=n_views, seed=seed)


def render(rig_: sim.Rig) -> list[sim.View]:
    return sim.render_rig(rig_)


def encode_jpeg(grey: np.ndarray, quality: int) -> bytes:
    """grey (uint8 H x W) as a baseline YCbCr 4:2:0 JPEG whose luma is grey."""
    rgb = np.repeat(np.ascontiguousarray(grey, dtype=np.uint8)[:, :, None], 3, axis=2)
    out = io.BytesIO()
    Image.fromarray(rgb, "RGB").save(out, "JPEG", quality=quality, subsampling="4:2:0", optimize=False)
    return out.getvalue()


def decode_y(data: bytes) -> np.ndarray:
    """The JPEG's decoded luma plane, uint8 H x W (no conversion to and from RGB)."""
    im = Image.open(io.BytesIO(data))
    im.draft("YCbCr", im.size)  # the decoder's own YCbCr, as libyuv takes it
    if im.mode != "YCbCr":
        raise ValueError(f"JPEG decoded as {im.mode}, not YCbCr")
    return np.ascontiguousarray(np.asarray(im)[:, :, 0])


def write_pgm(path: Path, grey: np.ndarray) -> None:
    h, w = grey.shape
    path.write_bytes(f"P5\n{w} {h}\n255\n".encode() + np.ascontiguousarray(grey, dtype=np.uint8).tobytes())


def virtual_yaml(frames_dir: str, camera_id: str = CAMERA_ID) -> str:
    """The virtual.yaml that declares one camera serving the images in frames_dir
    (a path as the camera's process sees it, ending in '/')."""
    if not frames_dir.endswith("/"):
        raise ValueError("the virtual pipeline takes a folder only when its path ends in '/'")
    return (
        "%YAML 1.1\n---\n"
        f'"{camera_id}":\n'
        "  supported_formats:\n"
        f"  - width: {WIDTH}\n"
        f"    height: {HEIGHT}\n"
        "    frame_rates:\n"
        f"    - {FPS}\n"
        "  frames:\n"
        f'    path: "{frames_dir}"\n'
        '  location: "CameraLocationFront"\n'
        '  model: "dotcal rendered board"\n'
    )


def write_frames(folder: Path, views: list[sim.View], quality: int = QUALITY) -> list[Path]:
    """views as folder/0.jpg, 1.jpg, ... (the names the pipeline orders by)."""
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for k, v in enumerate(views):
        p = folder / f"{k}.jpg"
        p.write_bytes(encode_jpeg(v.image, quality))
        paths.append(p)
    return paths


def board_conf(path: Path, *, serial_device: str, store: str, camera_id: str = CAMERA_ID) -> Path:
    """A board.conf for dotcamd with `camera = libcamera` on the virtual camera;
    exposure and gain are set so that the camera's lack of those controls shows."""
    path.write_text(
        "name = virtual\n"
        "camera = libcamera\n"
        f"camera_id = {camera_id}\n"
        f"width = {WIDTH}\n"
        f"height = {HEIGHT}\n"
        f"fps = {FPS}\n"
        "exposure_us = 8000\n"
        "gain = 2.0\n"
        f"serial_device = {serial_device}\n"
        "baud = 1000000\n"
        f"store = {store}\n"
        "serial = VIRT-1\n"
    )
    return path
