"""One reload cycle of the watcher: snapshot the inputs, compile, render, write, compare.

The watcher (``watch.py``) runs :class:`ReloadSession` in a worker process; the
functions here are plain so that tests can drive a cycle in-process.
"""

from __future__ import annotations

import hashlib
import os
import re
import signal
import time
import tomllib
from dataclasses import dataclass, field

import numpy as np

from ..errors import SceneError, ShaderError, WgshadeError
from ..gpu.renderer import Renderer
from ..output import png8, srgb_encode, write_image
from ..reference.analytic import analytic_reference
from ..reference.budget import raster_budget
from ..reference.raster import raster_reference
from ..scene.loading import loads_scene
from ..shading.compose import SHADER_FILES
from ..verify.compare import compare_images, heatmap, pixel_verdicts
from ..writer import OutputError, atomic_open

READ_TRIES = 6  # an empty or still-growing file is read again, up to this many times
READ_WAIT = 0.025  # seconds between tries: editors finish a save within a few ms


# --- inputs -------------------------------------------------------------------------------

def read_stable(path: str, *, tries: int = READ_TRIES, wait: float = READ_WAIT) -> bytes:
    """The content of ``path`` once it stops changing.

    A file caught mid-save reads empty or shorter than it ends up; it is read again
    until it is non-empty and its size and mtime agree before and after the read.
    After ``tries`` the last content is returned as it is (a file can be empty on purpose).

    Raises
    ------
    OSError
        The file cannot be read (e.g. deleted).
    """
    data = b""
    for attempt in range(tries):
        before = os.stat(path)
        with open(path, "rb") as f:
            data = f.read()
        after = os.stat(path)
        steady = (before.st_size, before.st_mtime_ns) == (after.st_size, after.st_mtime_ns) == (len(data), after.st_mtime_ns)
        if data and steady:
            return data
        if attempt + 1 < tries:
            time.sleep(wait)
    return data


def _mtl_libraries(obj_path: str) -> list[str]:
    """The ``mtllib`` files an OBJ names (none where it cannot be read)."""
    try:
        with open(obj_path, encoding="utf-8", errors="replace") as f:
            return [os.path.normpath(os.path.join(os.path.dirname(obj_path), lib))
                    for line in f if line.startswith("mtllib") for lib in line.split("#", 1)[0].split()[1:]]
    except OSError:
        return []


def referenced_files(scene_path: str, data: bytes) -> list[str]:
    """Absolute paths of the files a scene's text references (mesh ``path`` keys, and the MTL
    libraries an OBJ names where its materials are used).

    Lenient on purpose: a scene that does not parse references nothing new.
    """
    try:
        table = tomllib.loads(data.decode("utf-8"))
    except (UnicodeDecodeError, tomllib.TOMLDecodeError):
        return []
    base = os.path.dirname(os.path.abspath(scene_path))
    objects = table.get("object", [])
    out = []
    for obj in objects if isinstance(objects, list) else []:
        p = obj.get("path") if isinstance(obj, dict) else None
        if isinstance(p, str) and p:
            mesh = os.path.normpath(os.path.join(base, p))
            out.append(mesh)
            if obj.get("materials") == "file":
                out.extend(_mtl_libraries(mesh))
    return out


@dataclass
class Snapshot:
    """Everything one render reads, taken at one moment.

    Attributes
    ----------
    scene_path : str
    scene : bytes or None
        The scene file's text (None when it could not be read; ``fault`` says why).
    shader_dir : str or None
        The ``--shaders`` folder, None for the built-in WGSL.
    shaders : dict of str to str, or None
        File name -> WGSL text from ``shader_dir``.
    files : dict of str to str
        Referenced file -> SHA-256 of its content ("" when it cannot be read).
    fault : str
        A one-line error when an input could not be read, else "".
    """

    scene_path: str
    scene: bytes | None
    shader_dir: str | None = None
    shaders: dict[str, str] | None = None
    files: dict[str, str] = field(default_factory=dict)
    fault: str = ""

    def digests(self) -> dict[str, str]:
        """Input name -> content digest: what is compared to tell what changed."""
        out = {self.scene_path: _sha(self.scene) if self.scene is not None else ""}
        for name, text in (self.shaders or {}).items():
            out[os.path.join(self.shader_dir or "", name)] = _sha(text.encode("utf-8"))
        out.update(self.files)
        return out


def _sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def take_snapshot(scene_path: str, shader_dir: str | None = None) -> Snapshot:
    """Read the scene, its referenced files and the shader files (each read stably)."""
    snap = Snapshot(scene_path, None, shader_dir)
    try:
        snap.scene = read_stable(scene_path)
    except OSError as e:
        snap.fault = f"{scene_path}: error: cannot read the scene file: {e.strerror or e}"
        return snap
    for path in referenced_files(scene_path, snap.scene):
        try:
            snap.files[path] = _sha(read_stable(path))
        except OSError:
            snap.files[path] = ""  # the render reports it, naming the key
    if shader_dir is not None:
        snap.shaders = {}
        for name in SHADER_FILES:
            path = os.path.join(shader_dir, name)
            try:
                snap.shaders[name] = read_stable(path).decode("utf-8")
            except (OSError, UnicodeDecodeError) as e:
                reason = getattr(e, "strerror", None) or str(e)
                snap.fault = f"{path}: error: cannot read the shader: {reason}"
                return snap
    return snap


def what_changed(before: dict[str, str] | None, after: dict[str, str]) -> list[str]:
    """Base names of the inputs whose digests differ (all of them on the first render)."""
    if before is None:
        return ["start"]
    names = [p for p in after if before.get(p) != after[p]] + [p for p in before if p not in after]
    return [os.path.basename(p) for p in names]


# --- locating a scene fault in its file ------------------------------------------------------

_HEADER = re.compile(r"^\s*(\[\[?)\s*([\w.\s\"]+?)\s*\]\]?")
_ASSIGN = re.compile(r"^\s*([\w.\s\"]+?)\s*=")
_TOML_AT = re.compile(r"\(at line (\d+), column (\d+)\)")


def _key_tokens(key: str) -> list[tuple[str, int | None]]:
    return [(name, int(i) if i else None) for name, i in re.findall(r"(\w+)(?:\[(\d+)\])?", key)]


def locate_key(text: str, key: str) -> tuple[int, int] | None:
    """1-based (line, column) where the dotted ``key`` (e.g. ``light[2].position``) is set
    in a scene file's text, or its table's header when the key itself is absent."""
    want = _key_tokens(key)
    if not want:
        return None
    counts: dict[str, int] = {}
    path: list[tuple[str, int | None]] = []
    best: tuple[int, tuple[int, int]] | None = None  # (tokens matched, position)
    for lineno, line in enumerate(text.splitlines(), 1):
        if line.lstrip().startswith("#"):
            continue
        m = _HEADER.match(line)
        if m:
            names = [n.strip().strip('"') for n in m.group(2).split(".")]
            if m.group(1) == "[[":
                counts[names[0]] = counts.get(names[0], -1) + 1
                path = [(names[0], counts[names[0]])] + [(n, None) for n in names[1:]]
            else:
                path = [(n, counts[n] if i == 0 and n in counts else None) for i, n in enumerate(names)]
            here = path
            col = line.index(names[-1]) + 1
        else:
            m = _ASSIGN.match(line)
            if not m:
                continue
            names = [n.strip().strip('"') for n in m.group(1).split(".")]
            here = path + [(n, None) for n in names]
            col = line.index(names[0]) + 1
        n = 0
        for a, b in zip(here, want, strict=False):
            if a[0] != b[0] or (b[1] is not None and a[1] != b[1]):
                break
            n += 1
        if n == len(want) and len(here) == len(want):
            return lineno, col
        if n == len(here) and (best is None or n > best[0]):
            best = (n, (lineno, col))  # a table on the way to the key
    return best[1] if best else None


def scene_fault(err: SceneError, text: bytes | None) -> str:
    """``PATH:LINE:COL: error: KEY: FAULT`` and the offending line, when the line is known."""
    src = (text or b"").decode("utf-8", errors="replace")
    m = _TOML_AT.search(err.fault)
    where = (int(m.group(1)), int(m.group(2))) if m else (locate_key(src, err.key) if err.key else None)
    what = f"{err.key}: {err.fault}" if err.key else err.fault
    if where is None:
        return f"{err.file}: error: {what}"
    lines = src.splitlines()
    code = lines[where[0] - 1].strip() if where[0] <= len(lines) else ""
    return f"{err.file}:{where[0]}:{where[1]}: error: {what}" + (f"\n    {code}" if code else "")


# --- one cycle ---------------------------------------------------------------------------

@dataclass
class Outcome:
    """What one reload cycle produced: the status line, or an error and nothing else."""

    ok: bool
    line: str  # the status line, or the error (PATH:LINE:COL: error: MESSAGE ...)
    png: bytes = b""  # the new image as PNG (ok only)
    heatmap: bytes = b""  # error / budget as PNG (ok only)
    figures: dict = field(default_factory=dict)


class ReloadSession:
    """The long-lived side of the watcher: one device, reused across reloads.

    Parameters
    ----------
    out : str
        The image to replace (atomically) after each good render: .png or .npy.
    heatmap : str, optional
        Where to write the error / budget heatmap PNG as well.
    """

    def __init__(self, *, out: str, heatmap: str | None = None, renderer=None):
        self.out, self.heatmap_path = out, heatmap
        self.renderer = renderer or Renderer()
        self._builtin, self._builtin_dir = dict(self.renderer.sources), self.renderer.shader_dir
        self._reference_key: str | None = None
        self._reference = None  # (raster result, budget, analytic image or None)

    def cycle(self, snap: Snapshot, changed: list[str]) -> Outcome:
        """Compile what changed, render, write OUT, compare with the reference."""

        if snap.fault:
            return Outcome(False, snap.fault)
        try:
            scene = loads_scene(snap.scene, path=snap.scene_path)
        except SceneError as e:
            return Outcome(False, scene_fault(e, snap.scene))
        r = self.renderer
        sources, folder = ((snap.shaders, snap.shader_dir) if snap.shaders is not None
                           else (self._builtin, self._builtin_dir))
        try:
            t0, before = time.perf_counter(), r.stats["pipelines"]
            if not r.set_sources(sources, folder=folder, scene=scene):  # new sources compile the scene's pipelines
                r.prepare(scene)
            compiled = r.stats["pipelines"] - before
            t1 = time.perf_counter()
            image = r.render(scene)
            t2 = time.perf_counter()
            compile_s, render_s = t1 - t0, t2 - t1
            if compiled:  # lavapipe compiles a new pipeline's code at its first draw: time a second one
                image = r.render(scene)
                render_s = time.perf_counter() - t2
                compile_s += max((t2 - t1) - render_s, 0.0)
        except SceneError as e:
            return Outcome(False, scene_fault(e, snap.scene))
        except ShaderError as e:
            return Outcome(False, str(e))

        png = png8(srgb_encode(image[..., :3]))
        try:
            if self.out.lower().endswith(".png"):  # the bytes write_image would make: encode once
                with atomic_open(self.out, "wb") as f:
                    f.write(png)
            else:
                write_image(self.out, image)
        except OutputError as e:  # a full disk: said on the page and the terminal, the watch goes on
            return Outcome(False, str(e))
        figures = {"compile_ms": 1e3 * compile_s, "render_ms": 1e3 * render_s,
                   "pipelines_compiled": compiled, "width": scene.render.width, "height": scene.render.height}
        heat_png = b""
        try:
            compared, heat = self._compare(scene, snap, image)
            figures.update(compared)
            heat_png = png8(heat)
        except WgshadeError as e:
            figures["reference_fault"] = str(e)
        if self.heatmap_path and heat_png:
            with atomic_open(self.heatmap_path, "wb") as f:
                f.write(heat_png)
        return Outcome(True, status_line(changed, figures, self.out), png, heat_png, figures)

    def _compare(self, scene, snap: Snapshot, image: np.ndarray) -> tuple[dict, np.ndarray]:
        """Error figures against the raster reference (with the budget) and the exact surfaces,
        and the error / budget heatmap (H, W, 3) uint8."""

        key = _sha(repr(sorted(snap.files.items())).encode() + (snap.scene or b""))
        t0 = time.perf_counter()
        if key != self._reference_key:  # a shader edit reuses the reference of the same scene
            result = raster_reference(scene)
            budget = raster_budget(scene, result.meshes, result.fragments)
            try:

                exact = analytic_reference(scene)
            except SceneError:  # meshes have no exact surface
                exact = None
            self._reference, self._reference_key = (result, budget, exact), key
        result, budget, exact = self._reference
        frags = result.fragments
        c = compare_images(image, result.image, budget, frags.dont_care)
        ratio, bad = pixel_verdicts(image, result.image, budget, frags.dont_care)
        out = {"max_abs": c.max_abs, "rmse": c.rmse, "over_budget": c.over_budget,
               "over_budget_share": int(bad.sum()) / max(c.compared, 1),
               "coverage_mismatches": c.coverage_mismatches, "compared": c.compared}
        if exact is not None:
            both = (exact[..., 3] == 1.0) & (image[..., 3] == 1.0)
            e = np.abs(image[..., :3][both].astype(np.float64) - exact[..., :3][both])
            out["exact_max_abs"] = float(e.max()) if e.size else 0.0
            out["exact_rmse"] = float(np.sqrt(np.mean(e ** 2))) if e.size else 0.0
        out["reference_ms"] = 1e3 * (time.perf_counter() - t0)
        return out, heatmap(ratio, bad, frags.dont_care)


def status_line(changed: list[str], f: dict, out: str) -> str:
    """One line: what changed, compile and render times, the error against the reference."""
    parts = [f"{', '.join(changed) or 'nothing'}:",
             f"compile {f['compile_ms']:.0f} ms ({f['pipelines_compiled']} pipelines),",
             f"render {f['render_ms']:.1f} ms, {f['width']}x{f['height']} -> {os.path.basename(out)};"]
    if "max_abs" in f:
        verdict = "ok" if f["over_budget"] == 0 and f["coverage_mismatches"] == 0 else "OVER BUDGET"
        parts.append(f"vs raster reference: max abs {f['max_abs']:.2e}, rmse {f['rmse']:.2e}, "
                     f"pixels over budget {100 * f['over_budget_share']:.3f}% ({verdict})")
        if f["coverage_mismatches"]:
            parts[-1] += f", coverage mismatches {f['coverage_mismatches']}"
        if "exact_max_abs" in f:
            parts[-1] += f"; vs exact surfaces: max abs {f['exact_max_abs']:.2e}, rmse {f['exact_rmse']:.2e}"
        parts[-1] += f" [{f['reference_ms']:.0f} ms]"
    else:
        parts.append(f"no reference: {f.get('reference_fault', '?')}")
    return " ".join(parts)


def worker_main(conn, out: str, heatmap: str | None) -> None:
    """The worker process: one ReloadSession, one (snapshot, changed) job at a time."""

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the watcher's to handle
    try:
        session = ReloadSession(out=out, heatmap=heatmap)
        conn.send(("ready", session.renderer.adapter_description))
    except WgshadeError as e:
        conn.send(("fatal", str(e)))
        return
    while True:
        try:
            job = conn.recv()
        except EOFError:
            return
        if job is None:
            return
        snap, changed = job
        try:
            conn.send(("done", session.cycle(snap, changed)))
        except Exception as e:  # a bug must not end the watcher; say what it was
            conn.send(("done", Outcome(False, f"{snap.scene_path}: error: internal error: {type(e).__name__}: {e}")))
