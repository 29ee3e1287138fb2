"""The OpenGL peer: the same per-pixel work as tools/bare.py (and as wgshade's scenes in
tools/bench.py), drawn by moderngl in a standalone EGL context on Mesa's llvmpipe, the OpenGL
driver beside lavapipe in the same Mesa (`pip install 'wgshade[bench]'`; Debian's
libegl1 and libgl1-mesa-dri).

Each ``make_*`` returns ``frame()`` -> (H, W, 4) float32, row 0 the top row, as wgshade's.
"""

from __future__ import annotations

import numpy as np

# WebGPU's clip space has z in [0, 1], OpenGL's in [-1, 1]: the same matrices, remapped once
GL_DEPTH = np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 2, -1], [0, 0, 0, 1]], np.float64)

PLANE_VS = """
#version 330
uniform mat4 vp;
in vec3 p;
out vec3 wp;
void main() { wp = p; gl_Position = vp * vec4(p, 1.0); }
"""
PLANE_FS = """
#version 330
uniform vec3 eye;
uniform vec3 light;
in vec3 wp;
out vec4 colour;
void main() {
    vec3 n = vec3(0.0, 0.0, 1.0);
    vec3 l = normalize(light - wp);
    vec3 v = normalize(eye - wp);
    float nl = dot(n, l);
    vec3 r = 2.0 * nl * n - l;
    vec3 c = vec3(0.04) + vec3(0.8) * max(nl, 0.0);
    if (nl > 0.0) { c += vec3(pow(max(dot(r, v), 0.0), 32.0)); }
    colour = vec4(c, 1.0);
}
"""

# one lighting function for both stages: N point lights without attenuation, colour products
# formed on the host (as wgshade and tools/bare.py do)
LIGHTING = """
uniform vec3 eye;
uniform vec3 base;
uniform vec3 lpos[@N@];
uniform vec3 ldif[@N@];
uniform vec3 lspe[@N@];
vec3 shade(vec3 p, vec3 n) {
    vec3 v = normalize(eye - p);
    vec3 c = base;
    for (int i = 0; i < @N@; i++) {
        vec3 l = normalize(lpos[i] - p);
        float nl = dot(n, l);
        c += ldif[i] * max(nl, 0.0);
        if (nl > 0.0) { c += lspe[i] * pow(max(dot(2.0 * nl * n - l, v), 0.0), @F@); }
    }
    return c;
}
"""
PHONG_VS = """
#version 330
uniform mat4 vp;
in vec3 p;
in vec3 n;
out vec3 wp;
out vec3 wn;
void main() { wp = p; wn = n; gl_Position = vp * vec4(p, 1.0); }
"""
PHONG_FS = """
#version 330
LIGHTING
in vec3 wp;
in vec3 wn;
out vec4 colour;
void main() { colour = vec4(shade(wp, normalize(wn)), 1.0); }
"""
GOURAUD_VS = """
#version 330
LIGHTING
uniform mat4 vp;
in vec3 p;
in vec3 n;
out vec3 c;
void main() { c = shade(p, normalize(n)); gl_Position = vp * vec4(p, 1.0); }
"""
GOURAUD_FS = """
#version 330
in vec3 c;
out vec4 colour;
void main() { colour = vec4(c, 1.0); }
"""

_CTX = []


def context():
    """One standalone EGL context for the process (moderngl), on llvmpipe, made current: wgpu's
    adapter enumeration makes its own GL backend's EGL context current on this thread."""
    import moderngl  # noqa: PLC0415 (the [bench] extra)

    if not _CTX:
        _CTX.append(moderngl.create_standalone_context(backend="egl"))
    _CTX[0].__enter__()
    return _CTX[0]


def renderer_name() -> str:
    info = context().info
    return f"{info['GL_RENDERER']}, OpenGL {info['GL_VERSION']}"


def _target(ctx, w: int, h: int, depth: bool):
    colour = ctx.renderbuffer((w, h), 4, dtype="f4")
    return ctx.framebuffer(color_attachments=[colour],
                           depth_attachment=ctx.depth_renderbuffer((w, h)) if depth else None)


def _read(fbo, w: int, h: int) -> np.ndarray:
    """The float32 attachment to NumPy, flipped to row 0 at the top (a view, no copy)."""
    return np.frombuffer(fbo.read(components=4, dtype="f4"), np.float32).reshape(h, w, 4)[::-1]


def make_plane_frame(size: int, clear: bool = True):
    """The full-view plane of tools/bare.py: one point light, per pixel; ``clear=False`` draws
    over the last frame (the plane covers every pixel)."""
    ctx = context()
    prog = ctx.program(vertex_shader=PLANE_VS, fragment_shader=PLANE_FS)
    vp = np.eye(4)
    vp[2, 2], vp[2, 3] = -0.1, 0.5
    prog["vp"].write((GL_DEPTH @ vp).T.astype("f4").tobytes())
    prog["eye"].value, prog["light"].value = (0, 0, 5), (0.3, 0.2, 1.5)
    quad = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, -1, 0], [1, 1, 0], [-1, 1, 0]], "f4")
    vao = ctx.vertex_array(prog, [(ctx.buffer(quad.tobytes()), "3f", "p")])
    fbo = _target(ctx, size, size, depth=False)

    def frame() -> np.ndarray:
        ctx.__enter__()
        fbo.use()
        if clear:
            fbo.clear(0.0, 0.0, 0.0, 0.0)
        vao.render()
        return _read(fbo, size, size)

    return frame


def make_mesh_frame(size: int, positions, normals, faces, vp, eye, base, lights, shininess: float, *,
                    shading: str = "phong", cull: bool = False, depth: bool = True, narrowed: bool = False):
    """Indexed triangles lit by N point lights, Phong (per pixel) or Gouraud (per vertex,
    colours interpolated), with a depth test unless ``depth`` is False; ``lights`` as in
    tools/bare.py; ``cull`` draws front (counter-clockwise) faces only. ``narrowed`` (no depth
    test): a scissored clear of the box the last frame drew (``bare.drawn_box``) instead of a
    clear of every pixel, as wgshade does."""
    import bare  # noqa: PLC0415 (tools/bare.py: the box, worked out as the bare pipeline does)

    assert not (narrowed and depth), "the narrowed clear is measured where neither tests depth"
    box = bare.drawn_box(positions, vp, size) if narrowed else None  # the camera does not move: the same every frame
    last = [None]
    ctx = context()
    lighting = LIGHTING.replace("@N@", str(len(lights))).replace("@F@", f"{float(shininess):.1f}")
    vs, fs = (PHONG_VS, PHONG_FS) if shading == "phong" else (GOURAUD_VS, GOURAUD_FS)
    prog = ctx.program(vertex_shader=vs.replace("LIGHTING", lighting), fragment_shader=fs.replace("LIGHTING", lighting))
    prog["vp"].write((GL_DEPTH @ np.asarray(vp, np.float64)).T.astype("f4").tobytes())
    prog["eye"].value, prog["base"].value = tuple(map(float, eye)), tuple(map(float, base))
    for name, k in (("lpos", 0), ("ldif", 1), ("lspe", 2)):
        prog[name].write(np.array([light[k] for light in lights], "f4").tobytes())
    verts = np.concatenate([positions, normals], axis=1).astype("f4")
    vao = ctx.vertex_array(prog, [(ctx.buffer(verts.tobytes()), "3f 3f", "p", "n")],
                           index_buffer=ctx.buffer(np.asarray(faces, "u4").tobytes()), index_element_size=4)
    fbo = _target(ctx, size, size, depth=depth)

    def frame() -> np.ndarray:
        ctx.__enter__()
        fbo.use()
        (ctx.enable if depth else ctx.disable)(ctx.DEPTH_TEST)
        (ctx.enable if cull else ctx.disable)(ctx.CULL_FACE)  # GL's defaults: cull back, front counter-clockwise
        if narrowed and bare.narrow(last[0], size):
            x0, y0, x1, y1 = last[0]
            if x1 > x0 and y1 > y0:
                fbo.clear(0.0, 0.0, 0.0, 0.0, viewport=(x0, size - y1, x1 - x0, y1 - y0))  # GL's rows from the bottom
        else:
            fbo.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
        last[0] = box if narrowed else None
        vao.render()
        return _read(fbo, size, size)

    return frame
