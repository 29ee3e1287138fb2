"""GPU renders against the float64 raster reference: every term, light, mode and convention."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest
from helpers import L, M, O, assert_matches_reference, scene, shiny

import wgshade

POINT = L(type="point", position=(1.5, 2.0, 3.0), diffuse=(0.9, 0.8, 0.7), specular=(1.0, 1.0, 0.9))
SUN = L(type="directional", direction=(-0.5, -0.3, -1.0), diffuse=(0.3, 0.4, 0.5), specular=(0.5, 0.5, 0.5))
SPOT = L(type="spot", position=(0.0, 0.5, 3.0), direction=(0.0, -0.15, -1.0), cutoff=25.0, exponent=6.0,
         diffuse=(0.2, 0.9, 0.3), specular=(0.4, 1.0, 0.4))


@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
@pytest.mark.parametrize("interpolation", ["perspective", "screen"])
def test_shading_modes_and_interpolation(renderer, shading, interpolation):
    s = scene([O(shape="sphere", segments=12, shading=shading, interpolation=interpolation, rotate=(60, 10, 0),
                 material=shiny(24))], [POINT, SUN, SPOT])
    c = assert_matches_reference(renderer, s)
    if shading == "flat":  # no interpolation: the goal holds on every compared pixel
        assert c.max_goal_ratio <= 1.0, c.summary()


@pytest.mark.parametrize("term", ["emission", "global_ambient", "light_ambient", "diffuse", "specular"])
def test_each_term_alone(renderer, term):
    black = (0.0, 0.0, 0.0)
    mat = M(ambient=(0.3, 0.2, 0.1), diffuse=black, specular=black, emission=black, shininess=16)
    light = L(type="point", position=(1, 1, 3), ambient=black, diffuse=black, specular=black)
    g = black
    if term == "emission":
        mat.emission = (0.25, 0.5, 0.75)
    elif term == "global_ambient":
        g = (0.5, 0.4, 0.3)
    elif term == "light_ambient":
        light.ambient = (0.7, 0.6, 0.5)
    elif term == "diffuse":
        mat.diffuse, light.diffuse = (0.8, 0.6, 0.4), (1.0, 0.9, 0.8)
    else:
        mat.specular, light.specular = (1.0, 0.9, 0.8), (1.0, 1.0, 1.0)
    s = scene([O(shape="sphere", segments=24, material=mat)], [light],
              lighting=wgshade.Lighting(global_ambient=g))
    assert_matches_reference(renderer, s)
    img = renderer.render(s)
    assert img[..., :3].max() > 0.05, f"{term} contributes nothing: the test would be vacuous"


@pytest.mark.parametrize("kind", ["point", "directional", "spot"])
@pytest.mark.parametrize("shading", ["gouraud", "phong"])
def test_each_light_kind(renderer, kind, shading):
    light = {"point": POINT, "directional": SUN, "spot": SPOT}[kind]
    s = scene([O(shape="plane", segments=8, scale=1.4, shading=shading, material=shiny(12))], [light])
    assert_matches_reference(renderer, s)


def test_attenuation(renderer):
    lights = [L(type="point", position=(0.5, 0.5, 1.0), attenuation=(0.5, 0.8, 0.3)),
              L(type="spot", position=(-0.5, 0.0, 1.5), direction=(0.2, 0, -1), cutoff=40, exponent=2,
                attenuation=(0.0, 0.0, 1.0))]
    s = scene([O(shape="plane", segments=4, scale=1.5, material=shiny(8))], lights)
    assert_matches_reference(renderer, s)


@pytest.mark.parametrize("cutoff,exponent", [(180.0, 5.0), (90.0, 0.0), (10.0, 40.0)])
def test_spot_cutoffs(renderer, cutoff, exponent):
    spot = L(type="spot", position=(0.2, 0.1, 1.2), direction=(0, 0, -1), cutoff=cutoff, exponent=exponent)
    s = scene([O(shape="plane", segments=2, scale=1.5)], [spot])
    assert_matches_reference(renderer, s)


@pytest.mark.parametrize("model", ["phong", "blinn"])
@pytest.mark.parametrize("viewer", ["local", "infinite"])
@pytest.mark.parametrize("f", [0.0, 1.0, 64.0, 128.0])
def test_specular_models_viewers_shininess(renderer, model, viewer, f):
    s = scene([O(shape="sphere", segments=32, material=shiny(f))], [POINT, SUN],
              lighting=wgshade.Lighting(model=model, viewer=viewer))
    assert_matches_reference(renderer, s)


def test_models_differ(renderer):
    """Guards against a test setup where phong and blinn happen to coincide."""
    base = dict(objects=[O(shape="sphere", segments=32, material=shiny(32))], lights=[POINT])
    a = renderer.render(scene(**base, lighting=wgshade.Lighting(model="phong")))
    b = renderer.render(scene(**base, lighting=wgshade.Lighting(model="blinn")))
    assert np.abs(a - b).max() > 0.05


@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
def test_two_sided(renderer, shading):
    """A plane seen from behind: lit with −n when two_sided, as is otherwise."""
    behind = L(type="point", position=(0.3, 0.2, -2.0))
    obj = O(shape="plane", segments=3, rotate=(0, 180, 0), shading=shading, material=shiny(10))
    one = scene([obj], [behind], lighting=wgshade.Lighting(two_sided=False))
    two = scene([obj], [behind], lighting=wgshade.Lighting(two_sided=True))
    assert_matches_reference(renderer, one)
    assert_matches_reference(renderer, two)
    # rotated 180° about y, the plane faces away (−z): the light behind it lights its front
    lit_one = renderer.render(one)[48, 48, :3]
    lit_two = renderer.render(two)[48, 48, :3]
    assert lit_one.max() > lit_two.max() + 0.1


def test_non_uniform_scale_renormalizes(renderer):
    s = scene([O(shape="sphere", segments=32, scale=(1.0, 0.25, 0.6), rotate=(20, 30, 40), material=shiny(16))],
              [POINT, SUN])
    assert_matches_reference(renderer, s)


def test_mirroring_scale_keeps_front_faces(renderer):
    s = scene([O(shape="sphere", segments=16, scale=(-1.0, 1.0, 1.0), material=shiny(16))], [POINT],
              lighting=wgshade.Lighting(two_sided=True))
    assert_matches_reference(renderer, s)


def test_many_lights(renderer):
    rng = np.random.default_rng(7)
    lights = []
    for i in range(18):
        kind = ("point", "directional", "spot")[i % 3]
        colour = tuple(rng.uniform(0.02, 0.12, 3))
        if kind == "directional":
            lights.append(L(type=kind, direction=tuple(rng.normal(size=3) - [0, 0, 2]), diffuse=colour, specular=colour))
        else:
            pos = tuple(rng.uniform(-2, 2, 3) + [0, 0, 3])
            lights.append(L(type=kind, position=pos, direction=tuple(-np.array(pos)), cutoff=30.0, exponent=2.0,
                            diffuse=colour, specular=colour, attenuation=(1.0, 0.05, 0.01)))
    s = scene([O(shape="sphere", segments=24, shading=sh, translate=(x, 0, 0), scale=0.7, material=shiny(20))
               for sh, x in (("gouraud", -0.8), ("phong", 0.8))], lights)
    c = assert_matches_reference(renderer, s)
    assert c.compared > 0


def test_several_objects_depth_test(renderer):
    """A small sphere in front of a plane in front of a large sphere; the depth test decides."""
    objs = [O(shape="sphere", segments=24, scale=1.2, translate=(0, 0, -1.5), material=shiny(8)),
            O(shape="plane", segments=2, scale=0.9, shading="gouraud", material=M(diffuse=(0.2, 0.8, 0.2))),
            O(shape="sphere", segments=16, scale=0.4, translate=(0.3, 0.2, 0.6), shading="flat")]
    s = scene(objs, [POINT, SUN], size=128)
    assert_matches_reference(renderer, s)
    img = renderer.render(s)
    assert (img[..., 3] == 1).sum() > 0.15 * img.shape[0] * img.shape[1]


def test_orthographic(renderer):
    s = scene([O(shape="sphere", segments=20, material=shiny(16))], [POINT],
              camera=wgshade.Camera(projection="orthographic", height=3.0))
    assert_matches_reference(renderer, s)


def test_image_conventions(renderer):
    """Row 0 is the top; pixel (i, j) has its centre at NDC ((2j+1)/W − 1, 1 − (2i+1)/H).

    Under an orthographic camera of height 2 looking at the plane z = 0, a
    plane of half-size 0.5 shifted to the upper left covers exactly the pixel
    centres with x in (−1, 0) and y in (0, 1).
    """
    w, h = 16, 8
    cam = wgshade.Camera(projection="orthographic", height=2.0, eye=(0, 0, 5))
    obj = O(shape="plane", scale=(0.5 * w / h, 0.5, 1), translate=(-0.5 * w / h, 0.5, 0),
            material=M(emission=(1, 1, 1), ambient=(0, 0, 0), diffuse=(0, 0, 0)))
    s = wgshade.Scene(render=wgshade.RenderSettings(width=w, height=h), camera=cam, objects=[obj])
    alpha = renderer.render(s)[..., 3]
    expected = np.zeros((h, w))
    expected[: h // 2, : w // 2] = 1.0
    assert (alpha == expected).all(), alpha


def test_background_and_alpha(renderer):
    s = scene([O(shape="sphere", scale=0.3)], [POINT])
    s.render.background = (0.25, 0.5, 0.75)
    img = renderer.render(s)
    assert (img[0, 0] == np.float32([0.25, 0.5, 0.75, 0.0])).all()
    assert img[48, 48, 3] == 1.0


@pytest.mark.parametrize("ext", ["obj", "ply", "stl", "glb"])
def test_mesh_formats(renderer, tmp_path, ext):
    import trimesh

    mesh = trimesh.creation.icosphere(subdivisions=2)
    assert mesh.vertex_normals.shape == mesh.vertices.shape  # computed, so the exporters write them
    path = tmp_path / f"ico.{ext}"
    mesh.export(path, include_normals=True) if ext == "obj" else mesh.export(path)
    for normals in ["smooth", "face"] + ([] if ext == "stl" else ["file"]):
        s = scene([O(shape="mesh", path=str(path), normals=normals, shading="phong", material=shiny(16))], [POINT])
        assert_matches_reference(renderer, s)


def test_second_render_creates_no_pipeline(renderer):
    s = scene([O(shape="sphere", segments=16, material=shiny(8)), O(shape="plane", shading="gouraud")],
              [POINT, SPOT])
    renderer.render(s)
    before = dict(renderer.stats)
    s.lights[0] = L(type="point", position=(-2, 1, 2), diffuse=(0.1, 0.9, 0.1), specular=(0.5, 0.5, 0.5))
    s.lights[1].diffuse = (0.9, 0.1, 0.1)
    s.objects[0].material.diffuse = (0.1, 0.1, 0.9)
    s.camera.eye = (0.5, 0.3, 4.0)
    renderer.render(s)
    assert renderer.stats["shader_modules"] == before["shader_modules"]
    assert renderer.stats["pipelines"] == before["pipelines"]


def test_deterministic_across_thread_counts(renderer, tmp_path):
    """LP_NUM_THREADS=0 (no rasterizer threads) and the default give bit-identical images.

    The default is this process's renderer when LP_NUM_THREADS is unset here (a new
    process costs seconds), else a second process."""
    scene_file = tmp_path / "s.toml"
    scene_file.write_text(
        '[render]\nwidth = 128\nheight = 96\n[[light]]\ntype = "point"\nposition = [1, 2, 3]\n'
        '[[object]]\nshape = "sphere"\nsegments = 24\n[object.material]\nspecular = [1, 1, 1]\nshininess = 30\n'
        '[[object]]\nshape = "plane"\nshading = "gouraud"\nscale = 2\ntranslate = [0, 0, -1]\n')
    outs = []
    if not os.environ.get("LP_NUM_THREADS"):
        outs.append(renderer.render(wgshade.load_scene(scene_file)))
    for threads in ((None, "0") if not outs else ("0",)):
        env = dict(os.environ)
        env.pop("LP_NUM_THREADS", None)
        if threads is not None:
            env["LP_NUM_THREADS"] = threads
        out = tmp_path / f"t{threads}.npy"
        subprocess.run([sys.executable, "-m", "wgshade", "render", str(scene_file), "-o", str(out)],
                       env=env, check=True, capture_output=True)
        outs.append(np.load(out))
    assert outs[0].tobytes() == outs[1].tobytes()


TILED = [
    [O(shape="sphere", segments=16, shading="phong", material=shiny(30), translate=(-0.6, 0, 0)),
     O(shape="torus", segments=(24, 12), shading="gouraud", rotate=(60, 0, 0), translate=(0.6, 0, 0)),
     O(shape="plane", scale=2.5, translate=(0, 0, -1), shading="flat")],
    [O(shape="plane", scale=0.9, shading="phong", material=shiny(12))],  # no depth attachment
    [O(shape="plane", scale=4.0, segments=3, shading="phong", material=shiny(12))],  # covers the image: no clear
]


@pytest.mark.parametrize("objects", TILED, ids=["meshes", "plane", "full-view-plane"])
@pytest.mark.parametrize("tile", [37, 64])
def test_tiles_are_bit_identical_to_one_pass(objects, tile):
    """Each tile is drawn with the viewport offset by its corner and the same interpolation
    set-up (its anchors shifted by whole pixels, exactly), so the tiles join into the image
    one pass gives, bit for bit, edge tiles smaller than the rest included."""
    s = scene(objects, [POINT], size=150)
    s.render.height = 100
    whole = wgshade.Renderer().render(s)
    tiled_renderer = wgshade.Renderer(tile=tile)
    tiled = tiled_renderer.render(s)
    assert tiled.tobytes() == whole.tobytes()
    assert tiled_renderer.stats["frames"] == 1
    # the buffers the tiles rewrote are restored: a plain render of the same renderer agrees
    assert wgshade.Renderer(tile=4096).render(s).tobytes() == tiled_renderer.render(s).tobytes()


def test_images_wider_than_a_viewport_get_a_projection_per_tile(renderer):
    """Past the device's largest viewport each tile has its own projection: its vertices round
    differently in float32, so a pixel centre within the don't-care band of an edge can flip;
    everything else is bit-identical, and the image is within budget of the reference."""
    s = scene(TILED[0], [POINT], size=150)
    tiled_renderer = wgshade.Renderer(tile=50)
    tiled_renderer.max_texture = 100  # as if 150 were more than the device's viewport
    v = wgshade.validate_scene(s)
    tiled, whole = tiled_renderer.render(v), renderer.render(v)
    from wgshade.reference.raster import raster_reference

    dont_care = raster_reference(v).fragments.dont_care
    differ = (tiled != whole).any(axis=2)
    assert not (differ & ~dont_care).any()
    assert_matches_reference(tiled_renderer, v)


def test_an_image_wider_than_the_device_renders_in_tiles(renderer):
    s = scene([O(shape="sphere", segments=12, shading="phong", material=shiny(20))], [POINT], size=8)
    s.render.width = renderer.max_texture + 1
    image = renderer.render(s)
    assert image.shape == (8, renderer.max_texture + 1, 4) and image[..., 3].any()


def test_an_image_larger_than_memory_is_refused(renderer, monkeypatch):
    monkeypatch.setattr("wgshade.limits.available_memory", lambda: 10 ** 9)
    s = scene([O()], [POINT], size=8000)
    with pytest.raises(wgshade.SceneError, match="8000 × 8000 needs its float32 image: about 1.02 GB, more than "
                                                 "the 1 GB of memory available") as e:
        renderer.render(s)
    assert e.value.key == "render.width"
    s.render.width = s.render.height = 1500  # the image fits, its float64 reference does not
    renderer.render(s)
    with pytest.raises(wgshade.SceneError, match="1500 × 1500 needs its float64 reference and budget: about 1.12 GB"):
        wgshade.reference(s)


def test_light_buffers_grow_and_shrink(renderer):
    """More lights than the storage buffer held reallocate it; the bind groups follow."""
    s = scene([O(shape="sphere", segments=12, material=shiny(8))], [POINT])
    assert_matches_reference(renderer, s)
    s.lights = [L(type="point", position=(np.cos(a), np.sin(a), 2.5), diffuse=(0.03, 0.03, 0.03),
                  specular=(0.03, 0.03, 0.03)) for a in np.linspace(0, 6, 40)]
    assert_matches_reference(renderer, s)
    s.lights = s.lights[:3]
    assert_matches_reference(renderer, s)


def test_lights_beyond_a_uniform_buffer_use_storage(renderer):
    """1400 lights: the per-object colour products outgrow 64 KiB and move to a storage buffer."""
    rng = np.random.default_rng(11)
    lights = [L(type="directional", direction=tuple(rng.normal(size=3) - [0, 0, 2]), ambient=(1e-4,) * 3,
                diffuse=(4e-4,) * 3, specular=(4e-4,) * 3) for _ in range(1400)]
    s = scene([O(shape="sphere", segments=12, material=shiny(10))], lights, size=32)
    from wgshade.shading.features import colours_binding, scene_features
    assert colours_binding(scene_features(wgshade.validate_scene(s))).space == "storage"
    assert_matches_reference(renderer, s)


def test_subnormal_inputs_flush_within_budget(renderer):
    """lavapipe flushes subnormal float32 values to zero; the budget's 2^-126 floor covers it."""
    tiny = (1e-39, 2e-39, 5e-40)  # subnormal in float32
    s = scene([O(shape="sphere", segments=12, material=M(emission=tiny, ambient=(0, 0, 0), diffuse=(1, 1, 1)))],
              [L(type="point", position=(1, 2, 3), diffuse=(0.5, 0.5, 0.5))],
              lighting=wgshade.Lighting(global_ambient=(0, 0, 0)))
    assert_matches_reference(renderer, s)


@pytest.mark.parametrize("segments", [1, 6])
@pytest.mark.parametrize("shading", ["gouraud", "phong"])
def test_ground_plane_crossing_the_eye_plane(renderer, segments, shading):
    """A ground plane reaching behind the camera: its triangles cross w = 0 and are clipped at
    the near plane. The reference handles them with homogeneous barycentrics and compares them
    like any other (only the clip line itself is don't-care)."""
    ground = O(shape="plane", segments=segments, scale=20.0, rotate=(-90, 0, 0), shading=shading,
               material=shiny(12))
    s = scene([ground], [L(type="point", position=(0.5, 2.0, 0.0), attenuation=(1, 0.2, 0.05)), SUN],
              camera=wgshade.Camera(eye=(0, 1.0, 3.0), target=(0, 0, 0)), size=96)
    v = wgshade.validate_scene(s)
    from wgshade.geometry.camera import view_projection
    from wgshade.geometry.objects import object_mesh
    mesh = object_mesh(v.objects[0])
    w = (np.c_[mesh.positions, np.ones(len(mesh.positions))] @ view_projection(v.camera, 96, 96).T)[:, 3]
    assert (w < 0).any() and (w > 0).any()  # some vertices behind the eye
    assert_matches_reference(renderer, s, min_compared=0.8)


def test_rerendering_after_changes_is_exact(renderer):
    """Buffers are reused and unchanged uploads skipped: A, then B, then A again gives A's pixels."""
    a = scene([O(shape="sphere", segments=12, material=shiny(8))], [POINT, SPOT])
    first = renderer.render(a)
    b = scene([O(shape="sphere", segments=12, material=shiny(8, diffuse=(0.1, 0.9, 0.1)))],
              [L(type="point", position=(-1, 0, 2)), SPOT])
    assert not np.array_equal(renderer.render(b), first)
    assert np.array_equal(renderer.render(a), first)


@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
def test_torus(renderer, shading):
    s = scene([O(shape="torus", segments=[32, 16], rotate=(60, 20, 0), shading=shading, material=shiny(24))],
              [POINT, SUN, SPOT])
    assert_matches_reference(renderer, s)


@pytest.mark.parametrize("shape", ["plane", "sphere", "torus", "mesh"])
def test_subdivide_every_shape(renderer, tmp_path, shape):
    import trimesh

    path = None
    if shape == "mesh":
        path = str(tmp_path / "ico.ply")
        trimesh.creation.icosphere(subdivisions=1).export(path)
    obj = O(shape=shape, path=path, subdivide=2, shading="gouraud", rotate=(50, 10, 0), material=shiny(16),
            segments=None if shape == "mesh" else ({"plane": 2, "sphere": 8, "torus": [12, 6]}[shape]))
    assert_matches_reference(renderer, scene([obj], [POINT, SUN]))


def test_subdivision_brings_gouraud_towards_the_highlight(renderer):
    """The lecture: Gouraud loses highlights on big polygons; subdividing recovers them."""
    from wgshade.reference.raster import raster_reference

    errs = []
    for k in (0, 1, 2, 3):
        s = scene([O(shape="sphere", segments=8, subdivide=k, shading="gouraud", material=shiny(60))],
                  [L(position=(1.0, 1.5, 4.0))], size=96)
        g = renderer.render(s)
        phong = raster_reference(wgshade.validate_scene(scene([O(shape="sphere", segments=8, subdivide=k,
                                                                 shading="phong", material=shiny(60))],
                                                               [L(position=(1.0, 1.5, 4.0))], size=96)))
        # off the don't-care pixels: where a pixel centre lies on an edge the reference may take
        # another triangle (seen: one of the far side, ambient only, 1.2 below the GPU's front)
        both = (g[..., 3] == 1) & (phong.image[..., 3] == 1) & ~phong.fragments.dont_care
        errs.append(np.abs(g[..., :3] - phong.image[..., :3])[both].max())
    assert errs[0] > 0.2 and all(b < a for a, b in zip(errs, errs[1:], strict=False)), errs


PARAM_SPHERE = dict(shape="parametric", x="sin(u) * cos(v)", y="sin(u) * sin(v)", z="cos(u)",
                    u=(0.0, np.pi), v=(0.0, 2 * np.pi))
IMPLICIT_SPHERE = dict(shape="implicit", f="x**2 + y**2 + z**2 - 1", bounds=((-1.2, -1.2, -1.2), (1.2, 1.2, 1.2)))


@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
@pytest.mark.parametrize("shape", ["parametric", "implicit"])
def test_parametric_and_implicit(renderer, shape, shading):
    kw = dict(PARAM_SPHERE, segments=(24, 48)) if shape == "parametric" else dict(IMPLICIT_SPHERE, resolution=24)
    s = scene([O(**kw, shading=shading, rotate=(30, 0, 0), material=shiny(24))], [POINT, SUN])
    assert_matches_reference(renderer, s)


@pytest.mark.parametrize("kw", [dict(PARAM_SPHERE, segments=(64, 128)), dict(IMPLICIT_SPHERE, resolution=96)],
                         ids=["parametric", "implicit"])
def test_parametric_and_implicit_spheres_against_the_analytic_sphere(renderer, kw):
    s = scene([O(**kw, material=shiny(16))], [POINT], size=96)
    exact = wgshade.reference(scene([O(shape="sphere", material=shiny(16))], [POINT], size=96), mode="analytic")
    img = renderer.render(s)
    both = (img[..., 3] == 1) & (exact[..., 3] == 1)
    err = np.abs(img[..., :3] - exact[..., :3])[both]
    assert (img[..., 3] != exact[..., 3]).sum() < 0.01 * both.sum()  # silhouette pixels only
    assert np.median(err) < 2e-3 and err.max() < 0.05


def test_flattened_sphere_against_the_analytic_ellipsoid(renderer):
    """A 100:1 non-uniformly scaled sphere: normals through the inverse transpose."""
    s = scene([O(shape="sphere", segments=128, scale=(1.5, 1.5, 0.015), rotate=(50, 0, 0), material=shiny(16))],
              [POINT, SUN], size=96)
    assert_matches_reference(renderer, s)
    exact = wgshade.reference(s, mode="analytic")
    img = renderer.render(s)
    both = (img[..., 3] == 1) & (exact[..., 3] == 1)
    assert np.median(np.abs(img[..., :3] - exact[..., :3])[both]) < 2e-3


@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
def test_degenerate_triangles_and_cancelling_normals_stay_finite(renderer, tmp_path, shading):
    """A zero-area triangle and a triangle whose vertex normals cancel across it: the fallback
    is safe_normalize's (nearly) zero normal, lit by the base colour only, on the GPU and in
    the reference alike; never NaN."""
    path = tmp_path / "bad.obj"
    path.write_text(
        "v -1 -1 0\nv 1 -1 0\nv 0 1 0\nv 2 2 0\nv 2 2 0\nv 3 3 0\n"
        "vn 1 0 0.001\nvn -1 0 0.001\nvn 0 0 1\nvn 0 0 1\nvn 0 0 1\nvn 0 0 1\n"
        "f 1//1 2//2 3//3\nf 4//4 5//5 6//6\n")
    s = scene([O(shape="mesh", path=str(path), normals="file", shading=shading, material=shiny(8))],
              [L(position=(0.2, 0.1, 3.0))], lighting=wgshade.Lighting(two_sided=True))
    img = renderer.render(s)
    assert np.isfinite(img).all()
    assert_matches_reference(renderer, s, min_compared=0.2)


@pytest.mark.parametrize("offset", [(1e6, 1e6, 1e6), (1e6, -3e5, 2e6), (300.0, 0.0, 0.0)])
def test_scenes_far_from_the_origin_render_as_well_as_at_it(renderer, offset):
    """Render space: a scene 10^6 out (camera, light and object moved together) gives the
    image it gives at the origin. Drawn in world coordinates it was off by up to 0.8 and
    over the budget at hundreds of pixels (float32 at 10^6 is good to 1/16)."""
    def at(o):
        o = np.asarray(o, dtype=np.float64)
        return wgshade.Scene(render=wgshade.RenderSettings(width=64, height=64),
                             camera=wgshade.Camera(eye=tuple(o + [0, 0, 4]), target=tuple(o)),
                             lights=[L(type="point", position=tuple(o + [2, 2, 3]))],
                             objects=[O(shape="sphere", shading="phong", segments=24, translate=tuple(o),
                                        material=shiny(30))])

    far, near = wgshade.validate_scene(at(offset)), wgshade.validate_scene(at((0, 0, 0)))
    assert_matches_reference(renderer, far)
    from wgshade.geometry.camera import render_origin, render_space
    assert np.allclose(render_origin(far), offset) and render_space(render_space(far)) == render_space(far)
    a, b = renderer.render(far), renderer.render(near)
    assert np.abs(a - b).max() <= 1e-5 * (1 + np.abs(b).max())


def test_an_equal_scene_reuses_the_last_frames_work_and_a_changed_one_does_not(renderer, tmp_path, monkeypatch):
    """The fast path: rendering a scene equal (in values and types) to the last one skips
    validation, packing and uploads; any change, an in-place one included, goes the full way."""
    import wgshade.gpu.renderer as gpu

    s = scene([O(shape="sphere", segments=12, material=shiny(16))], [L(position=(1.0, 1.0, 3.0))])
    v = wgshade.validate_scene(s)
    first = renderer.render(v)
    calls = []
    real = gpu.validate_scene
    monkeypatch.setattr(gpu, "validate_scene", lambda x: calls.append(1) or real(x))
    assert np.array_equal(renderer.render(v), first) and not calls
    v.lights[0].position = (-1.0, 1.0, 3.0)  # in place
    moved = renderer.render(v)
    assert calls and not np.array_equal(moved, first)
    assert_matches_reference(renderer, v)
    v.objects[0].subdivide = False  # equal to 0, but not an integer: validation must see it
    with pytest.raises(wgshade.SceneError, match="subdivide"):
        renderer.render(v)


def test_a_scene_that_does_not_pickle_is_validated_again(renderer, monkeypatch):
    """The equal-scene check compares pickled bytes; a scene that cannot be pickled (here a
    lambda hung on it) is never taken for equal, and renders the same through validation."""
    import wgshade.gpu.renderer as gpu

    v = wgshade.validate_scene(scene([O(shape="sphere", segments=12, material=shiny(16))], [L(position=(1.0, 1.0, 3.0))]))
    first = renderer.render(v)
    calls = []
    real = gpu.validate_scene
    monkeypatch.setattr(gpu, "validate_scene", lambda x: calls.append(1) or real(x))
    assert np.array_equal(renderer.render(v), first) and not calls
    v.note = lambda: None
    assert np.array_equal(renderer.render(v), first) and calls


def test_an_edited_mesh_file_is_new_geometry_in_an_equal_scene(renderer, tmp_path):
    import trimesh

    path = tmp_path / "m.obj"
    trimesh.creation.icosphere(subdivisions=1).export(path)
    s = wgshade.validate_scene(scene([O(shape="mesh", path=str(path), normals="smooth")], [POINT]))
    a = renderer.render(s)
    trimesh.creation.box().export(path)
    os.utime(path, ns=(os.stat(path).st_atime_ns, os.stat(path).st_mtime_ns + 10 ** 9))
    b = renderer.render(s)
    assert not np.array_equal(a, b)
    assert_matches_reference(renderer, s)


# --- back faces left out where they cannot be seen -------------------------------------------

@pytest.fixture(scope="module")
def every_face(renderer):
    """A renderer that draws every face (``cull=False``), to hold the culled images to."""
    return wgshade.Renderer(cull=False)


CLOSED = {
    "phong": ([O(shape="sphere", segments=24, material=shiny(16))], {}),
    "gouraud": ([O(shape="sphere", segments=24, shading="gouraud", material=shiny(16))], {}),
    "flat": ([O(shape="torus", segments=(24, 12), shading="flat", rotate=(60, 0, 0))], {}),
    "two-sided": ([O(shape="torus", segments=(32, 16), rotate=(70, 10, 0), material=shiny(8))],
                  {"lighting": wgshade.Lighting(two_sided=True)}),
    "orthographic": ([O(shape="sphere", segments=20, scale=(1.0, 0.5, 0.8), material=shiny(16))],
                     {"camera": wgshade.Camera(projection="orthographic", height=3.0)}),
    "mixed": ([O(shape="sphere", segments=16, scale=0.5, translate=(0.3, 0.2, 0.6), shading="gouraud"),
               O(shape="plane", segments=2, scale=1.5, translate=(0, 0, -0.5), material=shiny(8))], {}),
}


@pytest.mark.parametrize("name", CLOSED)
def test_culling_back_faces_changes_no_pixel(renderer, every_face, name):
    """Closed shapes wholly beyond the near plane are drawn with their back faces culled: the
    image is the one of every face drawn, bit for bit, wherever the reference cares."""
    from wgshade.reference.raster import raster_reference

    objects, sections = CLOSED[name]
    s = wgshade.validate_scene(scene(objects, [POINT, SUN], size=128, **sections))
    before = renderer.stats["culled_draws"]
    culled = renderer.render(s)
    solids = sum(o.shape != "plane" for o in objects)
    assert renderer.stats["culled_draws"] - before == solids
    drawn = every_face.render(s)
    assert every_face.stats["culled_draws"] == 0
    cares = ~raster_reference(s).fragments.dont_care
    assert np.array_equal(culled[cares], drawn[cares])
    assert (culled[..., 3] == 1).sum() > 500


CONVEX = {
    "phong": [O(shape="sphere", segments=24, material=shiny(16))],
    "gouraud": [O(shape="sphere", segments=24, shading="gouraud", material=shiny(16))],
    "flat": [O(shape="sphere", segments=12, shading="flat", rotate=(30, 40, 0))],
    "ellipsoid": [O(shape="sphere", segments=20, scale=(1.2, 0.5, 0.8), rotate=(20, 0, 50), material=shiny(40))],
}


@pytest.mark.parametrize("name", CONVEX)
def test_a_lone_convex_solid_is_drawn_without_a_depth_test(renderer, every_face, name):
    """One convex solid with its back faces culled: no triangle can hide another, so it is
    drawn with no depth attachment, and the image is the one of every face drawn with the
    depth test, bit for bit, wherever the reference cares."""
    from wgshade.reference.raster import raster_reference

    s = wgshade.validate_scene(scene(CONVEX[name], [POINT, SUN], size=128))
    before = renderer.stats["depth_tests_left_out"]
    image = renderer.render(s)
    assert renderer.stats["depth_tests_left_out"] == before + 1
    drawn = every_face.render(s)
    assert every_face.stats["depth_tests_left_out"] == 0
    cares = ~raster_reference(s).fragments.dont_care
    assert np.array_equal(image[cares], drawn[cares])
    assert (image[..., 3] == 1).sum() > 500


@pytest.mark.parametrize("case", ["torus", "two spheres", "near plane cuts", "cull = false"])
def test_the_depth_test_stays_unless_one_convex_solid_is_culled(renderer, case):
    sphere = O(shape="sphere", segments=16, material=shiny(8))
    objects, camera = {"torus": ([O(shape="torus", rotate=(60, 0, 0))], wgshade.Camera()),
                       "two spheres": ([sphere, O(shape="sphere", segments=12, scale=0.3, translate=(0.3, 0.3, 1.2))],
                                       wgshade.Camera()),
                       "near plane cuts": ([sphere], wgshade.Camera(eye=(0.0, 0.0, 1.08), near=0.2)),
                       "cull = false": ([O(shape="sphere", segments=16, cull=False)], wgshade.Camera())}[case]
    s = scene(objects, [POINT], size=64, camera=camera, lighting=wgshade.Lighting(two_sided=True))
    before = renderer.stats["depth_tests_left_out"]
    assert_matches_reference(renderer, s)
    assert renderer.stats["depth_tests_left_out"] == before


def test_a_torus_taken_for_convex_shows_through_itself(renderer, monkeypatch):
    """The convexity test is what keeps the image right: a torus seen nearly edge-on, drawn
    culled without a depth test, shows its far side through its near side (118 pixels)."""
    from wgshade.gpu import geometry as gpu_geometry
    from wgshade.reference.raster import raster_reference

    s = wgshade.validate_scene(scene([O(shape="torus", segments=(32, 16), rotate=(80, 0, 0))], [POINT], size=96))
    cares = ~raster_reference(s).fragments.dont_care
    right = wgshade.Renderer().render(s)
    monkeypatch.setattr(gpu_geometry, "GeometryBuffers", _convex_buffers(gpu_geometry.GeometryBuffers))
    wrong = wgshade.Renderer().render(s)
    assert (np.abs(wrong - right)[cares] > 1e-3).any(axis=-1).sum() > 20


def _convex_buffers(cls):
    """GeometryBuffers whose mesh is always taken for convex."""
    class Convex(cls):
        def __setattr__(self, name, value):
            super().__setattr__(name, True if name == "convex" else value)
    return Convex


# --- no set-up for triangles the GPU cannot draw -----------------------------------------------

LEFT_OUT = {  # (objects, sections, the least share of triangles left out)
    "phong sphere": ([O(shape="sphere", segments=24, material=shiny(16))], {}, 0.5),
    "gouraud sphere": ([O(shape="sphere", segments=24, shading="gouraud", material=shiny(16))], {}, 0.5),
    "screen-linear": ([O(shape="sphere", segments=20, interpolation="screen", material=shiny(16))], {}, 0.5),
    "orthographic": ([O(shape="sphere", segments=20, scale=(1.0, 0.5, 0.8), material=shiny(16))],
                     {"camera": wgshade.Camera(projection="orthographic", height=3.0)}, 0.4),
    "torus beyond the edges": ([O(shape="torus", segments=(48, 24), rotate=(30, 0, 0), material=shiny(8))],
                               {"camera": wgshade.Camera(eye=(0.4, 0.3, 2.2))}, 0.55),
    "open plane beyond the edges": ([O(shape="plane", segments=24, scale=4.0, rotate=(-50, 0, 0), material=shiny(8))],
                                    {}, 0.45),
}


def _set_up_whole(monkeypatch):
    """record_planes as the renderer calls it, but setting up every triangle."""
    from wgshade.gpu import geometry as gpu_geometry

    real = gpu_geometry.record_planes
    monkeypatch.setattr(gpu_geometry, "record_planes", lambda *a, **k: real(*a, **{**k, "leave_out": False}))


@pytest.mark.parametrize("name", LEFT_OUT)
def test_triangles_the_gpu_cannot_draw_get_no_set_up(monkeypatch, name):
    """Sure back faces of a culled solid and triangles beyond the image get zeros for their
    planes and are not drawn: the image is the one of every triangle set up and drawn, bit
    for bit at every pixel (a drawn triangle's planes are the same bits, in the same order),
    and a share of the triangles is left out."""
    objects, sections, share = LEFT_OUT[name]
    s = wgshade.validate_scene(scene(objects, [POINT, SUN], size=96, **sections))
    renderer = wgshade.Renderer()  # its own: a renderer that drew this scene before sets up nothing
    before = renderer.stats["triangles_left_out"]
    image = renderer.render(s)
    left_out = renderer.stats["triangles_left_out"] - before
    gb = renderer._last_frame.draws[0].geometry
    assert len(renderer._last_frame.draws) == 1
    triangles = gb.count // 3
    assert left_out >= share * triangles, (left_out, triangles)
    assert gb.drawn[1] == 3 * (triangles - left_out)  # the index buffer drawn holds the rest
    _set_up_whole(monkeypatch)
    whole = wgshade.Renderer()
    np.testing.assert_array_equal(image, whole.render(s))
    assert whole.stats["triangles_left_out"] == 0
    assert (image[..., 3] == 1).sum() > 1000


def test_objects_that_share_triangles_share_what_is_left_out(renderer):
    """Two objects of the same triangles share one set-up and one index buffer: where one of
    them draws its back faces (``cull = false``), no back face is left out, whichever comes
    first."""
    culled = O(shape="sphere", segments=12, material=shiny(16))
    drawn = O(shape="sphere", segments=12, cull=False)
    for objects in ([culled, drawn], [drawn, culled]):
        before = renderer.stats["triangles_left_out"]
        renderer.render(wgshade.validate_scene(scene(objects, [POINT], size=48)))
        assert renderer.stats["triangles_left_out"] == before
        assert len({id(d.geometry) for d in renderer._last_frame.draws}) == 1
    renderer.render(wgshade.validate_scene(scene([culled], [POINT], size=48)))
    assert renderer.stats["triangles_left_out"] > before  # alone, its back faces are left out


def test_a_slack_too_small_leaves_out_triangles_that_are_drawn(monkeypatch):
    """The slack is what keeps the image right: with the corners taken to move by -1/2 px
    instead of up to 1/16 px, front faces on the silhouette and triangles at the image's
    edges lose their planes (475 pixels), which the comparison above catches."""
    from wgshade.gpu import setup

    objects, sections, _ = LEFT_OUT["torus beyond the edges"]
    s = wgshade.validate_scene(scene(objects, [POINT, SUN], size=96, **sections))
    right = wgshade.Renderer().render(s)
    monkeypatch.setattr(setup, "SNAP", -0.5)
    wrong = wgshade.Renderer().render(s)
    assert (~np.isclose(wrong, right, rtol=0, atol=1e-3)).any(axis=-1).sum() > 200


def test_objects_are_drawn_nearest_first_with_the_same_image(renderer):
    """With the depth test, the nearest object is drawn first so that what it hides is not
    shaded: a floor listed first is drawn last. The image is the one of the scene listed
    nearest first, bit for bit wherever the reference cares, and matches the reference."""
    from wgshade.reference.raster import raster_reference

    floor = O(shape="plane", segments=2, scale=3.0, translate=(0, 0, -1.2), material=shiny(8))
    ball = O(shape="sphere", segments=16, material=shiny(16))
    bead = O(shape="sphere", segments=8, scale=0.2, translate=(0.4, 0.3, 1.4), shading="gouraud")
    def counts() -> list[int]:
        return [d.geometry.count for d in renderer._last_frame.draws]

    alone = []
    for obj in (bead, ball, floor):
        renderer.render(scene([obj], [POINT], size=16))
        alone += counts()
    assert len(set(alone)) == 3  # the three meshes told apart by their index counts
    listed = wgshade.validate_scene(scene([floor, ball, bead], [POINT, SUN], size=96))
    image = renderer.render(listed)
    assert counts() == alone  # the bead, the ball, the floor
    expected = renderer.render(wgshade.validate_scene(scene([bead, ball, floor], [POINT, SUN], size=96)))
    assert counts() == alone
    cares = ~raster_reference(listed).fragments.dont_care
    assert np.array_equal(image[cares], expected[cares])
    assert_matches_reference(renderer, listed)


@pytest.mark.parametrize("camera", [wgshade.Camera(eye=(0.2, 0.1, 0.0), target=(0, 0, -1)),
                                    wgshade.Camera(eye=(0.0, 0.0, 1.08), near=0.2)],
                         ids=["eye-inside", "near-plane-cuts"])
def test_back_faces_that_can_be_seen_are_drawn(renderer, camera):
    """From inside a sphere, or where the near plane cuts it open, its inside (back faces) is
    seen: nothing is culled and the image matches the reference."""
    inside = L(type="point", position=(0.1, 0.3, 0.2), attenuation=(1.0, 0.5, 0.0))
    s = scene([O(shape="sphere", segments=32, material=shiny(8))], [inside, POINT], size=96, camera=camera,
              lighting=wgshade.Lighting(two_sided=True))
    before = renderer.stats["culled_draws"]
    assert_matches_reference(renderer, s)
    assert renderer.stats["culled_draws"] == before


def test_the_culling_pipeline_is_compiled_once_and_by_prepare(renderer):
    """A camera that moves into a sphere and out again compiles one pipeline for each case,
    once; ``prepare`` compiles the one that the next frame draws with."""
    s = scene([O(shape="sphere", segments=12, material=shiny(23.5))], [POINT], size=32)
    compiled = renderer.prepare(s)
    assert compiled == 1
    before = renderer.stats["pipelines"]
    renderer.render(s)
    assert renderer.stats["pipelines"] == before
    for eye, new in (((0, 0, 0.1), 1), ((0, 0, 5), 0), ((0, 0, 0.2), 0)):
        s.camera.eye = eye
        s.camera.target = (0, 0, -5)
        renderer.render(s)
        assert renderer.stats["pipelines"] == before + new
        before = renderer.stats["pipelines"]


def test_an_object_with_cull_false_draws_every_face(renderer, every_face):
    s = wgshade.validate_scene(scene([O(shape="sphere", segments=24, material=shiny(16), cull=False),
                                      O(shape="sphere", segments=12, scale=0.3, translate=(0.8, 0.8, 0.5))],
                                     [POINT], size=64))
    before = renderer.stats["culled_draws"]
    image = renderer.render(s)
    assert renderer.stats["culled_draws"] - before == 1  # the second sphere only
    from wgshade.reference.raster import raster_reference

    cares = ~raster_reference(s).fragments.dont_care
    assert np.array_equal(image[cares], every_face.render(s)[cares])


# --- no clear where a lone plane covers every pixel ------------------------------------------

FULL_VIEW = [O(shape="plane", scale=4.0, segments=2, material=shiny(20)),
             O(shape="plane", scale=(8.0, 6.0, 1.0), rotate=(-30, 10, 5), shading="gouraud", material=shiny(8)),
             O(shape="plane", scale=2.0, shading="flat")]


@pytest.mark.parametrize("obj", FULL_VIEW, ids=["phong", "tilted-gouraud", "flat-ortho"])
def test_a_plane_over_the_whole_view_is_drawn_without_a_clear(renderer, obj):
    """Every pixel is drawn, so the colour target is not cleared first: after a frame of
    background alone (alpha 0 everywhere) every pixel has the plane's alpha, and the image
    matches the reference."""
    camera = wgshade.Camera(projection="orthographic", height=3.0) if obj.shading == "flat" else wgshade.Camera()
    empty = scene([], [POINT], size=96, camera=camera)
    empty.render.background = (0.9, 0.1, 0.4)
    renderer.render(empty)
    s = scene([obj], [POINT], size=96, camera=camera)
    before = renderer.stats["clears_left_out"]
    image = renderer.render(s)
    assert renderer.stats["clears_left_out"] == before + 1
    assert (image[..., 3] == 1.0).all()
    assert_matches_reference(renderer, s)


@pytest.mark.parametrize("obj,camera", [
    (O(shape="plane", scale=1.5), wgshade.Camera()),  # inside the view
    (O(shape="plane", scale=50.0, rotate=(-80, 0, 0)), wgshade.Camera()),  # a ground plane to the horizon
    (O(shape="plane", scale=4.0), wgshade.Camera(eye=(0, 0, 0.05), near=0.1)),  # the near plane cuts it
], ids=["inside", "horizon", "near-plane"])
def test_a_plane_that_leaves_pixels_uncovered_is_cleared(renderer, obj, camera):
    """After a frame that covers every pixel, the pixels this plane leaves uncovered (the
    reference's, where it cares) are exactly the background again."""
    from wgshade.reference.raster import raster_reference

    renderer.render(scene([O(shape="plane", scale=4.0, material=shiny(20))], [POINT], size=96))
    s = wgshade.validate_scene(scene([obj], [POINT], size=96, camera=camera))
    s.render.background = (0.25, 0.5, 0.75)
    before = renderer.stats["clears_left_out"]
    image = renderer.render(s)
    assert renderer.stats["clears_left_out"] == before
    frags = raster_reference(s).fragments
    uncovered = ~frags.covered & ~frags.dont_care
    assert uncovered.sum() > 100
    assert (image[uncovered] == np.float32([0.25, 0.5, 0.75, 0.0])).all()


def _moving_sphere(frames: int = 6):
    from helpers import ANIMATED

    from wgshade.scene.loading import loads_scene

    text = ANIMATED.replace("frames = 6", f"frames = {frames}").replace("segments = 16", "segments = 13") + (
        '[[animation.path]]\nkey = "object[0].translate"\nfrom = [0, 0, 0]\nto = [0.3, -0.2, 0.1]\n')
    return loads_scene(text.encode(), path="/x/moving.toml")


def test_the_geometry_cache_is_bounded_in_memory(renderer, monkeypatch):
    """An object that moves gets new triangles every frame. The renderer keeps old ones only
    within GEOMETRY_CACHE_BYTES (the least recently drawn go first), not 64 of them whatever
    their size; the frames are still those rendered alone."""
    from wgshade.scene.animation import frame_scenes

    s = _moving_sphere(6)
    alone = [renderer.render(f) for f in frame_scenes(s)]
    newest = next(reversed(renderer.geometry.cache.values()))  # 13 segments: no other test's triangles
    moved = lambda: [g for g in renderer.geometry.cache.values() if len(g.faces) == len(newest.faces)]  # noqa: E731
    assert len(moved()) == 6  # within the default bound, every place is kept
    monkeypatch.setattr(renderer.geometry.cache, "nbytes", int(2.5 * newest.nbytes()))
    for f in frame_scenes(_moving_sphere(7))[1:]:  # six more places, none of them cached
        renderer.render(f)
    assert len(moved()) <= 3 and sum(g.nbytes() for g in renderer.geometry.cache.values()) <= 3.5 * newest.nbytes()
    assert all(np.array_equal(a, b) for a, b in zip(alone, renderer.render_frames(s), strict=True))


def test_a_frame_keeps_the_triangles_it_draws_whatever_the_bound(renderer, monkeypatch):
    """Objects of one frame above GEOMETRY_CACHE_BYTES together are all kept: the next frame
    (a light moved) makes none of them again."""
    from wgshade.gpu import geometry as module

    monkeypatch.setattr(renderer.geometry.cache, "nbytes", 1)
    objects = [O(shape="sphere", segments=12, translate=(-1.0, 0.0, 0.0)), O(shape="torus", translate=(1.0, 0.0, 0.0)),
               O(shape="sphere", segments=10, translate=(0.0, 1.0, 0.0))]
    renderer.render(scene(objects, [L(position=(2.0, 2.0, 3.0))], size=32))
    made = []
    real = module.object_mesh
    monkeypatch.setattr(module, "object_mesh", lambda obj: made.append(obj) or real(obj))
    renderer.render(scene(objects, [L(position=(-2.0, 2.0, 3.0))], size=32))
    assert made == []


def _narrowing_scenes() -> list:
    """Scenes one after another into one target: a sphere moving about, another background,
    two depth-tested objects, a plane over the whole view (no clear at all), the eye inside a
    sphere (its vertices behind the eye: the drawn pixels not known), and the sphere again."""
    light = [L(position=(2.0, 2.0, 3.0))]
    sphere = lambda x, **kw: O(shape="sphere", segments=12, translate=(x, 0.2 * x, 0.0), scale=(0.5, 0.5, 0.5), **kw)  # noqa: E731

    def blue(objects):
        s = scene(objects, light, size=64)
        s.render.background = (0.1, 0.2, 0.3)
        return s

    return [scene([sphere(0.0)], light, size=64), scene([sphere(0.9)], light, size=64),
            scene([sphere(-1.2)], light, size=64), blue([sphere(-1.2)]), blue([sphere(0.4)]),
            scene([sphere(0.3), O(shape="torus", translate=(-0.4, 0.0, -1.0))], light, size=64),
            scene([O(shape="plane", scale=(20.0, 20.0, 1.0))], light, size=64),
            scene([sphere(0.0)], light, size=64),
            scene([O(shape="sphere", segments=12, scale=(10.0, 10.0, 10.0))], light, size=64,
                  lighting=wgshade.Lighting(two_sided=True)),
            scene([sphere(0.5)], light, size=64)]


def test_the_clear_is_narrowed_to_the_pixels_the_frames_before_wrote(renderer, monkeypatch):
    """Where the frames since the last clear wrote a small part of the target, the background
    is drawn over that part only (Target.narrowed), and every image is the same, bit
    for bit, as with the whole target cleared; a rectangle too small is caught."""
    from wgshade.gpu import plan, target

    def images():
        out = []
        for s in _narrowing_scenes():
            out.append(renderer.render(s))
        return out

    renderer.frames.target = None
    before = renderer.stats["clears_narrowed"]
    narrowed = images()
    assert renderer.stats["clears_narrowed"] - before >= 4
    monkeypatch.setattr(target, "NARROW_CLEAR", -1.0)  # the whole target cleared every time
    cleared = images()
    assert all(np.array_equal(a.view(np.uint32), b.view(np.uint32)) for a, b in zip(narrowed, cleared, strict=True))
    monkeypatch.setattr(target, "NARROW_CLEAR", 0.5)
    monkeypatch.setattr(plan, "BOX_MARGIN", -4.0)  # a defect: the rectangle 4 px short on each side
    renderer.frames.target = None
    short = images()
    assert not all(np.array_equal(a, b) for a, b in zip(short, cleared, strict=True))


def test_a_python_built_scene_rendered_again_is_not_validated_again(renderer, monkeypatch):
    """The plan remembers the scene as it was asked for: a scene built in Python whose values
    share one tuple (which pickles unlike its validated twin) finds it the second time."""
    import wgshade.gpu.renderer as gpu

    grey = (0.5, 0.5, 0.5)
    s = scene([O(shape="sphere", segments=12, material=M(diffuse=grey, specular=grey, shininess=8))],
              [L(position=(1.0, 1.0, 3.0), diffuse=grey, specular=grey)])
    first = renderer.render(s)
    calls = []
    real = gpu.validate_scene
    monkeypatch.setattr(gpu, "validate_scene", lambda x: calls.append(1) or real(x))
    assert np.array_equal(renderer.render(s), first) and not calls
    s.lights[0].position = (-1.0, 1.0, 3.0)  # in place: validated again
    assert not np.array_equal(renderer.render(s), first) and calls


def test_the_cache_bound_is_the_renderers_to_set():
    """Renderer(cache_bytes=0) keeps no triangles beyond those of the frame in hand; the
    default keeps the three spheres."""
    def kept(r) -> int:
        for segments in (8, 9, 10):
            r.render(scene([O(shape="sphere", segments=segments)], [L(position=(1.0, 1.0, 3.0))], size=16))
        return len(r.geometry.cache)

    assert kept(wgshade.Renderer(cache_bytes=0)) == 1
    assert kept(wgshade.Renderer()) == 3


def test_equal_values_however_written_find_the_plan(renderer):
    """Lists or tuples, one tuple shared or two, ints for floats, NumPy scalars, a number for a
    uniform scale: the same validated values, so the same frame plan (validated, not planned
    and uploaded again), and the same image. A value that differs makes a new plan."""
    def written(kind: int):
        grey = (0.5, 0.5, 0.5)
        if kind == 0:
            material = M(diffuse=grey, specular=grey, shininess=8)
            pos, scale, translate = (1.0, 2.0, 3.0), 1.5, (0.0, 0.1, 0.0)
        elif kind == 1:
            material, pos, scale, translate = M(diffuse=[0.5] * 3, specular=(0.5, 0.5, 0.5), shininess=8.0), [1, 2, 3], \
                (1.5, 1.5, 1.5), [0, 0.1, 0]
        else:
            material = M(diffuse=np.full(3, 0.5), specular=tuple(np.float32(0.5) for _ in range(3)), shininess=np.int64(8))
            pos, scale, translate = np.array([1.0, 2.0, 3.0]), np.float64(1.5), (np.float64(0.0), 0.1, 0)
        return scene([O(shape="sphere", segments=12, material=material, scale=scale, translate=translate)],
                     [L(position=pos)], size=48)

    first = renderer.render(written(0))
    plan = renderer._last_frame
    for kind in (1, 2, 1, 0):
        assert np.array_equal(renderer.render(written(kind)), first)
        assert renderer._last_frame is plan, kind
    moved = written(1)
    moved.lights[0].position = [1, 2, 3.5]
    renderer.render(moved)
    assert renderer._last_frame is not plan


def test_scenes_taken_up_again_write_their_values_not_a_new_plan(renderer):
    """Two scenes that differ in a light's values, in turn: after the first of each, no plan is
    made again (their uniforms are written again instead) and every image is the one each
    renders alone. A scene whose camera moved in between sets its planes up again."""
    import dataclasses

    def lit(position, diffuse, eye=(0.0, 0.0, 5.0)):
        return wgshade.validate_scene(scene([O(shape="sphere", segments=16, material=shiny(12))],
                                            [L(position=position, diffuse=diffuse), L(position=(-2, 1, 3))],
                                            camera=wgshade.Camera(eye=eye), size=64))

    a, b = lit((1, 2, 3), (0.9, 0.8, 0.7)), lit((-1, 2, 3), (0.2, 0.9, 0.3))
    alone = {"a": renderer.render(a), "b": renderer.render(b)}
    plans = renderer.stats["plans"]
    for name in "abababba":
        assert np.array_equal(renderer.render(a if name == "a" else b), alone[name]), name
    assert renderer.stats["plans"] == plans
    moved = dataclasses.replace(b, camera=wgshade.Camera(eye=(0.5, 0.2, 5.0)))
    renderer.render(moved)  # the sphere's planes set up for another camera: a's plan is stale
    assert np.array_equal(renderer.render(a), alone["a"]) and renderer.stats["plans"] > plans
