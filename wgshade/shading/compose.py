"""WGSL composition: preprocess the shader files for a pipeline key and join them.

The composed module keeps a line map, so a compiler error at line N can be
reported at the file and line the user edits.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from pathlib import Path

from ..errors import ShaderError
from ..writer import atomic_open
from .features import KINDS, PREPROCESSOR_NAMES, PipelineKey, flat_values, prologue, vertex_layout

SHADER_FILES = ("lighting.wgsl", "lights.wgsl", "interpolate.wgsl", "vertex_lit.wgsl", "fragment_lit.wgsl")
_DIRECTIVE = re.compile(r"^\s*//\s*#(if|else|endif)\b(.*)$")
_PLACEHOLDER = re.compile(r"\{\{(\w+)\}\}")


def builtin_shader_dir() -> Path:
    """The folder holding the shipped WGSL, ``wgshade/shading/wgsl`` (the checkout's top-level
    ``wgsl/`` is a link to it)."""
    return Path(__file__).resolve().parent / "wgsl"


def read_sources(shader_dir: str | Path | None = None) -> dict[str, str]:
    """File name -> WGSL text, from ``shader_dir`` or the built-in folder.

    Raises
    ------
    ShaderError
        A file is missing, unreadable or not UTF-8.
    """
    folder = Path(shader_dir) if shader_dir is not None else builtin_shader_dir()
    out = {}
    for name in SHADER_FILES:
        path = folder / name
        try:
            out[name] = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as e:
            reason = getattr(e, "strerror", None) or str(e)
            raise ShaderError(f"{path}: error: cannot read the shader: {reason}", path=str(path)) from None
    return out


def export_sources(folder: str | Path) -> list[Path]:
    """Write the built-in WGSL files into ``folder`` (created if needed), each atomically."""

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for name, text in read_sources().items():
        with atomic_open(str(folder / name), "w", encoding="utf-8") as f:
            f.write(text)
        written.append(folder / name)
    return written


def _condition(expr: str, names: set[str], where: str, known: frozenset[str]) -> bool:
    """``a``, ``!a``, ``a && !b``, ``a || b && c`` (&& binds tighter), over ``known`` names."""
    expr = expr.strip()
    if not expr:
        raise ShaderError(f"{where}: error: #if needs a condition")
    result = False
    for alternative in expr.split("||"):
        ok = True
        for term in alternative.split("&&"):
            term = term.strip()
            negate = term.startswith("!")
            name = term[1:].strip() if negate else term
            if not re.fullmatch(r"\w+", name):
                raise ShaderError(f"{where}: error: bad #if term {term!r}")
            if name not in known:
                raise ShaderError(f"{where}: error: unknown #if name {name!r}; the names are "
                                  f"{', '.join(sorted(known))}")
            ok = ok and ((name in names) != negate)
        result = result or ok
    return result


def preprocess(text: str, names: set[str], values: dict[str, str], path: str, *,
               known: frozenset[str] = PREPROCESSOR_NAMES) -> list[tuple[str, int]]:
    """Keep the lines whose ``// #if`` conditions hold; substitute ``{{name}}``.

    ``names`` are the true ones among ``known``; a condition on a name outside ``known``, or
    a placeholder without a value, is a ShaderError at its file and line (a typo such as
    ``#if specualr`` would otherwise drop code without a word).

    Returns ``(line, source_line_number)`` pairs (1-based numbers).
    """
    out: list[tuple[str, int]] = []
    stack: list[tuple[bool, bool]] = []  # (this branch active, parent active)
    active = True
    for number, line in enumerate(text.splitlines(), start=1):
        where = f"{path}:{number}:1"
        m = _DIRECTIVE.match(line)
        if m:
            word, rest = m.groups()
            if word == "if":
                stack.append((active, active))
                try:
                    active = _condition(rest, names, where, known) and active
                except ShaderError as e:
                    raise ShaderError(str(e), path=path, line=number, col=1) from None
                stack[-1] = (active, stack[-1][1])
            elif not stack:
                raise ShaderError(f"{where}: error: #{word} without #if", path=path, line=number, col=1)
            elif word == "else":
                taken, parent = stack[-1]
                active = parent and not taken
                stack[-1] = (True, parent)
            else:
                active = stack.pop()[1]
            continue
        for mm in _PLACEHOLDER.finditer(line):  # in every branch: a typo is found in any scene
            if mm.group(1) not in values:
                raise ShaderError(f"{path}:{number}:{mm.start() + 1}: error: unknown placeholder "
                                  f"{{{{{mm.group(1)}}}}}; the placeholders are "
                                  f"{', '.join(sorted(values)) or '(none in this file)'}",
                                  path=path, line=number, col=mm.start() + 1)
        if active:
            line = _PLACEHOLDER.sub(lambda mm: values[mm.group(1)], line)
            out.append((line, number))
    if stack:
        raise ShaderError(f"{path}: error: #if without #endif", path=path)
    return out


@dataclass(frozen=True)
class Composed:
    code: str
    line_map: tuple[tuple[str, int], ...]  # per output line: (file, line) it came from

    def locate(self, line: int) -> tuple[str, int]:
        """Source file and line of composed line ``line`` (1-based)."""
        if 1 <= line <= len(self.line_map):
            return self.line_map[line - 1]
        return ("<composed>", line)


def compose(key: PipelineKey, sources: dict[str, str] | None = None, folder: str = "") -> Composed:
    """The WGSL module of one pipeline key (``folder``: where the sources are, for errors)."""
    sources = sources if sources is not None else read_sources()
    names = key.names()
    values = {f"{kind}_count": str(n) for kind, n in zip(KINDS, key.features.counts, strict=True)}
    lines: list[tuple[str, tuple[str, int]]] = []
    generated = prologue(key.features) + "\n" + vertex_layout(key).wgsl() + "\n\n" + flat_values(key).wgsl() + "\n"
    for i, line in enumerate(generated.splitlines(), start=1):
        lines.append((line, ("<generated prologue>", i)))
    interpolation = ("interpolate.wgsl",) if key.shading != "flat" else ()
    for name in ("lighting.wgsl", "lights.wgsl", *interpolation, key.stage_file):
        lines.append(("", ("<generated>", 0)))
        path = os.path.join(folder, name) if folder else name
        kept = preprocess(sources[name], names, values, path)
        for text, n in kept:
            old = re.match(r"\s*struct\s+(VertexIn|VertexOut)\b", text)  # a folder exported by an earlier version
            if old:
                where = "vertex_layout" if old[1] == "VertexIn" else "flat_values"
                raise ShaderError(f"{path}:{n}:1: error: {old[1]} is generated from its declaration now "
                                  f"(wgshade/shading/features.py, {where}): delete this struct, or export "
                                  "the current files with wgshade shaders --export", path=path, line=n, col=1)
        lines.extend((text, (name, n)) for text, n in kept)
    return Composed("\n".join(t for t, _ in lines) + "\n", tuple(loc for _, loc in lines))
