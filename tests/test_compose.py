"""WGSL composition: the preprocessor, placeholders, line mapping and shader errors."""

from __future__ import annotations

import shutil

import pytest
from helpers import L, O, scene

import wgshade
from wgshade.errors import ShaderError
from wgshade.shading.compose import builtin_shader_dir, compose, preprocess
from wgshade.shading.features import Features, PipelineKey

TEXT = """a
// #if x
b
// #if y
c
// #else
d
// #endif
// #endif
// #if !x || y && z
e
// #endif
f {{v}}"""
XYZ = frozenset({"x", "y", "z"})


@pytest.mark.parametrize("names,expected", [
    (set(), ["a", "e", "f 1"]),
    ({"x"}, ["a", "b", "d", "f 1"]),
    ({"x", "y"}, ["a", "b", "c", "f 1"]),
    ({"x", "y", "z"}, ["a", "b", "c", "e", "f 1"]),
])
def test_preprocessor_nesting_else_and_conditions(names, expected):
    assert [t for t, _ in preprocess(TEXT, names, {"v": "1"}, "t.wgsl", known=XYZ)] == expected


def test_preprocessor_keeps_source_line_numbers():
    lines = preprocess(TEXT, {"x", "y"}, {"v": "1"}, "t.wgsl", known=XYZ)
    assert [n for _, n in lines] == [1, 3, 5, 13]


@pytest.mark.parametrize("bad", ["// #if x\n", "// #endif\n", "// #else\n", "// #if\n// #endif\n",
                                 "// #if x-y\n// #endif\n"])
def test_preprocessor_errors(bad):
    with pytest.raises(ShaderError):
        preprocess(bad, set(), {}, "t.wgsl", known=XYZ)


@pytest.mark.parametrize("text, where, what", [
    ("a\n// #if specualr\nb\n// #endif\n", "t.wgsl:2:1", "unknown #if name 'specualr'; the names are x, y, z"),
    ("// #if x\n// #if !x && zz\n// #endif\n// #endif\n", "t.wgsl:2:1", "unknown #if name 'zz'"),
    ("// #if x\nc = {{w}};\n// #endif\n", "t.wgsl:2:5", "unknown placeholder {{w}}; the placeholders are v"),
])
def test_unknown_names_are_errors_even_in_branches_not_taken(text, where, what):
    """A typo would otherwise drop code (an unknown name was false) or leave {{w}} in the WGSL."""
    with pytest.raises(ShaderError) as e:
        preprocess(text, set(), {"v": "1"}, "t.wgsl", known=XYZ)
    assert str(e.value).startswith(f"{where}: error: {what}")
    assert (e.value.path, e.value.line) == ("t.wgsl", int(where.split(":")[1]))


def test_every_name_the_shipped_wgsl_tests_is_known():
    from wgshade.shading.compose import read_sources
    from wgshade.shading.features import PREPROCESSOR_NAMES

    for name, text in read_sources().items():
        preprocess(text, set(), {"point_count": "1", "directional_count": "1", "spot_count": "1"}, name)
    assert PREPROCESSOR_NAMES >= Features(point=True, directional=True, spot=True, attenuation=True, ambient=True,
                                          specular=True, two_sided=True).names()


def test_a_typo_in_an_exported_shader_is_exit_2(tmp_path):
    from helpers import run_cli

    assert run_cli("shaders", "--export", tmp_path / "sh").returncode == 0
    lights = tmp_path / "sh" / "lights.wgsl"
    text = lights.read_text()
    assert "// #if spot\n" in text
    lights.write_text(text.replace("// #if spot\n", "// #if sopt\n", 1))
    line = text[: text.index("// #if spot\n")].count("\n") + 1
    r = run_cli("render", "-o", tmp_path / "o.png", "--shaders", tmp_path / "sh")
    assert r.returncode == 2 and not (tmp_path / "o.png").exists()
    assert r.stderr.startswith(f"wgshade: {lights}:{line}:1: error: unknown #if name 'sopt'; the names are "
                               "affine, ambient, attenuation,"), r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_line_map_points_into_the_files():
    c = compose(PipelineKey(Features(point=True), "phong", "perspective"))
    for i, line in enumerate(c.code.splitlines(), start=1):
        path, n = c.locate(i)
        if path.endswith(".wgsl"):
            src = (builtin_shader_dir() / path).read_text().splitlines()[n - 1]
            assert line.strip() == src.strip() or "{{" in src


def test_shader_error_names_the_users_file_and_line(tmp_path):
    for f in builtin_shader_dir().glob("*.wgsl"):
        shutil.copy(f, tmp_path)
    lighting = (tmp_path / "lighting.wgsl").read_text().splitlines()
    target = next(i for i, l in enumerate(lighting) if "return max(dot(n, l), 0.0);" in l)
    lighting[target] = "    return max(dot(n, l), 0.0)"  # missing semicolon
    (tmp_path / "lighting.wgsl").write_text("\n".join(lighting) + "\n")
    r = wgshade.Renderer(shader_dir=tmp_path)
    with pytest.raises(ShaderError) as e:
        r.render(scene([O()], [L(position=(1, 1, 1))]))
    assert e.value.path == str(tmp_path / "lighting.wgsl")
    assert e.value.line in (target + 1, target + 2)
    assert str(e.value).startswith(f"{tmp_path / 'lighting.wgsl'}:{e.value.line}:")
    assert "expected" in str(e.value).splitlines()[0]  # naga's diagnosis, not wgpu's "Validation Error"


@pytest.mark.parametrize("struct, where", [("VertexIn", "vertex_layout"), ("VertexOut", "flat_values")])
def test_a_shader_folder_that_still_declares_a_generated_struct_is_told_what_to_do(tmp_path, struct, where):
    """VertexIn and VertexOut are generated now; a folder exported before declares its own,
    which would fail as a redefinition: the error says which file and line, and the fix."""
    from helpers import run_cli

    assert run_cli("shaders", "--export", tmp_path / "sh").returncode == 0
    stage = tmp_path / "sh" / "fragment_lit.wgsl"
    stage.write_text(f"struct {struct} {{\n    @location(0) position: vec3<f32>,\n}}\n" + stage.read_text())
    scene_file = tmp_path / "s.toml"
    scene_file.write_text('[[light]]\ntype = "point"\nposition = [1, 1, 3]\n[[object]]\nshape = "sphere"\n'
                          'shading = "phong"\n')
    r = run_cli("render", scene_file, "-o", tmp_path / "o.png", "--shaders", tmp_path / "sh")
    assert r.returncode == 2 and r.stderr.startswith(f"wgshade: {stage}:1:1: error: {struct} is generated")
    assert f"features.py, {where}" in r.stderr
    assert "wgshade shaders --export" in r.stderr and len(r.stderr.strip().splitlines()) == 1
