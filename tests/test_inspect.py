"""The pixel inspector: the GPU's value and the reference's at one pixel, the budget, and the
reference's terms, which add up to its colour, and vectors, which the terms follow from."""

from __future__ import annotations

import json

import numpy as np
import pytest
from helpers import L, M, O, run_cli, scene

import wgshade

LIGHTS = [L(position=(1.5, 2.0, 3.0), diffuse=(0.9, 0.8, 0.7), specular=(1, 1, 0.9), attenuation=(1, 0.1, 0.02)),
          L(type="directional", direction=(-0.5, -0.3, -1.0), diffuse=(0.3, 0.4, 0.5)),
          L(type="spot", position=(0.0, 0.5, 3.0), direction=(0.0, -0.15, -1.0), cutoff=25.0, exponent=6.0,
            diffuse=(0.2, 0.9, 0.3))]


@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
def test_the_terms_add_up_to_the_reference_and_the_gpu_value_is_the_renders(renderer, shading):
    s = wgshade.validate_scene(scene([O(shape="sphere", segments=16, shading=shading,
                                        material=M(specular=(0.8, 0.8, 0.8), shininess=20, emission=(0.01, 0, 0)))],
                                     LIGHTS, size=64))
    image = renderer.render(s)
    for row, col in ((32, 32), (20, 40), (40, 22)):
        found = wgshade.inspect(s, row, col, renderer=renderer)
        assert found.covered and found.obj == 0 and found.tri >= 0
        np.testing.assert_array_equal(found.gpu, image[row, col])
        total = sum(found.terms.values())
        np.testing.assert_allclose(total, found.reference[:3], rtol=1e-12, atol=1e-15)
        assert len(found.terms) == 1 + 3 * len(LIGHTS)
        assert found.dont_care or found.ratio <= 1.0


def test_the_phong_terms_follow_from_the_vectors(renderer):
    """Lit per pixel, each light's diffuse term is ρd·Id·max(n·l, 0)·attenuation·spot, and its
    specular ρs·Is·(r·v)^f where n·l > 0, from the inspector's own vectors."""
    m = M(specular=(0.8, 0.8, 0.8), shininess=20)
    s = wgshade.validate_scene(scene([O(shape="sphere", segments=32, material=m)], LIGHTS, size=64))
    found = wgshade.inspect(s, 30, 34, renderer=renderer)
    v = found.vectors
    assert abs(np.linalg.norm(v["normal"]) - 1) < 1e-12 and abs(np.linalg.norm(v["to_viewer"]) - 1) < 1e-12
    for i, (light, at) in enumerate(zip(s.lights, v["lights"], strict=True)):
        factor = at["attenuation"] * at["spot"]
        diffuse = np.multiply(m.diffuse, light.diffuse) * max(at["n_dot_l"], 0.0) * factor
        np.testing.assert_allclose(found.terms[f"light[{i}] ({light.type}) diffuse"], diffuse, rtol=1e-12, atol=1e-15)
        specular = np.multiply(m.specular, light.specular) * max(at["r_dot_v"], 0.0) ** m.shininess * factor
        specular = specular if at["n_dot_l"] > 0 else 0 * specular
        np.testing.assert_allclose(found.terms[f"light[{i}] ({light.type}) specular"], specular, rtol=1e-9, atol=1e-15)


def test_two_sided_lighting_shows_the_normal_it_lit(renderer):
    """A plane seen from behind with two-sided lighting: the normal the inspector gives is the
    flipped one, towards the viewer."""
    s = wgshade.validate_scene(scene([O(shape="plane", scale=2.0, rotate=(0, 180, 0), shading="phong")],
                                     [L(position=(0.0, 0.0, 3.0))], size=32,
                                     lighting=wgshade.Lighting(two_sided=True)))
    found = wgshade.inspect(s, 10, 13, renderer=renderer)  # off the diagonal between its two triangles
    assert found.covered and not found.dont_care
    assert found.vectors["normal"][2] > 0.99 and found.vectors["lights"][0]["n_dot_l"] > 0.9


def test_the_background_has_its_colour_as_its_one_term(renderer):
    s = scene([O(shape="sphere", scale=0.2)], [L(position=(1, 1, 3))], size=32)
    s = s.with_values({"render.background": [0.1, 0.2, 0.3]})
    found = wgshade.inspect(s, 0, 0, renderer=renderer)
    assert not found.covered and found.obj == -1 and found.vectors == {}
    np.testing.assert_array_equal(found.terms["background"], [0.1, 0.2, 0.3])
    assert found.ratio <= 1.0


def test_the_command_line_prints_it_and_refuses_a_pixel_outside(shared_device, tmp_path):
    from test_cli import SCENE

    path = tmp_path / "s.toml"
    path.write_text(SCENE)
    r = run_cli("inspect", path, 20, 24)
    assert r.returncode == 0 and r.stdout.startswith("pixel (row 20, col 24): object 0")
    assert "light[0] (point): l" in r.stdout
    data = json.loads(run_cli("inspect", path, 20, 24, "--json").stdout)
    assert data["covered"] and set(data["vectors"]) == {"position", "normal", "to_viewer", "lights"}
    bad = run_cli("inspect", path, 20, 48)
    assert bad.returncode == 2 and bad.stderr == f"wgshade: {path}: col: must be an integer in [0, 48), got 48\n"


def test_a_scene_shows_itself_in_jupyter_as_a_small_png(renderer):
    """Scene._repr_png_: the preview keeps the aspect, at most 256 px on the longer side, and
    is the scene's own image at that size."""
    import imageio.v3 as iio

    s = scene([O(shape="sphere", material=M(specular=(1, 1, 1), shininess=16))], [L(position=(1, 2, 3))])
    wide = s.with_values({"render.width": 1024, "render.height": 512})
    picture = iio.imread(wide._repr_png_(), extension=".png")
    assert picture.shape == (128, 256, 3)
    small = wide.with_values({"render.width": 256, "render.height": 128})
    np.testing.assert_array_equal(picture, renderer.render(small, srgb8=True))
    assert iio.imread(s._repr_png_(), extension=".png").shape == (96, 96, 3)  # small scenes as they are
