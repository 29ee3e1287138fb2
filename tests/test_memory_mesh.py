"""Meshes from memory: a trimesh.Trimesh or NumPy arrays render, and are referenced, bit for
bit as the same mesh from a file; bad arrays get the scene's one-line errors."""

from __future__ import annotations

import dataclasses
import pickle

import numpy as np
import pytest
import trimesh
from helpers import L, M, O, scene

import wgshade
from wgshade.reference.raster import raster_reference

LIGHTS = [L(position=(1.5, 2.0, 3.0), specular=(1, 1, 1)), L(type="directional", direction=(-0.4, -0.2, -1.0))]
SHINY = M(specular=(0.8, 0.8, 0.8), shininess=24)


def _obj_file(tmp_path, with_normals: bool) -> tuple[str, trimesh.Trimesh]:
    """An icosphere, a little squashed, with one zero-area triangle added, written as an OBJ,
    and the Trimesh of exactly the file's values (loaded back as wgshade loads files)."""
    m = trimesh.creation.icosphere(subdivisions=2)
    v = m.vertices * (1.0, 0.8, 0.9)
    f = np.vstack([m.faces, [[0, 0, 1]]])  # degenerate: drawn as files draw it
    path = str(tmp_path / ("n.obj" if with_normals else "plain.obj"))
    mesh = trimesh.Trimesh(v, f, process=False)
    if with_normals:
        mesh.vertex_normals = trimesh.Trimesh(v, m.faces, process=False).vertex_normals
    mesh.export(path, include_normals=with_normals)
    loaded = next(iter(trimesh.load_scene(path, process=False).geometry.values()))
    return path, loaded


@pytest.mark.parametrize("with_normals", [False, True])
@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
def test_a_mesh_from_memory_renders_bit_for_bit_as_its_file(renderer, tmp_path, with_normals, shading):
    path, loaded = _obj_file(tmp_path, with_normals)
    keys = dict(shading=shading, material=SHINY, rotate=(20, 30, 0))
    from_file = wgshade.validate_scene(scene([O(shape="mesh", path=path, **keys)], LIGHTS, size=96))
    forms = [wgshade.Object.from_trimesh(loaded, **keys),
             O(shape="mesh", mesh=(loaded.vertices, loaded.faces) + ((loaded.vertex_normals,) if with_normals else ()),
               **keys)]
    image = renderer.render(from_file)
    reference = raster_reference(from_file).image
    assert (image[..., 3] > 0).sum() > 1000
    for obj in forms:
        s = wgshade.validate_scene(scene([obj], LIGHTS, size=96))
        assert s.objects[0].normals == from_file.objects[0].normals == ("file" if with_normals else "smooth")
        np.testing.assert_array_equal(renderer.render(s), image)
        np.testing.assert_array_equal(raster_reference(s).image, reference)


def test_a_scene_with_a_mesh_from_memory_pickles_checks_and_renders_again(renderer, tmp_path):
    """Validated, it holds the arrays (MeshArrays, equal by digest); pickled (for Dask) and
    back, it renders the same and passes its check."""
    _, loaded = _obj_file(tmp_path, False)
    s = wgshade.validate_scene(scene([wgshade.Object.from_trimesh(loaded, material=SHINY)], LIGHTS, size=64))
    assert isinstance(s.objects[0].mesh, wgshade.scene.model.MeshArrays)
    back = pickle.loads(pickle.dumps(s))
    assert back.objects[0].mesh == s.objects[0].mesh
    np.testing.assert_array_equal(renderer.render(back), renderer.render(s))
    assert wgshade.check(back, renderer).ok


def test_a_mesh_from_memory_rendered_again_is_not_validated_again(renderer, monkeypatch):
    import wgshade.gpu.renderer as gpu

    v, f = trimesh.creation.icosphere(subdivisions=3).vertices, trimesh.creation.icosphere(subdivisions=3).faces
    s = scene([O(shape="mesh", mesh=(v, f))], LIGHTS, size=64)
    first = renderer.render(s)
    calls = []
    real = gpu.validate_scene
    monkeypatch.setattr(gpu, "validate_scene", lambda x: calls.append(1) or real(x))
    assert np.array_equal(renderer.render(s), first) and not calls
    v[0] *= 1.5  # the user's array changed in place: a new mesh
    assert not np.array_equal(renderer.render(s), first) and calls


V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0], [0, 0, 1], [1, 0, 1], [0, 1, 1], [1, 1, 1], [2, 0, 0],
              [0, 2, 0]], dtype=np.float64)
F = np.array([[0, 1, 2], [1, 3, 2]])


@pytest.mark.parametrize("mesh, keys, fault", [
    ((V, np.array([[0, 1, 12]])), {}, "object[0].mesh.faces: index 12 out of range for 10 vertices"),
    ((V, np.array([[0, 1, -1]])), {}, "object[0].mesh.faces: index -1 out of range for 10 vertices"),
    ((np.where(np.arange(30).reshape(10, 3) == 4, np.nan, V), F), {},
     "object[0].mesh.vertices: vertex 1 is not finite: [1.0, nan, 0.0]"),
    ((np.where(np.arange(30).reshape(10, 3) == 0, np.inf, V), F), {},
     "object[0].mesh.vertices: vertex 0 is not finite: [inf, 0.0, 0.0]"),
    ((V[:, :2], F), {}, "object[0].mesh.vertices: expected shape (N, 3), got (10, 2)"),
    ((V, F.astype(np.float64)), {}, "object[0].mesh.faces: expected integers, got dtype float64"),
    ((V.astype(str), F), {}, "object[0].mesh.vertices: expected numbers, got dtype <U32"),
    ((V, np.zeros((0, 3), int)), {}, "object[0].mesh.faces: has no faces: a mesh needs at least one triangle"),
    ((V, F, V[:4]), {}, "object[0].mesh.normals: 4 normals for 10 vertices"),
    ((V, F, V), {}, "object[0].mesh.normals: normal 0 is [0.0, 0.0, 0.0]: not a direction"),
    ((V,), {}, "object[0].mesh: expected a trimesh.Trimesh, or (vertices, faces) or (vertices, faces, "
               "vertex_normals) arrays, got tuple"),
    ("sphere.obj", {}, "object[0].mesh: expected a trimesh.Trimesh, or (vertices, faces) or (vertices, faces, "
                       "vertex_normals) arrays, got str"),
    ((V, F), {"path": "m.obj"}, "object[0].mesh: and path are both given: a mesh comes from memory or from a "
                                "file, not both"),
    ((V, F), {"materials": "file"}, 'object[0].materials: materials = "file" reads Wavefront OBJ/MTL files: a mesh '
                                    "from memory has none"),
    ((V, F), {"normals": "file"}, "object[0].normals: is 'file' but the mesh was given without vertex normals"),
    ((V, F), {"subdivide": 4}, "object[0].subdivide: would make about 512 triangles"),
])
def test_bad_arrays_are_one_line_naming_the_key(mesh, keys, fault):
    s = scene([O(shape="mesh", mesh=mesh, **keys)], LIGHTS)
    if "subdivide" in keys:
        s.render = dataclasses.replace(s.render, max_triangles=100)
    with pytest.raises(wgshade.SceneError) as e:
        wgshade.validate_scene(s)
    assert str(e.value).startswith(f"<scene>: {fault}"), str(e.value)
    assert "\n" not in str(e.value)


def test_a_mesh_key_on_another_shape_is_refused():
    with pytest.raises(wgshade.SceneError, match=r"object\[0\]\.mesh: applies to shape = 'mesh' only"):
        wgshade.validate_scene(scene([O(shape="sphere", mesh=(V, F))], LIGHTS))
