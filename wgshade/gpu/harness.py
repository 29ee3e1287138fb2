"""The compute harness: wgshade's own WGSL lighting functions, compiled into a compute shader and
evaluated element-wise on arrays, to compare with the NumPy reference functions one by one.

Only the functions named in FUNCTIONS can be called; their WGSL comes from wgsl/lighting.wgsl
exactly as the render pipelines compose it (every feature on).
"""

from __future__ import annotations

import numpy as np
import wgpu

from ..shading.compose import preprocess
from ..shading.features import Features, light_colours_struct, surface_struct

# name -> (argument WGSL types, result type)
FUNCTIONS = {
    "pow_guarded": (("f32", "f32"), "f32"),
    "lambert": (("vec3<f32>", "vec3<f32>"), "f32"),
    "safe_normalize": (("vec3<f32>",), "vec3<f32>"),
    "reflect_dir": (("vec3<f32>", "vec3<f32>"), "vec3<f32>"),
    "attenuation": (("vec3<f32>", "f32"), "f32"),
    "spot_factor": (("vec3<f32>", "vec3<f32>", "f32", "f32"), "f32"),
}
_ALL = Features(point=True, directional=True, spot=True, attenuation=True, ambient=True, specular=True,
                model="phong", viewer="local", two_sided=True, counts=(1, 1, 1))


def _source(renderer, name: str) -> str:
    args, result = FUNCTIONS[name]
    lines = preprocess(renderer.sources["lighting.wgsl"], _ALL.names(), {}, "lighting.wgsl")
    lighting = "\n".join(t for t, _ in lines)
    decls = [f"@group(0) @binding({i}) var<storage, read> a{i}: array<vec4<f32>>;" for i in range(len(args))]
    decls.append(f"@group(0) @binding({len(args)}) var<storage, read_write> out: array<vec4<f32>>;")
    call = ", ".join(f"a{i}[i].x" if t == "f32" else f"a{i}[i].xyz" for i, t in enumerate(args))
    store = "vec4<f32>(r, 0.0, 0.0, 0.0)" if result == "f32" else "vec4<f32>(r, 0.0)"
    return "\n".join([
        light_colours_struct(_ALL).wgsl(), surface_struct(_ALL).wgsl(), lighting, *decls,
        "@compute @workgroup_size(64)",
        "fn main(@builtin(global_invocation_id) id: vec3<u32>) {",
        "    let i = id.x + id.y * 64u * 1024u;",
        "    if (i >= arrayLength(&out)) { return; }",
        f"    let r = {name}({call});",
        f"    out[i] = {store};",
        "}",
    ])


def chunk_elements(device) -> int:
    """How many elements one dispatch takes: each argument and the result is a 16-byte
    vec4 per element, bound whole, so the device's storage-binding and buffer limits
    decide (lavapipe: 128 MiB, 8 Mi elements), capped at 4 Mi to bound host memory."""
    limit = min(int(device.limits["max-storage-buffer-binding-size"]), int(device.limits["max-buffer-size"]))
    return max(1, min(limit // 16, 1 << 22))


def evaluate_wgsl(renderer, name: str, *args: np.ndarray, max_elements: int | None = None) -> np.ndarray:
    """Evaluate WGSL function ``name`` element-wise on the GPU.

    Parameters
    ----------
    renderer : wgshade.Renderer
        Its device and shader sources are used.
    *args : (N,) for f32 arguments, (N, 3) for vec3<f32>
        Rounded to float32 on upload.
    max_elements : int, optional
        Elements per dispatch (default :func:`chunk_elements`); longer inputs run in chunks.

    Returns
    -------
    (N,) or (N, 3) float32, as the function's result type.
    """
    types, result = FUNCTIONS[name]
    if len(args) != len(types):
        raise TypeError(f"{name} takes {len(types)} arguments")
    n = len(args[0])
    device = renderer.device
    module = device.create_shader_module(code=_source(renderer, name))
    pipe = device.create_compute_pipeline(layout="auto", compute={"module": module, "entry_point": "main",
                                                                  "constants": {"SHININESS": 1.0}})
    chunk = max_elements or chunk_elements(device)
    out = np.zeros((n,) if result == "f32" else (n, 3), np.float32)
    for start in range(0, n, chunk):
        part = [np.asarray(a)[start: start + chunk] for a in args]
        out[start: start + len(part[0])] = _dispatch(device, pipe, types, result, part)
    return out


def _dispatch(device, pipe, types, result: str, args: list[np.ndarray]) -> np.ndarray:
    n = len(args[0])
    entries = []
    for i, (a, t) in enumerate(zip(args, types, strict=False)):
        packed = np.zeros((n, 4), np.float32)
        packed[:, : (1 if t == "f32" else 3)] = np.asarray(a, dtype=np.float32).reshape(n, -1)
        buf = device.create_buffer_with_data(data=packed, usage=wgpu.BufferUsage.STORAGE)
        entries.append({"binding": i, "resource": {"buffer": buf}})
    out = device.create_buffer(size=16 * n, usage=wgpu.BufferUsage.STORAGE | wgpu.BufferUsage.COPY_SRC)
    entries.append({"binding": len(args), "resource": {"buffer": out}})
    group = device.create_bind_group(layout=pipe.get_bind_group_layout(0), entries=entries)
    enc = device.create_command_encoder()
    cp = enc.begin_compute_pass()
    cp.set_pipeline(pipe)
    cp.set_bind_group(0, group)
    groups = -(-n // 64)
    cp.dispatch_workgroups(min(groups, 1024), -(-groups // 1024))
    cp.end()
    device.queue.submit([enc.finish()])
    res = np.frombuffer(device.queue.read_buffer(out), np.float32).reshape(n, 4)
    for e in entries:
        e["resource"]["buffer"].destroy()  # release now, not at garbage collection: chunks add up
    return res[:, 0] if result == "f32" else res[:, :3]
