"""The lighting equation in float64 NumPy, mirroring wgsl/lighting.wgsl and wgsl/lights.wgsl.

Same function names, same order of operations, so the two read side by side.
Arrays are vectorized over points: vectors are (N, 3), scalars (N,). Unlike the
shader, this is never specialized: absent terms are evaluated with their zero
values, which must give the same result as leaving them out.
Nothing here is shared with the shader path (the GPU's uniforms are packed
in wgshade/gpu/records.py); lights are read straight from the validated scene. As on
the GPU, the colour products ρ·I are formed first (light_colours) and the
geometry-dependent factors applied to them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..scene.model import Light, Material, Scene

ATT_MIN = 2.0 ** -60
LEN2_MIN = 1e-30


def dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.einsum("...i,...i->...", a, b)


def safe_normalize(x: np.ndarray) -> np.ndarray:
    return x * (1.0 / np.sqrt(np.maximum(dot(x, x), LEN2_MIN)))[..., None]


def pow_guarded(x: np.ndarray, f: float) -> np.ndarray:
    if f == 0.0:
        return np.ones_like(x)
    with np.errstate(divide="ignore", invalid="ignore", under="ignore"):
        return np.where(x <= 0.0, 0.0, np.power(np.maximum(x, 0.0), f))


def raised_whole(f: float) -> bool:
    """Whether specular_power raises x^f by squaring (pow_whole): f whole, in [1, 256)."""
    return 1.0 <= f < 256.0 and f == np.floor(f)


def pow_whole(x: np.ndarray, e: int) -> np.ndarray:
    with np.errstate(over="ignore", under="ignore"):
        return np.power(x, float(e))  # the squarings' exact value


def specular_power(x: np.ndarray, f: float) -> np.ndarray:
    if raised_whole(f):
        with np.errstate(invalid="ignore"):
            return np.where(x <= 0.0, 0.0, pow_whole(x, int(f)))
    return pow_guarded(x, f)


def lambert(n, l):
    return np.maximum(dot(n, l), 0.0)


@dataclass(frozen=True)
class LightColours:
    """One object's colour products with one light: ρa·Ia, ρd·Id, ρs·Is (each (3,))."""

    ambient: np.ndarray
    diffuse: np.ndarray
    specular: np.ndarray


def light_colours(m: Material, L: Light) -> LightColours:
    return LightColours(np.multiply(m.ambient, L.ambient), np.multiply(m.diffuse, L.diffuse),
                        np.multiply(m.specular, L.specular))


def diffuse_term(n, l, c: LightColours):
    return c.diffuse * lambert(n, l)[..., None]


def ambient_term(c: LightColours):
    return c.ambient


def reflect_dir(n, l):
    return 2.0 * dot(n, l)[..., None] * n - l


def specular_factor_phong(n, l, v, f):
    return specular_power(np.maximum(dot(reflect_dir(n, l), v), 0.0), f)


def specular_factor_blinn(n, l, v, f):
    h = safe_normalize(l + v)
    return specular_power(np.maximum(dot(n, h), 0.0), f)


def specular_term(m: Material, model: str, n, l, v, c: LightColours):
    factor = (specular_factor_phong if model == "phong" else specular_factor_blinn)(n, l, v, m.shininess)
    term = c.specular * factor[..., None]
    return np.where((dot(n, l) <= 0.0)[..., None], 0.0, term)


def attenuation(a, d):
    return 1.0 / np.maximum(a[0] + a[1] * d + a[2] * d * d, ATT_MIN)


def spot_factor(l, axis, cos_cutoff: float, exponent: float):
    cos_psi = dot(-l, axis)
    return np.where(cos_psi <= cos_cutoff, 0.0, pow_guarded(cos_psi, exponent))


@dataclass(frozen=True)
class Surface:
    position: np.ndarray  # (N, 3)
    normal: np.ndarray  # (N, 3), unit
    to_viewer: np.ndarray  # (N, 3), unit


def light_terms(s: Surface, m: Material, model: str, l, light: Light):
    c = light_colours(m, light)
    return ambient_term(c) + diffuse_term(s.normal, l, c) + specular_term(m, model, s.normal, l, s.to_viewer, c)


def point_light(L: Light, s: Surface, m: Material, model: str):
    to_light = np.asarray(L.position) - s.position
    l = safe_normalize(to_light)
    c = light_terms(s, m, model, l, L)
    return c * attenuation(L.attenuation, np.sqrt(dot(to_light, to_light)))[..., None]


def directional_light(L: Light, s: Surface, m: Material, model: str):
    d = np.asarray(L.direction, dtype=np.float64)
    to_light = -d / np.linalg.norm(d)
    return light_terms(s, m, model, np.broadcast_to(to_light, s.normal.shape), L)


def spot_cos_cutoff(L: Light) -> tuple[float, float]:
    """(cos ψ0, p), with cutoff 180 as 'always inside, factor 1'."""
    if L.cutoff == 180.0:
        return -2.0, 0.0
    return float(np.cos(np.radians(L.cutoff))), L.exponent


def spot_light(L: Light, s: Surface, m: Material, model: str):
    to_light = np.asarray(L.position) - s.position
    l = safe_normalize(to_light)
    c = light_terms(s, m, model, l, L)
    axis = np.asarray(L.direction, dtype=np.float64)
    axis = axis / np.linalg.norm(axis)
    cos_cutoff, exponent = spot_cos_cutoff(L)
    factor = attenuation(L.attenuation, np.sqrt(dot(to_light, to_light))) * spot_factor(l, axis, cos_cutoff, exponent)
    return c * factor[..., None]


def view_vector(P, scene: Scene):
    eye, target = np.asarray(scene.camera.eye), np.asarray(scene.camera.target)
    if scene.lighting.viewer == "local":
        return safe_normalize(eye - P)
    return np.broadcast_to((eye - target) / np.linalg.norm(eye - target), P.shape)


def base_colour(m: Material, scene: Scene) -> np.ndarray:
    """The light-independent part Ie + ρa·Ia_global, (3,)."""
    return np.asarray(m.emission) + np.asarray(m.ambient) * np.asarray(scene.lighting.global_ambient)


def shade(P: np.ndarray, n: np.ndarray, m: Material, scene: Scene) -> np.ndarray:
    """I = Ie + ρa·Ia_global + Σ lights (point, then directional, then spot).

    Parameters
    ----------
    P, n : (N, 3) float64
        Surface points and unit normals.

    Returns
    -------
    (N, 3) float64 linear RGB.
    """
    s = Surface(P, n, view_vector(P, scene))
    model = scene.lighting.model
    c = base_colour(m, scene)
    c = np.broadcast_to(c, P.shape).copy()
    for kind, fn in (("point", point_light), ("directional", directional_light), ("spot", spot_light)):
        for L in scene.lights:
            if L.type == kind:
                c += fn(L, s, m, model)
    return c
