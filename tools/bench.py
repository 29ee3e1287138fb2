"""Benchmarks against a bare wgpu-py baseline measured in the same run (medians of warm frames).

    python tools/bench.py [--size 1024] [--repeat 15]

1. Warm frame: a full-view plane with one point light, render + readback to NumPy, wgshade
   against a bare wgpu-py pipeline that evaluates the same per-pixel lighting.
2. Cold start: `wgshade render` of a 512×512 PNG in a new process, against a bare wgpu-py
   process that creates the device, compiles one pipeline, renders and writes the PNG.
3. The NumPy reference: raster and analytic modes of a 64-segment sphere at 256², and the
   derived error budget (what a CI check costs beyond the render).
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import textwrap
import time

import numpy as np

BARE = textwrap.dedent('''
    import sys, time, numpy as np, wgpu
    size = int(sys.argv[1]); repeat = int(sys.argv[2]); png = sys.argv[3] if len(sys.argv) > 3 else None
    code = """
    struct U { vp: mat4x4<f32>, eye: vec3<f32>, light: vec3<f32> };
    @group(0) @binding(0) var<uniform> u: U;
    struct V { @builtin(position) clip: vec4<f32>, @location(0) p: vec3<f32> };
    @vertex fn vs(@location(0) p: vec3<f32>) -> V { return V(u.vp * vec4<f32>(p, 1.0), p); }
    @fragment fn fs(in: V) -> @location(0) vec4<f32> {
        let n = vec3<f32>(0.0, 0.0, 1.0);
        let l = normalize(u.light - in.p);
        let v = normalize(u.eye - in.p);
        let nl = dot(n, l);
        let r = 2.0 * nl * n - l;
        var c = vec3<f32>(0.04) + vec3<f32>(0.8) * max(nl, 0.0);
        if (nl > 0.0) { c += vec3<f32>(pow(max(dot(r, v), 0.0), 32.0)); }
        return vec4<f32>(c, 1.0);
    }"""
    t0 = time.perf_counter()
    dev = wgpu.gpu.request_adapter_sync(power_preference="high-performance").request_device_sync()
    mod = dev.create_shader_module(code=code)
    pipe = dev.create_render_pipeline(layout="auto",
        vertex={"module": mod, "entry_point": "vs", "buffers": [{"array_stride": 12, "attributes": [{"format": "float32x3", "offset": 0, "shader_location": 0}]}]},
        primitive={"topology": "triangle-list"}, fragment={"module": mod, "entry_point": "fs", "targets": [{"format": "rgba32float"}]})
    # orthographic full view of the square [-1, 1]^2
    vp = np.eye(4, dtype=np.float32); vp[2, 2] = -0.1; vp[2, 3] = 0.5
    ub = np.zeros(24, np.float32); ub[:16] = vp.T.ravel(); ub[16:19] = (0, 0, 5); ub[20:23] = (0.3, 0.2, 1.5)
    ubuf = dev.create_buffer_with_data(data=ub, usage=wgpu.BufferUsage.UNIFORM)
    quad = np.array([[-1,-1,0],[1,-1,0],[1,1,0],[-1,-1,0],[1,1,0],[-1,1,0]], np.float32)
    vbuf = dev.create_buffer_with_data(data=quad, usage=wgpu.BufferUsage.VERTEX)
    bg = dev.create_bind_group(layout=pipe.get_bind_group_layout(0), entries=[{"binding": 0, "resource": {"buffer": ubuf}}])
    tex = dev.create_texture(size=(size, size, 1), format="rgba32float", usage=wgpu.TextureUsage.RENDER_ATTACHMENT | wgpu.TextureUsage.COPY_SRC)
    view = tex.create_view()
    row = -(-16 * size // 256) * 256
    rb = dev.create_buffer(size=row * size, usage=wgpu.BufferUsage.COPY_DST | wgpu.BufferUsage.MAP_READ)
    def frame():
        enc = dev.create_command_encoder()
        rp = enc.begin_render_pass(color_attachments=[{"view": view, "load_op": "clear", "store_op": "store", "clear_value": (0, 0, 0, 0)}])
        rp.set_pipeline(pipe); rp.set_bind_group(0, bg); rp.set_vertex_buffer(0, vbuf); rp.draw(6); rp.end()
        enc.copy_texture_to_buffer({"texture": tex}, {"buffer": rb, "bytes_per_row": row, "rows_per_image": size}, (size, size, 1))
        dev.queue.submit([enc.finish()])
        rb.map_sync(wgpu.MapMode.READ)
        img = np.frombuffer(rb.read_mapped(copy=False), np.float32).reshape(size, row // 4)[:, :4 * size].reshape(size, size, 4).copy()
        rb.unmap()
        return img
    if png:
        import imageio.v3 as iio
        img = frame()
        iio.imwrite(png, (np.clip(img[..., :3], 0, 1) * 255).astype(np.uint8))
        sys.exit(0)
    frame()
    times = []
    for _ in range(repeat):
        t = time.perf_counter(); frame(); times.append(time.perf_counter() - t)
    print(" ".join(f"{x:.6f}" for x in times))
''')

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


def warm_wgshade(size: int, repeat: int) -> list[float]:
    import wgshade

    s = wgshade.scene_from_dict(__import__("tomllib").loads(PLANE.format(size=size)))
    r = wgshade.Renderer()
    r.render(s)
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        r.render(s)
        times.append(time.perf_counter() - t)
    return times


def warm_bare(size: int, repeat: int) -> list[float]:
    out = subprocess.run([sys.executable, "-c", BARE, str(size), str(repeat)], capture_output=True, text=True, check=True)
    return [float(x) for x in out.stdout.split()]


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


def fmt(ts: list[float]) -> str:
    return f"median {1e3 * statistics.median(ts):7.1f} ms (min {1e3 * min(ts):.1f}, max {1e3 * max(ts):.1f})"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--size", type=int, default=1024)
    ap.add_argument("--repeat", type=int, default=15)
    ap.add_argument("--cold-repeat", type=int, default=5)
    args = ap.parse_args()
    # interleave the two sides so that machine noise hits both alike
    ws, bs = [], []
    for _ in range(3):
        ws += warm_wgshade(args.size, args.repeat)
        bs += warm_bare(args.size, args.repeat)
    print(f"warm {args.size}² plane, 1 point light, render + readback")
    print(f"  bare wgpu-py : {fmt(bs)}")
    print(f"  wgshade      : {fmt(ws)}")
    print(f"  ratio        : {statistics.median(ws) / statistics.median(bs):.2f}")
    with tempfile.TemporaryDirectory() as d:
        scene = os.path.join(d, "plane.toml")
        with open(scene, "w") as f:
            f.write(PLANE.format(size=512))
        wg = [sys.executable, "-m", "wgshade", "render", scene, "-o", os.path.join(d, "a.png")]
        bare = [sys.executable, "-c", BARE, "512", "0", os.path.join(d, "b.png")]
        cw, cb = [], []
        for _ in range(args.cold_repeat):
            cw += cold(wg, 1)
            cb += cold(bare, 1)
    print("cold start, new process rendering a 512² PNG")
    print(f"  bare wgpu-py : {fmt(cb)}")
    print(f"  wgshade      : {fmt(cw)}")
    print(f"  ratio        : {statistics.median(cw) / statistics.median(cb):.2f}")
    print("reference, 64-segment sphere (7 680 triangles) at 256²")
    for name, ts in reference_times(5).items():
        print(f"  {name:15s}: {fmt(ts)}")


if __name__ == "__main__":
    main()
