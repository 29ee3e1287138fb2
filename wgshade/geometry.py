"""Geometry: built-in shapes and trimesh meshes, transformed to world space.

Everything here is float64 on the host; :func:`object_mesh` rounds the result
to float32 once, and both the GPU and the raster reference consume exactly
those float32 triangles.
"""

from __future__ import annotations

import functools
import os
import warnings
from dataclasses import dataclass

import numpy as np

from .errors import SceneError
from .scene import Object


@dataclass(frozen=True)
class Mesh:
    """Triangles ready to draw.

    Attributes
    ----------
    positions : (N, 3) float32
        World-space vertex positions.
    normals : (N, 3) float32
        Unit world-space vertex normals.
    faces : (F, 3) uint32
        Counter-clockwise (front) vertex indices.
    """

    positions: np.ndarray
    normals: np.ndarray
    faces: np.ndarray

    @property
    def triangles(self) -> int:
        return len(self.faces)


@dataclass(frozen=True)
class LoadedMesh:
    vertices: np.ndarray  # (N, 3) float64
    faces: np.ndarray  # (F, 3) int64
    file_normals: np.ndarray | None  # (N, 3) float64 or None
    smooth_normals: np.ndarray  # (N, 3) float64, trimesh's angle-weighted vertex normals

    @property
    def has_file_normals(self) -> bool:
        return self.file_normals is not None


def model_matrix(translate, rotate, scale) -> np.ndarray:
    """M = T · Rz · Ry · Rx · S as a (4, 4) float64 matrix (angles in degrees)."""
    ax, ay, az = np.radians(rotate)
    cx, sx, cy, sy, cz, sz = np.cos(ax), np.sin(ax), np.cos(ay), np.sin(ay), np.cos(az), np.sin(az)
    rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    m = np.eye(4)
    m[:3, :3] = rz @ ry @ rx @ np.diag(scale)
    m[:3, 3] = translate
    return m


def plane(segments: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The square [−1, 1]² at z = 0, normal +z, as segments² quads of two triangles."""
    t = np.linspace(-1.0, 1.0, segments + 1)
    x, y = np.meshgrid(t, t)  # row = y index
    vertices = np.column_stack([x.ravel(), y.ravel(), np.zeros(x.size)])
    normals = np.tile([0.0, 0.0, 1.0], (len(vertices), 1))
    i, j = np.meshgrid(np.arange(segments), np.arange(segments), indexing="ij")
    a = (i * (segments + 1) + j).ravel()  # lower-left corner of each quad
    b, c, d = a + 1, a + segments + 2, a + segments + 1
    faces = np.concatenate([np.column_stack([a, b, c]), np.column_stack([a, c, d])])
    return vertices, normals, faces


def sphere(segments: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """trimesh's UV sphere, ``segments`` around and ``segments // 2`` (at least 3) from pole to pole."""
    import trimesh  # imported on first use: it costs a third of a second

    # trimesh returns no triangles for 2 rows, which segments 3-5 used to ask for
    m = trimesh.creation.uv_sphere(radius=1.0, count=[max(segments // 2, 3), segments])
    vertices = np.asarray(m.vertices, dtype=np.float64)
    normals = vertices / np.linalg.norm(vertices, axis=1, keepdims=True)  # exact sphere normals
    return vertices, normals, np.asarray(m.faces, dtype=np.int64)


def torus(major: float, minor: float, around: int, tube: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The torus about the z axis, P(u, v) = ((R + r cos v) cos u, (R + r cos v) sin u, r sin v),
    with its exact normals (cos v cos u, cos v sin u, sin v); ``around`` × ``tube`` quads."""
    u = np.linspace(0.0, 2.0 * np.pi, around, endpoint=False)
    v = np.linspace(0.0, 2.0 * np.pi, tube, endpoint=False)
    uu, vv = (a.ravel() for a in np.meshgrid(u, v, indexing="ij"))  # vertex (i, j) at i * tube + j
    normals = np.column_stack([np.cos(vv) * np.cos(uu), np.cos(vv) * np.sin(uu), np.sin(vv)])
    ring = major + minor * np.cos(vv)
    vertices = np.column_stack([ring * np.cos(uu), ring * np.sin(uu), minor * np.sin(vv)])
    i, j = (a.ravel() for a in np.meshgrid(np.arange(around), np.arange(tube), indexing="ij"))
    a = i * tube + j
    b = ((i + 1) % around) * tube + j
    c = ((i + 1) % around) * tube + (j + 1) % tube
    d = i * tube + (j + 1) % tube
    faces = np.concatenate([np.column_stack([a, b, c]), np.column_stack([a, c, d])])  # outward: u then v
    return vertices, normals, faces


def unit(v: np.ndarray) -> np.ndarray:
    """Rows of ``v`` (N, 3) normalized; a zero (or non-finite) row stays zero, never NaN."""
    v = np.where(np.isfinite(v), v, 0.0)
    length = np.linalg.norm(v, axis=1, keepdims=True)
    return np.where(length > 1e-300, v / np.where(length > 1e-300, length, 1.0), 0.0)


def face_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Cross products of the triangles' edges (F, 3), unnormalized (their length is twice the area)."""
    tri = vertices[faces]
    return np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])


def _unit_with_fallback(normals: np.ndarray, vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Unit normals; where a normal is zero, the area-weighted mean of its triangles' normals."""
    normals = np.where(np.isfinite(normals), normals, 0.0)
    zero = np.linalg.norm(normals, axis=1) <= 1e-300
    if zero.any():
        acc = np.zeros_like(vertices)
        fn = face_normals(vertices, faces)
        for k in range(3):
            np.add.at(acc, faces[:, k], fn)
        normals = np.where(zero[:, None], acc, normals)
    return unit(normals)


def _finite(values: np.ndarray, key: str, where) -> np.ndarray:
    """``values`` if all finite; else a SceneError at ``key`` saying ``where(index)`` it is not."""
    bad = ~np.isfinite(values)
    if bad.any():
        raise SceneError(f"is not finite at {where(np.argmax(bad))}", key=key)
    return values


def parametric(obj: Object) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """P(u, v) on a (nu + 1) × (nv + 1) grid, with normals m = ∂P/∂u × ∂P/∂v from exact
    derivatives of the expressions. Where m vanishes (a pole, a degenerate edge) the normal
    is its limit, taken one-sidedly towards the middle of the domain: m at (u ± δu, v ± δv),
    δ = 1e-7 of the range, normalized; where even that vanishes, the mean of the adjacent
    grid-quad normals; where that vanishes too, 0 (lit by the base colour only), never NaN.
    Triangles wind with m, so front faces are where m points."""
    from .expr import derivative, evaluate, parse

    nu, nv = obj.segments
    (u0, u1), (v0, v1) = obj.u, obj.v
    uu, vv = (a.ravel() for a in np.meshgrid(np.linspace(u0, u1, nu + 1), np.linspace(v0, v1, nv + 1),
                                             indexing="ij"))
    trees = {k: parse(getattr(obj, k), ("u", "v")) for k in "xyz"}
    du = [derivative(trees[k], "u") for k in "xyz"]
    dv = [derivative(trees[k], "v") for k in "xyz"]

    def at(u, v):
        env = {"u": u, "v": v}
        P = np.column_stack([np.broadcast_to(evaluate(trees[k], env), u.shape) for k in "xyz"])
        Pu = np.column_stack([np.broadcast_to(evaluate(d, env), u.shape) for d in du])
        Pv = np.column_stack([np.broadcast_to(evaluate(d, env), u.shape) for d in dv])
        return P, Pu, Pv

    def normal(Pu, Pv):
        # an infinite derivative (sqrt(u) at 0) makes inf·0 here: such normals are replaced below
        with np.errstate(invalid="ignore", over="ignore"):
            return np.cross(Pu, Pv)

    P, Pu, Pv = at(uu, vv)
    for i, k in enumerate("xyz"):  # before anything is derived from the positions
        _finite(P[:, i], k, lambda j: f"u = {uu[j]:g}, v = {vv[j]:g}")
    m = normal(Pu, Pv)
    with np.errstate(invalid="ignore", over="ignore"):  # inf·0 again: a degenerate normal
        scale = np.linalg.norm(Pu, axis=1) * np.linalg.norm(Pv, axis=1)
        length = np.linalg.norm(m, axis=1)
    degenerate = ~np.isfinite(length) | (length <= 1e-12 * np.maximum(scale, 1e-300)) | (length == 0)
    if degenerate.any():
        idx = np.flatnonzero(degenerate)
        cu, cv = (u0 + u1) / 2, (v0 + v1) / 2
        su = np.sign(cu - uu[idx]) * 1e-7 * abs(u1 - u0)
        sv = np.sign(cv - vv[idx]) * 1e-7 * abs(v1 - v0)
        m[idx] = normal(*at(uu[idx] + su, vv[idx] + sv)[1:])
    grid = np.arange((nu + 1) * (nv + 1)).reshape(nu + 1, nv + 1)
    a, b = grid[:-1, :-1].ravel(), grid[1:, :-1].ravel()
    c, d = grid[1:, 1:].ravel(), grid[:-1, 1:].ravel()
    faces = np.concatenate([np.column_stack([a, b, c]), np.column_stack([a, c, d])])
    if (u1 - u0) * (v1 - v0) < 0:
        faces = faces[:, ::-1]
    return P, _unit_with_fallback(m, P, faces), faces


def implicit(obj: Object) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The surface f = 0 inside ``bounds``, polygonized by scikit-image's marching cubes at
    ``resolution`` cells along the longest side. Vertex normals are ∇f (exact derivatives),
    normalized, towards increasing f; where ∇f vanishes, the mesh's own angle-weighted normal;
    triangles wind with the normals."""
    from skimage.measure import marching_cubes

    from .expr import derivative, evaluate, parse

    lo, hi = (np.asarray(b, dtype=np.float64) for b in obj.bounds)
    h = (hi - lo).max() / obj.resolution
    counts = np.maximum(np.ceil((hi - lo) / h).astype(int) + 1, 2)
    axes = [np.linspace(lo[k], hi[k], counts[k]) for k in range(3)]
    tree = parse(obj.f, ("x", "y", "z"))
    X, Y, Z = np.meshgrid(*axes, indexing="ij")
    values = np.broadcast_to(evaluate(tree, {"x": X, "y": Y, "z": Z}), X.shape)
    flat = values.ravel()
    _finite(flat, "f", lambda j: f"x = {X.ravel()[j]:g}, y = {Y.ravel()[j]:g}, z = {Z.ravel()[j]:g}")
    if not (flat.min() < 0.0 < flat.max()):
        raise SceneError(f"has no zero inside bounds: it ranges over [{flat.min():g}, {flat.max():g}] there "
                         f"(at resolution {obj.resolution})", key="f")
    spacing = tuple((hi - lo) / (counts - 1))
    with warnings.catch_warnings():
        # scikit-image 0.26 sets ndarray.shape, which NumPy 2.5 deprecates: 59 warnings a call
        # on Python 3.13. That message only; tests/test_geometry.py runs this under -W error.
        warnings.filterwarnings("ignore", message="Setting the shape on a NumPy array",
                                category=DeprecationWarning)
        verts, faces, _, _ = marching_cubes(np.ascontiguousarray(values), level=0.0, spacing=spacing)
    verts = verts + lo
    env = {"x": verts[:, 0], "y": verts[:, 1], "z": verts[:, 2]}
    g = np.column_stack([np.broadcast_to(evaluate(derivative(tree, k), env), (len(verts),)) for k in "xyz"])
    g = np.where(np.isfinite(g), g, 0.0)
    faces = np.asarray(faces, dtype=np.int64)
    if np.einsum("ij,ij->", face_normals(verts, faces), g[faces].sum(axis=1)) < 0:
        faces = faces[:, ::-1]  # wind with ∇f
    return verts, _unit_with_fallback(g, verts, faces), faces


def subdivide(vertices: np.ndarray, normals: np.ndarray, faces: np.ndarray,
              rounds: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``rounds`` of midpoint subdivision (trimesh's: shared edges get one midpoint, so no
    cracks); a new vertex's normal is the renormalized mean of its edge's two normals."""
    import trimesh

    for _ in range(rounds):
        vertices, faces, attrs = trimesh.remesh.subdivide(vertices, faces, vertex_attributes={"normal": normals})
        normals = unit(attrs["normal"])
    return vertices, normals, faces


@functools.lru_cache(maxsize=8)
def _load_mesh_cached(path: str, mtime_ns: int, size: int) -> LoadedMesh:
    # The scene's own geometry keeps the file's vertex normals; trimesh.load(force="mesh")
    # and Scene.dump() drop them, so the graph's transforms are applied here.
    import trimesh

    scene = trimesh.load_scene(path, process=False)
    vertices, faces, file_normals, smooth, offset = [], [], [], [], 0
    for node in scene.graph.nodes_geometry:
        transform, name = scene.graph[node]
        g = scene.geometry[name]
        if not isinstance(g, trimesh.Trimesh) or not len(g.faces):
            continue
        has_normals = "vertex_normals" in g._cache
        normals = np.asarray(g.vertex_normals, dtype=np.float64) if has_normals else None
        m3 = np.asarray(transform, dtype=np.float64)[:3, :3]
        v = np.asarray(g.vertices, dtype=np.float64) @ m3.T + np.asarray(transform)[:3, 3]
        f = np.asarray(g.faces, dtype=np.int64)
        if np.linalg.det(m3) < 0:
            f = f[:, ::-1]
        if normals is not None:
            normals = unit(normals @ np.linalg.inv(m3))  # M^-T n, as rows
        vertices.append(v)
        faces.append(f + offset)
        file_normals.append(normals)
        smooth.append(np.asarray(trimesh.Trimesh(v, f, process=False).vertex_normals))
        offset += len(v)
    if not faces:
        raise ValueError("the file holds no triangles")
    has_file = all(n is not None for n in file_normals)
    arrays = [np.concatenate(vertices), np.concatenate(faces),
              np.concatenate(file_normals) if has_file else None, np.concatenate(smooth)]
    for a in arrays:  # shared by every caller of the cache
        if a is not None:
            a.setflags(write=False)
    return LoadedMesh(*arrays)


def load_mesh(path: str, *, key: str = "path") -> LoadedMesh:
    """Load a mesh file trimesh can read (cached by path, size and modification time)."""
    try:
        st = os.stat(path)
        with open(path, "rb"):
            pass
    except OSError as e:
        raise SceneError(f"cannot read mesh {path}: {e.strerror or e}", key=key) from None
    try:
        mesh = _load_mesh_cached(os.path.abspath(path), st.st_mtime_ns, st.st_size)
    except SceneError:
        raise
    except Exception as e:  # trimesh raises many types for unreadable files
        raise SceneError(f"cannot load mesh {path}: {type(e).__name__}: {e}".split("\n")[0], key=key) from None
    if not np.isfinite(mesh.vertices).all():
        raise SceneError(f"mesh {path} has non-finite vertex coordinates", key=key)
    return mesh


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
    else:
        n = len(load_mesh(obj.path).faces)
    return n * 4 ** obj.subdivide


@functools.lru_cache(maxsize=32)
def _implicit_estimate(f: str, bounds, resolution: int) -> int:
    from .expr import evaluate, parse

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


def mesh_file_triangles(path: str) -> int | None:
    """Triangles in a mesh file, counted without parsing it, so that a file far too large is
    refused before it is loaded (None where the format needs a parse): a binary STL's record
    count, an OBJ's face lines (a polygon of k corners makes k − 2), a PLY header's face count
    (its polygons, each at least one triangle)."""
    ext = os.path.splitext(path)[1].lower()
    try:
        size = os.path.getsize(path)
        with open(path, "rb") as f:
            head = f.read(4096)
            if ext == ".stl" and not head.lstrip().lower().startswith(b"solid") and size >= 84:
                return int.from_bytes(head[80:84], "little")
            if ext == ".ply" and head.startswith(b"ply"):
                for line in head.split(b"end_header")[0].splitlines():
                    parts = line.split()
                    if parts[:2] == [b"element", b"face"] and len(parts) == 3 and parts[2].isdigit():
                        return int(parts[2])
                return None
            if ext == ".obj":
                f.seek(0)
                n = 0
                for line in f:
                    if line.startswith(b"f ") or line.startswith(b"f\t"):
                        n += max(len(line.split()) - 3, 0)
                return n
    except OSError:
        return None
    return None


def has_constant_normals(obj: Object) -> bool:
    """Whether each triangle's three vertex normals are equal (a plane, face normals), so that
    interpolating them is the identity and the GPU can pass them flat."""
    return obj.shape == "plane" or (obj.shape == "mesh" and obj.normals == "face")


def _object_space(obj: Object) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return subdivide(*_base_shape(obj), obj.subdivide) if obj.subdivide else _base_shape(obj)


def _base_shape(obj: Object) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    if obj.shape == "plane":
        return plane(obj.segments)
    if obj.shape == "sphere":
        return sphere(obj.segments)
    if obj.shape == "torus":
        return torus(obj.major, obj.minor, *obj.segments)
    if obj.shape == "parametric":
        return parametric(obj)
    if obj.shape == "implicit":
        return implicit(obj)
    mesh = load_mesh(obj.path)
    if obj.normals == "face":
        n = unit(face_normals(mesh.vertices, mesh.faces))
        faces = np.arange(3 * len(mesh.faces)).reshape(-1, 3)
        return mesh.vertices[mesh.faces].reshape(-1, 3), np.repeat(n, 3, axis=0), faces
    normals = mesh.file_normals if obj.normals == "file" else mesh.smooth_normals
    return mesh.vertices, normals, mesh.faces


def geometry_key(obj: Object) -> tuple:
    """Everything of a validated object that shapes its triangles (for caches)."""
    mtime = os.stat(obj.path).st_mtime_ns if obj.path else 0
    return (obj.shape, obj.segments, obj.major, obj.minor, obj.subdivide, tuple(obj.translate), tuple(obj.rotate),
            tuple(obj.scale), obj.path, mtime, obj.normals, obj.x, obj.y, obj.z, obj.u, obj.v, obj.f, obj.bounds,
            obj.resolution)


def object_meshes(scene) -> list[Mesh]:
    """The meshes of a validated scene's objects; a fault names the object and the file."""
    out = []
    for i, obj in enumerate(scene.objects):
        try:
            out.append(object_mesh(obj))
        except SceneError as e:
            raise e.within(f"object[{i}]", scene.source) from None
    return out


def object_mesh(obj: Object) -> Mesh:
    """World-space float32 triangles of a validated object.

    Normals go through the inverse transpose of M's upper 3×3 and are
    renormalized; a mirroring transform (det M < 0) reverses the winding so
    that front faces stay counter-clockwise.
    """
    vertices, normals, faces = _object_space(obj)
    m = model_matrix(obj.translate, obj.rotate, obj.scale)
    world = vertices @ m[:3, :3].T + m[:3, 3]
    normal_matrix = np.linalg.inv(m[:3, :3]).T
    n = unit(normals @ normal_matrix.T)
    if np.linalg.det(m[:3, :3]) < 0:
        faces = faces[:, ::-1]
    return Mesh(
        positions=np.ascontiguousarray(world, dtype=np.float32),
        normals=np.ascontiguousarray(n, dtype=np.float32),
        faces=np.ascontiguousarray(faces, dtype=np.uint32),
    )


def flat_attributes(mesh: Mesh) -> tuple[np.ndarray, np.ndarray]:
    """Per-triangle centroid and geometric unit normal, float32 (F, 3) each.

    Computed in float64 from the float32 positions, then rounded once: the GPU
    lights these values and the reference lights the same ones.
    """
    positions = mesh.positions.astype(np.float64)
    centroid = positions[mesh.faces].mean(axis=1)
    n = unit(face_normals(positions, mesh.faces))
    return centroid.astype(np.float32), n.astype(np.float32)
