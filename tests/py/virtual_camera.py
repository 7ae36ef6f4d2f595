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
plane with PIL's accurate IDCT (no colour conversion); tests/bench/bench_jpeg.py's
table of what JPEG costs, and `QUALITY`, are from it. libyuv, which the
virtual camera decodes with, asks libjpeg for the fast IDCT instead:
`libyuv_decode_y` is its decode (on the qemu board the frames dotcamd
measures are exactly that), and `encode_for_virtual_camera` writes a JPEG
whose libyuv decode is close to the render, for checks against the truth.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import functools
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


@functools.cache
def _libyuv() -> ctypes.CDLL:
    name = ctypes.util.find_library("yuv") or "libyuv.so.0"
    try:
        return ctypes.CDLL(name)
    except OSError as e:
        raise RuntimeError(f"libyuv is missing ({e}): apt-get install libyuv0 (scripts/deps.sh board)") from e


def libyuv_decode_y(data: bytes, width: int = WIDTH, height: int = HEIGHT) -> np.ndarray:
    """The JPEG's luma as libcamera's virtual camera hands it over: libyuv's
    MJPGToI420, the call its image frame generator makes. libyuv asks libjpeg
    for the fast integer IDCT (JDCT_IFAST), not the accurate one PIL decodes
    with (`decode_y`): at quality 100 the two differ by up to 17 grey levels
    at the dots' edges, enough to move their centres 0.03 px."""
    y = np.zeros((height, width), np.uint8)
    u = np.zeros(((height + 1) // 2, (width + 1) // 2), np.uint8)
    v = np.zeros_like(u)
    p = ctypes.c_void_p
    cw = (width + 1) // 2
    rc = _libyuv().MJPGToI420(
        ctypes.c_char_p(data), ctypes.c_size_t(len(data)), y.ctypes.data_as(p), width,
        u.ctypes.data_as(p), cw, v.ctypes.data_as(p), cw, width, height, width, height,
    )  # fmt: skip
    if rc != 0:
        raise ValueError(f"libyuv could not decode the JPEG as {width}x{height} (MJPGToI420 returned {rc})")
    return y


#: Rounds of `encode_for_virtual_camera`: the decoded luma's error stops
#: falling after 5-7 (0.71 grey levels RMS, from 1.04 for the plain encoding).
PRECOMPENSATE_ROUNDS = 8


def encode_for_virtual_camera(grey: np.ndarray, rounds: int = PRECOMPENSATE_ROUNDS) -> bytes:
    """A quality-100 JPEG whose luma, decoded as the virtual camera decodes it
    (`libyuv_decode_y`), is as close to grey as these rounds get: each round
    adds the last decode's error to what is encoded; the round whose decode is
    nearest grey (least squares) is kept. The fast IDCT's error is a function
    of the image, so it is taken out before the camera sees it, as a real
    camera's lens and sensor would not add it."""
    target = np.ascontiguousarray(grey, dtype=np.uint8)
    h, w = target.shape
    want = target.astype(np.float64)
    x = want.copy()
    best: tuple[float, bytes] | None = None
    for _ in range(rounds):
        data = encode_jpeg(np.clip(np.rint(x), 0, 255).astype(np.uint8), 100)
        err = want - libyuv_decode_y(data, w, h)
        sq = float(np.mean(err * err))
        if best is None or sq < best[0]:
            best = (sq, data)
        x += err
    assert best is not None
    return best[1]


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
