"""Geometry: shapes and mesh files to float32 world-space triangles with their normals, the
triangle budget, and the camera (view, projection, render space)."""

from .estimate import estimate_triangles
from .meshes import load_mesh
from .objects import Mesh, object_mesh, object_meshes

__all__ = ["Mesh", "estimate_triangles", "load_mesh", "object_mesh", "object_meshes"]
