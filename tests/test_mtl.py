"""Phong materials from OBJ/MTL files: read as floats, one draw per usemtl group, illum told
apart, [object.material] overriding key by key, and bad files named at their line."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import run_cli

import wgshade
from wgshade.scene.loading import load_scene

MTL = """# two materials and a texture map wgshade does not use
newmtl warm
Ka 0.1 0.05 0.02
Kd 0.8 0.3 0.123456
Ks 0.6 0.6 0.6
Ns 24
illum 2
map_Kd warm.png

newmtl cool
Kd 0.2 0.4 0.9
Ke 0.01 0.02 0.03
illum 1
"""
QUAD = "v {x0} -1 0\nv {x1} -1 0\nv {x1} 1 0\nv {x0} 1 0\n"


def _obj(usemtl: bool = True) -> str:
    out = "mtllib m.mtl\n" + QUAD.format(x0=-1.0, x1=-0.05) + QUAD.format(x0=0.05, x1=1.0)
    out += ("usemtl warm\n" if usemtl else "") + "f 1 2 3\nf 1 3 4\n"
    out += ("usemtl cool\n" if usemtl else "") + "f 5 6 7\nf 5 7 8\n"
    return out


LIGHTS = '[[light]]\ntype = "point"\nposition = [0.5, 1, 2.5]\n[[light]]\ntype = "directional"\ndirection = [0, 0, -1]\n'


@pytest.fixture
def model(tmp_path):
    (tmp_path / "m.mtl").write_text(MTL)
    (tmp_path / "m.obj").write_text(_obj())
    return tmp_path


def _scene(folder, body: str, name="s.toml"):
    (folder / name).write_text("[render]\nwidth = 48\nheight = 32\n" + LIGHTS + body)
    return folder / name


def test_values_finer_than_8_bits_survive_and_illum_is_told_apart(model):
    s = load_scene(_scene(model, '[[object]]\nshape = "mesh"\npath = "m.obj"\nmaterials = "file"\n'))
    by_group = {o.group: o.material for o in s.objects}
    assert set(by_group) == {"warm", "cool"} and len(s.objects) == 2
    warm, cool = by_group["warm"], by_group["cool"]
    assert warm.diffuse == (0.8, 0.3, 0.123456) and warm.ambient == (0.1, 0.05, 0.02)  # not 31/255
    assert warm.specular == (0.6, 0.6, 0.6) and warm.shininess == 24.0
    assert cool.specular == (0.0, 0.0, 0.0)  # illum 1: no specular
    assert cool.emission == (0.01, 0.02, 0.03) and cool.ambient == (0.2, 0.2, 0.2)  # absent: OpenGL's default
    (model / "m.mtl").write_text(MTL.replace("illum 1", "illum 0"))
    unlit = {o.group: o.material for o in load_scene(model / "s.toml").objects}["cool"]
    assert unlit.emission == (0.2, 0.4, 0.9) and unlit.diffuse == unlit.ambient == unlit.specular == (0, 0, 0)


def test_two_material_groups_render_as_two_meshes_with_those_materials(model, renderer):
    """The same triangles split into two OBJ files, the MTL's values written in TOML."""
    s = _scene(model, '[[object]]\nshape = "mesh"\npath = "m.obj"\nmaterials = "file"\nshading = "phong"\n')
    lines = _obj(usemtl=False).splitlines()
    (model / "a.obj").write_text("\n".join(lines[1:5]) + "\nf 1 2 3\nf 1 3 4\n")
    (model / "b.obj").write_text("\n".join(lines[5:9]) + "\nf 1 2 3\nf 1 3 4\n")
    split = _scene(model, '[[object]]\nshape = "mesh"\npath = "a.obj"\nshading = "phong"\n[object.material]\n'
                   'ambient = [0.1, 0.05, 0.02]\ndiffuse = [0.8, 0.3, 0.123456]\nspecular = [0.6, 0.6, 0.6]\n'
                   'shininess = 24\n[[object]]\nshape = "mesh"\npath = "b.obj"\nshading = "phong"\n'
                   '[object.material]\ndiffuse = [0.2, 0.4, 0.9]\nemission = [0.01, 0.02, 0.03]\n', "split.toml")
    a, b = renderer.render(load_scene(s)), renderer.render(load_scene(split))
    assert a[..., 3].sum() > 200 and np.array_equal(a, b)
    from helpers import assert_matches_reference

    assert_matches_reference(renderer, load_scene(s))


def test_object_material_keys_win_over_the_files(model):
    s = load_scene(_scene(model, '[[object]]\nshape = "mesh"\npath = "m.obj"\nmaterials = "file"\n'
                          '[object.material]\nshininess = 5\nemission = [0, 0, 0.5]\n'))
    for o in s.objects:
        assert o.material.shininess == 5.0 and o.material.emission == (0.0, 0.0, 0.5)
    assert {o.group: o.material.diffuse for o in s.objects}["warm"] == (0.8, 0.3, 0.123456)  # not overridden


def test_notes_for_texture_maps_and_other_illum_models(model, capsys):
    (model / "m.mtl").write_text(MTL.replace("illum 1", "illum 7"))
    load_scene(_scene(model, '[[object]]\nshape = "mesh"\npath = "m.obj"\nmaterials = "file"\n'))
    err = capsys.readouterr().err.splitlines()
    line = MTL.replace("illum 1", "illum 7").splitlines().index("illum 7") + 1
    assert f"wgshade: note: {model / 'm.mtl'}:{line}: illum 7 is treated as 2 (the full Phong model)" in err
    assert sum("texture maps are not used" in e for e in err) == 1
    (model / "m.mtl").write_text((model / "m.mtl").read_text() + "# edited\n")  # a new version of the file
    r = run_cli("render", model / "s.toml", "-o", model / "o.png")  # validated several times: noted once
    assert r.returncode == 0 and r.stderr.count("texture maps are not used") == 1 and r.stderr.count("illum 7") == 1


@pytest.mark.parametrize("change, key, fault", [
    (("mtl", "Ns 24", "Ns -3"), "Ns", "must be ≥ 0, got -3"),
    (("mtl", "Kd 0.2 0.4 0.9", "Kd 0.2 zero 0.9"), "Kd", "not a number in '0.2 zero 0.9'"),
    (("mtl", "Kd 0.2 0.4 0.9", "Kd 0.2 0.4"), "Kd", "expected 3 numbers, got '0.2 0.4'"),
    (("mtl", "Ks 0.6 0.6 0.6", "Ks nan 0 0"), "Ks", "must be finite, got 'nan 0 0'"),
    (("mtl", "Ka 0.1 0.05 0.02", "Ka 1e9 0 0"), "Ka", "components must be within ±1e+08"),
    (("obj", "mtllib m.mtl", "mtllib missing.mtl"), "mtllib", "missing.mtl not found"),
    (("obj", "usemtl cool", "usemtl cold"), "usemtl", "material 'cold' is in no mtllib of the file"),
])
def test_bad_files_exit_2_at_the_file_and_line(model, change, key, fault):
    which, old, new = change
    f = model / ("m.mtl" if which == "mtl" else "m.obj")
    assert old in f.read_text()
    f.write_text(f.read_text().replace(old, new))
    where = f"{f.name}:{f.read_text().splitlines().index(new) + 1}"
    path = _scene(model, '[[object]]\nshape = "mesh"\npath = "m.obj"\nmaterials = "file"\n')
    r = run_cli("render", path, "-o", model / "o.png")
    assert r.returncode == 2 and not (model / "o.png").exists()
    last = r.stderr.strip().splitlines()[-1]
    assert last.startswith(f"wgshade: {model / where}: {key}: {fault}"), last


def test_materials_needs_an_obj_mesh(model):
    with pytest.raises(wgshade.SceneError, match="applies to shape = 'mesh' only"):
        load_scene(_scene(model, '[[object]]\nshape = "sphere"\nmaterials = "file"\n'))
    with pytest.raises(wgshade.SceneError, match='must be "file"'):
        load_scene(_scene(model, '[[object]]\nshape = "mesh"\npath = "m.obj"\nmaterials = "yes"\n'))
    with pytest.raises(wgshade.SceneError, match="has no material group 'x'"):
        load_scene(_scene(model, '[[object]]\nshape = "mesh"\npath = "m.obj"\ngroup = "x"\n'))
    one = load_scene(_scene(model, '[[object]]\nshape = "mesh"\npath = "m.obj"\nmaterials = "file"\ngroup = "cool"\n'))
    assert [o.group for o in one.objects] == ["cool"]
