"""Specialization: a scene's WGSL carries only the lights and terms it uses."""

from __future__ import annotations

from helpers import L, M, O, scene, shiny

import wgshade
from wgshade.shading.features import pipeline_keys, scene_features


def wgsl_of(renderer, s) -> str:
    return "\n".join(renderer.wgsl(s).values())


def test_minimal_gouraud_scene_has_no_unused_code(renderer):
    s = scene([O(shape="sphere", shading="gouraud")], [L(type="point", position=(1, 1, 3))])
    code = wgsl_of(renderer, s)
    for absent in ("spot_factor", "SpotLight", "attenuation(", "specular_factor", "pow(", "DirectionalLight",
                   "ambient_term", "reflect_dir", "front_facing) front: bool) -> @location(0) vec4<f32> {\n    var n",
                   "back_colour", "view_vector"):
        assert absent not in code, absent
    assert "fn point_light" in code and "@vertex" in code
    assert "fn fs_main" in code and "shade(P, n)" not in code  # no per-fragment lighting
    assert "front_facing" not in code


def test_phong_scene_lights_per_fragment_and_keeps_what_it_uses(renderer):
    s = scene([O(shape="sphere", shading="phong", material=shiny(20))],
              [L(type="spot", position=(0, 0, 3), cutoff=30, attenuation=(1, 0.1, 0)),
               L(type="directional", direction=(0, 0, -1), ambient=(0.1, 0.1, 0.1))],
              lighting=wgshade.Lighting(model="blinn", viewer="infinite", two_sided=True))
    code = wgsl_of(renderer, s)
    for present in ("fn spot_factor", "fn attenuation", "fn directional_light", "fn ambient_term",
                    "safe_normalize(l + v)", "frame.view_dir", "shade(P, n)", "if (!front)"):
        assert present in code, present
    for absent in ("fn point_light", "PointLight", "fn reflect_dir", "frame.eye", "v.colour = shade", "v.c0 = shade"):
        assert absent not in code, absent


def test_constant_normals_are_passed_flat(renderer):
    light = [L(type="point", position=(1, 1, 3))]
    plane = "\n".join(renderer.wgsl(scene([O(shape="plane", shading="phong")], light)).values())
    sphere = "\n".join(renderer.wgsl(scene([O(shape="sphere", shading="phong")], light)).values())
    assert "    normal: vec3<f32>," in plane and "plane3_at(v.p_value, v.p_ddx, v.p_ddy, d)" in plane
    assert "n_value" not in plane
    assert "safe_normalize(plane3_at(v.n_value, v.n_ddx, v.n_ddy, d))" in sphere


def test_no_specular_when_no_material_has_it(renderer):
    s = scene([O(material=M(specular=(0, 0, 0), shininess=50))], [L(type="point", position=(1, 1, 1))])
    f = scene_features(wgshade.validate_scene(s))
    assert not f.specular
    assert "specular" not in wgsl_of(renderer, s).replace("// #if specular", "")


def test_unit_attenuation_is_left_out():
    s = scene([O()], [L(type="point", position=(1, 1, 1), attenuation=(1, 0, 0)),
                      L(type="directional", direction=(0, 0, -1), attenuation=(1, 2, 3))])
    assert not scene_features(wgshade.validate_scene(s)).attenuation


def test_mixed_modes_get_one_pipeline_each(renderer):
    """One module per shading mode, and for Phong one per kind of interpolation: the host's
    planes (wgshade.setup) carry the difference, so screen-linear Phong only leaves out the
    per-pixel division (affine), and Gouraud's two interpolations share a module. No varying
    is left to the rasterizer's interpolation."""
    s = scene([O(shading="flat"), O(shading="gouraud"), O(shading="gouraud", interpolation="screen"),
               O(shading="phong"), O(shading="phong", interpolation="screen"), O(shading="phong")],
              [L(position=(1, 1, 1))])
    modules = renderer.wgsl(s)
    assert sorted((k.shading, k.affine) for k in modules) == [
        ("flat", False), ("gouraud", False), ("phong", False), ("phong", True)]
    for key, code in modules.items():
        assert "@interpolate(perspective)" not in code and "@interpolate(linear)" not in code
        assert ("fn plane_weights" in code) == ("fn mix3" in code) == (key.shading == "gouraud")
        assert ("fn plane3_at" in code) == (key.shading == "phong")
        if key.shading == "phong":
            assert ("1.0 / plane_at(v.sum, d)" in code) == ("fn plane_at" in code) == (not key.affine)
    assert len(set(pipeline_keys(wgshade.validate_scene(s)))) == 4


def test_an_orthographic_camera_leaves_out_the_division(renderer):
    light = [L(position=(1, 1, 1))]
    ortho = scene([O(shading="phong")], light, camera=wgshade.Camera(projection="orthographic"))
    (key,) = renderer.wgsl(ortho)
    code = renderer.wgsl(ortho)[key]
    assert key.affine and "v.sum" not in code and "sum: vec3<f32>" not in code  # neither passed nor used


def test_shininess_is_a_pipeline_constant(renderer):
    """A new shininess makes a new pipeline from the same shader module."""
    s = scene([O(shape="sphere", segments=8, material=shiny(17.0))], [L(position=(1, 1, 3))])
    assert "override SHININESS: f32;" in wgsl_of(renderer, s)
    renderer.render(s)
    modules, pipelines = renderer.stats["shader_modules"], renderer.stats["pipelines"]
    s.objects[0].material.shininess = 18.5
    renderer.render(s)
    assert renderer.stats["shader_modules"] == modules
    assert renderer.stats["pipelines"] == pipelines + 1


def test_changing_features_compiles_a_new_pipeline(renderer):
    s = scene([O(shape="sphere", segments=8)], [L(position=(1, 1, 3))])
    renderer.render(s)
    n = renderer.stats["pipelines"]
    s.lights.append(L(type="spot", position=(0, 0, 3)))
    renderer.render(s)
    assert renderer.stats["pipelines"] == n + 1


def test_the_debug_switch_compiles_every_feature_and_changes_no_pixel(renderer):
    """Renderer(specialize=False), for measuring what specialization saves: every term and
    light kind in every pipeline, and bit-identical images (each extra term is +0.0 or ×1.0)."""
    import numpy as np

    from wgshade.demo import demo_scene

    generic = wgshade.Renderer(specialize=False)
    L, O, M = wgshade.Light, wgshade.Object, wgshade.Material
    small = wgshade.RenderSettings(width=48, height=48)
    scenes = [
        demo_scene(),
        wgshade.Scene(render=small, lights=[L(position=(1, 1, 3))], objects=[O(shading="gouraud", segments=12)]),
        wgshade.Scene(render=small, lighting=wgshade.Lighting(two_sided=True, model="blinn", viewer="infinite"),
                      lights=[L(type="spot", position=(0, 0, 3), direction=(0, 0, -1), cutoff=30, exponent=4)],
                      objects=[O(shape="plane", material=M(specular=(1, 1, 1), shininess=10))]),
    ]
    for s in scenes:
        assert np.array_equal(generic.render(s), renderer.render(s))
    plain = scenes[1]
    lean, full = "\n".join(renderer.wgsl(plain).values()), "\n".join(generic.wgsl(plain).values())
    for name in ("fn spot_factor", "fn directional_light", "fn attenuation", "fn specular_term", "fn ambient_term"):
        assert name in full and name not in lean, name
