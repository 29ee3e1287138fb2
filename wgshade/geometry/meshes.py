"""Mesh files: loaded with trimesh (keeping the file's vertex normals), cached by path, size and
modification time, and counted before they are parsed."""

from __future__ import annotations

import functools
import hashlib
import os
from dataclasses import dataclass

import numpy as np

from ..errors import SceneError
from ..limits import BoundedCache, array_bytes
from ..scene.model import MeshArrays
from .shapes import unit


@dataclass(frozen=True)
class LoadedMesh:
    vertices: np.ndarray  # (N, 3) float64
    faces: np.ndarray  # (F, 3) int64
    file_normals: np.ndarray | None  # (N, 3) float64 or None
    smooth_normals: np.ndarray  # (N, 3) float64, trimesh's angle-weighted vertex normals
    # per geometry of the file, in order: (its material's name, first face, end face)
    groups: tuple[tuple[str, int, int], ...] = ()

    @property
    def has_file_normals(self) -> bool:
        return self.file_normals is not None

    def group(self, name: str) -> "LoadedMesh":
        """The triangles of one material group (a ``usemtl`` name), its vertices compacted."""
        spans = [(a, b) for n, a, b in self.groups if n == name]
        if not spans:
            raise KeyError(name)
        faces = np.concatenate([self.faces[a:b] for a, b in spans])
        used, inverse = np.unique(faces, return_inverse=True)
        normals = None if self.file_normals is None else self.file_normals[used]
        return LoadedMesh(self.vertices[used], inverse.reshape(-1, 3), normals,
                          self.smooth_normals[used], ((name, 0, len(faces)),))


def _mesh_bytes(mesh: LoadedMesh) -> int:
    return array_bytes(mesh.vertices, mesh.faces, mesh.file_normals, mesh.smooth_normals)


# the last files loaded, by path, modification time and size (about 48 bytes a triangle)
_LOADED = BoundedCache(8, 1 << 30, _mesh_bytes)


def _load_mesh_cached(path: str, mtime_ns: int, size: int) -> LoadedMesh:
    key = (path, mtime_ns, size)
    mesh = _LOADED.get(key)
    if mesh is None:
        mesh = _parse_mesh(path)
        _LOADED.put(key, mesh)
    return mesh


def _parse_mesh(path: str) -> LoadedMesh:
    # The scene's own geometry keeps the file's vertex normals; trimesh.load(force="mesh")
    # and Scene.dump() drop them, so the graph's transforms are applied here.
    import trimesh  # noqa: PLC0415 (heavy: imported where first needed)

    scene = trimesh.load_scene(path, process=False)
    vertices, faces, file_normals, smooth, groups, offset, count = [], [], [], [], [], 0, 0
    for node in scene.graph.nodes_geometry:
        transform, name = scene.graph[node]
        g = scene.geometry[name]
        if not isinstance(g, trimesh.Trimesh) or not len(g.faces):
            continue
        has_normals = "vertex_normals" in g._cache
        normals = np.asarray(g.vertex_normals, dtype=np.float64) if has_normals else None
        v, f, normals, smooth_normals = _placed(g.vertices, g.faces, normals, transform)
        vertices.append(v)
        faces.append(f + offset)
        file_normals.append(normals)
        smooth.append(smooth_normals)
        material = getattr(getattr(g.visual, "material", None), "name", None)
        groups.append((str(material or name), count, count + len(f)))
        offset += len(v)
        count += len(f)
    if not faces:
        raise ValueError("the file holds no triangles")
    has_file = all(n is not None for n in file_normals)
    arrays = [np.concatenate(vertices), np.concatenate(faces),
              np.concatenate(file_normals) if has_file else None, np.concatenate(smooth)]
    for a in arrays:  # shared by every caller of the cache
        if a is not None:
            a.setflags(write=False)
    return LoadedMesh(*arrays, groups=tuple(groups))


def _placed(vertices, faces, normals, transform) -> tuple:
    """One geometry of a file, or a mesh from memory (the identity ``transform``), as drawn:
    float64 vertices moved by the (4, 4) ``transform``, int64 faces (turned where it mirrors),
    its normals by M^-T renormalized, and trimesh's angle-weighted vertex normals."""
    import trimesh  # noqa: PLC0415 (heavy: imported where first needed)

    m3 = np.asarray(transform, dtype=np.float64)[:3, :3]
    v = np.asarray(vertices, dtype=np.float64) @ m3.T + np.asarray(transform, dtype=np.float64)[:3, 3]
    f = np.asarray(faces, dtype=np.int64)
    if np.linalg.det(m3) < 0:
        f = f[:, ::-1]
    if normals is not None:
        normals = unit(np.asarray(normals, dtype=np.float64) @ np.linalg.inv(m3))  # M^-T n, as rows
    return v, f, normals, np.asarray(trimesh.Trimesh(v, f, process=False).vertex_normals)


def memory_mesh(arrays: MeshArrays) -> LoadedMesh:
    """A validated mesh from memory as a file's would be loaded (cached by its digest)."""
    key = ("memory", arrays.digest)
    mesh = _LOADED.get(key)
    if mesh is None:
        v, f, normals, smooth = _placed(arrays.vertices, arrays.faces, arrays.normals, np.eye(4))
        for a in (v, f, normals, smooth):
            if a is not None:
                a.setflags(write=False)
        mesh = LoadedMesh(v, f, normals, smooth, groups=(("mesh", 0, len(f)),))
        _LOADED.put(key, mesh)
    return mesh


def mesh_arrays(value, *, key: str = "mesh") -> MeshArrays:
    """Check what ``Object.mesh`` was given and keep it as :class:`MeshArrays`.

    Parameters
    ----------
    value : trimesh.Trimesh or tuple
        A Trimesh (its vertex normals count where it has them: set, or read from a file), or
        ``(vertices, faces)`` or ``(vertices, faces, vertex_normals)``: (V, 3) numbers,
        (F, 3) integers in [0, V), (V, 3) numbers.
    key : str
        The key path of the value, for messages.

    Raises
    ------
    SceneError
        A wrong type, shape or dtype, NaN or Inf, no faces, an index out of range, normals of
        another count than the vertices or of zero length; at ``KEY.vertices``, ``KEY.faces``
        or ``KEY.normals``.
    """
    if type(value).__name__ == "Trimesh" and hasattr(value, "faces"):
        normals = value.vertex_normals if "vertex_normals" in value._cache else None
        parts = (value.vertices, value.faces) + (() if normals is None else (normals,))
    elif isinstance(value, (tuple, list)) and len(value) in (2, 3):
        parts = tuple(value)
    else:
        raise SceneError(f"expected a trimesh.Trimesh, or (vertices, faces) or (vertices, faces, vertex_normals) "
                         f"arrays, got {type(value).__name__}", key=key)
    v = _rows(parts[0], f"{key}.vertices", "fiu")
    if not np.isfinite(v).all():
        bad = int(np.flatnonzero(~np.isfinite(v).all(axis=1))[0])
        raise SceneError(f"vertex {bad} is not finite: {v[bad].tolist()}", key=f"{key}.vertices")
    f = _rows(parts[1], f"{key}.faces", "iu")
    if not len(f):
        raise SceneError("has no faces: a mesh needs at least one triangle", key=f"{key}.faces")
    out = (f < 0) | (f >= len(v))
    if out.any():
        bad = int(f[out].flat[0])
        raise SceneError(f"index {bad} out of range for {len(v)} vertices", key=f"{key}.faces")
    n = None
    if len(parts) == 3 and parts[2] is not None:
        n = _rows(parts[2], f"{key}.normals", "fiu")
        if len(n) != len(v):
            raise SceneError(f"{len(n)} normals for {len(v)} vertices", key=f"{key}.normals")
        length = np.linalg.norm(n, axis=1)
        if not (np.isfinite(length) & (length > 0)).all():
            bad = int(np.flatnonzero(~(np.isfinite(length) & (length > 0)))[0])
            raise SceneError(f"normal {bad} is {n[bad].tolist()}: not a direction", key=f"{key}.normals")
    v, f = v.astype(np.float64), f.astype(np.int64)
    n = None if n is None else n.astype(np.float64)
    for a in (v, f, n):
        if a is not None:
            a.setflags(write=False)
    digest = hashlib.sha256(b"".join(a.tobytes() for a in (v, f, n if n is not None else np.zeros(0)))
                            + bytes([n is not None])).hexdigest()
    return MeshArrays(v, f, n, digest)


def _rows(value, key: str, kinds: str) -> np.ndarray:
    """``value`` as an (N, 3) array of one of the dtype ``kinds``, or a SceneError at ``key``."""
    try:
        a = np.array(value, copy=True)
    except (TypeError, ValueError) as e:
        raise SceneError(f"not an array: {e}", key=key) from None
    if a.ndim != 2 or a.shape[1] != 3:
        raise SceneError(f"expected shape (N, 3), got {a.shape}", key=key)
    if a.dtype.kind not in kinds:
        want = "integers" if kinds == "iu" else "numbers"
        raise SceneError(f"expected {want}, got dtype {a.dtype}", key=key)
    return np.ascontiguousarray(a)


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


def mesh_file_triangles(path: str) -> int | None:
    """Triangles in a mesh file, counted without parsing it, so that a file far too large is
    refused before it is loaded (None where the format needs a parse): a binary STL's record
    count, an OBJ's face lines (a polygon of k corners makes k − 2), a PLY header's face count
    (its polygons, each at least one triangle). Cached by path, size and modification time: a
    scene is validated more than once per render, and an OBJ's count reads the whole file."""
    try:
        st = os.stat(path)
    except OSError:
        return None
    return _count_triangles(os.path.abspath(path), st.st_mtime_ns, st.st_size)


@functools.lru_cache(maxsize=32)
def _count_triangles(path: str, mtime_ns: int, size: int) -> int | None:
    ext = os.path.splitext(path)[1].lower()
    try:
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
