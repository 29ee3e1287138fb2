"""The float64 reference: analytic closed forms, raster against analytic, the lighting functions."""

from __future__ import annotations

import numpy as np

import wgshade
from helpers import L, M, O, scene
from wgshade.reference import lighting as ref


def test_analytic_plane_closed_form():
    """Orthographic camera, plane facing it, directional light: every pixel is
    ρe + ρa·Ia_g + ρd·Id·cos θ + ρs·Is·max(r·v, 0)^f exactly."""
    d = np.array([0.0, -0.6, -0.8])
    light = L(type="directional", direction=tuple(d), diffuse=(0.9, 0.7, 0.5), specular=(0.5, 0.5, 0.5))
    mat = M(emission=(0.01, 0.02, 0.03), specular=(1, 1, 1), shininess=3.0)
    s = scene([O(shape="plane", scale=3.0, material=mat)], [light], size=16,
              camera=wgshade.Camera(projection="orthographic", height=2.0),
              lighting=wgshade.Lighting(viewer="infinite"))
    img = wgshade.reference(s, mode="analytic")
    l = -d  # unit already
    n = np.array([0.0, 0.0, 1.0])
    r = 2 * (n @ l) * n - l
    expected = (np.array([0.01, 0.02, 0.03]) + 0.2 * 0.2 + 0.8 * np.array([0.9, 0.7, 0.5]) * (n @ l)
                + 0.5 * max(r @ np.array([0, 0, 1.0]), 0) ** 3.0)
    assert np.allclose(img[..., :3], expected, rtol=1e-14, atol=0)
    assert (img[..., 3] == 1).all()


def test_analytic_sphere_matches_fine_tessellation():
    """The raster reference of an ellipsoid converges to the analytic one as segments grow."""
    base = dict(lights=[L(type="point", position=(2, 2, 3))], size=48)
    errs = []
    for seg in (16, 64):
        s = scene([O(shape="sphere", segments=seg, scale=(1, 0.6, 0.8), rotate=(10, 20, 30))], **base)
        a, r = wgshade.reference(s, mode="analytic"), wgshade.reference(s, mode="raster")
        both = (a[..., 3] == 1) & (r[..., 3] == 1)
        errs.append(np.abs(a - r)[both].max())
    assert errs[1] < errs[0] / 4


def test_analytic_sphere_silhouette_and_normals():
    """Unit sphere under an orthographic camera: covered pixels are those with x² + y² < 1,
    and the emission-free, ambient-free diffuse under a light along +z equals n_z = √(1 − x² − y²)."""
    size = 32
    s = scene([O(shape="sphere", material=M(ambient=(0, 0, 0), diffuse=(1, 1, 1)))],
              [L(type="directional", direction=(0, 0, -1))], size=size,
              camera=wgshade.Camera(projection="orthographic", height=2.0),
              lighting=wgshade.Lighting(global_ambient=(0, 0, 0)))
    img = wgshade.reference(s, mode="analytic")
    c = (2 * np.arange(size) + 1) / size - 1
    x, y = np.meshgrid(c, -c)
    rr = x * x + y * y
    assert np.array_equal(img[..., 3] == 1, rr <= 1)
    assert np.allclose(img[..., 0][rr <= 1], np.sqrt(1 - rr[rr <= 1]), atol=1e-12)


def test_pow_guarded_follows_the_contract():
    x = np.array([0.0, -0.5, 0.25, 1.0])
    assert ref.pow_guarded(x, 0.0).tolist() == [1.0, 1.0, 1.0, 1.0]  # x^0 = 1, 0^0 included
    assert ref.pow_guarded(x, 2.0).tolist() == [0.0, 0.0, 0.0625, 1.0]


def test_safe_normalize_of_zero_is_zero_not_nan():
    out = ref.safe_normalize(np.array([[0.0, 0.0, 0.0], [3.0, 0.0, 4.0]]))
    assert np.isfinite(out).all() and out[0].tolist() == [0, 0, 0] and np.allclose(out[1], [0.6, 0, 0.8])


def test_reflect_and_specular_guard():
    n = np.array([[0.0, 0.0, 1.0]])
    l = np.array([[0.6, 0.0, 0.8]])
    assert np.allclose(ref.reflect_dir(n, l), [[-0.6, 0.0, 0.8]])
    m = M(specular=(1, 1, 1), shininess=1.0)
    c = ref.light_colours(m, L(position=(0, 0, 1)))
    behind = ref.specular_term(m, "phong", n, -l, np.array([[0.6, 0.0, -0.8]]), c)
    assert (behind == 0).all()  # n·l < 0: no specular, even where r·v > 0


def test_attenuation_and_spot():
    assert ref.attenuation(np.array([1.0, 0.5, 0.25]), np.array([2.0]))[0] == 1.0 / (1 + 1 + 1)
    axis = np.array([0.0, 0.0, -1.0])
    inside = np.array([[0.0, 0.0, 1.0]])  # the light is straight above: cos ψ = 1
    assert ref.spot_factor(inside, axis, np.cos(np.radians(30)), 5.0)[0] == 1.0
    outside = np.array([[np.sin(np.radians(40)), 0.0, np.cos(np.radians(40))]])
    assert ref.spot_factor(outside, axis, np.cos(np.radians(30)), 5.0)[0] == 0.0


def test_analytic_torus_closed_form():
    """Torus about z seen from +z by an orthographic camera, lit along −z: covered pixels are
    those with R − r < ρ < R + r, and the diffuse is n_z = √(1 − ((ρ − R)/r)²)."""
    R, r, size = 1.0, 0.4, 48
    s = scene([O(shape="torus", major=R, minor=r, material=M(ambient=(0, 0, 0), diffuse=(1, 1, 1)))],
              [L(type="directional", direction=(0, 0, -1))], size=size,
              camera=wgshade.Camera(projection="orthographic", height=3.0),
              lighting=wgshade.Lighting(global_ambient=(0, 0, 0)))
    img = wgshade.reference(s, mode="analytic")
    c = ((2 * np.arange(size) + 1) / size - 1) * 1.5
    x, y = np.meshgrid(c, -c)
    rho = np.hypot(x, y)
    inside = np.abs(rho - R) < r
    assert np.array_equal(img[..., 3] == 1, inside)
    expected = np.sqrt(1 - ((rho[inside] - R) / r) ** 2)
    assert np.allclose(img[..., 0][inside], expected, atol=1e-9)


def test_analytic_torus_converges_with_tessellation():
    base = dict(lights=[L(position=(2, 2, 3))], size=64)
    errs = []
    for seg in ([24, 12], [96, 48]):
        s = scene([O(shape="torus", segments=seg, rotate=(60, 0, 0))], **base)
        a, r = wgshade.reference(s, mode="analytic"), wgshade.reference(s, mode="raster")
        both = (a[..., 3] == 1) & (r[..., 3] == 1)
        errs.append(np.median(np.abs(a - r)[both]))
    assert errs[1] < errs[0] / 8  # second order: 4× the segments, ~16× less error
