"""Bind group layouts and bind groups from one declaration of each resource.

The lit pipelines' resources are declared once, as :class:`wgshade.shading.features.Binding`
records that also write their WGSL; the built-in passes (the background, the sRGB8 encoder)
declare theirs as :class:`Slot` records beside their hand-written WGSL. Either way the layout
entries and the bind group entries are made here, from the same records, so the two cannot
disagree on a binding's number or kind.
"""

from __future__ import annotations

from dataclasses import dataclass

import wgpu

from ..shading.features import Binding

_BUFFER_KINDS = {"uniform": wgpu.BufferBindingType.uniform, "storage": wgpu.BufferBindingType.storage,
                 "read_only_storage": wgpu.BufferBindingType.read_only_storage}


@dataclass(frozen=True)
class Slot:
    """One binding of a bind group: its number and kind (``"uniform"``, ``"storage"``,
    ``"read_only_storage"`` or ``"texture"``, an unfilterable float texture)."""

    binding: int
    kind: str


def slots(bindings: tuple[Binding, ...]) -> tuple[Slot, ...]:
    """The slots of a group of shader bindings: storage arrays are read-only to the shaders."""
    return tuple(Slot(b.binding, "uniform" if b.space == "uniform" else "read_only_storage") for b in bindings)


def layout_entries(group: tuple[Slot, ...], visibility) -> list[dict]:
    """The ``entries`` of :meth:`wgpu.GPUDevice.create_bind_group_layout` for ``group``."""
    out = []
    for s in group:
        if s.kind == "texture":
            out.append({"binding": s.binding, "visibility": visibility,
                        "texture": {"sample_type": wgpu.TextureSampleType.unfilterable_float}})
        else:
            out.append({"binding": s.binding, "visibility": visibility, "buffer": {"type": _BUFFER_KINDS[s.kind]}})
    return out


def group_entries(group: tuple[Slot, ...], resources: tuple) -> list[dict]:
    """The ``entries`` of :meth:`wgpu.GPUDevice.create_bind_group`: each slot's buffer (or, for
    a texture, its view) in the order of ``group``."""
    if len(resources) != len(group):
        raise ValueError(f"{len(group)} bindings declared, {len(resources)} resources given")
    return [{"binding": s.binding, "resource": r if s.kind == "texture" else {"buffer": r}}
            for s, r in zip(group, resources, strict=True)]
