"""Benchmarks against a bare wgpu-py baseline measured in the same run (medians of warm frames).

    python tools/bench.py [--size 1024] [--repeat 15]

1. Warm frame: a full-view plane with one point light, render + readback to NumPy, wgshade
   against a bare wgpu-py pipeline that evaluates the same per-pixel lighting.
2. Cold start: `wgshade render` of a 512×512 PNG in a new process, against a bare wgpu-py
   process that creates the device, compiles one pipeline, renders and writes the PNG.
3. The NumPy reference: raster and analytic modes of a 64-segment sphere at 256², and the
   derived error budget (what a CI check costs beyond the render).
4. Geometry: a 128×64 parametric sphere and a resolution-96 implicit sphere, from the scene
   to float32 triangles ready to upload.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import bare  # noqa: E402  (tools/bare.py)

BARE_SCRIPT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "bare.py")

PLANE = """
[render]
width = {size}
height = {size}
[camera]
eye = [0, 0, 5]
projection = "orthographic"
height = 2
[lighting]
global_ambient = [0.2, 0.2, 0.2]
[[light]]
type = "point"
position = [0.3, 0.2, 1.5]
[[object]]
shape = "plane"
[object.material]
specular = [1, 1, 1]
shininess = 32
"""


def warm(size: int, repeat: int, rounds: int) -> tuple[list[float], list[float]]:
    """Warm frame times of wgshade and of the bare pipeline, in one process, alternating
    ``rounds`` blocks of ``repeat`` frames so that machine noise falls on both alike."""
    import tomllib

    import wgshade

    s = wgshade.scene_from_dict(tomllib.loads(PLANE.format(size=size)))
    renderer = wgshade.Renderer()
    bare_frame = bare.make_frame(size)
    a, b = renderer.render(s), bare_frame()
    assert np.abs(a - b).max() < 1e-4, "the baseline must compute the same image"
    ws, bs = [], []
    for _ in range(rounds):
        for fn, out in ((lambda: renderer.render(s), ws), (bare_frame, bs)):
            fn()
            for _ in range(repeat):
                t = time.perf_counter()
                fn()
                out.append(time.perf_counter() - t)
    return ws, bs


def cold(cmd: list[str], repeat: int) -> list[float]:
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True)
        times.append(time.perf_counter() - t)
    return times


SPHERE = """
[render]
width = 256
height = 256
[[light]]
type = "point"
position = [2, 2, 3]
[[object]]
shape = "sphere"
segments = 64
[object.material]
specular = [1, 1, 1]
shininess = 32
"""


def reference_times(repeat: int) -> dict[str, list[float]]:
    import tomllib

    import wgshade
    from wgshade.reference.budget import raster_budget
    from wgshade.reference.raster import raster_reference

    s = wgshade.scene_from_dict(tomllib.loads(SPHERE))
    out: dict[str, list[float]] = {"raster": [], "raster + budget": [], "analytic": []}
    for _ in range(repeat):
        t = time.perf_counter()
        res = raster_reference(s)
        out["raster"].append(time.perf_counter() - t)
        raster_budget(s, res.meshes, res.fragments)
        out["raster + budget"].append(time.perf_counter() - t)
        t = time.perf_counter()
        wgshade.reference(s, mode="analytic")
        out["analytic"].append(time.perf_counter() - t)
    return out


def geometry_times(repeat: int) -> dict[str, list[float]]:
    import wgshade
    from wgshade.geometry import object_mesh

    cases = {
        "parametric 128×64": wgshade.Object(shape="parametric", x="sin(u) * cos(v)", y="sin(u) * sin(v)",
                                            z="cos(u)", u=(0.0, 3.141592653589793), v=(0.0, 6.283185307179586),
                                            segments=(128, 64)),
        "implicit, res 96": wgshade.Object(shape="implicit", f="x**2 + y**2 + z**2 - 1",
                                           bounds=((-1.2, -1.2, -1.2), (1.2, 1.2, 1.2)), resolution=96),
    }
    out: dict[str, list[float]] = {}
    for name, obj in cases.items():
        v = wgshade.validate_scene(wgshade.Scene(objects=[obj])).objects[0]
        object_mesh(v)  # first use imports scikit-image
        out[name] = []
        for _ in range(repeat):
            t = time.perf_counter()
            mesh = object_mesh(v)
            out[name].append(time.perf_counter() - t)
        out[f"{name} ({mesh.triangles} triangles)"] = out.pop(name)
    return out


def fmt(ts: list[float]) -> str:
    return f"median {1e3 * statistics.median(ts):7.1f} ms (min {1e3 * min(ts):.1f}, max {1e3 * max(ts):.1f})"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--size", type=int, default=1024)
    ap.add_argument("--repeat", type=int, default=15)
    ap.add_argument("--rounds", type=int, default=6)
    ap.add_argument("--cold-repeat", type=int, default=5)
    args = ap.parse_args()
    ws, bs = warm(args.size, args.repeat, args.rounds)
    print(f"warm {args.size}² plane, 1 point light, render + readback")
    print(f"  bare wgpu-py : {fmt(bs)}")
    print(f"  wgshade      : {fmt(ws)}")
    print(f"  ratio        : {statistics.median(ws) / statistics.median(bs):.2f}")
    with tempfile.TemporaryDirectory() as d:
        scene = os.path.join(d, "plane.toml")
        with open(scene, "w") as f:
            f.write(PLANE.format(size=512))
        wg = [sys.executable, "-m", "wgshade", "render", scene, "-o", os.path.join(d, "a.png")]
        bare_cmd = [sys.executable, BARE_SCRIPT, "512", os.path.join(d, "b.png")]
        cw, cb = [], []
        for _ in range(args.cold_repeat):
            cw += cold(wg, 1)
            cb += cold(bare_cmd, 1)
    print("cold start, new process rendering a 512² PNG")
    print(f"  bare wgpu-py : {fmt(cb)}")
    print(f"  wgshade      : {fmt(cw)}")
    print(f"  ratio        : {statistics.median(cw) / statistics.median(cb):.2f}")
    print("reference, 64-segment sphere (7 680 triangles) at 256²")
    for name, ts in reference_times(5).items():
        print(f"  {name:15s}: {fmt(ts)}")
    print("geometry, scene to float32 triangles")
    for name, ts in geometry_times(5).items():
        print(f"  {name:38s}: {fmt(ts)}")


if __name__ == "__main__":
    main()
