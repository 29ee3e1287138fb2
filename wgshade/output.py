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


class atomic_open:
    """``open()`` for writing that leaves either the old file or the complete new one:
    the data goes to a temporary file in the same folder, renamed over ``path`` on success."""

    def __init__(self, path: str, mode: str = "w", **kwargs):
        self.path, self.mode, self.kwargs = path, mode, kwargs

    def __enter__(self):
        folder = os.path.dirname(os.path.abspath(self.path))
        fd, self.tmp = tempfile.mkstemp(prefix=".wgshade-", suffix=os.path.splitext(self.path)[1], dir=folder)
        self.file = os.fdopen(fd, self.mode, **self.kwargs)
        return self.file

    def __exit__(self, kind, value, tb):
        self.file.close()
        if kind is None:
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(self.tmp, 0o666 & ~umask)  # mkstemp makes 0600 files; give the usual permissions
            os.replace(self.tmp, self.path)
        elif os.path.exists(self.tmp):
            os.unlink(self.tmp)
        return False


def write_image(path: str, image: np.ndarray, *, dtype=np.float32) -> None:
    """Write an (H, W, 4) linear RGBA image to ``path`` via a temporary file and a rename.

    ``.npy`` keeps RGBA as ``dtype``; ``.png`` stores clamped sRGB RGB.
    """
    import imageio.v3 as iio

    ext = check_output_path(path)
    with atomic_open(path, "wb") as f:
        if ext == ".npy":
            np.save(f, np.ascontiguousarray(image, dtype=dtype))
        else:
            f.write(iio.imwrite("<bytes>", srgb_encode(image[..., :3]), extension=".png"))
