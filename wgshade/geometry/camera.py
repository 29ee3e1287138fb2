"""View and projection matrices (float64; WebGPU clip space, z in [0, 1])."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..scene.model import Camera

# The matrices are worked out in Python floats, each sum in a fixed order. NumPy's `@`,
# np.dot and the 1-D np.linalg.norm go through OpenBLAS, whose kernels differ from one CPU to
# the next (with or without FMA, in another order), and so did the camera's last bits
# (measured: the kernels OpenBLAS chose on an AVX-512 machine, against its Sandybridge ones,
# which sum in turn, changed 42% of the translations and 12% of the norms of 2 000 random
# cameras). This is also 0.6× the time, on every frame's path.

def _unit(v: tuple) -> tuple:
    n = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    return v[0] / n, v[1] / n, v[2] / n


def _cross(a: tuple, b: tuple) -> tuple:
    return a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]


def _view_rows(camera: Camera) -> list[list[float]]:
    eye, target, up = (tuple(float(x) for x in v) for v in (camera.eye, camera.target, camera.up))
    f = _unit((target[0] - eye[0], target[1] - eye[1], target[2] - eye[2]))
    s = _unit(_cross(f, up))
    u = _cross(s, f)
    rows = [list(s), list(u), [-f[0], -f[1], -f[2]]]
    for r in rows:
        r.append(-(r[0] * eye[0] + r[1] * eye[1] + r[2] * eye[2]))
    return rows + [[0.0, 0.0, 0.0, 1.0]]


def _projection_rows(camera: Camera, aspect: float, width: int | None = None,
                     height: int | None = None) -> list[list[float]]:
    n, f = camera.near, camera.far
    p = [[0.0] * 4 for _ in range(4)]
    if camera.fx is not None:  # intrinsics: pixel u = fx·x/z + cx lands on the pixel whose centre is at u
        if width is None or height is None:
            raise ValueError("a camera with intrinsics needs the image's width and height")
        # OpenCV puts pixel (0, 0)'s centre at (0, 0); OpenGL's (pyrender's) the image's corner
        half = 0.5 if camera.convention == "opencv" else 0.0
        p[0][0], p[0][2] = 2.0 * camera.fx / width, 1.0 - 2.0 * (camera.cx + half) / width
        p[1][1], p[1][2] = 2.0 * camera.fy / height, 2.0 * (camera.cy + half) / height - 1.0
        p[2][2], p[2][3] = f / (n - f), n * f / (n - f)
        p[3][2] = -1.0
    elif camera.projection == "perspective":
        t = 1.0 / math.tan(math.radians(camera.fov_y) / 2.0)
        p[0][0], p[1][1] = t / aspect, t
        p[2][2], p[2][3] = f / (n - f), n * f / (n - f)
        p[3][2] = -1.0
    else:
        half_h = camera.height / 2.0
        p[0][0], p[1][1] = 1.0 / (half_h * aspect), 1.0 / half_h
        p[2][2], p[2][3] = 1.0 / (n - f), n / (n - f)
        p[3][3] = 1.0
    return p


def view_matrix(camera: Camera) -> np.ndarray:
    """World -> view: camera at the origin looking down −z, +y up. (4, 4)."""
    return np.array(_view_rows(camera))


def projection_matrix(camera: Camera, aspect: float, width: int | None = None, height: int | None = None) -> np.ndarray:
    """View -> clip for ``aspect = width / height`` (a camera with intrinsics needs ``width`` and
    ``height``). (4, 4)."""
    return np.array(_projection_rows(camera, aspect, width, height))


def product4(a, b) -> np.ndarray:
    """(4, 4) float64 a·b of two 4×4 matrices (arrays or nested lists), each entry summed over
    k in turn, with no BLAS (see above)."""
    a, b = (m.tolist() if isinstance(m, np.ndarray) else m for m in (a, b))
    return np.array([[a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j] + a[i][3] * b[3][j]
                      for j in range(4)] for i in range(4)])


def view_projection(camera: Camera, width: int, height: int) -> np.ndarray:
    """World -> clip, (4, 4) float64: projection times view (:func:`product4`)."""
    return product4(_projection_rows(camera, width / height, width, height), _view_rows(camera))


def pixel_centres_ndc(width: int, height: int) -> tuple[np.ndarray, np.ndarray]:
    """NDC of pixel centres: x = (2j + 1)/W − 1, y = 1 − (2i + 1)/H; each (H, W)."""
    x = (2.0 * np.arange(width) + 1.0) / width - 1.0
    y = 1.0 - (2.0 * np.arange(height) + 1.0) / height
    return np.broadcast_to(x, (height, width)), np.broadcast_to(y[:, None], (height, width))


ORIGIN_SHIFT_MIN = 256.0  # objects centred this far out are rendered about their centre


def render_origin(scene) -> np.ndarray:
    """Where the float32 coordinates of ``scene`` are measured from, (3,) float64.

    The centre of the objects' translations, when that lies ORIGIN_SHIFT_MIN or more
    from the origin, else the origin: at 10^6 a float32 coordinate is only good to
    1/16, so a scene far out would have its triangles and light vectors rounded that
    coarsely. Lighting depends on differences only (P − light, P − eye), so
    translating everything by the same float64 vector changes no exact value.
    """
    if not scene.objects:
        return np.zeros(3)
    t = np.array([o.translate for o in scene.objects], dtype=np.float64)
    centre = (t.min(axis=0) + t.max(axis=0)) / 2.0
    return centre if np.abs(centre).max() >= ORIGIN_SHIFT_MIN else np.zeros(3)


def render_space(scene):
    """``scene`` translated by −render_origin(scene) in float64: the scene the GPU and the
    raster reference draw (the same one, so their float32 triangles agree). Idempotent."""

    o = render_origin(scene)
    if not o.any():
        return scene

    def shift(v):
        return tuple(float(x) for x in np.asarray(v, dtype=np.float64) - o)

    cam = dataclasses.replace(scene.camera, eye=shift(scene.camera.eye), target=shift(scene.camera.target))
    lights = [dataclasses.replace(l, position=shift(l.position)) if l.type != "directional" else l
              for l in scene.lights]
    objects = [dataclasses.replace(ob, translate=shift(ob.translate)) for ob in scene.objects]
    return dataclasses.replace(scene, camera=cam, lights=lights, objects=objects)
