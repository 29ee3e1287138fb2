"""Many scenes rendered, and with ``check`` compared with the reference, on any runner
(`wgshade batch`): one row per scene in DIR/batch.csv, whatever happened to it."""

from __future__ import annotations

import csv
import io
import os
import time
from dataclasses import dataclass

import numpy as np

from ..distributed import LocalRunner, Task
from ..distributed.tasks import Lost
from ..errors import SceneError, UsageError, WgshadeError
from ..gpu.device import wgpu_cause
from ..output import check_exr, png8, progress_bar, srgb_encode, write_image
from ..provenance import made_by, provenance
from ..scene.loading import load_scene
from ..scene.model import Scene
from ..scene.validate import validate_scene
from ..shading.features import pipeline_keys, scene_features
from ..writer import atomic_open
from .compare import render_and_check

FORMATS = ("png", "npy", "exr")
COLUMNS = ("scene", "status", "seconds", "max_error_over_budget", "pixels_over_budget", "error")
# what a row's status says, and the exit code it asks for (the batch exits with the largest)
STATUS_EXIT = {"rendered": 0, "pass": 0, "fail": 1, "error": 3, "lost": 3, "bad-input": 2}
EXIT_ORDER = (2, 3, 1, 0)  # bad input first: it is the user's to fix


@dataclass
class Row:
    """One scene's line of batch.csv.

    ``status``: ``rendered`` (no check asked), ``pass``/``fail`` (the check), ``bad-input``
    (the scene or a file it names is invalid), ``error`` (anything else, e.g. the device),
    ``lost`` (on a cluster, its worker died each time it ran it).
    """

    scene: str
    status: str
    seconds: float = 0.0
    max_ratio: float | None = None
    over: int | None = None
    error: str = ""

    def cells(self) -> list[str]:
        return [self.scene, self.status, f"{self.seconds:.3f}",
                "" if self.max_ratio is None else f"{self.max_ratio:.6g}",
                "" if self.over is None else str(self.over), self.error]


@dataclass
class Outcome:
    """What a worker sends back for one scene: the output file's bytes, encoded there (a PNG
    is a small part of the float image it comes from), or for EXR the image itself."""

    status: str
    seconds: float
    data: bytes | np.ndarray | None = None
    max_ratio: float | None = None
    over: int | None = None
    error: str = ""
    made: dict | None = None


def encode(image: np.ndarray, fmt: str) -> bytes:
    """The bytes of ``fmt`` ("png": clamped sRGB 8-bit, from float32 linear RGBA or from 8-bit
    sRGB already; "npy": float32 linear RGBA)."""
    if fmt == "png":
        return png8(image if image.dtype == np.uint8 else srgb_encode(image[..., :3]))
    buf = io.BytesIO()
    np.save(buf, np.ascontiguousarray(image, dtype=np.float32))
    return buf.getvalue()


def scene_task(renderer, scene: Scene, check: bool, fmt: str) -> Outcome:
    """Render (and check) one validated scene; every fault becomes the outcome's one line."""
    t0 = time.perf_counter()
    try:
        if check:
            image, c = render_and_check(scene, renderer)
            out = Outcome("pass" if c.ok else "fail", 0.0, image, c.max_budget_ratio, c.failing_pixels)
        elif fmt == "png":  # 8 bits are all it keeps: encoded on the device (the same bytes)
            out = Outcome("rendered", 0.0, renderer.render(scene, srgb8=True))
        else:
            out = Outcome("rendered", 0.0, renderer.render(scene))
        if fmt == "exr":
            out.made = made_by(renderer, scene)
        else:
            out.data = encode(out.data, fmt)
    except WgshadeError as e:
        out = Outcome("bad-input", 0.0, error=str(e))
    except Exception as e:  # a device or driver fault: this scene's row, not the batch's end
        out = Outcome("error", 0.0, error=f"{type(e).__name__}: {wgpu_cause(str(e).strip())}")
    out.seconds = time.perf_counter() - t0
    return out


def scene_name(path: str) -> str:
    return os.path.splitext(os.path.basename(path))[0]


def check_batch(paths: list[str], folder: str, fmt: str) -> None:
    """Faults of the command line itself (exit 2 before anything runs)."""
    if not paths:
        raise UsageError("needs at least one scene file", option="SCENES", command="batch")
    if fmt not in FORMATS:
        raise UsageError(f"must be one of {', '.join(FORMATS)}, got {fmt!r}", option="--format", command="batch")
    seen: dict[str, str] = {}
    for p in paths:
        other = seen.setdefault(scene_name(p), p)
        if other != p:
            raise UsageError(f"{other} and {p} would both write {scene_name(p)}.{fmt}", option="SCENES",
                             command="batch")
    parent = os.path.dirname(os.path.abspath(folder))
    if not os.path.isdir(parent):
        raise SceneError(f"folder {parent} does not exist", key="-o", file=folder)
    if fmt == "exr":
        check_exr(os.path.join(folder, "x.exr"))


def specialization(scene: Scene) -> tuple:
    """The pipelines a validated scene needs, as a key: scenes with equal keys share them."""
    return tuple(dict.fromkeys(pipeline_keys(scene, scene_features(scene))))


def run_batch(paths: list[str], folder: str, *, fmt: str = "png", check: bool = False, runner=None,
              progress=progress_bar) -> list[Row]:
    """Render (and check) every scene of ``paths`` into ``folder``/<scene>.<fmt>, then write
    ``folder``/batch.csv with a row per scene, in the order given.

    Scenes are read and validated here; a bad one is a row with its one-line error, never
    the end of the batch. The rest run on ``runner`` (default: this process), grouped by
    the pipelines they need. Each output file is written whole (a temporary file renamed).
    """
    check_batch(paths, folder, fmt)
    os.makedirs(folder, exist_ok=True)
    runner = runner or LocalRunner()
    rows: list[Row | None] = [None] * len(paths)
    tasks, where = [], []
    for i, p in enumerate(paths):
        try:
            v = validate_scene(load_scene(p))
        except WgshadeError as e:
            rows[i] = Row(p, "bad-input", error=str(e))
            continue
        tasks.append(Task(scene_task, (v, check, fmt), group=specialization(v)))
        where.append(i)
    done = len(paths) - len(tasks)
    progress(done, len(paths), "scenes")
    for j, out in runner.imap(tasks, ordered=False, keep_lost=True):
        i = where[j]
        p = paths[i]
        if isinstance(out, Lost):  # the rest of the batch goes on
            rows[i] = Row(p, "lost", error=out.reason)
            done += 1
            progress(done, len(paths), scene_name(p))
            continue
        target = os.path.join(folder, f"{scene_name(p)}.{fmt}")
        if fmt == "exr" and out.data is not None:
            write_image(target, out.data, provenance=provenance(p, **out.made))
        elif out.data is not None:
            with atomic_open(target, "wb") as f:
                f.write(out.data)
        rows[i] = Row(p, out.status, out.seconds, out.max_ratio, out.over, out.error)
        done += 1
        progress(done, len(paths), scene_name(p))
    write_csv(rows, os.path.join(folder, "batch.csv"))
    return rows


def write_csv(rows: list[Row], path: str) -> None:
    with atomic_open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(COLUMNS)
        for r in rows:
            w.writerow(r.cells())


def exit_code(rows: list[Row]) -> int:
    """2 if a scene is bad input, else 3 if one met another fault, else 1 if a check failed."""
    codes = {STATUS_EXIT[r.status] for r in rows}
    return next((c for c in EXIT_ORDER if c in codes), 0)
