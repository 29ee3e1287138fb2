"""Error against run time: each shading mode over a ladder of tessellations, timed on the GPU
and measured against the analytic reference (`wgshade sweep`)."""

from __future__ import annotations

import copy
import csv
import os
import statistics
import sys
import time
from dataclasses import dataclass

import numpy as np

from .. import Camera, Light, Material, Object, RenderSettings
from ..distributed import LocalRunner, Task
from ..errors import SceneError
from ..geometry.objects import object_meshes
from ..output import progress_bar
from ..reference import reference
from ..scene.loading import load_scene
from ..scene.model import Scene
from ..scene.validate import validate_scene
from ..writer import atomic_open

MODES = ("flat", "gouraud", "phong")
LADDER = (8, 16, 32, 64, 128)  # segments around; a torus gets [n, n // 2]
SUBDIVIDE = (1, 2)  # rounds, on the coarsest tessellation
COLUMNS = ("case", "shading", "segments", "subdivide", "triangles", "time_ms", "rmse", "max_abs", "peak_error")


@dataclass
class Row:
    case: str
    shading: str
    segments: int
    subdivide: int
    triangles: int
    time_ms: float
    rmse: float
    max_abs: float
    peak_error: float


def default_cases() -> dict[str, Scene]:
    """The lecture's case, a sharp highlight on a sphere, and a torus."""

    light = [Light(type="point", position=(1.5, 2.0, 4.0), specular=(1, 1, 1))]
    shiny = dict(diffuse=(0.7, 0.3, 0.2), specular=(0.8, 0.8, 0.8), shininess=80.0)
    size = RenderSettings(width=256, height=256)
    return {
        "sphere": Scene(render=size, lights=light, objects=[Object(shape="sphere", rotate=(90, 0, 0),
                                                                  material=Material(**shiny))],
                        source="<sweep sphere>"),
        "torus": Scene(render=size, lights=light, camera=Camera(eye=(0, -2.5, 4)),
                       objects=[Object(shape="torus", major=1.0, minor=0.4, rotate=(30, 0, 0),
                                       material=Material(**shiny))], source="<sweep torus>"),
    }


def _tessellated(scene: Scene, shading: str, segments: int, subdivide: int) -> Scene:
    s = copy.deepcopy(scene)
    for o in s.objects:
        o.shading = shading
        o.subdivide = subdivide
        if o.shape == "torus":
            o.segments = [segments, max(segments // 2, 3)]
        elif o.shape == "implicit":
            o.resolution = segments
        elif o.shape in ("sphere", "plane"):
            o.segments = segments
        elif o.shape == "parametric":
            o.segments = [segments, segments]
    return s



def sweep_row(renderer, name: str, mode: str, seg: int, k: int, scene: Scene, exact: np.ndarray,
              repeat: int) -> Row:
    """One row: ``scene`` at one tessellation, warm frames timed (median of ``repeat``) and
    measured against ``exact``, the analytic reference of its case."""
    s = validate_scene(_tessellated(scene, mode, seg, k))
    triangles = sum(m.triangles for m in object_meshes(s))
    renderer.render(s)  # warm: pipeline and geometry
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        img = renderer.render(s)
        times.append(time.perf_counter() - t)
    both = (img[..., 3] == 1) & (exact[..., 3] == 1)
    err = np.abs(img[..., :3].astype(np.float64) - exact[..., :3])[both]
    peak = np.unravel_index(np.argmax(np.where(both, exact[..., :3].sum(-1), -np.inf)), both.shape)
    return Row(name, mode, seg, k, triangles, 1e3 * statistics.median(times),
               float(np.sqrt(np.mean(err ** 2))) if err.size else 0.0,
               float(err.max()) if err.size else 0.0,
               float(np.abs(img[peak][:3].astype(np.float64) - exact[peak][:3]).max()))


def run_sweep(cases: dict[str, Scene], *, renderer=None, repeat: int = 5,
              ladder=LADDER, subdivide=SUBDIVIDE, progress=progress_bar, runner=None) -> list[Row]:
    """Render every mode at every tessellation; time warm frames (median of ``repeat``) and
    measure against the analytic reference of each case (computed once: it is exact).

    The rows run on ``runner`` (default: this process, on ``renderer``), those of one case
    and mode together (one pipeline); on several workers their times are taken side by
    side, so compare them within one run.
    """
    runner = runner or LocalRunner(renderer=renderer)
    plan = [(name, mode, seg, 0) for name in cases for mode in MODES for seg in ladder]
    plan += [(name, mode, ladder[0], k) for name in cases for mode in MODES for k in subdivide]
    exact = {name: reference(validate_scene(scene), mode="analytic") for name, scene in cases.items()}
    tasks = [Task(sweep_row, (name, mode, seg, k, cases[name], exact[name], repeat), group=(name, mode))
             for name, mode, seg, k in plan]
    rows = []
    progress(0, len(plan), "")
    for _, row in runner.imap(tasks, ordered=True):
        rows.append(row)
        progress(len(rows), len(plan), f"{row.case} {row.shading} {row.segments}"
                 + (f" +{row.subdivide}" if row.subdivide else ""))
    return rows


def pareto(rows: list[Row]) -> set[int]:
    """Indices of rows no other row beats in both time and RMSE (per case)."""
    front = set()
    for i, r in enumerate(rows):
        if not any(o.case == r.case and o.time_ms <= r.time_ms and o.rmse <= r.rmse
                   and (o.time_ms < r.time_ms or o.rmse < r.rmse) for o in rows):
            front.add(i)
    return front


def write_outputs(rows: list[Row], folder: str) -> list[str]:
    """DIR/sweep.csv, DIR/sweep.md and (with matplotlib) DIR/sweep.png; each written atomically."""

    os.makedirs(folder, exist_ok=True)
    front = pareto(rows)
    paths = []
    csv_path = os.path.join(folder, "sweep.csv")
    with atomic_open(csv_path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(COLUMNS)
        for r in rows:
            w.writerow([r.case, r.shading, r.segments, r.subdivide, r.triangles, f"{r.time_ms:.3f}",
                        f"{r.rmse:.6g}", f"{r.max_abs:.6g}", f"{r.peak_error:.6g}"])
    paths.append(csv_path)
    md_path = os.path.join(folder, "sweep.md")
    with atomic_open(md_path, "w") as f:
        f.write("| case | shading | segments | subdivide | triangles | time (ms) | RMSE | max abs | peak error | Pareto |\n")
        f.write("|---|---|---|---|---|---|---|---|---|---|\n")
        for i, r in enumerate(rows):
            f.write(f"| {r.case} | {r.shading} | {r.segments} | {r.subdivide} | {r.triangles} | {r.time_ms:.2f} | "
                    f"{r.rmse:.2e} | {r.max_abs:.2e} | {r.peak_error:.2e} | {'●' if i in front else ''} |\n")
    paths.append(md_path)
    try:
        import matplotlib  # noqa: PLC0415 (heavy: imported where first needed)

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt  # noqa: PLC0415 (heavy: imported where first needed)
    except ImportError:
        print("wgshade sweep: matplotlib is not installed (pip install 'wgshade[plot]'): no plot",
              file=sys.stderr)
        return paths
    cases = list(dict.fromkeys(r.case for r in rows))
    fig, axes = plt.subplots(1, len(cases), figsize=(6 * len(cases), 4.5), squeeze=False)
    colours = {"flat": "#c0392b", "gouraud": "#2980b9", "phong": "#27ae60"}
    for ax, case in zip(axes[0], cases, strict=False):
        for mode in MODES:
            sel = [(i, r) for i, r in enumerate(rows) if r.case == case and r.shading == mode]
            ladder = [(r.time_ms, r.rmse) for _, r in sel if r.subdivide == 0]
            sub = [(r.time_ms, r.rmse) for _, r in sel if r.subdivide > 0]
            ax.plot(*zip(*ladder, strict=False), "o-", color=colours[mode], label=f"{mode} (segments)")
            if sub:
                ax.plot(*zip(*sub, strict=False), "s--", color=colours[mode], mfc="none", label=f"{mode} (subdivide)")
            for _, r in sel:
                if r.subdivide == 0:
                    ax.annotate(str(r.segments), (r.time_ms, r.rmse), fontsize=7, xytext=(3, 3),
                                textcoords="offset points")
        fr = sorted((rows[i].time_ms, rows[i].rmse) for i in front if rows[i].case == case)
        ax.plot(*zip(*fr, strict=False), "-", color="black", lw=4, alpha=0.15, label="Pareto front")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("warm frame time, render + readback (ms)")
        ax.set_ylabel("RMSE against the analytic reference")
        ax.set_title(case)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    png_path = os.path.join(folder, "sweep.png")
    with atomic_open(png_path, "wb") as f:
        fig.savefig(f, format="png", dpi=110)
    plt.close(fig)
    paths.append(png_path)
    return paths


def sweep_scene(path: str | None) -> dict[str, Scene]:
    """The cases of ``wgshade sweep [SCENE]``."""
    if path is None:
        return default_cases()

    s = load_scene(path)
    for i, o in enumerate(s.objects):
        if o.shape not in ("plane", "sphere", "torus", "implicit"):
            raise SceneError(f"the sweep needs an analytic reference; shape {o.shape!r} has none",
                             key=f"object[{i}].shape", file=path)
    return {os.path.splitext(os.path.basename(path))[0]: s}

