"""The struct layer: WGSL offsets and sizes, and a GPU round trip proving host and shader agree."""

from __future__ import annotations

import itertools
import re

import numpy as np
import pytest
import wgpu

from wgshade.shading.features import (
    Features,
    colours_binding,
    directional_struct,
    frame_struct,
    light_bindings,
    light_colours_struct,
    material_struct,
    point_struct,
    spot_struct,
)
from wgshade.shading.layout import Struct


def test_vec3_aligns_to_16_and_scalars_pack_into_its_tail():
    s = Struct("S", (("a", "vec3<f32>"), ("b", "f32"), ("c", "vec3<f32>"), ("d", "vec2<f32>"), ("e", "f32")))
    assert s.offsets == {"a": 0, "b": 12, "c": 16, "d": 32, "e": 40}
    assert s.size == 48 and s.alignment == 16
    assert s.dtype.itemsize == 48
    assert [s.dtype.fields[n][1] for n in ("a", "b", "c", "d", "e")] == [0, 12, 16, 32, 40]


def test_struct_size_rounds_up_to_alignment():
    assert Struct("A", (("x", "f32"),)).size == 4
    assert Struct("B", (("x", "f32"), ("y", "vec2<f32>"))).offsets == {"x": 0, "y": 8}
    assert Struct("C", (("v", "vec3<f32>"),)).size == 16
    assert Struct("D", (("m", "mat4x4<f32>"), ("v", "vec3<f32>"))).size == 80


def test_wgsl_text_lists_fields_in_order():
    text = Struct("Light", (("position", "vec3<f32>"), ("power", "f32"))).wgsl()
    assert text.splitlines()[0] == "struct Light {"
    assert "position: vec3<f32>," in text and "power: f32," in text
    assert text.index("position") < text.index("power")


def test_rejects_unknown_types_and_empty_structs():
    with pytest.raises(ValueError):
        Struct("X", (("a", "vec3<f16>"),))
    with pytest.raises(ValueError):
        Struct("X", ())


def test_pack_zero_fills_and_keeps_at_least_one_element():
    s = Struct("S", (("a", "vec3<f32>"), ("b", "f32")))
    arr = s.pack([])
    assert arr.shape == (1,) and arr.tobytes() == bytes(16)
    arr = s.pack([{"a": (1, 2, 3), "b": 4}, {"b": 5}])
    assert np.frombuffer(arr.tobytes(), np.float32).tolist() == [1, 2, 3, 4, 0, 0, 0, 5]


ALL_FEATURES = [Features(point=True, directional=True, spot=True, attenuation=a, ambient=m, specular=s)
                for a, m, s in itertools.product([False, True], repeat=3)]
STRUCTS = [frame_struct, material_struct, light_colours_struct, point_struct, directional_struct, spot_struct]


def _round_trip(device, struct: Struct, rows):
    """Upload packed structs; a compute shader copies every field out as f32 values."""
    comps = {"f32": 1, "u32": 1, "vec2<f32>": 2, "vec3<f32>": 3, "vec4<f32>": 4, "vec4<u32>": 4, "mat4x4<f32>": 16}
    per = sum(comps[t] for _, t in struct.fields)
    body = []
    k = 0
    for n, t in struct.fields:
        if t == "mat4x4<f32>":
            for c in range(4):
                for r in range(4):
                    body.append(f"out[base + {k}u] = src[i].{n}[{c}][{r}];")
                    k += 1
        elif comps[t] == 1:
            body.append(f"out[base + {k}u] = f32(src[i].{n});")
            k += 1
        else:
            for c in range(comps[t]):
                body.append(f"out[base + {k}u] = f32(src[i].{n}[{c}]);")
                k += 1
    code = struct.wgsl() + f"""
@group(0) @binding(0) var<storage, read> src: array<{struct.name}>;
@group(0) @binding(1) var<storage, read_write> out: array<f32>;
@compute @workgroup_size(1) fn main(@builtin(global_invocation_id) id: vec3<u32>) {{
    let i = id.x;
    let base = i * {per}u;
    {chr(10).join(body)}
}}"""
    data = struct.pack(rows)
    module = device.create_shader_module(code=code)
    pipe = device.create_compute_pipeline(layout="auto", compute={"module": module, "entry_point": "main"})
    src = device.create_buffer_with_data(data=data, usage=wgpu.BufferUsage.STORAGE)
    out = device.create_buffer(size=4 * per * len(rows), usage=wgpu.BufferUsage.STORAGE | wgpu.BufferUsage.COPY_SRC)
    group = device.create_bind_group(layout=pipe.get_bind_group_layout(0), entries=[
        {"binding": 0, "resource": {"buffer": src}}, {"binding": 1, "resource": {"buffer": out}}])
    enc = device.create_command_encoder()
    cp = enc.begin_compute_pass()
    cp.set_pipeline(pipe)
    cp.set_bind_group(0, group)
    cp.dispatch_workgroups(len(rows))
    cp.end()
    device.queue.submit([enc.finish()])
    return np.frombuffer(device.queue.read_buffer(out), np.float32).reshape(len(rows), per)


@pytest.mark.parametrize("features", ALL_FEATURES, ids=lambda f: "-".join(sorted(f.names())))
@pytest.mark.parametrize("make", STRUCTS, ids=lambda m: m.__name__)
def test_gpu_reads_what_the_host_packed(renderer, features, make):
    struct = make(features)
    rng = np.random.default_rng(3)
    rows, expected = [], []
    for _ in range(3):
        row, flat = {}, []
        for n, t in struct.fields:
            shape = {"f32": (), "u32": (), "vec2<f32>": (2,), "vec3<f32>": (3,), "vec4<f32>": (4,),
                     "vec4<u32>": (4,), "mat4x4<f32>": (4, 4)}[t]
            v = rng.integers(0, 1000, shape) if "u32" in t else rng.normal(size=shape).astype(np.float32)
            row[n] = v
            flat.extend(np.ravel(v).tolist())  # a matrix field holds WGSL's columns as rows
        rows.append(row)
        expected.append(flat)
    got = _round_trip(renderer.device, struct, rows)
    assert np.array_equal(got, np.float32(expected))


def test_light_arrays_are_uniform_when_they_fit_else_storage():
    small = Features(point=True, specular=True, ambient=True, counts=(3, 0, 0))
    big = Features(directional=True, specular=True, ambient=True, counts=(0, 1400, 0))
    assert light_bindings(small)["point"].space == "uniform"
    assert light_bindings(small)["point"].wgsl() == "@group(0) @binding(1) var<uniform> point_lights: array<PointLight, 3>;"
    assert colours_binding(small).space == "uniform"
    assert colours_binding(big).struct.size * 1400 > 65536
    assert colours_binding(big).space == "storage"
    assert colours_binding(big).wgsl().endswith("var<storage, read> light_colours: array<LightColours>;")
    assert colours_binding(Features()) is None


# --- vertex layouts ------------------------------------------------------------------------------

def _keys():
    from wgshade.shading.features import Features, PipelineKey

    f = Features(point=True)
    yield PipelineKey(f, "flat")
    yield PipelineKey(f, "gouraud")
    for constant in (False, True):
        for affine in (False, True):
            yield PipelineKey(f, "phong", constant_normals=constant, affine=affine)


@pytest.mark.parametrize("key", list(_keys()), ids=lambda k: f"{k.shading}-{k.constant_normals}-{k.affine}")
def test_a_vertex_layout_and_its_wgsl_agree(key):
    """The one declaration (features.vertex_layout) gives the composed shader's VertexIn, the
    wgpu buffer layouts and the widths the host's records fill; each is checked against it."""
    import re

    import numpy as np

    from wgshade.geometry.shapes import sphere
    from wgshade.gpu.geometry import GeometryBuffers
    from wgshade.gpu.records import flat_corners, record_planes, records
    from wgshade.shading.compose import compose
    from wgshade.shading.features import vertex_layout

    layout = vertex_layout(key)
    code = compose(key).code
    body = re.search(r"struct VertexIn \{(.*?)\}", code, re.S).group(1)
    declared = re.findall(r"@location\((\d+)\) (\w+): ([\w<>]+)", body)
    assert [(int(loc), name, typ) for loc, name, typ in declared] == \
        [(layout.locations[n], n, t) for fields in layout.groups for n, t in fields]
    assert code.count("struct VertexIn") == 1
    for name in layout.locations:  # every input is read by the stage
        assert f"in.{name}" in code, name
    for b, buf in enumerate(layout.buffers()):
        cols = layout.columns(b)
        assert buf["array_stride"] == 4 * layout.width(b)
        for attr, (name, typ) in zip(buf["attributes"], layout.groups[b], strict=True):
            assert attr["shader_location"] == layout.locations[name] and attr["offset"] == 4 * cols[name].start
            assert attr["format"] == {"vec2<f32>": "float32x2", "vec3<f32>": "float32x3"}[typ]
    v, n, f = sphere(8)
    from wgshade.geometry.objects import Mesh

    mesh = Mesh(v.astype(np.float32), n.astype(np.float32), f.astype(np.uint32))
    if key.shading == "flat":
        assert flat_corners(mesh, key).shape[1] == layout.width(0)
        return
    data, index = records(mesh, key)
    assert data.shape[1] == layout.width(0)
    gb = GeometryBuffers(None, None, index.size, mesh.positions, mesh.normals, mesh.faces, key.shading,
                         key.constant_normals, len(data))
    vp = np.diag([0.5, 0.5, -0.1, 1.0])
    vp[2, 3], vp[3, 2], vp[3, 3] = 0.5, 0.0, 1.0
    assert record_planes(gb, key, vp, 32, 32, linear=False)[0].shape[1] == layout.width(1)


def test_vertex_layout_errors():
    from wgshade.shading.layout import VertexLayout

    with pytest.raises(ValueError, match="unsupported type"):
        VertexLayout(((("a", "mat4x4<f32>"),),))
    with pytest.raises(ValueError, match="repeat"):
        VertexLayout(((("a", "f32"),), (("a", "f32"),))).wgsl()


@pytest.mark.parametrize("key", list(_keys()), ids=lambda k: f"{k.shading}-{k.constant_normals}-{k.affine}")
@pytest.mark.parametrize("two_sided", [False, True])
def test_the_flat_values_and_their_packing_agree(key, two_sided):
    """The one declaration (features.flat_values) gives the composed shader's Flat and its
    packed VertexOut: every float lands in one slot component, none twice, in as few vec4
    slots as hold them; pack_flat writes and unpack_flat reads each value from there; Phong's
    are its vertex layout's camera planes; and every value is set in the vertex stage and
    read in the fragment stage."""
    import dataclasses
    import re

    from wgshade.shading.compose import compose
    from wgshade.shading.features import flat_values, vertex_layout

    key = dataclasses.replace(key, features=dataclasses.replace(key.features, two_sided=two_sided))
    flat = flat_values(key)
    code = compose(key).code
    sizes = {"f32": 1, "vec2<f32>": 2, "vec3<f32>": 3}
    total = sum(sizes[t] for _, t in flat.fields)
    assert flat.slots() == -(-total // 4)
    seen = [p for places in flat.places().values() for p in places]
    assert len(seen) == len(set(seen)) == total and all(slot < flat.slots() for slot, _ in seen)
    body = re.search(r"struct Flat \{(.*?)\}", code, re.S).group(1)
    assert re.findall(r"(\w+): ([\w<>]+),", body) == list(flat.fields)
    out = re.search(r"struct VertexOut \{(.*?)\}", code, re.S).group(1)
    assert re.findall(r"@location\((\d+)\) @interpolate\(flat\) flat(\d+): vec4<f32>", out) == \
        [(str(k), str(k)) for k in range(flat.slots())]
    assert "@interpolate(flat)" not in code.split("struct VertexOut")[0]  # nothing else is passed
    for name, places in flat.places().items():
        for slot, c in places:  # unpack_flat reads each float from its slot (pack_flat writes it there)
            assert f"in.flat{slot}.{c}" in code.split(f"v.{name} = ")[1].split(";")[0]
        assert re.search(rf"\n\s+v\.{name} = ", code.split("fn vs_main")[1].split("fn fs_main")[0]), name
        assert f"v.{name}" in code.split("fn fs_main")[1], name
    if key.shading == "phong":
        assert flat.fields[: len(vertex_layout(key).groups[1])] == vertex_layout(key).groups[1]


# --- the bindings: one declaration, and what the GPU's layouts and the WGSL make of it ---------

_DECL = re.compile(r"@group\((\d+)\)\s*@binding\((\d+)\)\s*var(?:<([\w, ]+)>)?\s+(\w+)\s*:\s*([^;]+);")
_SPACES = {"uniform": "uniform", "storage, read": "read_only_storage", "storage, read_write": "storage"}


def _declared(code: str) -> dict[tuple[int, int], tuple[str, str]]:
    """(group, binding) -> (slot kind, name) of each resource the WGSL declares."""
    out = {}
    for group, binding, space, name, type_ in _DECL.findall(code):
        kind = "texture" if type_.strip().startswith("texture_") else _SPACES[space.strip()]
        out[int(group), int(binding)] = (kind, name)
    return out


@pytest.mark.parametrize("features", [
    Features(point=True, counts=(2, 0, 0)),
    Features(point=True, directional=True, spot=True, attenuation=True, ambient=True, specular=True,
             counts=(1, 2, 3)),
    Features(spot=True, specular=True, viewer="infinite", counts=(0, 0, 1400)),  # colours in storage
])
@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
def test_the_bind_groups_the_gpu_makes_are_the_ones_the_wgsl_declares(features, shading):
    """The lit pipelines' layouts come from shading.features' Binding records through
    gpu.bindings.slots; the composed WGSL's declarations come from the same records: both are
    held to each other here, binding by binding and kind by kind."""
    from wgshade.gpu.bindings import slots
    from wgshade.shading.compose import builtin_shader_dir, compose, read_sources
    from wgshade.shading.features import PipelineKey, frame_bindings, material_bindings

    key = PipelineKey(features, shading)
    code = compose(key, read_sources(builtin_shader_dir()), str(builtin_shader_dir())).code
    made = {(b.group, s.binding): (s.kind, b.var)
            for group in (frame_bindings(features), material_bindings(features))
            for b, s in zip(group, slots(group), strict=True)}
    assert made == _declared(code)


def test_the_built_in_passes_declare_the_slots_their_layouts_are_made_from():
    from wgshade.gpu import pipelines

    for code, group in ((pipelines.BACKGROUND_WGSL, pipelines.BACKGROUND_SLOTS),
                        (pipelines.SRGB8_WGSL, pipelines.SRGB8_SLOTS)):
        assert {k: kind for k, (kind, _) in _declared(code).items()} == {(0, s.binding): s.kind for s in group}
