"""Image loading for the host tool: PNG, JPEG and PGM to 8-bit grey arrays."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image, UnidentifiedImageError

from dotcal.errors import DotcalError

# ITU-R BT.601 luma weights, the same as OpenCV's and Pillow's "L" conversion.
_BT601 = np.array([0.299, 0.587, 0.114])


class ImageLoadError(DotcalError):
    """An image file is missing, unreadable, corrupt or truncated."""


def to_grey(pixels: np.ndarray) -> np.ndarray:
    """Converts an H x W, H x W x 3 or H x W x 4 array to uint8 grey (BT.601).

    16-bit input is scaled to 8 bits; alpha is ignored.
    """
    a = np.asarray(pixels)
    if a.dtype == np.uint16:
        a = a.astype(np.float64) / 257.0
    if a.ndim == 2:
        grey = a
    elif a.ndim == 3 and a.shape[2] in (3, 4):
        grey = a[..., :3].astype(np.float64) @ _BT601
    else:
        raise ValueError(f"cannot convert an array of shape {a.shape} to grey")
    return np.clip(np.rint(grey), 0, 255).astype(np.uint8)


def load_grey(path: str | Path) -> np.ndarray:
    """Loads PNG, JPEG or PGM at path as a C-contiguous uint8 H x W array.

    Raises ImageLoadError with a message naming the file for a missing,
    unreadable, corrupt or truncated file.
    """
    p = Path(path)
    if not p.exists():
        raise ImageLoadError(f"{p}: no such file")
    if not p.is_file():
        raise ImageLoadError(f"{p}: not a file")
    try:
        with Image.open(p) as im:
            im.load()  # decodes now, so truncation is detected here
            if im.mode.startswith("I"):
                # 16-bit grey: PNG ("I;16"), or PGM with maxval > 255, which
                # Pillow scales to 0..65535 ("I"). Always full 16-bit range,
                # so the grey levels do not depend on the image's content.
                arr = np.asarray(im, dtype=np.float64) / 257.0
            elif im.mode == "L":
                arr = np.asarray(im)
            else:
                arr = np.asarray(im.convert("RGB"))
    except FileNotFoundError as exc:
        raise ImageLoadError(f"{p}: no such file") from exc
    except PermissionError as exc:
        raise ImageLoadError(f"{p}: permission denied") from exc
    except UnidentifiedImageError as exc:
        raise ImageLoadError(f"{p}: not a PNG, JPEG or PGM image (or corrupt)") from exc
    except (OSError, SyntaxError, ValueError) as exc:
        raise ImageLoadError(f"{p}: corrupt or truncated image ({exc})") from exc
    grey = to_grey(arr)
    if grey.size == 0:
        raise ImageLoadError(f"{p}: empty image")
    return np.ascontiguousarray(grey)
