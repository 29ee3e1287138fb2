"""Benchmarks against a bare wgpu-py baseline measured in the same run (medians of warm frames).

    python tools/bench.py [--repeat 10] [--rounds 6] [--cold-repeat 5] [--sizes 256,512,1024,2048]

Each case runs wgshade and a hand-written wgpu-py pipeline (tools/bare.py) doing the same
per-pixel work, checked to give the same image, alternating in blocks in one process.

1. Warm frames, render + readback to NumPy: a full-view plane with one point light at 256²,
   512², 1024² and 2048²; a 64-segment sphere with three point lights at 1024²; a plane
   with 16 point lights at 1024².
2. Frame sequences (Renderer.render_frames) against the bare pipeline rewriting a uniform
   each frame: a light on a path, and the camera on an orbit (which makes wgshade set up the
   triangles' interpolation planes again every frame): time per frame.
3. Cold start: `wgshade render` of a 512×512 PNG in a new process, against a bare wgpu-py
   process that creates the device, compiles one pipeline, renders and writes the PNG.
4. The readback's share of a 2048² frame (the bare pipeline with and without the copy).
5. The NumPy reference: raster (with and without the derived budget) and analytic modes of
   a 64-segment sphere at 256² and 512²: what a CI check costs beyond the render.
6. Geometry: a 128×64 parametric sphere and a resolution-96 implicit sphere, from the scene
   to float32 triangles ready to upload.
7. OpenGL on the same Mesa (tools/gl_peer.py: moderngl, EGL, llvmpipe), the peer a user
   would pick instead: the plane at each size, and the 64-segment sphere with 3 point lights
   at 1024², Phong and Gouraud, each checked to give the same image. `--only gl` alone.
8. `wgshade batch --check` of 16 scenes at 256² (spheres and tori, Phong and Gouraud, one to
   three lights): in this process against a local Dask cluster of 2 workers, end to end (a
   new process each, the cluster's start included) and warm (the cluster already up).
   `--only batch` runs this case alone.
9. `wgshade check` of a 4 608-triangle Phong torus at 1024² in new processes: the time it
   reports for the float64 reference and its budget (goal 1.5 s), and the whole command.
   `--only reference` runs this case alone.
10. `--only gouraud`: the 3-light Gouraud sphere at 1024² as drawn, and with its shaders
   edited to light one corner of three or to leave the interpolation out (wrong images, on
   purpose), and with the sphere out of view: what those parts of the frame cost.
11. `--only threads`: renders from 1, 2 and 4 threads sharing one renderer, and from 2
   threads with a renderer each (tools/bench_threads.py).
12. `--only values`: two scenes that differ in a light's values, in turn, against one scene
   again, at 512² (tools/bench_api.py, which also times Python-built scenes).
"""

from __future__ import annotations

import argparse
import os
import resource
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


def alternate(fns: dict, repeat: int, rounds: int) -> dict[str, list[float]]:
    """Time each callable in blocks of ``repeat`` calls, ``rounds`` times, alternating, so
    that machine noise falls on all alike; one untimed call starts each block."""
    out: dict[str, list[float]] = {k: [] for k in fns}
    for _ in range(rounds):
        for name, fn in fns.items():
            fn()
            for _ in range(repeat):
                t = time.perf_counter()
                fn()
                out[name].append(time.perf_counter() - t)
    return out


# The bare pipelines interpolate with lavapipe's plane equations, anchored at the framebuffer
# origin, wgshade with its own float64 set-up; on a curved mesh's slivers the two differ by up
# to ~7e-5 at 1024² (docs/error-budget.md). A baseline that skipped a light or a term would
# differ by orders of magnitude more.
MESH_TOL = 2e-4


def _same(a: np.ndarray, b: np.ndarray, what: str, tol: float = 1e-5) -> None:
    err = float(np.abs(a - b).max())
    assert err <= tol * (1 + float(np.abs(b).max())), f"{what}: the baseline must compute the same image ({err})"


def warm(size: int, repeat: int, rounds: int) -> tuple[list[float], list[float]]:
    """Warm frames of the full-view plane: wgshade and the bare pipeline, alternating."""
    import tomllib

    import wgshade

    s = wgshade.scene_from_dict(tomllib.loads(PLANE.format(size=size)))
    renderer = _renderer()
    bare_frame = bare.make_frame(size, clear=renders_with_clear(renderer, s))
    _same(renderer.render(s), bare_frame(), f"plane {size}")
    t = alternate({"wgshade": lambda: renderer.render(s), "bare": bare_frame}, repeat, rounds)
    return t["wgshade"], t["bare"]


_RENDERER = []


def _renderer():
    import wgshade

    if not _RENDERER:
        _RENDERER.append(wgshade.Renderer())
    return _RENDERER[0]


def peer_inputs(scene) -> tuple:
    """What a hand-written peer draws for a wgshade scene of point lights without attenuation:
    the same float32 triangles, matrices and colour products (formed on the host, as wgshade
    does). Returns (object, size, positions, normals, faces, view-projection, eye, base colour,
    [(position, ρd·Id, ρs·Is)], shininess)."""
    from wgshade.geometry.camera import view_projection
    from wgshade.geometry.objects import object_mesh
    from wgshade.scene.validate import validate_scene

    s = validate_scene(scene)
    (obj,) = s.objects
    mesh = object_mesh(obj)
    m = obj.material
    base = np.add(m.emission, np.multiply(m.ambient, s.lighting.global_ambient))
    lights = [(l.position, np.multiply(m.diffuse, l.diffuse), np.multiply(m.specular, l.specular)) for l in s.lights]
    vp = view_projection(s.camera, s.render.width, s.render.height)
    return (obj, s.render.width, mesh.positions, mesh.normals, mesh.faces, vp, s.camera.eye, base, lights,
            m.shininess)


def renders_with_clear(renderer, scene) -> bool:
    """Whether wgshade clears the colour target for ``scene`` (it does not where a lone plane
    covers every pixel): the peers do the same."""
    before = renderer.stats["clears_left_out"]
    renderer.render(scene)
    return renderer.stats["clears_left_out"] == before


def peer_culls(scene) -> bool:
    """Whether the peers cull back faces: where wgshade does, the same work
    (:func:`wgshade.geometry.objects.back_faces_hidden`)."""
    from wgshade.geometry.camera import view_projection
    from wgshade.geometry.objects import back_faces_hidden, object_mesh
    from wgshade.scene.validate import validate_scene

    s = validate_scene(scene)
    vp = view_projection(s.camera, s.render.width, s.render.height)
    return all(o.cull and back_faces_hidden(object_mesh(o), vp) for o in s.objects)


def peer_tests_depth(scene) -> bool:
    """Whether the peers test depth: not where wgshade leaves it out, for a lone plane or a
    lone convex solid whose back faces are culled (:func:`wgshade.geometry.objects.convex_solid`)."""
    from wgshade.geometry.objects import object_mesh
    from wgshade.scene.validate import validate_scene

    objects = validate_scene(scene).objects
    if len(objects) != 1:
        return True
    return not (objects[0].shape == "plane" or (peer_culls(scene) and object_mesh(objects[0]).convex))


def bare_for(scene, device=None):
    """The bare mesh pipeline for ``scene`` (:func:`peer_inputs`), hand-written WGSL."""
    _, *inputs = peer_inputs(scene)
    depth = peer_tests_depth(scene)  # without a depth test, the peers narrow their clear as wgshade does
    return bare.make_mesh_frame(*inputs, depth=depth, device=device, cull=peer_culls(scene), narrowed=not depth)


def mesh_case(text: str, repeat: int, rounds: int) -> dict[str, list[float]]:
    import tomllib

    import wgshade

    s = wgshade.scene_from_dict(tomllib.loads(text))
    renderer = _renderer()
    frame = bare_for(s)[0]
    _same(renderer.render(s), frame(), text.split("\n")[1], MESH_TOL if s.objects[0].shape != "plane" else 1e-5)
    return alternate({"wgshade": lambda: renderer.render(s), "bare": frame}, repeat, rounds)


def sequence_case(frames: int, rounds: int, *, camera: bool = False) -> dict[str, list[float]]:
    """Frame sequences: wgshade's render_frames (a light on a path, or with ``camera`` the
    eye on an orbit, which sets up the triangles again every frame) against the bare
    pipeline rewriting its light or camera uniform each frame; seconds per frame."""
    import tomllib

    import wgshade
    from wgshade.geometry.camera import view_projection
    from wgshade.scene.animation import frame_scenes

    s = wgshade.scene_from_dict(tomllib.loads(CAMERA_SEQUENCE if camera else SEQUENCE))
    renderer = _renderer()
    scenes = frame_scenes(s, frames)
    frame, set_light, set_camera = bare_for(scenes[0])
    if camera:
        w, h = scenes[0].render.width, scenes[0].render.height
        path = [(view_projection(f.camera, w, h), f.camera.eye) for f in scenes]
        step = lambda p: set_camera(*p)  # noqa: E731
    else:
        path = [f.lights[0].position for f in scenes]
        step = lambda p: set_light(0, p)  # noqa: E731
    out: dict[str, list[float]] = {"wgshade": [], "bare": []}
    list(renderer.render_frames(s, 2))  # warm
    for _ in range(rounds):
        t = time.perf_counter()
        for ours in renderer.render_frames(s, frames):  # noqa: B007 (the last frame is checked below)
            pass
        out["wgshade"].append((time.perf_counter() - t) / frames)
        t = time.perf_counter()
        for p in path:
            step(p)
            theirs = frame()
        out["bare"].append((time.perf_counter() - t) / frames)
    _same(ours, theirs, "the last frame of the sequence", MESH_TOL)
    return out


def _sequence_scene(size: int, camera: bool = False):
    import tomllib  # noqa: PLC0415

    import wgshade  # noqa: PLC0415

    text = (CAMERA_SEQUENCE if camera else SEQUENCE).replace("width = 512", f"width = {size}").replace(
        "height = 512", f"height = {size}")
    return wgshade.scene_from_dict(tomllib.loads(text))


def _cpu_seconds() -> float:
    """CPU time of this process so far, every thread's (lavapipe's rasterizer threads too)."""
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def throughput_case(frames: int, rounds: int, *, camera: bool = False, size: int = 512) -> dict[str, list[float]]:
    """A float32 frame sequence through render_frames (frame k+1 drawn while frame k is read
    back and used) against the same frames rendered one at a time. Seconds per frame, and
    the CPU seconds per frame of the sequence ("sequence cpu"): no schedule on C cores can
    take less than cpu / C a frame, which bounds what overlapping can gain. And two renderers
    (two devices, so two lavapipe queues) each rendering every other frame one at a time, in
    two threads: frames overlapping across devices instead of in one queue."""
    import threading  # noqa: PLC0415

    import wgshade  # noqa: PLC0415
    from wgshade.scene.animation import frame_scenes  # noqa: PLC0415

    s = _sequence_scene(size, camera)
    renderer, other = _renderer(), wgshade.Renderer()
    scenes = frame_scenes(s, frames)
    out: dict[str, list[float]] = {"sequence": [], "one at a time": [], "sequence cpu": [], "two renderers": []}
    list(renderer.render_frames(s, 2))  # warm
    list(other.render_frames(s, 2))

    def every_other(r, first: int) -> None:
        for f in scenes[first::2]:
            r.render(f)

    for _ in range(rounds):
        t, cpu = time.perf_counter(), _cpu_seconds()
        for _image in renderer.render_frames(s, frames):
            pass
        out["sequence"].append((time.perf_counter() - t) / frames)
        out["sequence cpu"].append((_cpu_seconds() - cpu) / frames)
        t = time.perf_counter()
        for f in scenes:
            renderer.render(f)
        out["one at a time"].append((time.perf_counter() - t) / frames)
        t = time.perf_counter()
        threads = [threading.Thread(target=every_other, args=(r, i)) for i, r in enumerate((renderer, other))]
        for th in threads:
            th.start()
        for th in threads:
            th.join()
        out["two renderers"].append((time.perf_counter() - t) / frames)
    return out


def png_sequence_case(frames: int, rounds: int, size: int = 2048) -> dict[str, list[float]]:
    """A frame sequence to numbered PNGs, end to end: as before this version (each frame
    rendered in float32, encoded to sRGB on the host and written, one after another) against
    now (8-bit sRGB encoded on the device, frames pipelined, PNGs written by a writer thread);
    and the parts: render + readback in float32 and in 8 bits, and the encoding from each."""
    from wgshade.output import png8, srgb_encode, write_image, write_sequence  # noqa: PLC0415
    from wgshade.scene.animation import frame_scenes  # noqa: PLC0415

    s = _sequence_scene(size)
    renderer = _renderer()
    scenes = frame_scenes(s, frames)
    keys = ("before", "now", "render float32", "render 8-bit", "encode from float32", "encode from 8-bit")
    out: dict[str, list[float]] = {k: [] for k in keys}
    with tempfile.TemporaryDirectory() as d:
        list(renderer.render_frames(s, 2, srgb8=True))  # warm
        for _ in range(rounds):
            t = time.perf_counter()
            for i, f in enumerate(scenes):
                write_image(os.path.join(d, f"b_{i:04d}.png"), renderer.render(f))
            out["before"].append((time.perf_counter() - t) / frames)
            t = time.perf_counter()
            write_sequence(os.path.join(d, "n.png"), renderer.render_frames(s, frames, srgb8=True), frames, fps=12)
            out["now"].append((time.perf_counter() - t) / frames)
            t = time.perf_counter()
            floats = [renderer.render(f) for f in scenes[:2]]
            out["render float32"].append((time.perf_counter() - t) / 2)
            t = time.perf_counter()
            eights = [renderer.render(f, srgb8=True) for f in scenes[:2]]
            out["render 8-bit"].append((time.perf_counter() - t) / 2)
            t = time.perf_counter()
            for img in floats:
                png8(srgb_encode(img[..., :3]))
            out["encode from float32"].append((time.perf_counter() - t) / 2)
            t = time.perf_counter()
            for img in eights:
                png8(img)
            out["encode from 8-bit"].append((time.perf_counter() - t) / 2)
    return out


def specialization_case(text: str, repeat: int, rounds: int, compiles: int = 3) -> dict[str, list[float]]:
    """The scene's specialized pipelines against every feature compiled in (the debug switch
    Renderer(specialize=False)): warm frame times, alternating, and compile times (a fresh
    renderer's prepare() plus the first draw, where lavapipe compiles, less a warm frame, at 16²)."""
    import tomllib

    import wgshade

    s = wgshade.scene_from_dict(tomllib.loads(text))
    tiny = wgshade.scene_from_dict(tomllib.loads(text.replace("width = 1024", "width = 16").replace(
        "height = 1024", "height = 16")))  # compiling does not depend on the size; a 16² frame costs ~nothing
    out: dict[str, list[float]] = {"compile specialized": [], "compile every feature": []}
    for _ in range(compiles):
        for name, spec in (("compile specialized", True), ("compile every feature", False)):
            r = wgshade.Renderer(specialize=spec)
            t = time.perf_counter()
            r.prepare(tiny)
            r.render(tiny)
            first = time.perf_counter() - t
            t = time.perf_counter()
            r.render(tiny)
            out[name].append(first - (time.perf_counter() - t))
    a, b = _renderer(), wgshade.Renderer(specialize=False)
    _same(a.render(s), b.render(s), "every feature")
    out.update(alternate({"specialized": lambda: a.render(s), "every feature": lambda: b.render(s)}, repeat, rounds))
    return out


def pygfx_frames() -> dict | None:
    """The peer: the same sphere and lights in pygfx's offscreen renderer, at its default
    settings (which supersample) and at one sample per pixel without anti-aliasing; a
    callable per setting that draws a frame and returns it as an array."""
    try:
        import pygfx as gfx
        from rendercanvas.offscreen import RenderCanvas
    except ImportError:
        return None
    out = {}
    for name, kw in (("pygfx, defaults", {}),
                     ("pygfx, 1 sample per pixel", dict(pixel_scale=1, pixel_filter="nearest", ppaa="none"))):
        canvas = RenderCanvas(size=(1024, 1024), pixel_ratio=1)
        renderer = gfx.renderers.WgpuRenderer(canvas, **kw)
        scene = gfx.Scene()
        # its front faces only, and no depth test: as wgshade draws a lone convex solid
        scene.add(gfx.Mesh(gfx.sphere_geometry(1, 64, 32), gfx.MeshPhongMaterial(color=(0.8, 0.8, 0.8), shininess=32,
                                                                                   side="front", depth_test=False)))
        for pos in ((2, 2, 3), (-3, 1, 2), (0, -3, 2)):
            light = gfx.PointLight()
            light.local.position = pos
            scene.add(light)
        camera = gfx.PerspectiveCamera(45, 1)
        camera.local.position = (0, 0, 5)
        canvas.request_draw(lambda renderer=renderer, scene=scene, camera=camera: renderer.render(scene, camera))
        out[name] = lambda canvas=canvas: np.asarray(canvas.draw())
    return out


def readback_share(size: int, repeat: int, rounds: int) -> dict[str, list[float]]:
    """The bare pipeline with and without the copy to NumPy: what the readback costs."""
    import tomllib

    import wgshade

    s = wgshade.scene_from_dict(tomllib.loads(PLANE.format(size=size)))
    frame = bare_for(s)[0]
    return alternate({"with readback": frame, "render only": lambda: frame(readback=False)}, repeat, rounds)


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


SPHERE3 = """
[render]
width = {size}
height = {size}
[[light]]
type = "point"
position = [2, 2, 3]
[[light]]
type = "point"
position = [-3, 1, 2]
diffuse = [0.3, 0.3, 0.6]
[[light]]
type = "point"
position = [0, -3, 2]
diffuse = [0.5, 0.2, 0.2]
specular = [0.5, 0.5, 0.5]
[[object]]
shape = "sphere"
segments = 64
[object.material]
specular = [1, 1, 1]
shininess = 32
"""

LIGHTS16 = PLANE.split("[[light]]")[0] + "".join(
    f"[[light]]\ntype = \"point\"\nposition = [{0.8 * np.cos(a):.4f}, {0.8 * np.sin(a):.4f}, 1.0]\n"
    f"diffuse = [0.06, 0.06, 0.06]\nspecular = [0.1, 0.1, 0.1]\n"
    for a in np.linspace(0, 2 * np.pi, 16, endpoint=False)) + "[[object]]" + PLANE.split("[[object]]")[1]


def _orbit_of(key: str, axis: str = "[0, 1, 0]") -> str:
    """The 3-light sphere at 512², ``key`` turning a full orbit over 30 frames."""
    return SPHERE3.format(size=512) + f"""
[animation]
frames = 30
[[animation.path]]
key = "{key}"
orbit = 360
axis = {axis}
"""


SEQUENCE = _orbit_of("light[0].position", "[0, 0, 1]")
CAMERA_SEQUENCE = _orbit_of("camera.eye")


def torus_check_scene() -> str:
    """docs/orbit.toml's Phong torus as one frame at 1024², with 48×48 segments: 4 608 triangles."""
    with open(os.path.join(os.path.dirname(BARE_SCRIPT), "..", "docs", "orbit.toml")) as f:
        text = f.read().split("[animation]")[0]
    out = text.replace("width = 128", "width = 1024").replace("height = 128", "height = 1024").replace(
        'shading = "phong"', 'shading = "phong"\nsegments = [48, 48]')
    assert out.count("1024") == 2 and "segments" in out, "docs/orbit.toml changed: update torus_check_scene"
    return out


def check_times(runs: int) -> dict[str, list[float]]:
    """`wgshade check` of :func:`torus_check_scene`, each run a new process (the reference's first run in a
    process is the one a check pays): the reference and budget it reports, and the command."""
    import re

    out: dict[str, list[float]] = {"reference and budget": [], "whole command": []}
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "torus.toml")
        with open(path, "w") as f:
            f.write(torus_check_scene())
        for _ in range(runs):
            t = time.perf_counter()
            done = subprocess.run([sys.executable, "-m", "wgshade", "check", path], capture_output=True, text=True,
                                  check=True)
            out["whole command"].append(time.perf_counter() - t)
            out["reference and budget"].append(float(re.search(r"reference ([\d.]+) ms", done.stdout)[1]) / 1e3)
    return out


def print_check(runs: int) -> None:
    t = check_times(runs)
    print("\n| `wgshade check`, 4 608-triangle Phong torus, 1024², new processes | time | goal |\n|---|---|---|")
    print(f"| the float64 reference and its budget | {fmt(t['reference and budget'])} | 1.5 s |")
    print(f"| the whole command (start, device, compile, render, reference, comparison) | "
          f"{fmt(t['whole command'])} | |")


def reference_times(repeat: int, size: int = 256) -> dict[str, list[float]]:
    import tomllib

    import wgshade
    from wgshade.reference.budget import raster_budget
    from wgshade.reference.raster import raster_reference

    s = wgshade.scene_from_dict(tomllib.loads(SPHERE.replace("256", str(size))))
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
    from wgshade.geometry import objects
    from wgshade.geometry.objects import object_mesh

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
        made, again = [], []
        for _ in range(repeat):
            objects._OBJECT_SPACE.clear()  # made anew: the shapes of the last frames are kept
            t = time.perf_counter()
            mesh = object_mesh(v)
            made.append(time.perf_counter() - t)
            t = time.perf_counter()
            object_mesh(v)
            again.append(time.perf_counter() - t)
        out[f"{name} ({mesh.triangles} triangles)"] = made
        out[f"{name}, the same shape again (kept from the frame before)"] = again
    return out


def gl_for(scene, shading: str = "phong"):
    """The moderngl peer for ``scene`` (:func:`peer_inputs`), in GLSL."""
    import gl_peer  # noqa: PLC0415 (needs moderngl, the [bench] extra)

    _, *inputs = peer_inputs(scene)
    depth = peer_tests_depth(scene)
    return gl_peer.make_mesh_frame(*inputs, shading=shading, cull=peer_culls(scene), depth=depth, narrowed=not depth)


def gl_cases(sizes: list[int], repeat: int, rounds: int, sphere: int = 1024) -> list[tuple[str, dict[str, list[float]]]]:
    """wgshade against moderngl on llvmpipe (OpenGL, the same Mesa), each checked to give the
    same image first: the plane at each size, and the 64-segment sphere with 3 point lights at
    1024², Phong and Gouraud. wgshade both copies its frame out (the default) and lends it
    (``copy=False``: a read-only array, as moderngl's frame over the bytes glReadPixels wrote)."""
    import tomllib  # noqa: PLC0415

    import gl_peer  # noqa: PLC0415

    import wgshade  # noqa: PLC0415

    renderer = _renderer()
    out = []
    for size in sizes:
        s = wgshade.scene_from_dict(tomllib.loads(PLANE.format(size=size)))
        gl = gl_peer.make_plane_frame(size, clear=renders_with_clear(renderer, s))
        _same(renderer.render(s), gl(), f"moderngl plane {size}")
        t = alternate({"wgshade": lambda s=s: renderer.render(s), "lent": lambda s=s: renderer.render(s, copy=False),
                       "moderngl": gl}, repeat if size < 2048 else max(3, repeat // 3), rounds)
        out.append((f"plane, 1 point light, {size}²", t))
    for shading in ("phong", "gouraud"):
        text = SPHERE3.format(size=sphere).replace('segments = 64', f'segments = 64\nshading = "{shading}"')
        s = wgshade.scene_from_dict(tomllib.loads(text))
        gl = gl_for(s, shading)
        _same(renderer.render(s), gl(), f"moderngl sphere {shading}", MESH_TOL)
        t = alternate({"wgshade": lambda s=s: renderer.render(s), "lent": lambda s=s: renderer.render(s, copy=False),
                       "moderngl": gl}, repeat, rounds)
        out.append((f"64-segment sphere, 3 point lights, {shading}, {sphere}²", t))
    return out


def print_gl(sizes: list[int], repeat: int, rounds: int) -> None:
    try:
        import gl_peer  # noqa: PLC0415

        name = gl_peer.renderer_name()
    except ImportError:
        print("\nmoderngl is not installed (pip install 'wgshade[bench]'): no OpenGL figures")
        return
    print(f"\n| against OpenGL ({name}), float32 render + readback | moderngl | wgshade | ratio "
          "| wgshade, `copy=False` | ratio | goal |\n|---|---|---|---|---|---|---|")
    for case, t in gl_cases(sizes, repeat, rounds):
        gl = statistics.median(t["moderngl"])
        print(f"| {case} | {fmt(t['moderngl'])} | {fmt(t['wgshade'])} | {statistics.median(t['wgshade']) / gl:.2f} "
              f"| {fmt(t['lent'])} | {statistics.median(t['lent']) / gl:.2f} | 1.0 |", flush=True)


def batch_scenes(folder: str, count: int = 16, size: int = 256) -> list[str]:
    """``count`` scenes: spheres and tori, Phong and Gouraud, one to three point lights."""
    paths = []
    for i in range(count):
        torus = 'shape = "torus"\nmajor = 0.8\nminor = 0.35\nrotate = [50, 0, 0]'
        shape = 'shape = "sphere"\nsegments = 48' if i % 2 else torus
        lights = "".join(f"[[light]]\ntype = \"point\"\nposition = [{1.5 - k}, 2.0, {3.0 + 0.1 * i}]\n"
                         f"diffuse = [0.6, 0.6, 0.6]\nspecular = [0.5, 0.5, 0.5]\n" for k in range(1 + i % 3))
        text = (f"[render]\nwidth = {size}\nheight = {size}\n{lights}[[object]]\n{shape}\n"
                f"shading = \"{'gouraud' if i % 4 == 3 else 'phong'}\"\n"
                f"[object.material]\nspecular = [0.6, 0.6, 0.6]\nshininess = {16 + 8 * (i % 2)}\n")
        paths.append(os.path.join(folder, f"scene{i:02d}.toml"))
        with open(paths[-1], "w") as f:
            f.write(text)
    return paths


def batch_case(rounds: int) -> dict[str, list[float]]:
    """`batch --check` of 16 scenes at 256²: serial and on 2 local Dask workers."""
    from wgshade.distributed import LocalRunner  # noqa: PLC0415 (after the baseline's imports)
    from wgshade.distributed.cluster import DaskRunner  # noqa: PLC0415
    from wgshade.verify.batch import run_batch  # noqa: PLC0415

    out: dict[str, list[float]] = {k: [] for k in ("serial, new process", "2 workers, new process",
                                                   "serial, warm", "2 workers, warm")}
    with tempfile.TemporaryDirectory() as d:
        paths = batch_scenes(d)
        for r in range(rounds):
            for name, extra in (("serial, new process", []), ("2 workers, new process", ["--workers", "2"])):
                t = time.perf_counter()
                subprocess.run([sys.executable, "-m", "wgshade", "batch", *paths, "-o", os.path.join(d, f"o{r}"),
                                "--check", *extra], check=True, capture_output=True)
                out[name].append(time.perf_counter() - t)
        quiet = lambda *a: None  # noqa: E731
        local = LocalRunner()
        run_batch(paths, os.path.join(d, "w"), check=True, runner=local, progress=quiet)
        with DaskRunner(workers=2) as cluster:
            run_batch(paths, os.path.join(d, "w"), check=True, runner=cluster, progress=quiet)
            for _ in range(rounds):
                for name, runner in (("serial, warm", local), ("2 workers, warm", cluster)):
                    t = time.perf_counter()
                    run_batch(paths, os.path.join(d, "w"), check=True, runner=runner, progress=quiet)
                    out[name].append(time.perf_counter() - t)
    return out


def print_pygfx(repeat: int) -> None:
    """The same sphere and lights in pygfx against wgshade's float32 frame (copied and lent)
    and its 8-bit sRGB frame (what pygfx returns), alternating in one run; pygfx's
    supersampled default, at about a second a frame, is timed on its own after."""
    import tomllib  # noqa: PLC0415

    import wgshade  # noqa: PLC0415

    peer = pygfx_frames()
    if peer is None:
        print("\npygfx is not installed (pip install 'wgshade[bench]'): no peer figures")
        return
    s = wgshade.scene_from_dict(tomllib.loads(SPHERE3.format(size=1024)))
    renderer = _renderer()
    one = "pygfx, 1 sample per pixel"
    t = alternate({"float32": lambda: renderer.render(s), "lent": lambda: renderer.render(s, copy=False),
                   "8-bit": lambda: renderer.render(s, srgb8=True), one: peer[one]}, repeat, 3)
    t["pygfx, defaults"] = alternate({"d": peer["pygfx, defaults"]}, max(2, repeat // 3), 1)["d"]
    mine = {k: statistics.median(t[k]) for k in ("float32", "lent", "8-bit")}
    print("\n| peer, 64-segment sphere, 3 point lights, 1024² | frame | wgshade float32 / this "
          "| float32, `copy=False` / this | 8-bit / this |\n|---|---|---|---|---|")
    print(f"| wgshade, float32 RGBA to NumPy | {fmt(t['float32'])} | | | |")
    print(f"| wgshade, the same, `copy=False` | {fmt(t['lent'])} | | | |")
    print(f"| wgshade, 8-bit sRGB to NumPy (`srgb8=True`) | {fmt(t['8-bit'])} | | | |")
    for name in ("pygfx, defaults", one):
        theirs = statistics.median(t[name])
        print(f"| {name} (8-bit RGBA to NumPy) | {fmt(t[name])} | {mine['float32'] / theirs:.2f} "
              f"| {mine['lent'] / theirs:.2f} | {mine['8-bit'] / theirs:.2f} |", flush=True)


def print_throughput(rounds: int) -> None:
    cores = len(os.sched_getaffinity(0))
    print("\n| frame sequence, sphere, 3 lights, float32, per frame | one at a time | render_frames | "
          f"throughput gain | CPU a frame (all threads) | most gain on {cores} cores | two renderers in two threads | goal |"
          "\n|---|---|---|---|---|---|---|---|")
    for label, kw in (("a light on a path, 512², 30 frames", {}),
                      ("the camera on an orbit, 512², 30 frames", {"camera": True})):
        t = throughput_case(30, rounds, **kw)
        one, cpu = statistics.median(t["one at a time"]), statistics.median(t["sequence cpu"])
        gain = one / statistics.median(t["sequence"])
        print(f"| {label} | {fmt(t['one at a time'])} | {fmt(t['sequence'])} | {gain:.2f}× | "
              f"{fmt(t['sequence cpu'])} | {one / (cpu / cores):.2f}× | "
              f"{fmt(t['two renderers'])}, {one / statistics.median(t['two renderers']):.2f}× | 1.5× |", flush=True)
    t = png_sequence_case(8, rounds)
    m = {k: statistics.median(v) for k, v in t.items()}
    print("\n| 2048² sequence to numbered PNGs, 8 frames, per frame | before | now | gain | goal |\n|---|---|---|---|---|")
    print(f"| end to end | {fmt(t['before'])} | {fmt(t['now'])} | {m['before'] / m['now']:.2f}× | 1.5× |")
    print(f"| render + readback (float32, then 8-bit on the device) | {fmt(t['render float32'])} | "
          f"{fmt(t['render 8-bit'])} | {m['render float32'] / m['render 8-bit']:.2f}× | |")
    print(f"| encoding (sRGB on the host + PNG, then PNG alone) | {fmt(t['encode from float32'])} | "
          f"{fmt(t['encode from 8-bit'])} | {m['encode from float32'] / m['encode from 8-bit']:.2f}× | |", flush=True)


def culling_case(sizes: list[int], repeat: int, rounds: int, frames: int = 30) -> list[tuple[str, dict[str, list[float]]]]:
    """wgshade with back faces culled where they are hidden (the default) against
    ``Renderer(cull=False)``, each checked to give the same image: single frames of the
    3-light sphere (Phong and Gouraud), and the orbit's frames through render_frames."""
    import tomllib  # noqa: PLC0415

    import wgshade  # noqa: PLC0415

    culled, every = _renderer(), wgshade.Renderer(cull=False)
    out = []
    for shading in ("phong", "gouraud"):
        for size in sizes:
            text = SPHERE3.format(size=size).replace("segments = 64", f'segments = 64\nshading = "{shading}"')
            s = wgshade.scene_from_dict(tomllib.loads(text))
            _same(culled.render(s), every.render(s), f"culled sphere {shading} {size}", 0.0)
            out.append((f"sphere, {shading}, {size}²", alternate(
                {"culled": lambda s=s: culled.render(s), "every face": lambda s=s: every.render(s)}, repeat, rounds)))
    orbit = wgshade.scene_from_dict(tomllib.loads(CAMERA_SEQUENCE))
    per_frame: dict[str, list[float]] = {"culled": [], "every face": []}
    for _ in range(max(3, rounds // 2)):
        for name, r in (("culled", culled), ("every face", every)):
            t = time.perf_counter()
            for _ in r.render_frames(orbit, frames):
                pass
            per_frame[name].append((time.perf_counter() - t) / frames)
    out.append(("the orbit, 512², render_frames, per frame", per_frame))
    return out


def print_culling(sizes: list[int], repeat: int, rounds: int) -> None:
    print("\n| 64-segment sphere, 3 point lights | every face drawn | back faces culled | gain |\n|---|---|---|---|")
    for label, t in culling_case(sizes, repeat, rounds):
        gain = statistics.median(t["every face"]) / statistics.median(t["culled"])
        print(f"| {label} | {fmt(t['every face'])} | {fmt(t['culled'])} | {gain:.2f}× |", flush=True)


GOURAUD_VARIANTS = {  # wrong images on purpose: what each part of Gouraud's shaders costs
    "one corner lit of three": [("    v.c1 = shade(in.p1, n1);\n    v.c2 = shade(in.p2, n2);\n",
                                 "    v.c1 = v.c0 + n1;\n    v.c2 = v.c0 + n2;\n")],
    "no interpolation (the first corner's colour)": [
        ("    let b = plane_weights(in.clip.xy, v.anchor, v.w0, v.w1, v.w2);\n", ""),
        ("    return vec4<f32>(mix3(b, v.c0, v.c1, v.c2), 1.0);\n", "    return vec4<f32>(v.c0, 1.0);\n")],
}


def gouraud_costs(rounds: int, repeat: int = 5, size: int = 1024) -> dict[str, list[float]]:
    """The 3-light Gouraud sphere with `copy=False`, as wgshade draws it and with its shaders
    edited (:data:`GOURAUD_VARIANTS`, on a copy of the built-in WGSL given as ``shader_dir``):
    how much of the frame the vertex stage's three corners and the fragment's weights take."""
    import shutil  # noqa: PLC0415
    import tomllib  # noqa: PLC0415

    import wgshade  # noqa: PLC0415
    from wgshade.shading.compose import builtin_shader_dir  # noqa: PLC0415

    text = SPHERE3.format(size=size).replace("segments = 64", 'segments = 64\nshading = "gouraud"')
    scene = wgshade.validate_scene(wgshade.scene_from_dict(tomllib.loads(text)))
    with tempfile.TemporaryDirectory() as d:
        renderers = {"as drawn": _renderer()}
        for name, edits in GOURAUD_VARIANTS.items():
            folder = os.path.join(d, str(len(renderers)))
            shutil.copytree(builtin_shader_dir(), folder)
            path = os.path.join(folder, "vertex_lit.wgsl")
            with open(path) as f:
                code = f.read()
            for old, new in edits:
                assert old in code, f"vertex_lit.wgsl changed: update GOURAUD_VARIANTS ({name})"
                code = code.replace(old, new)
            with open(path, "w") as f:
                f.write(code)
            renderers[name] = wgshade.Renderer(shader_dir=folder)
        images = {name: r.render(scene) for name, r in renderers.items()}
        assert all(not np.array_equal(images["as drawn"], im) for name, im in images.items() if name != "as drawn")
        away = wgshade.validate_scene(wgshade.scene_from_dict(tomllib.loads(text.replace(
            "segments = 64", "segments = 64\ntranslate = [100, 0, 0]"))))
        assert renderers["as drawn"].render(away)[..., 3].max() == 0.0
        fns = {name: (lambda r=r: r.render(scene, copy=False)) for name, r in renderers.items()}
        fns["nothing drawn: the sphere out of view (the pass, its copy and the map)"] = \
            lambda: renderers["as drawn"].render(away, copy=False)
        return alternate(fns, repeat, rounds)


def print_gouraud(rounds: int) -> None:
    t = gouraud_costs(rounds)
    base = statistics.median(t["as drawn"])
    print("\n| 64-segment sphere, 3 point lights, Gouraud, 1024², `copy=False` | frame | / as drawn |\n|---|---|---|")
    for name, ts in t.items():
        print(f"| {name} | {fmt(ts)} | {statistics.median(ts) / base:.3f} |")


def print_batch(rounds: int) -> None:
    t = batch_case(rounds)
    print("\n| batch --check, 16 scenes at 256² | in this process | 2 Dask workers | speed-up |\n|---|---|---|---|")
    for kind in ("new process", "warm"):
        a, b = t[f"serial, {kind}"], t[f"2 workers, {kind}"]
        print(f"| {kind} | {fmt(a)} | {fmt(b)} | {statistics.median(a) / statistics.median(b):.2f}× |", flush=True)


def fmt(ts: list[float]) -> str:
    return f"{1e3 * statistics.median(ts):.1f} ms ({1e3 * min(ts):.1f}–{1e3 * max(ts):.1f})"


def row(case: str, t: dict[str, list[float]], goal: str = "") -> str:
    ratio = statistics.median(t["wgshade"]) / statistics.median(t["bare"])
    return f"| {case} | {fmt(t['bare'])} | {fmt(t['wgshade'])} | {ratio:.2f} | {goal} |"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=10, help="timed frames per block")
    ap.add_argument("--rounds", type=int, default=6, help="alternating blocks per case")
    ap.add_argument("--cold-repeat", type=int, default=5)
    ap.add_argument("--sizes", default="256,512,1024,2048")
    ap.add_argument("--only", choices=("batch", "gl", "throughput", "pygfx", "reference", "culling", "gouraud",
                                       "threads", "values"),
                    help="run one case alone")
    args = ap.parse_args()
    os.environ.setdefault("XDG_RUNTIME_DIR", "/tmp")
    sizes = [int(x) for x in args.sizes.split(",")]
    if args.only == "batch":
        print_batch(max(3, args.rounds // 2))
        return
    if args.only == "gl":
        print_gl(sizes, args.repeat, args.rounds)
        return
    if args.only == "throughput":
        print_throughput(max(3, args.rounds // 2))
        return
    if args.only == "pygfx":
        print_pygfx(max(3, args.repeat // 2))
        return
    if args.only == "reference":
        print_check(args.cold_repeat)
        return
    if args.only == "gouraud":
        print_gouraud(args.rounds)
        return
    if args.only == "threads":
        from bench_threads import print_threads

        print_threads(rounds=max(3, args.rounds // 2))
        return
    if args.only == "values":
        from bench_api import print_values

        print_values(rounds=args.rounds)
        return
    if args.only == "culling":
        print_culling([s for s in sizes if s <= 1024], args.repeat, args.rounds)
        return
    rows = ["| case | bare wgpu-py | wgshade | ratio | goal |", "|---|---|---|---|---|"]
    goals = {256: "1.5", 1024: "1.3"}
    for size in (int(x) for x in args.sizes.split(",")):
        ws, bs = warm(size, args.repeat if size < 2048 else max(3, args.repeat // 3), args.rounds)
        rows.append(row(f"plane, 1 point light, {size}², render + readback", {"wgshade": ws, "bare": bs},
                        goals.get(size, "")))
        print(rows[-1], flush=True)
    rows.append(row("64-segment sphere, 3 point lights, 1024²", mesh_case(SPHERE3.format(size=1024), args.repeat,
                                                                             args.rounds)))
    print(rows[-1], flush=True)
    rows.append(row("plane, 16 point lights, 1024²", mesh_case(LIGHTS16.format(size=1024), args.repeat, args.rounds)))
    print(rows[-1], flush=True)
    rows.append(row("frame sequence (render_frames), sphere, 3 lights, 512², per frame",
                    sequence_case(30, max(3, args.rounds)), "1.3"))
    print(rows[-1], flush=True)
    rows.append(row("frame sequence, the camera on an orbit (triangles set up every frame), 512², per frame",
                    sequence_case(30, max(3, args.rounds), camera=True)))
    print(rows[-1], flush=True)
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
    rows.append(row("cold start: new process, one 512² PNG", {"wgshade": cw, "bare": cb}, "1.3"))
    print(rows[-1], flush=True)
    print("\n".join(rows))
    print("\n| specialization pays, 1024² | frame: specialized | frame: every feature | compile: specialized "
          "| compile: every feature |\n|---|---|---|---|---|")
    for case, text in (("plane, 1 point light", PLANE.format(size=1024)),
                       ("sphere, 3 point lights", SPHERE3.format(size=1024)),
                       ("plane, 16 point lights", LIGHTS16.format(size=1024))):
        t = specialization_case(text, max(3, args.repeat // 2), max(2, args.rounds // 2))
        print(f"| {case} | {fmt(t['specialized'])} | {fmt(t['every feature'])} | {fmt(t['compile specialized'])} "
              f"| {fmt(t['compile every feature'])} |", flush=True)
    print_pygfx(max(3, args.repeat // 2))
    rb = readback_share(2048, max(3, args.repeat // 3), args.rounds)
    full, render = statistics.median(rb["with readback"]), statistics.median(rb["render only"])
    print(f"\nreadback at 2048² (bare pipeline): frame {1e3 * full:.1f} ms, without the copy to NumPy "
          f"{1e3 * render:.1f} ms: the readback is {100 * (full - render) / full:.0f} % of the frame")
    print("\n| reference, 64-segment sphere (7 680 triangles) | 256² | 512² |\n|---|---|---|")
    small, large = reference_times(5, 256), reference_times(3, 512)
    for name in small:
        print(f"| {name} | {fmt(small[name])} | {fmt(large[name])} |")
    print_check(args.cold_repeat)
    print("\n| geometry, scene to float32 triangles | time |\n|---|---|")
    for name, ts in geometry_times(5).items():
        print(f"| {name} | {fmt(ts)} |")
    print_gl(sizes, args.repeat, args.rounds)
    print_culling([s for s in sizes if s <= 1024], args.repeat, args.rounds)
    print_batch(max(3, args.rounds // 2))
    from bench_threads import print_threads

    print_threads(rounds=max(3, args.rounds // 2))
    from bench_api import print_values

    print_values(rounds=args.rounds)


if __name__ == "__main__":
    main()
