"""What the GPU reads per vertex and per light: the vertex records of each shading mode, the
camera's interpolation planes beside them, their buffer layouts, and the colour products
formed on the host."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ..geometry.objects import flat_attributes
from ..shading.features import Features
from .setup import attribute_planes, denominator_plane, weight_planes

if TYPE_CHECKING:  # the renderer imports this module
    from .renderer import _GeometryBuffers


def flat_corners(mesh) -> np.ndarray:
    """(3F, 9) float32: per triangle corner, its position, the face normal and the centroid."""
    centroid, normal = flat_attributes(mesh)
    parts = [mesh.positions[mesh.faces], np.repeat(normal[:, None], 3, 1), np.repeat(centroid[:, None], 3, 1)]
    return np.ascontiguousarray(np.concatenate(parts, axis=2).reshape(-1, 9), dtype=np.float32)


def records(mesh, shading: str, constant_normals: bool) -> tuple[np.ndarray, np.ndarray]:
    """Vertex records and indices for Gouraud and Phong, whose fragments read everything
    flat, i.e. from each triangle's first (provoking) vertex.

    Record t (t < F) is triangle t's first corner and carries what of the triangle does not
    depend on the camera: for Gouraud its other two positions and its three normals, for
    Phong with constant normals the one normal (:func:`record_planes` adds the rest). Its
    index list is (t, r(b), r(c)), where r(v) is a record at vertex v: the first triangle
    whose first corner is v, or an extra record for a vertex that is no triangle's first
    corner. The winding is kept, and about F + V/2 vertices are shaded instead of 3F.

    Returns
    -------
    data : (F + E, K) float32
        Position (the triangle's first), then the payload (zeros in the E extras).
    indices : (F, 3) uint32
    """
    faces = mesh.faces.astype(np.int64)
    n_faces, n_vertices = len(faces), len(mesh.positions)
    owner = np.full(n_vertices, -1, np.int64)
    owner[faces[::-1, 0]] = np.arange(n_faces)[::-1]  # the first triangle starting at each vertex
    extra = np.flatnonzero(owner < 0)
    owner[extra] = n_faces + np.arange(len(extra))
    if shading == "gouraud":
        payload = np.concatenate([mesh.positions[faces[:, 1:]].reshape(n_faces, 6),
                                  mesh.normals[faces].reshape(n_faces, 9)], axis=1)
    elif constant_normals:
        payload = mesh.normals[faces[:, 0]]
    else:
        payload = np.zeros((n_faces, 0))
    data = np.zeros((n_faces + len(extra), 3 + payload.shape[1]), np.float32)
    data[:n_faces, :3] = mesh.positions[faces[:, 0]]
    data[:n_faces, 3:] = payload
    data[n_faces:, :3] = mesh.positions[extra]
    indices = np.stack([np.arange(n_faces), owner[faces[:, 1]], owner[faces[:, 2]]], axis=1).astype(np.uint32)
    return data, indices


def record_planes(gb: _GeometryBuffers, vp: np.ndarray, width: int, height: int, *, linear: bool,
                  affine: bool = False) -> np.ndarray:
    """(F + E, K) float32: what each triangle's record needs of this camera (zeros in the extras).

    Gouraud: the anchor and the three weight planes (:func:`setup.weight_planes`), K = 11.
    Phong: the anchor, the plane of the weights' sum, and the planes of the position and,
    unless constant, the normal (:func:`setup.attribute_planes`), K = 14 or 23; with
    ``affine`` interpolation (:func:`specialize.affine_interpolation`) the attribute planes
    are divided by the constant sum here and the sum is left out, K = 11 or 20. The set-up
    runs in float64 from the float32 vertices, as the raster reference projects them.
    """
    clip = gb.positions.astype(np.float64) @ vp[:, :3].T + vp[:, 3]
    planes = weight_planes(clip[gb.faces], width, height, linear=linear)
    if gb.shading == "phong":
        total = denominator_plane(planes)
        if gb.corner_values is None:  # the same for every camera
            values = [gb.positions] + ([] if gb.constant_normals else [gb.normals])
            gb.corner_values = [v.astype(np.float64)[gb.faces] for v in values]
        attrs = [attribute_planes(planes, v).reshape(-1, 9) for v in gb.corner_values]
        if affine:
            attrs = [a / total[:, :1] for a in attrs]
        columns = [planes[:, :2]] + ([] if affine else [total]) + attrs
    else:
        columns = [planes]
    out = np.zeros((gb.n_records, sum(c.shape[1] for c in columns)), np.float32)
    at = 0
    for c in columns:  # straight into the float32 records, without a float64 copy of them all
        out[: len(gb.faces), at: at + c.shape[1]] = c
        at += c.shape[1]
    return out


def colour_row(m, light, f: Features) -> dict:
    """One object's colour products with one light, formed in float64 (rounded once on upload)."""
    row = {"diffuse": np.multiply(m.diffuse, light.diffuse)}
    if f.ambient:
        row["ambient"] = np.multiply(m.ambient, light.ambient)
    if f.specular:
        row["specular"] = np.multiply(m.specular, light.specular)
    return row


def light_row(light, f: Features) -> dict:
    """The geometric fields of one validated light (directions normalized in float64)."""
    row = {}
    if light.type == "directional":
        d = np.asarray(light.direction, dtype=np.float64)
        row["to_light"] = -d / np.linalg.norm(d)
        return row
    row["position"] = light.position
    if f.attenuation:
        row["attenuation"] = light.attenuation
    if light.type == "spot":
        d = np.asarray(light.direction, dtype=np.float64)
        row["axis"] = d / np.linalg.norm(d)
        row["cos_cutoff"] = -2.0 if light.cutoff == 180.0 else math.cos(math.radians(light.cutoff))
        row["exponent"] = 0.0 if light.cutoff == 180.0 else light.exponent
    return row
