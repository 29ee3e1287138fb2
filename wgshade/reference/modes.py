"""The reference's shading modes: the colour of each covered pixel, flat, Gouraud or Phong."""

from __future__ import annotations

import numpy as np

from ..geometry.objects import flat_attributes
from .lighting import safe_normalize, shade
from .parts import by_parts

# --- one pair of functions per shading mode: the colour of each covered pixel -------------
# The first of each pair does what the mode does once per vertex or face (the vertex stage's
# share: Gouraud lights the vertices); the second, per pixel, takes what it returned, the
# winning triangle and weights of each pixel and whether that pixel sees the triangle's back
# (two-sided lighting), and returns (N, 3). The pixels are shaded in parts side by side, and
# the first runs once for all of them.

def flat_faces(mesh, material, scene, behind: bool) -> tuple:
    """What flat shading sends per face: its centroid and unit normal, in float64."""
    centroid, normal = (a.astype(np.float64) for a in flat_attributes(mesh))
    return centroid, safe_normalize(normal), material, scene


def shade_flat(faces, tri, b, back) -> np.ndarray:
    """One colour per face: the centroid lit with the face normal (−n from behind). Lit per
    pixel, which costs less than per face wherever faces outnumber the pixels."""
    centroid, n, material, scene = faces
    return np.where(back, shade(centroid[tri], -n[tri], material, scene), shade(centroid[tri], n[tri], material, scene))


def gouraud_vertices(mesh, material, scene, behind: bool) -> tuple:
    """Light the vertices (with −n too where a pixel may see a back)."""
    P = mesh.positions.astype(np.float64)
    n = safe_normalize(mesh.normals.astype(np.float64))
    return mesh.faces, shade(P, n, material, scene), shade(P, -n, material, scene) if behind else None


def shade_gouraud(lit, tri, b, back) -> np.ndarray:
    """Mix the vertices' colours (:func:`gouraud_vertices`) with the weights."""
    faces, front, behind = lit
    colours = np.einsum("ni,nic->nc", b, front[faces[tri]])
    if behind is not None and back.any():
        colours = np.where(back, np.einsum("ni,nic->nc", b, behind[faces[tri]]), colours)
    return colours


def phong_vertices(mesh, material, scene, behind: bool) -> tuple:
    """What Phong interpolates: the vertices' positions and normals, in float64."""
    return mesh.faces, mesh.positions.astype(np.float64), mesh.normals.astype(np.float64), material, scene


def shade_phong(vertices, tri, b, back) -> np.ndarray:
    """Mix the positions and normals with the weights, renormalize, light every pixel."""
    faces, positions, normals, material, scene = vertices
    idx = faces[tri]
    P = np.einsum("ni,nic->nc", b, positions[idx])
    n = safe_normalize(np.einsum("ni,nic->nc", b, normals[idx]))
    return shade(P, np.where(back, -n, n), material, scene)


SHADE = {"flat": (flat_faces, shade_flat), "gouraud": (gouraud_vertices, shade_gouraud),
         "phong": (phong_vertices, shade_phong)}


def shade_pixels(shading: str, mesh, tri, b, back, material, scene) -> np.ndarray:
    """(N, 3): the colour of N pixels of one object in ``shading`` mode: the mode's
    once-per-mesh stage, then its pixels in consecutive parts, in threads
    (:func:`parts.by_parts`). Each pixel's colour depends on that pixel alone, so the
    result is the same in any number of parts."""
    per_mesh, per_pixel = SHADE[shading]
    done = per_mesh(mesh, material, scene, bool(back.any()))
    return by_parts(lambda p: per_pixel(done, tri[p], b[p], back[p]), len(tri))
