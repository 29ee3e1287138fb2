"""The reference's terms and vectors at one pixel: what adds up to its colour, and the
lecture's quantities there (n·l, r·v, attenuation, the spot factor), for failure messages,
the pixel inspector and reports."""

from __future__ import annotations

import dataclasses

import numpy as np

from ..geometry.camera import render_origin, render_space
from ..geometry.objects import flat_attributes
from ..scene.model import Material, Scene
from .lighting import attenuation, dot, reflect_dir, safe_normalize, spot_cos_cutoff, spot_factor, view_vector
from .modes import shade_pixels


def _only(material: Material, **keep) -> Material:
    zero = (0.0, 0.0, 0.0)
    return dataclasses.replace(material, emission=keep.get("emission", zero), ambient=keep.get("ambient", zero),
                               diffuse=keep.get("diffuse", zero), specular=keep.get("specular", zero))


def pixel_terms(scene: Scene, res, row: int, col: int) -> list[tuple[str, np.ndarray]]:
    """The reference's terms at a covered pixel: emission plus global ambient, then each light's
    ambient, diffuse and specular (3 floats each), in the scene's light order. They add up to
    the reference's colour there: each shading mode's colour is linear in the lighting, so a
    term is that mode's colour with only that term's material colour and that one light.

    Parameters
    ----------
    scene : ValidScene
    res : wgshade.reference.raster.RasterResult
        Its raster reference.
    row, col : int
        A covered pixel.

    Returns
    -------
    list of (str, (3,) float64)
        Each term's name and linear RGB.
    """
    s = scene
    k, tri, b = res.fragments.obj[row, col], res.fragments.tri[row, col:col + 1], res.fragments.bary[row, col][None]
    back = np.array([[s.lighting.two_sided and not res.fragments.front[row, col]]])
    obj, mesh = s.objects[k], res.meshes[k]
    m = obj.material

    def shade(material, scene):
        return shade_pixels(obj.shading, mesh, tri, b, back, material, scene)[0]

    dark = dataclasses.replace(s.lighting, global_ambient=(0.0, 0.0, 0.0))
    terms = [("emission + global ambient", shade(_only(m, emission=m.emission, ambient=m.ambient),
                                                 dataclasses.replace(s, lights=[])))]
    for i, light in enumerate(s.lights):
        alone = dataclasses.replace(s, lights=[light], lighting=dark)
        for name in ("ambient", "diffuse", "specular"):
            value = shade(_only(m, **{name: getattr(m, name)}), alone)
            terms.append((f"light[{i}] ({light.type}) {name}", value))
    return terms


def pixel_vectors(scene: Scene, res, row: int, col: int) -> dict:
    """The lecture's vectors and factors at a covered pixel, in float64 world space: the point
    P, the unit normal n as lit (the face's for flat shading, the renormalized mix of the
    vertices' otherwise, flipped where two-sided lighting sees the back), the unit vector v to
    the viewer, and for each light, in the scene's order, the unit l to it, n·l, r·v (Phong's
    model) or n·h (Blinn's), the attenuation and the spot factor.

    Parameters
    ----------
    scene : ValidScene
    res : wgshade.reference.raster.RasterResult
        Its raster reference.
    row, col : int

    Returns
    -------
    dict
        ``position``, ``normal``, ``to_viewer`` (3 floats each) and ``lights``, a list of dicts
        with ``to_light``, ``n_dot_l``, ``r_dot_v`` or ``n_dot_h``, ``attenuation``, ``spot``.
    """
    s = render_space(scene)  # the space the reference drew in
    f = res.fragments
    k, tri, b = f.obj[row, col], f.tri[row, col], f.bary[row, col]
    obj, mesh = s.objects[k], res.meshes[k]
    corners = mesh.faces[tri]
    P = (b[:, None] * mesh.positions[corners].astype(np.float64)).sum(axis=0)[None]
    if obj.shading == "flat":
        n = safe_normalize(flat_attributes(mesh)[1][tri:tri + 1].astype(np.float64))
    else:
        n = safe_normalize((b[:, None] * mesh.normals[corners].astype(np.float64)).sum(axis=0)[None])
    if s.lighting.two_sided and not f.front[row, col]:
        n = -n
    v = view_vector(P, s)
    lights = []
    for L in s.lights:
        if L.type == "directional":
            d = np.asarray(L.direction, dtype=np.float64)
            l, att, spot = (-d / np.linalg.norm(d))[None], 1.0, 1.0
        else:
            to_light = np.asarray(L.position) - P
            l = safe_normalize(to_light)
            att = float(attenuation(L.attenuation, np.sqrt(dot(to_light, to_light)))[0])
            spot = 1.0
            if L.type == "spot":
                axis = np.asarray(L.direction, dtype=np.float64)
                spot = float(spot_factor(l, axis / np.linalg.norm(axis), *spot_cos_cutoff(L))[0])
        entry = {"type": L.type, "to_light": tuple(l[0]), "n_dot_l": float(dot(n, l)[0]),
                 "attenuation": att, "spot": spot}
        if s.lighting.model == "phong":
            entry["r_dot_v"] = float(dot(reflect_dir(n, l), v)[0])
        else:
            entry["n_dot_h"] = float(dot(n, safe_normalize(l + v))[0])
        lights.append(entry)
    origin = render_origin(scene)
    return {"position": tuple(P[0] + origin), "normal": tuple(n[0]), "to_viewer": tuple(v[0]), "lights": lights}
