"""The bare wgpu-py baseline: one hand-written pipeline lighting a full-view plane per pixel
(ambient, Lambert diffuse and r·v specular from one point light), exactly the lighting that
wgshade's PLANE scene in tools/bench.py asks for, with no generality at all.

    python tools/bare.py SIZE OUT.png     # the cold-start baseline: device, pipeline, frame, PNG
"""

import sys

import numpy as np
import wgpu

CODE = """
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


def drawn_box(positions, vp, size: int) -> tuple | None:
    """(x0, y0, x1, y1) pixels, rows from the top, holding every pixel the triangles may cover:
    their projected vertices' box, 2 px wider; None where a vertex is at or behind the eye.
    What a program of its own would track to clear only what its last frame drew."""
    p = np.asarray(positions, np.float64)
    clip = p @ np.asarray(vp)[:, :3].T + np.asarray(vp)[:, 3]
    if not clip[:, 3].min() > 0:
        return None
    x, y = clip[:, 0] / clip[:, 3], clip[:, 1] / clip[:, 3]
    box = ((x.min() + 1) * size / 2 - 2, (1 - y.max()) * size / 2 - 2, (x.max() + 1) * size / 2 + 2,
           (1 - y.min()) * size / 2 + 2)
    return tuple(int(min(max(np.floor(v) if i < 2 else np.ceil(v), 0), size)) for i, v in enumerate(box))


def narrow(box: tuple | None, size: int) -> bool:
    """Whether to clear only ``box`` (what the last frame drew) rather than every pixel: as
    wgshade does, where it is known and under half of the image."""
    return box is not None and (box[2] - box[0]) * (box[3] - box[1]) <= 0.5 * size * size


BACKGROUND = """
@vertex fn vs(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    return vec4<f32>(f32(i32(i & 1u) * 4 - 1), f32(i32(i >> 1u) * 4 - 1), 0.0, 1.0);
}
@fragment fn fs() -> @location(0) vec4<f32> { return vec4<f32>(0.0); }
"""


def submit_and_read(dev, enc, tex, rb, size: int, row: int) -> np.ndarray:
    """Copy the target into the mapped buffer, submit, and take one copy out to NumPy."""
    enc.copy_texture_to_buffer({"texture": tex}, {"buffer": rb, "bytes_per_row": row, "rows_per_image": size},
                               (size, size, 1))
    dev.queue.submit([enc.finish()])
    return read_frame(rb, size, row)


def read_frame(rb, size: int, row: int) -> np.ndarray:
    """Map a buffer the device has written a (size, size) float32 RGBA frame into, in rows of
    ``row`` bytes, and take one copy out to NumPy."""
    rb.map_sync(wgpu.MapMode.READ)
    img = np.frombuffer(rb.read_mapped(copy=False), np.float32).reshape(size, row // 4)[:, :4 * size]
    img = img.reshape(size, size, 4).copy()
    rb.unmap()
    return img


def make_frame(size: int, clear: bool = True):
    """A device and a pipeline; returns ``frame()`` -> (size, size, 4) float32 image.
    ``clear=False`` loads the target instead of clearing it (the plane covers every pixel)."""
    dev = wgpu.gpu.request_adapter_sync(power_preference="high-performance").request_device_sync()
    mod = dev.create_shader_module(code=CODE)
    pipe = dev.create_render_pipeline(
        layout="auto",
        vertex={"module": mod, "entry_point": "vs", "buffers": [
            {"array_stride": 12, "attributes": [{"format": "float32x3", "offset": 0, "shader_location": 0}]}]},
        primitive={"topology": "triangle-list"},
        fragment={"module": mod, "entry_point": "fs", "targets": [{"format": "rgba32float"}]})
    # orthographic full view of the square [-1, 1]², camera at z = 5 as in the PLANE scene
    vp = np.eye(4, dtype=np.float32)
    vp[2, 2], vp[2, 3] = -0.1, 0.5
    ub = np.zeros(24, np.float32)
    ub[:16], ub[16:19], ub[20:23] = vp.T.ravel(), (0, 0, 5), (0.3, 0.2, 1.5)
    ubuf = dev.create_buffer_with_data(data=ub, usage=wgpu.BufferUsage.UNIFORM)
    quad = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, -1, 0], [1, 1, 0], [-1, 1, 0]], np.float32)
    vbuf = dev.create_buffer_with_data(data=quad, usage=wgpu.BufferUsage.VERTEX)
    bg = dev.create_bind_group(layout=pipe.get_bind_group_layout(0), entries=[{"binding": 0, "resource": {"buffer": ubuf}}])
    tex = dev.create_texture(size=(size, size, 1), format="rgba32float",
                             usage=wgpu.TextureUsage.RENDER_ATTACHMENT | wgpu.TextureUsage.COPY_SRC)
    view = tex.create_view()
    row = -(-16 * size // 256) * 256
    rb = dev.create_buffer(size=row * size, usage=wgpu.BufferUsage.COPY_DST | wgpu.BufferUsage.MAP_READ)

    def frame() -> np.ndarray:
        enc = dev.create_command_encoder()
        rp = enc.begin_render_pass(color_attachments=[{"view": view, "load_op": "clear" if clear else "load",
                                                       "store_op": "store", "clear_value": (0, 0, 0, 0)}])
        rp.set_pipeline(pipe)
        rp.set_bind_group(0, bg)
        rp.set_vertex_buffer(0, vbuf)
        rp.draw(6)
        rp.end()
        return submit_and_read(dev, enc, tex, rb, size, row)

    return frame


MESH_CODE = """
struct Light { position: vec3<f32>, diffuse: vec3<f32>, specular: vec3<f32> };
struct U { vp: mat4x4<f32>, eye: vec3<f32>, base: vec3<f32> };
@group(0) @binding(0) var<uniform> u: U;
@group(0) @binding(1) var<uniform> lights: array<Light, {n}>;
struct V { @builtin(position) clip: vec4<f32>, @location(0) p: vec3<f32>, @location(1) n: vec3<f32> };
@vertex fn vs(@location(0) p: vec3<f32>, @location(1) n: vec3<f32>) -> V {
    return V(u.vp * vec4<f32>(p, 1.0), p, n);
}
@fragment fn fs(in: V) -> @location(0) vec4<f32> {
    let n = normalize(in.n);
    let v = normalize(u.eye - in.p);
    var c = u.base;
    for (var i = 0u; i < {n}u; i++) {
        let l = normalize(lights[i].position - in.p);
        let nl = dot(n, l);
        c += lights[i].diffuse * max(nl, 0.0);
        if (nl > 0.0) { c += lights[i].specular * pow(max(dot(2.0 * nl * n - l, v), 0.0), {f:.1f}); }
    }
    return vec4<f32>(c, 1.0);
}"""


def make_mesh_frame(size: int, positions, normals, faces, vp, eye, base, lights, shininess: float,
                    depth: bool = True, device=None, cull: bool = False, narrowed: bool = False):
    """The same per-pixel Phong work for any triangles and N point lights (no attenuation):
    ``lights`` is [(position, ρd·Id, ρs·Is), ...] with the colour products formed by the caller,
    as wgshade does; ``cull`` draws front (counter-clockwise) faces only. Returns ``(frame,
    set_light, set_camera)``: ``frame()`` renders and reads back, ``set_light(i, position)``
    rewrites one light's position and ``set_camera(vp, eye)`` the camera (for frame sequences).
    ``narrowed`` (no depth test): instead of clearing every pixel, the background is drawn over
    the box the last frame drew (:func:`drawn_box`, :func:`narrow`), as wgshade does."""
    dev = device or wgpu.gpu.request_adapter_sync(power_preference="high-performance").request_device_sync()
    mod = dev.create_shader_module(code=MESH_CODE.replace("{n}", str(len(lights))).replace(
        "{f:.1f}", f"{float(shininess):.1f}"))
    pipe = dev.create_render_pipeline(
        layout="auto",
        vertex={"module": mod, "entry_point": "vs", "buffers": [
            {"array_stride": 24, "attributes": [{"format": "float32x3", "offset": 0, "shader_location": 0},
                                                {"format": "float32x3", "offset": 12, "shader_location": 1}]}]},
        primitive={"topology": "triangle-list", "cull_mode": "back" if cull else "none"},
        depth_stencil={"format": "depth32float", "depth_write_enabled": True, "depth_compare": "less"} if depth else None,
        fragment={"module": mod, "entry_point": "fs", "targets": [{"format": "rgba32float"}]})
    ub = np.zeros(24, np.float32)
    ub[:16], ub[16:19], ub[20:23] = np.asarray(vp, np.float32).T.ravel(), eye, base
    ubuf = dev.create_buffer_with_data(data=ub, usage=wgpu.BufferUsage.UNIFORM | wgpu.BufferUsage.COPY_DST)
    lb = np.zeros((len(lights), 12), np.float32)
    for i, (pos, dif, spe) in enumerate(lights):
        lb[i, 0:3], lb[i, 4:7], lb[i, 8:11] = pos, dif, spe
    lbuf = dev.create_buffer_with_data(data=lb, usage=wgpu.BufferUsage.UNIFORM | wgpu.BufferUsage.COPY_DST)
    verts = np.concatenate([positions, normals], axis=1).astype(np.float32)
    vbuf = dev.create_buffer_with_data(data=verts, usage=wgpu.BufferUsage.VERTEX)
    ibuf = dev.create_buffer_with_data(data=np.asarray(faces, np.uint32).ravel(), usage=wgpu.BufferUsage.INDEX)
    count = int(np.asarray(faces).size)
    bg = dev.create_bind_group(layout=pipe.get_bind_group_layout(0), entries=[
        {"binding": 0, "resource": {"buffer": ubuf}}, {"binding": 1, "resource": {"buffer": lbuf}}])
    tex = dev.create_texture(size=(size, size, 1), format="rgba32float",
                             usage=wgpu.TextureUsage.RENDER_ATTACHMENT | wgpu.TextureUsage.COPY_SRC)
    view = tex.create_view()
    dview = dev.create_texture(size=(size, size, 1), format="depth32float",
                               usage=wgpu.TextureUsage.RENDER_ATTACHMENT).create_view() if depth else None
    row = -(-16 * size // 256) * 256
    rb = dev.create_buffer(size=row * size, usage=wgpu.BufferUsage.COPY_DST | wgpu.BufferUsage.MAP_READ)
    sync = dev.create_buffer(size=16, usage=wgpu.BufferUsage.COPY_SRC)
    state = {"vp": np.asarray(vp, np.float64), "last": None}  # the box the last frame drew
    if narrowed:
        assert not depth, "the narrowed clear is measured where neither tests depth"
        bmod = dev.create_shader_module(code=BACKGROUND)
        background = dev.create_render_pipeline(layout="auto", vertex={"module": bmod, "entry_point": "vs", "buffers": []},
                                                fragment={"module": bmod, "entry_point": "fs",
                                                          "targets": [{"format": "rgba32float"}]})

    def frame(readback: bool = True):
        enc = dev.create_command_encoder()
        last = state["last"]
        only_box = narrowed and narrow(last, size)
        rp = enc.begin_render_pass(
            color_attachments=[{"view": view, "load_op": "load" if only_box else "clear", "store_op": "store",
                                "clear_value": (0, 0, 0, 0)}],
            depth_stencil_attachment={"view": dview, "depth_load_op": "clear", "depth_store_op": "discard",
                                      "depth_clear_value": 1.0} if depth else None)
        if only_box and last[2] > last[0] and last[3] > last[1]:
            rp.set_pipeline(background)
            rp.set_scissor_rect(last[0], last[1], last[2] - last[0], last[3] - last[1])
            rp.draw(3)
            rp.set_scissor_rect(0, 0, size, size)
        if narrowed:
            state["last"] = drawn_box(positions, state["vp"], size)
        rp.set_pipeline(pipe)
        rp.set_bind_group(0, bg)
        rp.set_vertex_buffer(0, vbuf)
        rp.set_index_buffer(ibuf, "uint32")
        rp.draw_indexed(count)
        rp.end()
        if not readback:  # wait for the GPU through a 16-byte read (on_submitted_work_done fails in 0.32)
            dev.queue.submit([enc.finish()])
            dev.queue.read_buffer(sync)
            return None
        return submit_and_read(dev, enc, tex, rb, size, row)

    def set_light(i: int, position) -> None:
        dev.queue.write_buffer(lbuf, 48 * i, np.asarray(position, np.float32).tobytes())

    def set_camera(view_proj, eye) -> None:
        state["vp"] = np.asarray(view_proj, np.float64)
        ub[:16], ub[16:19] = np.asarray(view_proj, np.float32).T.ravel(), eye
        dev.queue.write_buffer(ubuf, 0, ub.tobytes())

    return frame, set_light, set_camera


if __name__ == "__main__":
    import imageio.v3 as iio

    size, out = int(sys.argv[1]), sys.argv[2]
    c = np.clip(make_frame(size)()[..., :3], 0.0, 1.0)
    srgb = np.where(c <= 0.0031308, 12.92 * c, 1.055 * np.power(c, 1 / 2.4) - 0.055)
    iio.imwrite(out, np.round(srgb * 255).astype(np.uint8))
