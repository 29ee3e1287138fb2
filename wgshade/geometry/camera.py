"""View and projection matrices (float64; WebGPU clip space, z in [0, 1])."""

from __future__ import annotations

import dataclasses

import numpy as np

from ..scene.model import Camera


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    # np.cross costs ~30 µs a call for 3-vectors; this is on every frame's path
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def view_matrix(camera: Camera) -> np.ndarray:
    """World -> view: camera at the origin looking down −z, +y up. (4, 4)."""
    eye, target, up = (np.asarray(v, dtype=np.float64) for v in (camera.eye, camera.target, camera.up))
    f = target - eye
    f /= np.linalg.norm(f)
    s = _cross(f, up)
    s /= np.linalg.norm(s)
    u = _cross(s, f)
    m = np.eye(4)
    m[0, :3], m[1, :3], m[2, :3] = s, u, -f
    m[:3, 3] = -m[:3, :3] @ eye
    return m


def projection_matrix(camera: Camera, aspect: float) -> np.ndarray:
    """View -> clip for ``aspect = width / height``. (4, 4)."""
    n, f = camera.near, camera.far
    p = np.zeros((4, 4))
    if camera.projection == "perspective":
        t = 1.0 / np.tan(np.radians(camera.fov_y) / 2.0)
        p[0, 0], p[1, 1] = t / aspect, t
        p[2, 2], p[2, 3] = f / (n - f), n * f / (n - f)
        p[3, 2] = -1.0
    else:
        half_h = camera.height / 2.0
        p[0, 0], p[1, 1] = 1.0 / (half_h * aspect), 1.0 / half_h
        p[2, 2], p[2, 3] = 1.0 / (n - f), n / (n - f)
        p[3, 3] = 1.0
    return p


def view_projection(camera: Camera, width: int, height: int) -> np.ndarray:
    """World -> clip, (4, 4) float64."""
    return projection_matrix(camera, width / height) @ view_matrix(camera)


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
