"""WGSL functions as Python callables: a function, compiled with its source into a compute
shader and evaluated element-wise on NumPy arrays. wgshade's own harness (``harness.py``) and
its users' tests (``wgshade.testing.wgsl_function``) both run on it."""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import wgpu

from ..errors import ShaderError
from ..shading.compose import Composed
from .device import shader_error

# WGSL scalar -> (the storage element it travels in, NumPy dtype it comes back as)
_SCALARS = {"f32": ("f32", np.float32), "i32": ("i32", np.int32), "u32": ("u32", np.uint32), "bool": ("u32", np.bool_)}
_TYPE = re.compile(r"^(?:(f32|i32|u32|bool)|vec([234])<(f32|i32|u32|bool)>)$")
GROUP = 3  # the harness's bindings: group 3, out of the way of a shader's own


def chunk_elements(device) -> int:
    """How many elements one dispatch takes: each argument and the result is a 16-byte
    vec4 per element, bound whole, so the device's storage-binding and buffer limits
    decide (lavapipe: 128 MiB, 8 Mi elements), capped at 4 Mi to bound host memory."""
    limit = min(int(device.limits["max-storage-buffer-binding-size"]), int(device.limits["max-buffer-size"]))
    return max(1, min(limit // 16, 1 << 22))


@dataclass(frozen=True)
class WgslType:
    scalar: str  # f32 | i32 | u32 | bool
    size: int  # 1 for a scalar, else the vector's components

    @classmethod
    def parse(cls, text: str) -> "WgslType | None":
        m = _TYPE.match(re.sub(r"\s+", "", text))
        if not m:
            return None
        return cls(m.group(1), 1) if m.group(1) else cls(m.group(3), int(m.group(2)))

    @property
    def wgsl(self) -> str:
        return self.scalar if self.size == 1 else f"vec{self.size}<{self.scalar}>"

    @property
    def storage(self) -> str:  # each element travels as a vec4 of this scalar
        return _SCALARS[self.scalar][0]


def signature(source: str, name: str, path: str) -> tuple[list[tuple[str, WgslType]], WgslType, int]:
    """``name``'s (argument, type) pairs, return type and line in ``source`` (``path`` for errors)."""
    m = re.search(rf"^[ \t]*fn\s+{re.escape(name)}\s*\(([^)]*)\)\s*(?:->\s*([^{{]+?))?\s*\{{", source, re.M)
    if not m:
        found = sorted(set(re.findall(r"^[ \t]*fn\s+(\w+)\s*\(", source, re.M)))
        raise ShaderError(f"{path}:1:1: error: no function {name!r} here (its functions: {', '.join(found) or 'none'})",
                          path=path, line=1, col=1)
    line = source[: m.start()].count("\n") + 1
    where = f"{path}:{line}:1"
    args = []
    for part in filter(None, (p.strip() for p in m.group(1).split(","))):
        arg, _, typ = (x.strip() for x in part.partition(":"))
        t = WgslType.parse(typ)
        if t is None:
            raise ShaderError(f"{where}: error: {name}'s argument {arg} has type {typ}; wgsl_function takes f32, "
                              "i32, u32, bool and vec2/3/4 of them", path=path, line=line, col=1)
        args.append((arg, t))
    if m.group(2) is None:
        raise ShaderError(f"{where}: error: {name} returns nothing to compare", path=path, line=line, col=1)
    result = WgslType.parse(m.group(2))
    if result is None:
        raise ShaderError(f"{where}: error: {name} returns {m.group(2).strip()}; wgsl_function takes f32, i32, u32, "
                          "bool and vec2/3/4 of them", path=path, line=line, col=1)
    return args, result, line


def _harness(name: str, args: list[tuple[str, WgslType]], result: WgslType) -> str:
    decls = [f"@group({GROUP}) @binding({i}) var<storage, read> wgshade_in{i}: array<vec4<{t.storage}>>;"
             for i, (_, t) in enumerate(args)]
    decls.append(f"@group({GROUP}) @binding({len(args)}) var<storage, read_write> wgshade_out: "
                 f"array<vec4<{result.storage}>>;")

    def load(i: int, t: WgslType) -> str:
        v = f"wgshade_in{i}[i]"
        comps = "xyzw"[: t.size]
        part = f"{v}.{comps}" if t.size > 1 else f"{v}.x"
        if t.scalar == "bool":
            return f"({part} != {'vec%d<u32>(0u)' % t.size if t.size > 1 else '0u'})"
        return part

    call = ", ".join(load(i, t) for i, (_, t) in enumerate(args))
    zero = {"f32": "0.0", "i32": "0i", "u32": "0u"}[result.storage]
    r = "r"
    if result.scalar == "bool":
        r = f"select(vec{result.size}<u32>(0u), vec{result.size}<u32>(1u), r)" if result.size > 1 else "select(0u, 1u, r)"
    pad = ", ".join([zero] * (4 - result.size))
    store = f"vec4<{result.storage}>({r}{', ' + pad if pad else ''})"
    return "\n".join([
        "", "// --- wgshade.testing's harness", *decls,
        "@compute @workgroup_size(64)",
        "fn wgshade_test_main(@builtin(global_invocation_id) id: vec3<u32>) {",
        "    let i = id.x + id.y * 64u * 1024u;",
        "    if (i >= arrayLength(&wgshade_out)) { return; }",
        f"    let r = {name}({call});",
        f"    wgshade_out[i] = {store};",
        "}", ""])


class WgslFunction:
    """A WGSL function evaluated element-wise on NumPy arrays (see :func:`wgsl_function`)."""

    def __init__(self, source: str, name: str, path: str, renderer, constants: dict | None):
        self.name, self.path, self.renderer = name, path, renderer
        self.args, self.result, self.line = signature(source, name, path)
        code = source + _harness(name, self.args, self.result)
        n_source = source.count("\n") + 1
        composed = Composed(code, tuple((os.path.basename(path), i + 1) if i < n_source else ("<harness>", i + 1)
                                        for i in range(code.count("\n") + 1)))
        device = renderer.device
        try:
            module = device.create_shader_module(label=os.path.basename(path), code=code)
            self._pipeline = device.create_compute_pipeline(
                layout="auto", compute={"module": module, "entry_point": "wgshade_test_main",
                                        "constants": dict(constants or {})})
        except wgpu.GPUError as e:
            raise shader_error(composed, os.path.basename(path), e, os.path.dirname(path)) from None

    def __repr__(self) -> str:
        sig = ", ".join(f"{a}: {t.wgsl}" for a, t in self.args)
        return f"<wgsl_function {self.name}({sig}) -> {self.result.wgsl} from {self.path}:{self.line}>"

    def __call__(self, *arrays, max_elements: int | None = None) -> np.ndarray:
        """Evaluate on arrays that broadcast like NumPy's; a vecN argument is an (..., N) array.
        Inputs longer than ``max_elements`` (default :func:`chunk_elements`) run in chunks.

        Returns
        -------
        (...) or (..., N) array: float32, int32, uint32 or bool, as the return type.
        """
        if len(arrays) != len(self.args):
            raise TypeError(f"{self.name} takes {len(self.args)} arguments, got {len(arrays)}")
        values, shapes = [], []
        for (arg, t), a in zip(self.args, arrays, strict=True):
            a = np.asarray(a)
            if a.dtype.kind not in "biuf":
                raise ValueError(f"argument {arg} ({t.wgsl}): expected numbers or booleans, got dtype {a.dtype}")
            if t.size > 1 and (a.ndim == 0 or a.shape[-1] != t.size):
                raise ValueError(f"argument {arg} ({t.wgsl}): expected an array of shape (..., {t.size}), "
                                 f"got {a.shape}")
            if t.scalar in ("i32", "u32") and a.dtype.kind == "f" and not np.all(np.isfinite(a) & (a == np.round(a))):
                raise ValueError(f"argument {arg} ({t.wgsl}): expected integers, got dtype {a.dtype} with fractions")
            values.append(a)
            shapes.append(a.shape[:-1] if t.size > 1 else a.shape)
        try:
            shape = np.broadcast_shapes(*shapes)
        except ValueError:
            raise ValueError(f"{self.name}: the arguments' shapes {[v.shape for v in values]} do not broadcast") from None
        n = int(np.prod(shape, dtype=np.int64))
        flat = []
        for (_, t), a in zip(self.args, values, strict=True):
            b = np.broadcast_to(a, shape + ((t.size,) if t.size > 1 else ()))
            flat.append(b.reshape(n, t.size))
        out_dtype = _SCALARS[self.result.scalar][1]
        out = np.zeros((n, self.result.size), out_dtype)
        chunk = max_elements or chunk_elements(self.renderer.device)
        for start in range(0, n, chunk):
            part = [f[start:start + chunk] for f in flat]
            count = min(chunk, n - start)
            out[start:start + count] = self._dispatch(part, count)
        return out.reshape(shape + ((self.result.size,) if self.result.size > 1 else ()))

    def _dispatch(self, parts: list[np.ndarray], n: int) -> np.ndarray:
        device = self.renderer.device
        entries, buffers = [], []
        storage = {"f32": np.float32, "i32": np.int32, "u32": np.uint32}
        for i, ((_, t), p) in enumerate(zip(self.args, parts, strict=True)):
            packed = np.zeros((n, 4), storage[t.storage])
            packed[:, : t.size] = p.astype(storage[t.storage])
            buf = device.create_buffer_with_data(data=packed, usage=wgpu.BufferUsage.STORAGE)
            buffers.append(buf)
            entries.append({"binding": i, "resource": {"buffer": buf}})
        out = device.create_buffer(size=16 * max(n, 1), usage=wgpu.BufferUsage.STORAGE | wgpu.BufferUsage.COPY_SRC)
        buffers.append(out)
        entries.append({"binding": len(self.args), "resource": {"buffer": out}})
        group = device.create_bind_group(layout=self._pipeline.get_bind_group_layout(GROUP), entries=entries)
        enc = device.create_command_encoder()
        cp = enc.begin_compute_pass()
        cp.set_pipeline(self._pipeline)
        cp.set_bind_group(GROUP, group)
        groups = -(-n // 64)
        cp.dispatch_workgroups(min(groups, 1024), -(-groups // 1024))
        cp.end()
        device.queue.submit([enc.finish()])
        raw = np.frombuffer(device.queue.read_buffer(out), storage[self.result.storage]).reshape(-1, 4)[:n]
        for b in buffers:
            b.destroy()
        return raw[:, : self.result.size].astype(_SCALARS[self.result.scalar][1])


def wgsl_function(source_or_path, name: str, *, renderer, constants: dict | None = None) -> WgslFunction:
    """A callable that evaluates the WGSL function ``name`` element-wise on NumPy arrays.

    Parameters
    ----------
    source_or_path : str or os.PathLike
        A ``.wgsl`` file, or WGSL text. The whole source is compiled, so the helper functions,
        constants and structs the function uses come with it; its own entry points and
        bindings stay (the harness binds group 3).
    name : str
        The function: its arguments and return type may be f32, i32, u32, bool or vec2/3/4
        of them.
    constants : dict, optional
        Values for the source's ``override`` constants.

    Raises
    ------
    ShaderError
        No such function, an unsupported type, or WGSL that does not compile: at the file and
        line.
    """
    path = "<wgsl>"
    if isinstance(source_or_path, os.PathLike) or (isinstance(source_or_path, str) and "\n" not in source_or_path
                                                   and source_or_path.endswith(".wgsl")):
        path = os.fspath(source_or_path)
        try:
            source = Path(path).read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as e:
            raise ShaderError(f"{path}: error: cannot read the shader: {getattr(e, 'strerror', None) or e}",
                              path=path) from None
    else:
        source = str(source_or_path)
    return WgslFunction(source, name, path, renderer, constants)
