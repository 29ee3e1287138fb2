"""What the GPU reads per vertex and per light: the vertex records of each shading mode, the
camera's interpolation planes beside them, their buffer layouts, and the colour products
formed on the host."""

from __future__ import annotations

import math

import numpy as np

from ..geometry.objects import flat_attributes
from ..limits import threaded_map
from ..shading.features import Features, PipelineKey, vertex_layout
from ..shading.layout import VertexLayout
from .setup import camera_vertices, corner_slack, may_be_drawn, outcodes, part_planes, triangle_lines


def flat_corners(mesh, key: PipelineKey) -> np.ndarray:
    """(3F, 9) float32: per triangle corner, its position, the face normal and the centroid, in
    the flat vertex layout (:func:`wgshade.shading.features.vertex_layout`)."""
    layout = vertex_layout(key)
    centroid, normal = flat_attributes(mesh)
    out = np.zeros((3 * len(mesh.faces), layout.width(0)), np.float32)
    _fill(out, layout, 0, len(out), {"position": mesh.positions[mesh.faces].reshape(-1, 3),
                                     "normal": np.repeat(normal, 3, axis=0), "centroid": np.repeat(centroid, 3, axis=0)})
    return out


def _fill(out: np.ndarray, layout: VertexLayout, buffer: int, rows: int, values: dict[str, np.ndarray]) -> None:
    """Write each named value into its columns (from the layout) of ``out``'s first ``rows``;
    every field of the buffer but the position of extra records must be given."""
    columns = _columns_for(layout, buffer, values)
    for name, value in values.items():
        out[:rows, columns[name]] = value


def _columns_for(layout: VertexLayout, buffer: int, values: dict) -> dict[str, slice]:
    """The buffer's columns, once every field has a value."""
    columns = layout.columns(buffer)
    missing = set(columns) - set(values)
    if missing:
        raise ValueError(f"no values for the vertex inputs {sorted(missing)}")
    return columns


def _write_rows(out: np.ndarray, layout: VertexLayout, buffer: int, part: slice | np.ndarray,
                values: dict[str, np.ndarray]) -> None:
    """As :func:`_fill`, from component-major values ((k, rows) each) into the rows ``part``
    of ``out``: each is written as contiguous rows of a transposed block, which is then
    copied across once (0.14 against 0.33 ms for a camera's planes of 7 680 triangles)."""
    columns = _columns_for(layout, buffer, values)
    rows = part.stop - part.start if isinstance(part, slice) else len(part)
    block = np.zeros((out.shape[1], rows), np.float32)
    for name, value in values.items():
        block[columns[name]] = value
    out[part] = block.T


def records(mesh, key: PipelineKey) -> tuple[np.ndarray, np.ndarray]:
    """Vertex records and indices for Gouraud and Phong, whose fragments read everything
    flat, i.e. from each triangle's first (provoking) vertex.

    Record t (t < F) is triangle t's first corner and carries what of the triangle does not
    depend on the camera: for Gouraud its other two positions and its three normals, for
    Phong with constant normals the one normal (:func:`record_planes` adds the rest). Its
    index list is (t, r(b), r(c)), where r(v) is a record at vertex v: the first triangle
    whose first corner is v, or an extra record for a vertex that is no triangle's first
    corner. The winding is kept, and about F + V/2 vertices are shaded instead of 3F. The
    columns are the vertex layout's buffer 0 (:func:`wgshade.shading.features.vertex_layout`).

    Returns
    -------
    data : (F + E, K) float32
        The triangle's first position, then the rest (zeros in the E extras).
    indices : (F, 3) uint32
    """
    layout = vertex_layout(key)
    faces = mesh.faces.astype(np.int64)
    n_faces, n_vertices = len(faces), len(mesh.positions)
    owner = np.full(n_vertices, -1, np.int64)
    owner[faces[::-1, 0]] = np.arange(n_faces)[::-1]  # the first triangle starting at each vertex
    extra = np.flatnonzero(owner < 0)
    owner[extra] = n_faces + np.arange(len(extra))
    values = {"position": mesh.positions[faces[:, 0]]}
    if key.shading == "gouraud":
        values.update(p1=mesh.positions[faces[:, 1]], p2=mesh.positions[faces[:, 2]],
                      **{f"n{i}": mesh.normals[faces[:, i]] for i in range(3)})
    elif key.constant_normals:
        values["normal"] = mesh.normals[faces[:, 0]]
    data = np.zeros((n_faces + len(extra), layout.width(0)), np.float32)
    _fill(data, layout, 0, n_faces, values)
    data[n_faces:, layout.columns(0)["position"]] = mesh.positions[extra]
    indices = np.stack([np.arange(n_faces), owner[faces[:, 1]], owner[faces[:, 2]]], axis=1).astype(np.uint32)
    return data, indices


PART = 16384  # triangles set up at a time: the temporaries stay in the cache and memory stays bounded


def record_planes(gb, key: PipelineKey, vp: np.ndarray, width: int, height: int, *,
                  linear: bool, culled: bool = False, leave_out: bool = True) -> tuple[np.ndarray, np.ndarray | None]:
    """What each triangle's record needs of this camera, in the vertex layout's buffer 1,
    and which triangles the GPU may draw. ``gb`` is the object's
    :class:`wgshade.gpu.geometry.GeometryBuffers`.

    Gouraud: the anchor and the three weight planes (:func:`setup.weight_planes`). Phong: the
    anchor, the plane of the weights' sum, and the planes of the position and, unless
    constant, the normal (:func:`setup.attribute_planes`). Both come from the mesh's lines,
    kept across cameras (:func:`setup.part_planes`, :data:`PART` triangles at a time, the
    parts in threads by :func:`wgshade.limits.threaded_map`, each writing its own rows); with
    ``key.affine`` interpolation (:func:`wgshade.shading.features.affine_interpolation`) the
    attribute planes are divided by the constant sum here and the sum is left out. The set-up
    runs in float64 from the float32 vertices, as the raster reference projects them.

    With ``leave_out``, a triangle the GPU cannot draw a fragment of gets zeros instead
    (:func:`setup.may_be_drawn`): one beyond an edge of the image, and, where the pipeline
    culls back faces (``culled``), a sure back face. Only the triangle's own record carries
    its planes (they are flat), so no drawn triangle reads them, and the renderer draws only
    the triangles kept.

    Returns
    -------
    records : (F + E, K) float32
        Zeros in the E extras and in the triangles left out.
    kept : (D,) intp or None
        The triangles set up (those the GPU may draw), in order; None where that is all.
    """
    layout = vertex_layout(key)
    clip = gb.clip(vp)  # (N, 4)
    phong = key.shading == "phong"
    if gb.lines is None:  # the same for every camera
        corners = [gb.positions] + ([] if gb.constant_normals else [gb.normals])
        gb.lines = triangle_lines(gb.positions, gb.faces, np.concatenate(corners, axis=1) if phong else None)
    camera = camera_vertices(clip, vp)
    out = np.zeros((gb.n_records, layout.width(1)), np.float32)
    slack = corner_slack(camera, gb.lines.extent, vp, width, height) if leave_out else np.inf
    codes = outcodes(camera, clip[:, 2], width, height, slack)

    def set_up(part: slice) -> np.ndarray | None:
        drawn = may_be_drawn(camera, gb.lines.corners[:, part], width, height, slack, culled=culled, codes=codes)
        rows = part if drawn is None else part.start + np.flatnonzero(drawn)
        planes = part_planes(gb.lines, camera, width, height, linear=linear, part=rows)
        values = {"anchor": planes.anchor}  # component-major: (k, part) each
        if phong:
            attributes = planes.attributes / planes.total[0] if key.affine else planes.attributes
            for i, prefix in enumerate(("p", "n")[:attributes.shape[1] // 3]):
                plane = attributes[:, 3 * i: 3 * i + 3]  # ([value, ddx, ddy], xyz, part)
                values.update({f"{prefix}_value": plane[0], f"{prefix}_ddx": plane[1], f"{prefix}_ddy": plane[2]})
            if not key.affine:
                values["sum"] = planes.total
        else:
            values.update({f"w{i}": planes.weights[i] for i in range(3)})
        _write_rows(out, layout, 1, rows, values)  # straight into float32
        return None if drawn is None else rows

    n = len(gb.faces)
    parts = [slice(start, min(start + PART, n)) for start in range(0, n, PART)]
    kept = threaded_map(set_up, parts)
    if all(rows is None for rows in kept):
        return out, None
    return out, np.concatenate([np.arange(p.start, p.stop) if rows is None else rows
                                for p, rows in zip(parts, kept, strict=True)])


def colour_row(m, light, f: Features) -> dict:
    """One object's colour products with one light, formed in float64 (rounded once on upload)."""
    row = {"diffuse": np.multiply(m.diffuse, light.diffuse)}
    if f.ambient:
        row["ambient"] = np.multiply(m.ambient, light.ambient)
    if f.specular:
        row["specular"] = np.multiply(m.specular, light.specular)
    return row


def light_row(light, f: Features) -> dict:
    """The geometric fields of one validated light (directions normalized in float64)."""
    row = {}
    if light.type == "directional":
        d = np.asarray(light.direction, dtype=np.float64)
        row["to_light"] = -d / np.linalg.norm(d)
        return row
    row["position"] = light.position
    if f.attenuation:
        row["attenuation"] = light.attenuation
    if light.type == "spot":
        d = np.asarray(light.direction, dtype=np.float64)
        row["axis"] = d / np.linalg.norm(d)
        row["cos_cutoff"] = -2.0 if light.cutoff == 180.0 else math.cos(math.radians(light.cutoff))
        row["exponent"] = 0.0 if light.cutoff == 180.0 else light.exponent
    return row
