"""Writing images, always atomically: float32 .npy (linear, unclamped), 8- or 16-bit sRGB .png,
and linear float32 OpenEXR with provenance (the optional ``wgshade[exr]`` extra)."""

from __future__ import annotations

import contextlib
import os
import sys
from concurrent.futures import ThreadPoolExecutor
from functools import lru_cache

import numpy as np

from . import limits
from .errors import SceneError
from .writer import OutputError, atomic_open, atomic_path

FORMATS = (".npy", ".png", ".exr")
# Rec. 709 / sRGB primaries and the D65 white point (x, y each): what linear RGB means here
CHROMATICITIES = (0.64, 0.33, 0.30, 0.60, 0.15, 0.06, 0.3127, 0.3290)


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
    if ext == ".exr":
        check_exr(path, key)
    return ext


def check_exr(path: str, key: str = "-o") -> None:
    """OpenEXR output needs the official bindings: ``pip install 'wgshade[exr]'``."""
    try:
        import OpenEXR  # noqa: F401, PLC0415 (optional: only whether it is there)
    except ImportError:
        raise SceneError("EXR output needs the OpenEXR package: pip install 'wgshade[exr]'", key=key,
                         file=path) from None


def srgb_encode(linear: np.ndarray, *, bits: int = 8) -> np.ndarray:
    """Clamp linear RGB to [0, 1] and encode as sRGB (IEC 61966-2-1) in ``bits`` (8 or 16)
    bits: round(s · (2^bits − 1)), same shape, uint8 or uint16.

    Large images go in blocks of rows, so the float64 arithmetic needs about 100 MB, not
    several times the image (a 16384² image is 4 GiB as float32)."""
    linear = np.asarray(linear)
    scale = float((1 << bits) - 1)
    out = np.empty(linear.shape, np.uint8 if bits == 8 else np.uint16)
    rows = max(1, (1 << 22) // max(1, linear[:1].size))  # about 4 Mi values a block
    for start in range(0, max(len(linear), 1), rows):
        c = np.clip(np.nan_to_num(np.asarray(linear[start:start + rows], dtype=np.float64)), 0.0, 1.0)
        s = np.where(c <= 0.0031308, 12.92 * c, 1.055 * np.power(c, 1.0 / 2.4) - 0.055)
        out[start:start + rows] = np.round(s * scale)
    return out


@lru_cache(maxsize=1)
def srgb8_edges() -> np.ndarray:
    """(255,) float32: edge k is the smallest float32 value whose 8-bit :func:`srgb_encode`
    is k + 1 or more. The encoding is monotonic, so the 8-bit value of any float32 c is the
    number of edges at or below it.

    Found by bisection over the bit patterns of the non-negative float32 values, which are in
    the order of the values: encode(0) = 0 < k + 1 <= 255 = encode(1).
    """
    want = np.arange(1, 256)
    lo = np.zeros(255, np.uint32)
    hi = np.full(255, np.float32(1.0).view(np.uint32))
    while (hi - lo > 1).any():
        mid = lo + (hi - lo) // 2
        up = srgb_encode(mid.view(np.float32)) >= want
        hi, lo = np.where(up, mid, hi), np.where(up, lo, mid)
    return hi.view(np.float32)


SRGB8_BUCKET_SHIFT = 14  # a bucket: the float32 values whose bit patterns agree but for the last 14 bits


@lru_cache(maxsize=1)
def srgb8_buckets() -> np.ndarray:
    """(B,) uint8: for each bucket of float32 values in [0, 1] (bit pattern >> SRGB8_BUCKET_SHIFT), the number
    of :func:`srgb8_edges` at or below its smallest value. No bucket holds more than one edge
    (checked here), so the 8-bit value of c is its bucket's count, plus one where c is at or
    above the next edge: what the device's encoder (wgshade/gpu/srgb8.wgsl) computes, equal
    value for value to :func:`srgb_encode`."""
    edges = srgb8_edges()
    count = (int(np.float32(1.0).view(np.uint32)) >> SRGB8_BUCKET_SHIFT) + 1
    first = (np.arange(count, dtype=np.uint64) << SRGB8_BUCKET_SHIFT).astype(np.uint32)
    last = first + np.uint32((1 << SRGB8_BUCKET_SHIFT) - 1)
    below = np.searchsorted(edges, first.view(np.float32), side="right")
    within = np.searchsorted(edges, last.view(np.float32), side="right") - below
    if within.max() > 1:  # the encoder's one comparison would not do
        raise AssertionError("a bucket of float32 values holds more than one sRGB edge")
    return below.astype(np.uint8)


def write_image(path: str, image: np.ndarray, *, dtype=np.float32, depth: int = 8,
                provenance: dict[str, str] | None = None) -> None:
    """Write an (H, W, 4) linear RGBA image to ``path`` via a temporary file and a rename.

    ``.npy`` keeps RGBA as ``dtype``; ``.png`` stores clamped sRGB RGB in ``depth`` (8 or 16)
    bits; ``.exr`` linear float32 RGBA, ZIP-compressed, with the sRGB chromaticities and
    ``provenance`` as ``wgshade:*`` string attributes.
    """
    ext = check_output_path(path)
    if image.dtype == np.uint8:  # already 8-bit sRGB (Renderer.render(srgb8=True)): PNG only
        if ext != ".png" or depth != 8:
            raise ValueError(f"an 8-bit sRGB image goes to an 8-bit PNG, not {path} at depth {depth}")
        with atomic_open(path, "wb") as f:
            f.write(png8(image))
        return
    if ext == ".exr":
        write_exr(path, image, provenance or {})
        return
    if depth not in (8, 16):
        raise SceneError(f"must be 8 or 16, got {depth}", key="--depth", file=path)
    with atomic_open(path, "wb") as f:
        if ext == ".npy":  # what np.save writes, through f.write: a full disk is an OSError with its errno
            data = np.ascontiguousarray(image, dtype=np.dtype(dtype).newbyteorder("<"))
            _npy_header(f, data.shape, data.dtype)
            f.write(data.data)
        elif depth == 16:
            write_png16(f, srgb_encode(image[..., :3], bits=16))
        else:
            f.write(png8(srgb_encode(image[..., :3])))


def png8(rgb: np.ndarray) -> bytes:
    """(H, W, 3) uint8 as PNG bytes."""
    import imageio.v3 as iio  # noqa: PLC0415 (heavy: imported where first needed)

    return iio.imwrite("<bytes>", rgb, extension=".png")


def write_png16(f, rgb: np.ndarray) -> None:
    """(H, W, 3) uint16 to a 16-bit RGB PNG (pypng: Pillow cannot write 16-bit RGB and
    imageio quietly writes 8 bits)."""
    import png  # noqa: PLC0415 (only for 16-bit PNG)

    h, w, _ = rgb.shape
    png.Writer(width=w, height=h, bitdepth=16, greyscale=False).write(f, rgb.reshape(h, w * 3))


def write_exr(path: str, image: np.ndarray, provenance: dict[str, str]) -> None:
    """Linear float32 RGBA to OpenEXR (ZIP), written to a temporary file and renamed."""
    import OpenEXR  # noqa: PLC0415 (the optional wgshade[exr] extra)

    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage,
              "chromaticities": CHROMATICITIES}
    header.update({f"wgshade:{k}": str(v) for k, v in provenance.items()})
    with atomic_path(path) as tmp:
        try:
            with OpenEXR.File(header, {"RGBA": np.ascontiguousarray(image, dtype=np.float32)}) as f:
                f.write(tmp)
        except RuntimeError as e:  # the bindings' word for a write that failed
            raise OutputError(path, str(e)) from None


def progress_bar(done: int, total: int, label: str = "") -> None:
    """``[####......] 12/30 label`` on stderr, redrawn in place on a terminal (first and
    last states only when stderr is a file or a pipe)."""
    if not sys.stderr.isatty() and done not in (0, total):
        return
    width = 30
    filled = int(width * done / max(total, 1))
    sys.stderr.write(f"\r[{'#' * filled}{'.' * (width - filled)}] {done}/{total} {label:<32}")
    _bar_open[0] = done != total
    if done == total:
        sys.stderr.write("\n")
    sys.stderr.flush()


_bar_open = [False]  # a progress bar's line is on stderr without its newline


def end_progress_line() -> None:
    """End a progress bar's unfinished line, so that a message after it has a line of its own."""
    if _bar_open[0]:
        sys.stderr.write("\n")
        _bar_open[0] = False


SEQUENCE_FORMATS = (".png", ".exr", ".gif", ".mp4", ".npy")


def sequence_paths(path: str, count: int) -> list[str]:
    """Where a sequence of ``count`` frames goes: OUT_0000.png … for PNG and EXR, else OUT itself."""
    stem, ext = os.path.splitext(path)
    if ext.lower() not in (".png", ".exr"):
        return [path]
    digits = max(4, len(str(count - 1)))
    return [f"{stem}_{i:0{digits}d}{ext}" for i in range(count)]


def check_sequence_path(path: str) -> str:
    """Fail early on an unusable output for ``render --frames`` (exit 2, nothing written)."""
    ext = os.path.splitext(path)[1].lower()
    if ext not in SEQUENCE_FORMATS:
        raise SceneError(f"a frame sequence goes to {', '.join(SEQUENCE_FORMATS)}, got {path!r}", key="-o", file=path)
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise SceneError(f"folder {folder} does not exist", key="-o", file=path)
    if ext == ".exr":
        check_exr(path)
    if ext == ".mp4":
        try:
            import imageio_ffmpeg  # noqa: F401, PLC0415 (optional: only whether it is there)
        except ImportError:
            raise SceneError("MP4 needs imageio-ffmpeg: pip install 'wgshade[video]'", key="-o", file=path) from None
    return ext


def sequence_wants_srgb8(path: str, depth: int = 8) -> bool:
    """Whether every frame of a sequence to ``path`` ends as 8-bit sRGB (PNG at depth 8, GIF,
    MP4), so that the frames can be rendered as such (``Renderer.render_frames(srgb8=True)``)."""
    ext = os.path.splitext(path)[1].lower()
    return ext in (".gif", ".mp4") or (ext == ".png" and depth == 8)


WRITE_AHEAD = 2  # frames being encoded and written while the next ones render


def check_sequence_memory(path: str, count: int, width: int, height: int, *, file: str) -> None:
    """A SceneError at ``animation.frames`` when a GIF or an MP4 of ``count`` frames would not
    fit in memory: their 8-bit frames are held until the last is in, and stacked once more
    for the encoder (other outputs are written frame by frame)."""
    if os.path.splitext(path)[1].lower() in (".gif", ".mp4"):
        limits.check_memory(2 * count * width * height * 3, f"{count} frames of {width} × {height} in one "
                            f"{os.path.splitext(path)[1][1:].upper()}", key="animation.frames", file=file)


def _npy_header(f, shape: tuple, dtype="<f4") -> None:
    """The header ``np.save`` writes for a C-ordered array of ``shape`` and ``dtype``."""
    header = {"descr": np.lib.format.dtype_to_descr(np.dtype(dtype)), "fortran_order": False, "shape": shape}
    try:
        np.lib.format.write_array_header_1_0(f, header)
    except ValueError:  # a header of more than 64 KiB: the format's version 2.0
        np.lib.format.write_array_header_2_0(f, header)


def write_sequence(path: str, frames, count: int, *, fps: float, progress=None, depth: int = 8,
                   provenance: dict[str, str] | None = None) -> list[str]:
    """Write ``count`` frames ((H, W, 4) float32 each, or (H, W, 3) uint8 sRGB where the
    output is 8-bit, from the iterable ``frames``).

    ``.png`` and ``.exr``: numbered files (8- or 16-bit sRGB, or float32 EXR), each renamed into
    place when complete, encoded and written in a writer thread while the next frames render;
    ``.gif`` / ``.mp4``: one animation at ``fps`` (their 8-bit frames held until the last is
    in: :func:`check_sequence_memory`); ``.npy``: one (N, H, W, 4) float32 array, as
    ``np.save`` writes it, each frame written as it comes. Single-file outputs appear only
    once every frame is in.
    """
    import imageio.v3 as iio  # noqa: PLC0415 (heavy: imported where first needed)

    ext = check_sequence_path(path)
    paths = sequence_paths(path, count)
    keep: list = []  # GIF and MP4 frames, for the end
    submitted: list = []  # the writer thread's futures (numbered files)
    try:
        _write_frames(path, ext, paths, frames, count, keep, submitted, progress, depth, provenance)
        if ext == ".gif":
            data = iio.imwrite("<bytes>", np.stack(keep), extension=".gif", duration=1000.0 / fps, loop=0)
            with atomic_open(path, "wb") as f:
                f.write(data)
        elif ext == ".mp4":
            with atomic_path(path) as tmp:
                iio.imwrite(tmp, np.stack(keep), plugin="FFMPEG", fps=fps)
    except OutputError as e:  # a full disk or a folder gone: the frames that are there, and the fault
        written = sum(f.done() and not f.cancelled() and f.exception() is None for f in submitted)
        raise OutputError(e.path, f"{e.fault} ({written} of {count} frames written)") from None
    return paths


def _write_frames(path: str, ext: str, paths: list[str], frames, count: int, keep: list, submitted: list,
                  progress, depth: int, provenance) -> None:
    """The frames in, for :func:`write_sequence`: numbered files written in a writer thread
    (their futures in ``submitted``), an .npy frame by frame, GIF and MP4 frames into ``keep``."""
    writing: list = []  # the writer thread's futures not yet waited for, oldest first
    with ThreadPoolExecutor(max_workers=1, thread_name_prefix="wgshade-writer") as writer, \
            contextlib.ExitStack() as stack:
        array = None  # the .npy file being written
        try:
            for i, image in enumerate(frames):
                if ext in (".png", ".exr"):
                    writing.append(writer.submit(write_image, paths[i], image, depth=depth, provenance=provenance))
                    submitted.append(writing[-1])
                    while len(writing) > WRITE_AHEAD:  # bounded: a slow disk holds the renderer back
                        writing.pop(0).result()
                elif ext == ".npy":  # frame by frame: 1 000 frames at 1024² would be 16 GB held, twice
                    if array is None:
                        array = stack.enter_context(atomic_open(path, "wb"))
                        first = image.shape
                        _npy_header(array, (count, *first))
                    if i >= count or image.shape != first:
                        raise ValueError(f"frame {i} of {path}: more than the {count} frames announced, or not "
                                         f"of the first frame's shape {first}")
                    array.write(np.ascontiguousarray(image, dtype="<f4").data)
                else:
                    keep.append(image if image.dtype == np.uint8 else srgb_encode(image[..., :3]))
                if progress:
                    progress(i + 1, count, os.path.basename(paths[min(i, len(paths) - 1)]))
            for f in writing:
                f.result()
            if ext == ".npy" and (array is None or i + 1 != count):
                raise ValueError(f"{count} frames announced for {path}, {0 if array is None else i + 1} given")
        except BaseException:
            for f in writing:  # an error or Ctrl-C: let the files being written finish or fail
                f.cancel()
            raise
