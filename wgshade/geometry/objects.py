"""Objects to triangles: the shape in object space, transformed to world space and rounded to
float32 once; the GPU and the raster reference both consume exactly those triangles."""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from ..errors import SceneError
from ..scene.model import Object
from .meshes import load_mesh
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
    if obj.group is not None:
        mesh = mesh.group(obj.group)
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
            obj.resolution, obj.group)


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
