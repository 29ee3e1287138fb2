"""Bad input, in scene files (through the command line) and in the Python API."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest
from helpers import L, O, scene

import wgshade

GOOD = """
[render]
width = 32
height = 32
[camera]
eye = [0, 0, 5]
[[light]]
type = "point"
position = [1, 1, 3]
[[object]]
shape = "sphere"
segments = 8
[object.material]
specular = [1, 1, 1]
shininess = 10
"""

SPHERE = 'shape = "sphere"\nsegments = 8'
PARAM = 'shape = "parametric"\nx = "u"\ny = "v"\nz = "u * v"\nu = [0, 1]\nv = [0, 1]'
IMPLICIT = 'shape = "implicit"\nf = "x*x + y*y + z*z - 0.5"\nbounds = [[-1, -1, -1], [1, 1, 1]]\nresolution = 16'
# (replacement of a line of GOOD or extra text, the key the message must name)
BAD_FILES = [
    ("width = 32", "width = 0", "render.width"),
    ("width = 32", "width = 32.5", "render.width"),
    ("width = 32", "width = \"big\"", "render.width"),
    ("width = 32", "widht = 32", "render.widht"),
    ("eye = [0, 0, 5]", "eye = [0, 0, 0]", "camera.target"),
    ("eye = [0, 0, 5]", "eye = [0, nan, 5]", "camera.eye[1]"),
    ("eye = [0, 0, 5]", "eye = [0, 0, inf]", "camera.eye[2]"),
    ("eye = [0, 0, 5]", "eye = [0, 5]", "camera.eye"),
    ("eye = [0, 0, 5]", "up = [0, 0, 1]", "camera.up"),
    ("eye = [0, 0, 5]", "fov_y = 180", "camera.fov_y"),
    ("eye = [0, 0, 5]", "near = 0", "camera.near"),
    ("eye = [0, 0, 5]", "far = 0.05", "camera.far"),
    ("eye = [0, 0, 5]", "projection = \"fisheye\"", "camera.projection"),
    ("type = \"point\"", "type = \"area\"", "light[0].type"),
    ("position = [1, 1, 3]", "", "light[0].position"),
    ("position = [1, 1, 3]", "position = [1, 1, 3]\ndirection = [0, 0, 0]", "light[0].direction"),
    ("position = [1, 1, 3]", "position = [1, 1, 3]\nattenuation = [0, 0, 0]", "light[0].attenuation"),
    ("position = [1, 1, 3]", "position = [1, 1, 3]\nattenuation = [1, -1, 0]", "light[0].attenuation[1]"),
    ("position = [1, 1, 3]", "position = [1, 1, 3]\ncutoff = 120", "light[0].cutoff"),
    ("position = [1, 1, 3]", "position = [1, 1, 3]\nexponent = -1", "light[0].exponent"),
    ("position = [1, 1, 3]", "position = [1, 1, 3]\ndiffuse = [1e300, 0, 0]", "light[0].diffuse"),
    ("shape = \"sphere\"", "shape = \"cube\"", "object[0].shape"),
    ("segments = 8", "segments = 0", "object[0].segments"),
    ("segments = 8", "segments = 8\nscale = [1, 0, 1]", "object[0].scale"),
    ("segments = 8", "segments = 8\nshading = \"toon\"", "object[0].shading"),
    ("segments = 8", "segments = 8\ncull = \"no\"", "object[0].cull"),
    ("segments = 8", "segments = 8\ninterpolation = \"cubic\"", "object[0].interpolation"),
    ("segments = 8", "segments = 8\npath = \"x.obj\"", "object[0].path"),
    ("shininess = 10", "shininess = -1", "object[0].material.shininess"),
    ("shininess = 10", "shininess = 10\ncolour = [1, 0, 0]", "object[0].material.colour"),
    ("[[object]]", "[extra]\n[[object]]", "extra"),
    (SPHERE, "shape = \"mesh\"\npath = \"missing.obj\"", "object[0].path"),
    (SPHERE, "shape = \"mesh\"\npath = \"garbage.obj\"", "object[0].path"),
    (SPHERE, "shape = \"mesh\"\npath = \"cube.stl\"\nnormals = \"file\"", "object[0].normals"),
    (SPHERE, "shape = \"mesh\"\npath = \"cube.stl\"\nsegments = 3", "object[0].segments"),
    ("[render]", "[render\n", ""),
    (SPHERE, "shape = \"torus\"\nminor = 1.5", "object[0].minor"),
    (SPHERE, "shape = \"torus\"\nmajor = 0", "object[0].major"),
    (SPHERE, "shape = \"torus\"\nsegments = [8]", "object[0].segments"),
    (SPHERE, "shape = \"torus\"\nsegments = [8, 2]", "object[0].segments[1]"),
    ("segments = 8", "segments = 8\nmajor = 2", "object[0].major"),
    ("segments = 8", "segments = 8\nsubdivide = -1", "object[0].subdivide"),
    ("segments = 8", "segments = 8\nsubdivide = 7", "object[0].subdivide"),
    ("segments = 8", "segments = 8\nsubdivide = 1.5", "object[0].subdivide"),
    (SPHERE, PARAM.replace('x = "u"', 'x = "__import__(\'os\').system(\'true\')"'), "object[0].x"),
    (SPHERE, PARAM.replace('x = "u"', 'x = "u.real"'), "object[0].x"),
    (SPHERE, PARAM.replace('x = "u"', 'x = "w * 2"'), "object[0].x"),
    (SPHERE, PARAM.replace('x = "u"', 'x = "u +"'), "object[0].x"),
    (SPHERE, PARAM.replace('y = "v"\n', ''), "object[0].y"),
    (SPHERE, PARAM.replace("u = [0, 1]", "u = [1, 1]"), "object[0].u"),
    (SPHERE, PARAM.replace("u = [0, 1]", "u = [0, nan]"), "object[0].u[1]"),
    (SPHERE, PARAM + "\nsegments = [0, 4]", "object[0].segments[0]"),
    (SPHERE, IMPLICIT.replace("resolution = 16", "resolution = 0"), "object[0].resolution"),
    (SPHERE, IMPLICIT.replace("[1, 1, 1]]", "[1, -1, 1]]"), "object[0].bounds"),
    (SPHERE, IMPLICIT.replace('f = "x*x + y*y + z*z - 0.5"', 'f = "x * y * q"'), "object[0].f"),
    (SPHERE, IMPLICIT + "\nsegments = 4", "object[0].segments"),
    ("segments = 8", "segments = 8\nf = \"x\"", "object[0].f"),
]

# faults only the geometry finds (the grid must be evaluated): exit 2 from render, SceneError from the API
GEOMETRY_FAULTS = [
    (PARAM.replace('x = "u"', 'x = "log(u - 0.5)"'), "object[0].x", "not finite"),
    (IMPLICIT.replace('f = "x*x + y*y + z*z - 0.5"', 'f = "x*x + y*y + z*z + 1"'), "object[0].f", "no zero"),
    (IMPLICIT.replace('f = "x*x + y*y + z*z - 0.5"', 'f = "sqrt(x) - 0.5"'), "object[0].f", "not finite"),
]


def _cube_stl(folder):
    import trimesh

    trimesh.creation.box().export(folder / "cube.stl")
    (folder / "garbage.obj").write_bytes(b"\x00\x01 this is not a mesh \xff")


def _run(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "wgshade", *args], capture_output=True, text=True, cwd=cwd)


@pytest.mark.parametrize("old,new,key", BAD_FILES, ids=[b[2] or "syntax" for b in BAD_FILES])
def test_bad_scene_file_one_line_exit_2_nothing_written(tmp_path, capsys, old, new, key):
    text = GOOD.replace(old, new, 1)
    assert text != GOOD
    _cube_stl(tmp_path)
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(wgshade.SceneError) as e:
        wgshade.load_scene(path)
    assert e.value.key == key
    assert e.value.file == str(path)
    out = tmp_path / "out.png"
    out.write_bytes(b"previous")
    # the command line in-process (same code as the console script, without an interpreter
    # start per case; test_missing_and_unreadable_scene_files and others run real processes)
    from wgshade.cli import main

    assert main(["render", str(path), "-o", str(out)]) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert str(path) in lines[0] and key in lines[0] and "Traceback" not in captured.err
    assert captured.out == ""
    assert out.read_bytes() == b"previous"
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(["bad.toml", "out.png", "cube.stl", "garbage.obj"])


def test_missing_and_unreadable_scene_files(tmp_path):
    r = _run("render", str(tmp_path / "nope.toml"), "-o", str(tmp_path / "o.png"))
    assert r.returncode == 2 and "nope.toml" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    p = tmp_path / "locked.toml"
    p.write_text(GOOD)
    p.chmod(0)
    if os.geteuid() != 0:  # root reads anything
        r = _run("render", str(p), "-o", str(tmp_path / "o.png"))
        assert r.returncode == 2


def test_bad_output_paths(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(GOOD)
    for out, fault in ((tmp_path / "o.jpg", ".npy or .png"), (tmp_path / "no" / "o.png", "does not exist")):
        r = _run("render", str(path), "-o", str(out))
        assert r.returncode == 2 and fault in r.stderr and len(r.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize("mutate,key", [
    (lambda s: setattr(s.lights[0], "position", (1, float("nan"), 1)), "light[0].position[1]"),
    (lambda s: setattr(s.lights[0], "position", None), "light[0].position"),
    (lambda s: setattr(s.lights[0], "type", "laser"), "light[0].type"),
    (lambda s: setattr(s.camera, "target", s.camera.eye), "camera.target"),
    (lambda s: setattr(s.objects[0].material, "shininess", float("inf")), "object[0].material.shininess"),
    (lambda s: setattr(s.objects[0], "scale", "big"), "object[0].scale"),
    (lambda s: setattr(s.render, "height", -3), "render.height"),
    (lambda s: setattr(s.lighting, "two_sided", "yes"), "lighting.two_sided"),
    (lambda s: setattr(s.objects[0], "cull", 0), "object[0].cull"),
    (lambda s: (setattr(s.objects[0], "shape", "mesh"), setattr(s.objects[0], "segments", None)), "object[0].path"),
])
def test_python_api_raises_scene_errors(renderer, mutate, key):
    s = scene([O(shape="sphere", segments=8)], [L(type="point", position=(1, 1, 3))])
    mutate(s)
    for call in (renderer.render, lambda x: wgshade.reference(x, mode="raster"), wgshade.validate_scene):
        with pytest.raises(wgshade.SceneError) as e:
            call(s)
        assert e.value.key == key and e.value.file == "<scene>"


def test_reference_rejects_unknown_mode():
    with pytest.raises(wgshade.SceneError, match="mode"):
        wgshade.reference(scene([O()], []), mode="exact")


def test_good_scene_loads_with_contract_defaults(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text(GOOD)
    s = wgshade.load_scene(p)
    assert s.lighting.model == "phong" and s.lighting.global_ambient == (0.2, 0.2, 0.2)
    assert s.objects[0].material.diffuse == (0.8, 0.8, 0.8) and s.objects[0].material.ambient == (0.2, 0.2, 0.2)
    assert s.lights[0].attenuation == (1.0, 0.0, 0.0) and s.lights[0].cutoff == 180.0
    assert s.render.background == (0.0, 0.0, 0.0) and s.camera.up == (0.0, 1.0, 0.0)


@pytest.mark.parametrize("new,key,fault", GEOMETRY_FAULTS, ids=[g[1] + " " + g[2] for g in GEOMETRY_FAULTS])
def test_geometry_faults(renderer, tmp_path, capsys, new, key, fault):
    path = tmp_path / "bad.toml"
    path.write_text(GOOD.replace(SPHERE, new, 1))
    s = wgshade.load_scene(path)
    with pytest.raises(wgshade.SceneError) as e:
        renderer.render(s)
    assert e.value.key == key and fault in e.value.fault and e.value.file == str(path)
    with pytest.raises(wgshade.SceneError):
        wgshade.reference(s, mode="raster")
    out = tmp_path / "out.npy"
    from wgshade.cli import main
    assert main(["render", str(path), "-o", str(out)]) == 2  # in-process: the same main() as the command
    err = capsys.readouterr().err
    assert key in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


# --- the triangle budget ([render] max_triangles) -------------------------------------------

def _file(tmp_path, text: str):
    path = tmp_path / "s.toml"
    path.write_text(text)
    return path


def test_a_scene_of_half_a_billion_triangles_is_refused_within_a_second(tmp_path):
    """A 256-segment sphere subdivided 6 times grew to 18.8 GB and ran past 120 s."""
    import time

    path = _file(tmp_path, '[[object]]\nshape = "sphere"\nsegments = 256\nsubdivide = 6\n')
    r = subprocess.run([sys.executable, "-m", "wgshade", "render", str(path), "-o", str(tmp_path / "o.png")],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and not (tmp_path / "o.png").exists()
    assert r.stderr == (f"wgshade: {path}: object[0].subdivide: would make about 536 870 912 triangles, "
                        "about 805 GB to render and check, over render.max_triangles = 4 000 000\n")
    t0 = time.perf_counter()  # in-process, without the interpreter's start
    with pytest.raises(wgshade.SceneError):
        wgshade.load_scene(path)
    assert time.perf_counter() - t0 < 1.0


@pytest.mark.parametrize("shape, key", [
    ('shape = "plane"\nsegments = 40', "segments"),
    ('shape = "sphere"\nsegments = 40', "segments"),
    ('shape = "torus"\nsegments = [60, 30]', "segments"),
    ('shape = "parametric"\nx = "u"\ny = "v"\nz = "u * v"\nu = [0, 1]\nv = [0, 1]\nsegments = [60, 30]', "segments"),
    ('shape = "implicit"\nf = "x*x + y*y + z*z - 0.5"\nbounds = [[-1, -1, -1], [1, 1, 1]]\nresolution = 64',
     "resolution"),
    ('shape = "sphere"\nsegments = 8\nsubdivide = 3', "subdivide"),
])
def test_every_shape_counts_against_max_triangles(tmp_path, shape, key):
    from wgshade.scene.loading import load_scene

    path = _file(tmp_path, f"[render]\nmax_triangles = 3000\n[[object]]\n{shape}\n")
    with pytest.raises(wgshade.SceneError, match="over render.max_triangles = 3 000") as e:
        wgshade.validate_scene(load_scene(path))
    assert e.value.key == f"object[0].{key}"
    raised = path.read_text().replace("max_triangles = 3000", "max_triangles = 300000")
    path.write_text(raised)
    wgshade.validate_scene(load_scene(path))  # within a larger budget


def test_the_estimate_bounds_what_is_built():
    """Exact for planes, tori, parametric surfaces and meshes, at most 2·n² for UV spheres,
    and within a few per cent for marching cubes (sampled coarsely)."""
    from wgshade.geometry.estimate import estimate_triangles
    from wgshade.geometry.objects import object_mesh

    objects = [O(shape="plane", segments=7, subdivide=1), O(shape="sphere", segments=5), O(shape="sphere", segments=64),
               O(shape="torus", segments=(12, 8)),
               O(shape="parametric", x="u", y="v", z="u*v", u=(0, 1), v=(0, 1), segments=(9, 4)),
               O(shape="implicit", f="x*x + y*y + z*z - 1", bounds=((-1.2,) * 3, (1.2,) * 3), resolution=100),
               O(shape="implicit", f="sin(8*x)*sin(8*y)*sin(8*z) - 0.1", bounds=((-1.2,) * 3, (1.2,) * 3),
                 resolution=64)]
    for o in wgshade.validate_scene(scene(objects, [])).objects:
        built, estimate = len(object_mesh(o).faces), estimate_triangles(o)
        if o.shape == "implicit":
            assert abs(estimate - built) < 0.05 * built, (o.f, estimate, built)
        elif o.shape == "sphere":
            assert built <= estimate <= 2 * built, (o.segments, estimate, built)
        else:
            assert estimate == built, (o.shape, estimate, built)


def test_the_objects_together_count(tmp_path):
    from wgshade.scene.loading import load_scene

    one = '[[object]]\nshape = "torus"\nsegments = [30, 30]\n'  # 1800 triangles
    path = _file(tmp_path, "[render]\nmax_triangles = 3000\n" + one + one)
    with pytest.raises(wgshade.SceneError, match="together would make about 3 600 triangles") as e:
        wgshade.validate_scene(load_scene(path))
    assert e.value.key == "render.max_triangles"


def test_a_mesh_file_too_large_is_refused_before_it_is_parsed(tmp_path, monkeypatch):
    import trimesh

    import wgshade.geometry.meshes
    from wgshade.scene.loading import load_scene

    ico = trimesh.creation.icosphere(subdivisions=3)  # 1280 triangles
    for ext in ("obj", "stl", "ply"):
        ico.export(tmp_path / f"m.{ext}")
        assert wgshade.geometry.meshes.mesh_file_triangles(str(tmp_path / f"m.{ext}")) == 1280, ext
    monkeypatch.setattr(wgshade.geometry.meshes, "_load_mesh_cached", lambda *a: pytest.fail("the file was parsed"))
    for ext in ("obj", "stl", "ply"):
        path = _file(tmp_path, f'[render]\nmax_triangles = 1000\n[[object]]\nshape = "mesh"\npath = "m.{ext}"\n')
        with pytest.raises(wgshade.SceneError, match=f"m.{ext} would make about 1 280 triangles") as e:
            wgshade.validate_scene(load_scene(path))
        assert e.value.key == "object[0].path"


@pytest.mark.parametrize("value", ["0", "-5", "1.5", '"many"', "true", str(1 << 31)])
def test_max_triangles_itself_is_checked(tmp_path, value):
    from wgshade.scene.loading import load_scene

    path = _file(tmp_path, f"[render]\nmax_triangles = {value}\n")
    with pytest.raises(wgshade.SceneError) as e:
        wgshade.validate_scene(load_scene(path))
    assert e.value.key == "render.max_triangles"


def test_a_validated_scene_is_its_own_type_and_not_validated_again():
    """validate_scene returns a ValidScene; given one back unchanged, it returns it as it is.
    Changed in place, replaced or pickled (another process's), it is validated anew."""
    import dataclasses
    import pickle

    s = wgshade.Scene(objects=[wgshade.Object(shape="sphere")], lights=[wgshade.Light(position=(1, 1, 3))])
    v = wgshade.validate_scene(s)
    assert type(v) is wgshade.ValidScene and type(s) is wgshade.Scene
    assert wgshade.validate_scene(v) is v
    v.lights[0].position = (2.0, 1.0, 3.0)
    again = wgshade.validate_scene(v)
    assert again is not v and again.lights[0].position == (2.0, 1.0, 3.0)
    assert wgshade.validate_scene(again) is again
    copy = dataclasses.replace(again, lights=[wgshade.Light(position=(0, 0, 1))])
    assert wgshade.validate_scene(copy) is not copy
    back = pickle.loads(pickle.dumps(again))
    assert back == again and wgshade.validate_scene(back) is not back
    again.objects[0].segments = "many"  # in place, and invalid: validation sees it
    with pytest.raises(wgshade.SceneError, match=r"object\[0\]\.segments"):
        wgshade.validate_scene(again)


def test_with_values_sets_key_paths_and_validates():
    """The key paths error messages use; a new validated scene, the old one untouched; a bad
    path or value is a SceneError naming it."""
    s = wgshade.Scene(objects=[wgshade.Object(), wgshade.Object(shape="torus")],
                      lights=[wgshade.Light(position=(1, 2, 3))])
    v = s.with_values({"light[0].position": [1, 2, 4], "object[1].material.shininess": 20, "camera.fov_y": 30,
                       "render.width": 64})
    assert type(v) is wgshade.ValidScene and v.lights[0].position == (1.0, 2.0, 4.0)
    assert v.objects[1].material.shininess == 20.0 and v.camera.fov_y == 30.0 and v.render.width == 64
    assert s.lights[0].position == (1, 2, 3) and s.objects[1].material.shininess == 0.0
    assert wgshade.validate_scene(v) is v and v.with_values({"light[0].position": [0, 0, 1]}).lights[0].position == \
        (0.0, 0.0, 1.0)
    for values, fault in (({"light[3].position": [0, 0, 1]}, "light[3].position: the scene has 1 light"),
                          ({"light[0].colour": 1}, "light[0].colour: no such key (known here: ambient, attenuation"),
                          ({"light.position": 1}, "light.position: light takes an index: light[i]"),
                          ({"eye": 1}, "eye: not a key path"),
                          ({"object[0].material.shininess": -1}, "object[0].material.shininess: must be ≥ 0"),
                          ({"camera.eye": [0, 0, 0], "camera.target": [0, 0, 0]}, "camera.target: eye equals target")):
        with pytest.raises(wgshade.SceneError) as e:
            s.with_values(values)
        assert str(e.value).startswith(f"<scene>: {fault}"), str(e.value)
