"""One declaration of a struct yields both its NumPy dtype and its WGSL text.

Host and shader layouts therefore cannot drift. The rules are WGSL's
(spec §14.4 "Memory Layout"): a member starts at the next multiple of its
alignment, vec3<f32> aligns to 16 bytes but occupies 12, and a struct's size
is rounded up to its largest member alignment. Arrays of such structs in a
storage buffer use that size as their stride.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

# WGSL type -> (alignment, size, numpy base type, numpy shape)
_TYPES: dict[str, tuple[int, int, str, tuple[int, ...]]] = {
    "f32": (4, 4, "<f4", ()),
    "u32": (4, 4, "<u4", ()),
    "i32": (4, 4, "<i4", ()),
    "vec2<f32>": (8, 8, "<f4", (2,)),
    "vec3<f32>": (16, 12, "<f4", (3,)),
    "vec4<f32>": (16, 16, "<f4", (4,)),
    "vec4<u32>": (16, 16, "<u4", (4,)),
    "mat4x4<f32>": (16, 64, "<f4", (4, 4)),
}


def _round_up(n: int, align: int) -> int:
    return -(-n // align) * align


@dataclass(frozen=True)
class Struct:
    """A WGSL struct declared once as ordered ``(name, wgsl_type)`` fields.

    Examples
    --------
    >>> s = Struct("Light", (("position", "vec3<f32>"), ("power", "f32")))
    >>> s.size, s.offsets
    (16, {'position': 0, 'power': 12})
    """

    name: str
    fields: tuple[tuple[str, str], ...]

    def __post_init__(self):
        if not self.fields:
            raise ValueError(f"struct {self.name} has no fields")
        for field, typ in self.fields:
            if typ not in _TYPES:
                raise ValueError(f"struct {self.name}: field {field} has unsupported type {typ}")

    @cached_property
    def alignment(self) -> int:
        return max(_TYPES[t][0] for _, t in self.fields)

    @cached_property
    def offsets(self) -> dict[str, int]:
        out, pos = {}, 0
        for field, typ in self.fields:
            align, size = _TYPES[typ][:2]
            pos = _round_up(pos, align)
            out[field] = pos
            pos += size
        return out

    @cached_property
    def size(self) -> int:
        field, typ = self.fields[-1]
        return _round_up(self.offsets[field] + _TYPES[typ][1], self.alignment)

    @cached_property
    def dtype(self) -> np.dtype:
        """Structured dtype with WGSL's offsets and ``itemsize == size``.

        A matrix field is stored column-major, as WGSL reads it: assign ``M.T``
        of a row-major NumPy matrix ``M``.
        """
        offsets = self.offsets
        return np.dtype(
            {
                "names": [f for f, _ in self.fields],
                "formats": [(_TYPES[t][2], _TYPES[t][3]) if _TYPES[t][3] else _TYPES[t][2] for _, t in self.fields],
                "offsets": [offsets[f] for f, _ in self.fields],
                "itemsize": self.size,
            }
        )

    def wgsl(self) -> str:
        offsets = self.offsets
        lines = [f"struct {self.name} {{"]
        for field, typ in self.fields:
            lines.append(f"    {field}: {typ},  // offset {offsets[field]}")
        lines.append(f"}};  // size {self.size}, align {self.alignment}")
        return "\n".join(lines)

    def pack(self, rows: list[dict[str, object]]) -> np.ndarray:
        """An array of ``len(rows)`` structs (at least one, zero-filled) ready to upload."""
        arr = np.zeros(max(len(rows), 1), dtype=self.dtype)
        for i, row in enumerate(rows):
            for key, value in row.items():
                arr[i][key] = value
        return arr


# WGSL vertex attribute type -> (float32 components, wgpu vertex format)
_VERTEX_TYPES = {"f32": (1, "float32"), "vec2<f32>": (2, "float32x2"), "vec3<f32>": (3, "float32x3"),
                 "vec4<f32>": (4, "float32x4")}


@dataclass(frozen=True)
class VertexLayout:
    """The vertex inputs of a pipeline declared once, as ordered ``(name, wgsl_type)`` fields
    in one or more buffers; the WGSL ``VertexIn`` struct (shader locations in order) and
    the wgpu vertex buffer layouts (tightly packed float32 columns) both come from it.

    Examples
    --------
    >>> v = VertexLayout(((("position", "vec3<f32>"),), (("anchor", "vec2<f32>"), ("w0", "vec3<f32>"))))
    >>> [b["array_stride"] for b in v.buffers()], v.columns(1)
    ([12, 20], {'anchor': slice(0, 2, None), 'w0': slice(2, 5, None)})
    """

    groups: tuple[tuple[tuple[str, str], ...], ...]  # per buffer: its fields

    def __post_init__(self):
        for fields in self.groups:
            for name, typ in fields:
                if typ not in _VERTEX_TYPES:
                    raise ValueError(f"vertex input {name} has unsupported type {typ}")

    @cached_property
    def locations(self) -> dict[str, int]:
        """Shader location of each field, numbered across the buffers in order."""
        names = [name for fields in self.groups for name, _ in fields]
        if len(set(names)) != len(names):
            raise ValueError(f"vertex inputs repeat a name: {names}")
        return {name: i for i, name in enumerate(names)}

    def width(self, buffer: int) -> int:
        """float32 columns of one vertex in ``buffer``."""
        return sum(_VERTEX_TYPES[t][0] for _, t in self.groups[buffer])

    def columns(self, buffer: int) -> dict[str, slice]:
        """Each field's columns in ``buffer``'s (vertices, width) float32 array."""
        out, at = {}, 0
        for name, typ in self.groups[buffer]:
            n = _VERTEX_TYPES[typ][0]
            out[name] = slice(at, at + n)
            at += n
        return out

    def buffers(self) -> list[dict]:
        """wgpu vertex buffer layouts, one per buffer."""
        out = []
        for b, fields in enumerate(self.groups):
            cols = self.columns(b)
            out.append({"array_stride": 4 * self.width(b), "attributes": [
                {"format": _VERTEX_TYPES[t][1], "offset": 4 * cols[name].start, "shader_location": self.locations[name]}
                for name, t in fields]})
        return out

    def wgsl(self, name: str = "VertexIn") -> str:
        lines = [f"    @location({self.locations[n]}) {n}: {t}," for fields in self.groups for n, t in fields]
        return f"struct {name} {{\n" + "\n".join(lines) + "\n}"


_COMPONENTS = "xyzw"


@dataclass(frozen=True)
class FlatValues:
    """What the vertex stage passes to the fragment stage unchanged across a triangle, declared
    once as ordered ``(name, wgsl_type)`` fields and packed, float by float, into as few
    ``@interpolate(flat)`` vec4 outputs as hold them. llvmpipe sets up every output slot of
    every triangle: packing Phong's 23 floats into 6 slots instead of 8 saved 1.7 ms of 9.7
    at 64², 2.9 of 18.9 at 512² and 0.7 of 31.1 at 1024² on the 7 680-triangle sphere, with
    bit-identical images (the values are only moved).

    Generated WGSL: ``struct Flat`` (the values by name), ``struct VertexOut`` (the clip
    position and the packed slots) and ``pack_flat(clip, v) -> VertexOut`` for the vertex
    stage, ``unpack_flat(in) -> Flat`` for the fragment stage.

    Examples
    --------
    >>> f = FlatValues((("anchor", "vec2<f32>"), ("w0", "vec3<f32>")))
    >>> f.slots(), f.places()["w0"]
    (2, [(0, 'z'), (0, 'w'), (1, 'x')])
    """

    fields: tuple[tuple[str, str], ...]

    def __post_init__(self):
        names = [name for name, _ in self.fields]
        if len(set(names)) != len(names):
            raise ValueError(f"flat values repeat a name: {names}")
        for name, typ in self.fields:
            if typ not in _VERTEX_TYPES:
                raise ValueError(f"flat value {name} has unsupported type {typ}")

    def places(self) -> dict[str, list[tuple[int, str]]]:
        """Each value's floats as (slot, component), in order, packed without gaps."""
        out, at = {}, 0
        for name, typ in self.fields:
            out[name] = [((at + i) // 4, _COMPONENTS[(at + i) % 4]) for i in range(_VERTEX_TYPES[typ][0])]
            at += _VERTEX_TYPES[typ][0]
        return out

    def slots(self) -> int:
        return -(-sum(_VERTEX_TYPES[t][0] for _, t in self.fields) // 4)

    def wgsl(self) -> str:
        places = self.places()
        flat = "\n".join(f"    {n}: {t}," for n, t in self.fields)
        slots = "\n".join(f"    @location({k}) @interpolate(flat) flat{k}: vec4<f32>," for k in range(self.slots()))
        sources: list[list[str]] = [[] for _ in range(self.slots())]  # per slot: what fills it, in order
        for name, typ in self.fields:
            for i, (slot, _) in enumerate(places[name]):
                sources[slot].append(f"v.{name}" if typ == "f32" else f"v.{name}.{_COMPONENTS[i]}")
        packs = []
        for k, parts in enumerate(sources):
            parts = parts + ["0.0"] * (4 - len(parts))
            packs.append(f"    out.flat{k} = vec4<f32>({', '.join(parts)});")
        unpacks = []
        for name, typ in self.fields:
            reads = [f"in.flat{slot}.{c}" for slot, c in places[name]]
            value = reads[0] if typ == "f32" else f"{typ}({', '.join(reads)})"
            unpacks.append(f"    v.{name} = {value};")
        pack = "\n".join(["fn pack_flat(clip: vec4<f32>, v: Flat) -> VertexOut {", "    var out: VertexOut;",
                          "    out.clip = clip;", *packs, "    return out;", "}"])
        unpack = "\n".join(["fn unpack_flat(in: VertexOut) -> Flat {", "    var v: Flat;", *unpacks, "    return v;", "}"])
        return "\n\n".join([f"struct Flat {{\n{flat}\n}}",
                            f"struct VertexOut {{\n    @builtin(position) clip: vec4<f32>,\n{slots}\n}}", pack, unpack])
