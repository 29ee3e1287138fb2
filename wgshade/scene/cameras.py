"""The ``[camera]`` table's checks: a camera placed by eye, target and up or by a view matrix,
its lens a field of view or the intrinsics fx, fy, cx, cy (a vision library's K), each pair
exclusive, in OpenCV's or OpenGL's convention."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..errors import SceneError
from .fields import choice, given_keys, number, vec3
from .model import Camera


def _intrinsics(c: Camera, given: frozenset[str]) -> dict[str, Any]:
    """fx, fy, cx, cy checked: all four or none, not with fov_y, for a perspective camera."""
    keys = ("fx", "fy", "cx", "cy")
    present = [k for k in keys if getattr(c, k) is not None]
    if not present:
        return {}
    missing = [k for k in keys if k not in present]
    if missing:
        raise SceneError(f"fx, fy, cx and cy go together: {', '.join(missing)} not given", key=missing[0])
    if "fov_y" in given:
        raise SceneError("and fx are both given: the intrinsics set the field of view (give one of fov_y, fx)",
                         key="fov_y")
    if c.projection != "perspective":
        raise SceneError("fx, fy, cx and cy are a perspective camera's", key="projection")
    return {"fx": number(c.fx, "fx", lo=0, lo_open=True), "fy": number(c.fy, "fy", lo=0, lo_open=True),
            "cx": number(c.cx, "cx"), "cy": number(c.cy, "cy")}


# the OpenCV camera frame (x right, y down, z forward) to OpenGL's (x right, y up, z back)
_CV_TO_GL = (1.0, -1.0, -1.0)


def _view(c: Camera, given: frozenset[str], convention: str) -> dict[str, Any]:
    """A view matrix checked (a rigid transform), and the eye, target and up it places."""
    if c.view is None:
        return {}
    for k in ("eye", "target", "up"):
        if k in given:
            raise SceneError(f"and {k} are both given: view places the camera (give one of view, {k})", key="view")
    try:
        v = np.array(c.view, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise SceneError(f"expected a 4 × 4 matrix of numbers: {e}", key="view") from None
    if v.shape != (4, 4) or not np.isfinite(v).all():
        raise SceneError(f"expected a 4 × 4 matrix of finite numbers, got shape {v.shape}", key="view")
    if tuple(v[3]) != (0.0, 0.0, 0.0, 1.0):
        raise SceneError(f"its last row must be [0, 0, 0, 1], got {v[3].tolist()}", key="view")
    r, t = v[:3, :3], v[:3, 3]
    if np.abs(r @ r.T - np.eye(3)).max() > 1e-6 or np.linalg.det(r) <= 0:
        raise SceneError("is not a rigid transform (a rotation and a translation: no scale, shear or mirror)",
                         key="view")
    if convention == "opencv":
        flip = np.array(_CV_TO_GL)
        r, t = flip[:, None] * r, flip * t
    eye = -(r.T @ t)
    return {"eye": tuple(float(x) for x in eye), "target": tuple(float(x) for x in eye - r[2]),
            "up": tuple(float(x) for x in r[1]), "view": tuple(tuple(float(x) for x in row) for row in v)}


def camera(c: Camera) -> Camera:
    """The ``[camera]`` table checked, with its view and intrinsics (:class:`Camera`)."""
    given = given_keys(c, Camera())
    convention = choice(c.convention, "convention", ("opencv", "opengl"))
    placed = _view(c, given, convention)
    intrinsics = _intrinsics(c, given)
    eye, target = vec3(placed.get("eye", c.eye), "eye"), vec3(placed.get("target", c.target), "target")
    up = vec3(placed.get("up", c.up), "up", nonzero=True)
    forward = [t - e for t, e in zip(target, eye, strict=False)]
    length = math.sqrt(sum(f * f for f in forward))
    if length <= 1e-12 * max(1.0, *map(abs, eye)):
        raise SceneError(f"eye equals target ({list(eye)}): the view direction is undefined", key="target")
    cross = (forward[1] * up[2] - forward[2] * up[1], forward[2] * up[0] - forward[0] * up[2],
             forward[0] * up[1] - forward[1] * up[0])
    up_len = math.sqrt(sum(u * u for u in up))
    if math.sqrt(sum(x * x for x in cross)) <= 1e-9 * length * up_len:
        raise SceneError("up is parallel to the view direction", key="up")
    projection = choice(c.projection, "projection", ("perspective", "orthographic"))
    fov_y = number(c.fov_y, "fov_y", lo=0, hi=180, lo_open=True, hi_open=True)
    height = number(c.height, "height", lo=0, lo_open=True)
    if projection == "perspective":
        near = number(c.near, "near", lo=0, lo_open=True)
    else:
        near = number(c.near, "near")
    far = number(c.far, "far")
    if far <= near:
        raise SceneError(f"must be greater than near ({near:g}), got {far:g}", key="far")
    return Camera(eye=eye, target=target, up=up, projection=projection, fov_y=fov_y,
                  height=height, near=near, far=far, view=placed.get("view"), convention=convention, **intrinsics)
