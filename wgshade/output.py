"""Writing images: float32 .npy (linear, unclamped) or 8-bit sRGB .png, always atomically."""

from __future__ import annotations

import os
import tempfile

import numpy as np

from .errors import SceneError

FORMATS = (".npy", ".png")


def check_output_path(path: str, key: str = "-o") -> str:
    """Fail early (before any rendering) on an unusable output path."""
    ext = os.path.splitext(path)[1].lower()
    if ext not in FORMATS:
        raise SceneError(f"output must end in {' or '.join(FORMATS)}, got {path!r}", key=key, file=path)
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise SceneError(f"folder {folder} does not exist", key=key, file=path)
    if not os.access(folder, os.W_OK):
        raise SceneError(f"folder {folder} is not writable", key=key, file=path)
    return ext


def srgb_encode(linear: np.ndarray) -> np.ndarray:
    """Clamp linear RGB to [0, 1] and encode as sRGB 8-bit (IEC 61966-2-1), same shape."""
    c = np.clip(np.nan_to_num(np.asarray(linear, dtype=np.float64)), 0.0, 1.0)
    s = np.where(c <= 0.0031308, 12.92 * c, 1.055 * np.power(c, 1.0 / 2.4) - 0.055)
    return np.round(s * 255.0).astype(np.uint8)


def write_image(path: str, image: np.ndarray, *, dtype=np.float32) -> None:
    """Write an (H, W, 4) linear RGBA image to ``path`` via a temporary file and a rename.

    ``.npy`` keeps RGBA as ``dtype``; ``.png`` stores clamped sRGB RGB.
    """
    import imageio.v3 as iio

    ext = check_output_path(path)
    folder = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix=".wgshade-", suffix=ext, dir=folder)
    try:
        with os.fdopen(fd, "wb") as f:
            if ext == ".npy":
                np.save(f, np.ascontiguousarray(image, dtype=dtype))
            else:
                f.write(iio.imwrite("<bytes>", srgb_encode(image[..., :3]), extension=".png"))
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600 files; give the usual permissions
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
