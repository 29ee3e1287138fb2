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
