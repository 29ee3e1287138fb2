"""Objects to triangles: the shape in object space, transformed to world space and rounded to
float32 once; the GPU and the raster reference both consume exactly those triangles."""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from ..errors import SceneError
from ..limits import BoundedCache, array_bytes
from ..scene.model import Object
from .meshes import load_mesh, memory_mesh
from .shapes import face_normals, implicit, parametric, plane, sphere, subdivide, torus, unit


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
    solid: bool = False  # see encloses_solid
    convex: bool = False  # see convex_solid

    @property
    def triangles(self) -> int:
        return len(self.faces)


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


def has_constant_normals(obj: Object) -> bool:
    """Whether each triangle's three vertex normals are equal (a plane, face normals), so that
    interpolating them is the identity and the GPU can pass them flat."""
    return obj.shape == "plane" or (obj.shape == "mesh" and obj.normals == "face")


def encloses_solid(vertices: np.ndarray, faces: np.ndarray) -> bool:
    """Whether the triangles are the outward boundary of a solid: every directed edge occurs
    once and its reverse once (closed, consistently wound), and each connected part (triangles
    joined through shared edges) has a positive signed volume.

    Then a ray from outside the solid enters it through a front face before it meets any
    back face, provided no part passes through itself inside out (a winding number below
    zero somewhere), which is not checked. Parts are checked one by one, so a part turned
    inside out that pokes out of another counts against it. Degenerate triangles (a
    repeated index) are left out: their two real edges pair with each other.

    Parameters
    ----------
    vertices : (N, 3) float
    faces : (F, 3) int
        Vertex indices: triangles meet where they share an index (equal positions at two
        indices do not count, so a mesh split at its seams is not solid here).
    """
    return _solid_parts(vertices, faces) is not None


def convex_solid(vertices: np.ndarray, faces: np.ndarray) -> bool:
    """Whether the triangles bound one convex solid: one part that :func:`encloses_solid`,
    convex at every edge (each triangle's neighbour across an edge lies on or behind its
    plane, to what the vertices' float64 rounding can move it by).

    A closed surface that is convex at every edge and does not pass through itself bounds a
    convex solid (as for :func:`encloses_solid`, passing through itself is not checked). Then
    a ray from outside meets at most one front face, so drawn alone with its back faces
    culled, no triangle can hide another and it needs no depth test. Coplanar neighbours
    (a cube's faces split in two) count as convex.

    Parameters
    ----------
    vertices : (N, 3) float
        In object space, before anything is rounded to float32: a flat quad split in two
        stays flat there.
    faces : (F, 3) int
    """
    return _convex(vertices, _solid_parts(vertices, faces))


def _convex(vertices: np.ndarray, solid: tuple | None) -> bool:
    """:func:`convex_solid` from :func:`_solid_parts`'s answer, edge by edge in chunks, so
    that a mesh that is not convex is usually told after the first (most are not)."""
    if solid is None or solid[3] != 1:
        return False
    f, edge_faces, slots, _ = solid
    v = np.asarray(vertices, dtype=np.float64)
    v = v - v.mean(axis=0)
    # what a vertex's float64 rounding can move a plane's height by, for coplanar neighbours
    slack = 16 * np.finfo(np.float64).eps * float(np.abs(v).max())
    for start in range(0, len(edge_faces), 1 << 16):
        first, second = edge_faces[start:start + (1 << 16)].T
        slot = slots[start:start + (1 << 16), 1]
        a, b, c = (v[f[first, k]] for k in range(3))
        normal = np.cross(b - a, c - a)
        # edge `slot` of the second triangle runs from its corner slot to slot + 1: the third is off it
        apart = v[f[second, (slot + 2) % 3]] - a
        height = np.einsum("ec,ec->e", normal, apart)
        if not np.all(height <= slack * np.linalg.norm(normal, axis=1)):
            return False
    return True


def _solid_parts(vertices: np.ndarray, faces: np.ndarray) -> tuple | None:
    """:func:`encloses_solid`'s test: None if the triangles do not enclose a solid, else the
    non-degenerate faces (F, 3), the two faces of each edge (E, 2), which of their edges it is
    (E, 2: edge k of a face runs from its corner k to corner k + 1) and the number of parts."""
    f = np.asarray(faces, dtype=np.int64)
    f = f[(f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 2] != f[:, 0])]
    if not len(f):
        return None
    a, b = f.ravel(), f[:, [1, 2, 0]].ravel()
    # each undirected edge twice, once either way: sorted by (edge, direction), the codes pair up
    codes = 2 * (np.minimum(a, b) * (int(f.max()) + 1) + np.maximum(a, b)) + (a < b)
    order = np.argsort(codes)
    pairs = codes[order].reshape(-1, 2) if len(codes) % 2 == 0 else None
    if pairs is None or not np.all(pairs[:, 1] - pairs[:, 0] == 1) or not np.all(pairs[:, 0] % 2 == 0):
        return None
    if not np.all(pairs[1:, 0] > pairs[:-1, 1]):  # a third face on an edge
        return None
    from scipy.sparse import coo_matrix  # noqa: PLC0415 (0.3 s to import: only for a closed mesh)
    from scipy.sparse.csgraph import connected_components  # noqa: PLC0415

    edge_faces, slots = (order // 3).reshape(-1, 2), (order % 3).reshape(-1, 2)  # each edge's two triangles
    n = len(f)
    parts, part = connected_components(coo_matrix((np.ones(len(edge_faces)), tuple(edge_faces.T)), shape=(n, n)),
                                       directed=False)
    v = np.asarray(vertices, dtype=np.float64)
    v = v - v.mean(axis=0)  # a closed part's volume is the same about any point; the centre rounds least
    (x0, x1, x2), (y0, y1, y2), (z0, z1, z2) = (v[:, k][f].T for k in range(3))
    six_volumes = x0 * (y1 * z2 - z1 * y2) + y0 * (z1 * x2 - x1 * z2) + z0 * (x1 * y2 - y1 * x2)
    if not np.all(np.bincount(part, weights=six_volumes) > 0.0):
        return None
    return f, edge_faces, slots, int(parts)


def in_front_of_near_plane(positions: np.ndarray, view_proj: np.ndarray, *, clip: np.ndarray | None = None) -> bool:
    """Whether every vertex lies beyond the near plane (clip z > 0 and w > 0, in float64).

    Then so does the solid they bound, inside their convex hull: neither the eye nor the
    start of an orthographic ray is inside it, and the near plane cuts none of it open.

    Parameters
    ----------
    clip : (N, 4) float64, optional
        The vertices' clip coordinates under ``view_proj``, where they are already worked out.
    """
    if clip is None:
        p = np.asarray(positions, dtype=np.float64)
        zw = np.einsum("vc,rc->vr", p, view_proj[2:, :3]) + view_proj[2:, 3]  # no BLAS: see gpu/setup._times
    else:
        zw = clip[:, 2:]
    return bool(len(zw)) and bool(np.all(zw > 0.0))


def back_faces_hidden(mesh: "Mesh", view_proj: np.ndarray, *, clip: np.ndarray | None = None) -> bool:
    """Whether no back face of ``mesh`` can be the nearest surface at any pixel, so that
    drawing only its front faces gives the same image: it encloses a solid
    (:func:`encloses_solid`) lying wholly beyond the near plane (:func:`in_front_of_near_plane`).

    Only pixels that a front face and a back face share exactly (on the silhouette, within
    the reference's don't-care band) can differ. ``clip``: as for :func:`in_front_of_near_plane`."""
    return mesh.solid and in_front_of_near_plane(mesh.positions, view_proj, clip=clip)


def covers_image(quad: np.ndarray, view_proj: np.ndarray, width: int, height: int) -> bool:
    """Whether a convex planar quad covers every pixel centre of the image, each by at least
    half a pixel, with nothing of it clipped by the near or far plane.

    Then every pixel is drawn (the rasterizer's edges are watertight inside the quad), so
    a lone plane needs no clear of the colour target first. Half a pixel is far more than
    the rasterizer's snapping (1/256 px) and the float32 transform move an edge by; corners
    more than 2^20 pixels out are not trusted to that and answer False.

    Parameters
    ----------
    quad : (4, 3) float
        The corners in turn round the quad, world space.
    """
    p = np.asarray(quad, dtype=np.float64)
    clip = np.einsum("vc,rc->vr", p, view_proj[:, :3]) + view_proj[:, 3]  # no BLAS: see gpu/setup._times
    x, y, z, w = clip.T
    if not (np.all(w > 0.0) and np.all(z > 0.0) and np.all(z < w)):
        return False
    sx, sy = (x / w + 1.0) * (width / 2.0), (1.0 - y / w) * (height / 2.0)
    if not (np.abs(sx).max() < 2.0 ** 20 and np.abs(sy).max() < 2.0 ** 20):
        return False
    ex, ey = np.roll(sx, -1) - sx, np.roll(sy, -1) - sy  # edge k from corner k to k + 1
    area = np.sum(sx * np.roll(sy, -1) - np.roll(sx, -1) * sy)
    cx, cy = np.array([0.0, width, width, 0.0]), np.array([0.0, 0.0, height, height])  # the image's corners
    side = ex[:, None] * (cy[None] - sy[:, None]) - ey[:, None] * (cx[None] - sx[:, None])  # (edge, corner)
    return bool(area != 0.0 and np.all(side * np.sign(area) >= 0.0))


# by shape: the last few, within 512 MiB (about 48 bytes a triangle)
_OBJECT_SPACE = BoundedCache(8, 1 << 29, lambda hit: array_bytes(*hit[:3]))


def _shape_key(obj: Object) -> tuple:
    """:func:`geometry_key` without the transform: what shapes the triangles in object space."""
    shape = geometry_key(obj)
    return (*shape[:5], *shape[8:])  # all but translate, rotate, scale


def _object_space(obj: Object) -> tuple[np.ndarray, np.ndarray, np.ndarray, tuple[bool, bool]]:
    """Vertices, normals and faces in object space (read-only: shared), and whether they
    enclose a solid and a convex one.

    Kept for the last few shapes: an object that moves has the same shape every frame, and
    making it again cost a frame of a turning 129 024-triangle sphere a third of its time
    (66 of 200 ms); an implicit surface would run marching cubes again."""
    key = _shape_key(obj)
    hit = _OBJECT_SPACE.get(key)
    if hit is not None:
        return hit
    vertices, normals, faces, topology = _base_shape(obj)
    if obj.subdivide:  # midpoints on the edges: the same surface
        vertices, normals, faces = subdivide(vertices, normals, faces, obj.subdivide)
    for a in (vertices, normals, faces):
        a.flags.writeable = False
    hit = vertices, normals, faces, _solid(obj, *topology)
    _OBJECT_SPACE.put(key, hit)
    return hit


_SOLID: dict[tuple, tuple[bool, bool]] = {}  # by shape: a transform (affine) changes neither


def _solid(obj: Object, vertices: np.ndarray, faces: np.ndarray) -> tuple[bool, bool]:
    key = _shape_key(obj)
    if key not in _SOLID:
        if len(_SOLID) >= 256:
            _SOLID.clear()
        parts = _solid_parts(vertices, faces)
        _SOLID[key] = parts is not None, _convex(vertices, parts)
    return _SOLID[key]


def _base_shape(obj: Object) -> tuple[np.ndarray, np.ndarray, np.ndarray, tuple[np.ndarray, np.ndarray]]:
    """Vertices, normals and faces, and the same surface over shared vertices (vertices,
    faces) for :func:`encloses_solid`: the shape itself, or for face normals the file's
    triangles before they were split."""
    if obj.shape == "plane":
        shape = plane(obj.segments)
    elif obj.shape == "sphere":
        shape = sphere(obj.segments)
    elif obj.shape == "torus":
        shape = torus(obj.major, obj.minor, *obj.segments)
    elif obj.shape == "parametric":
        shape = parametric(obj)
    elif obj.shape == "implicit":
        shape = implicit(obj)
    else:
        mesh = memory_mesh(obj.mesh) if obj.mesh is not None else load_mesh(obj.path)
        if obj.group is not None:
            mesh = mesh.group(obj.group)
        if obj.normals == "face":
            n = unit(face_normals(mesh.vertices, mesh.faces))
            faces = np.arange(3 * len(mesh.faces)).reshape(-1, 3)
            return (mesh.vertices[mesh.faces].reshape(-1, 3), np.repeat(n, 3, axis=0), faces,
                    (mesh.vertices, mesh.faces))
        normals = mesh.file_normals if obj.normals == "file" else mesh.smooth_normals
        shape = mesh.vertices, normals, mesh.faces
    return (*shape, (shape[0], shape[2]))


def geometry_key(obj: Object) -> tuple:
    """Everything of a validated object that shapes its triangles (for caches)."""
    mtime = os.stat(obj.path).st_mtime_ns if obj.path else 0
    return (obj.shape, obj.segments, obj.major, obj.minor, obj.subdivide, tuple(obj.translate), tuple(obj.rotate),
            tuple(obj.scale), obj.path, mtime, obj.normals, obj.x, obj.y, obj.z, obj.u, obj.v, obj.f, obj.bounds,
            obj.resolution, obj.group, obj.mesh.digest if obj.mesh is not None else None)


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
    vertices, normals, faces, (solid, convex) = _object_space(obj)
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
        solid=solid,  # the winding was reversed with the volume's sign: still outward
        convex=convex,  # an affine map keeps a convex solid convex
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
