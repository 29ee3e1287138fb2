"""WGSL composition: the preprocessor, placeholders, line mapping and shader errors."""

from __future__ import annotations

import shutil

import pytest

import wgshade
from helpers import L, O, scene
from wgshade.compose import builtin_shader_dir, compose, preprocess
from wgshade.errors import ShaderError
from wgshade.specialize import Features, PipelineKey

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


@pytest.mark.parametrize("names,expected", [
    (set(), ["a", "e", "f 1"]),
    ({"x"}, ["a", "b", "d", "f 1"]),
    ({"x", "y"}, ["a", "b", "c", "f 1"]),
    ({"x", "y", "z"}, ["a", "b", "c", "e", "f 1"]),
])
def test_preprocessor_nesting_else_and_conditions(names, expected):
    assert [t for t, _ in preprocess(TEXT, names, {"v": "1"}, "t.wgsl")] == expected


def test_preprocessor_keeps_source_line_numbers():
    lines = preprocess(TEXT, {"x", "y"}, {"v": "1"}, "t.wgsl")
    assert [n for _, n in lines] == [1, 3, 5, 13]


@pytest.mark.parametrize("bad", ["// #if x\n", "// #endif\n", "// #else\n", "// #if\n// #endif\n",
                                 "// #if x-y\n// #endif\n"])
def test_preprocessor_errors(bad):
    with pytest.raises(ShaderError):
        preprocess(bad, set(), {}, "t.wgsl")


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
