"""The triangle budget: how many triangles an object will have, found before it is built."""

from __future__ import annotations

import functools

import numpy as np

from ..scene.expr import evaluate, parse
from ..scene.model import Object
from .meshes import load_mesh

# Host memory per triangle while a scene is rendered and checked, measured on Phong spheres of
# 1 M and 4 M triangles at 256² (1.35 and 4.7 GB peak RSS to render, about 1.1 KB a triangle)
# with the reference's per-triangle arrays on top.
BYTES_PER_TRIANGLE = 1500


# f is sampled at up to this many cells a side to estimate an implicit surface's triangles
IMPLICIT_SAMPLE = 48


def estimate_triangles(obj: Object) -> int:
    """How many triangles a validated object will have, found without building it.

    Exact for planes, tori and parametric surfaces; at most 2·segments² for spheres
    (trimesh's UV sphere has a little fewer); for implicit surfaces, the cells that f changes
    sign in when sampled at up to :data:`IMPLICIT_SAMPLE` a side, scaled to the resolution
    (marching cubes makes about 2 triangles a crossed cell); for a mesh file, the loaded
    mesh's (validation has loaded it; :func:`mesh_file_triangles` counts before that). Each
    round of ``subdivide`` multiplies by 4.
    """
    if obj.shape == "plane":
        n = 2 * obj.segments ** 2
    elif obj.shape == "sphere":
        n = 2 * obj.segments ** 2
    elif obj.shape in ("torus", "parametric"):
        n = 2 * obj.segments[0] * obj.segments[1]
    elif obj.shape == "implicit":
        n = _implicit_estimate(obj.f, obj.bounds, obj.resolution)
    elif obj.mesh is not None:  # from memory: validated, MeshArrays
        n = len(obj.mesh.faces)
    else:
        mesh = load_mesh(obj.path)
        n = len(mesh.faces) if obj.group is None else len(mesh.group(obj.group).faces)
    return n * 4 ** obj.subdivide


@functools.lru_cache(maxsize=32)
def _implicit_estimate(f: str, bounds, resolution: int) -> int:
    lo, hi = (np.asarray(b, dtype=np.float64) for b in bounds)
    coarse = min(resolution, IMPLICIT_SAMPLE)
    h = (hi - lo).max() / coarse
    counts = np.maximum(np.ceil((hi - lo) / h).astype(int) + 1, 2)
    X, Y, Z = np.meshgrid(*[np.linspace(lo[k], hi[k], counts[k]) for k in range(3)], indexing="ij")
    sign = np.broadcast_to(evaluate(parse(f, ("x", "y", "z")), {"x": X, "y": Y, "z": Z}), X.shape) > 0
    corners = [sign[i:sign.shape[0] - 1 + i, j:sign.shape[1] - 1 + j, k:sign.shape[2] - 1 + k]
               for i in (0, 1) for j in (0, 1) for k in (0, 1)]
    crossed = int((np.any(corners, axis=0) & ~np.all(corners, axis=0)).sum())
    return int(2 * crossed * (resolution / coarse) ** 2) + 2
