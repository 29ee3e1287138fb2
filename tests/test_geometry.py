"""Geometry and camera: shapes, transforms, normals and the view/projection conventions."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from wgshade import Camera, Object, limits
from wgshade.geometry.camera import projection_matrix, view_matrix
from wgshade.geometry.meshes import load_mesh
from wgshade.geometry.objects import model_matrix, object_mesh
from wgshade.geometry.shapes import plane, sphere
from wgshade.scene.model import Scene
from wgshade.scene.validate import validate_scene


def _winding_normals(v, f):
    return np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])


def test_plane_is_the_unit_square_facing_plus_z():
    v, n, f = plane(3)
    assert v.min(0).tolist() == [-1, -1, 0] and v.max(0).tolist() == [1, 1, 0]
    assert (n == [0, 0, 1]).all() and len(f) == 2 * 3 * 3
    assert (_winding_normals(v, f)[:, 2] > 0).all()  # counter-clockwise seen from +z


def test_sphere_normals_are_normalized_positions_and_wind_outward():
    v, n, f = sphere(24)
    assert np.allclose(np.linalg.norm(v, axis=1), 1) and np.allclose(n, v)
    centroid = v[f].mean(1)
    assert (np.einsum("ij,ij->i", _winding_normals(v, f), centroid) > 0).all()


def test_model_matrix_order_is_t_rz_ry_rx_s():
    m = model_matrix((1, 2, 3), (90, 0, 0), (2, 1, 1))
    assert np.allclose(m @ [1, 0, 0, 1], [3, 2, 3, 1])  # scaled x, rotation about x keeps it
    assert np.allclose(m @ [0, 1, 0, 1], [1, 2, 4, 1])  # y rotates to +z


def test_normals_use_the_inverse_transpose_and_are_renormalized():
    obj = validate_scene(Scene(objects=[Object(shape="sphere", segments=16, scale=(4.0, 1.0, 0.5))])).objects[0]
    mesh = object_mesh(obj)
    p = mesh.positions.astype(np.float64)
    expected = p / np.array([16.0, 1.0, 0.25])  # gradient of x²/16 + y² + z²/0.25
    expected /= np.linalg.norm(expected, axis=1, keepdims=True)
    assert np.allclose(mesh.normals, expected, atol=1e-6)


def test_mirroring_keeps_counter_clockwise_front_faces():
    obj = validate_scene(Scene(objects=[Object(shape="sphere", segments=12, scale=(-1.0, 1.0, 1.0))])).objects[0]
    mesh = object_mesh(obj)
    v = mesh.positions.astype(np.float64)
    outward = np.einsum("ij,ij->i", _winding_normals(v, mesh.faces.astype(int)), v[mesh.faces].mean(1))
    assert (outward > 0).all()


def test_file_normals_survive_loading(tmp_path):
    """trimesh.load(force="mesh") drops a file's vertex normals; load_mesh must not."""
    path = tmp_path / "tri.obj"
    path.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 1 0 0\nvn 0 1 0\nvn 0 0 1\nf 1//1 2//2 3//3\n")
    mesh = load_mesh(str(path))
    assert mesh.has_file_normals
    assert np.allclose(mesh.file_normals, np.eye(3))
    box = tmp_path / "box.stl"
    trimesh.creation.box().export(box)
    assert not load_mesh(str(box)).has_file_normals  # STL has face normals only


def test_view_matrix_puts_the_eye_at_the_origin_looking_down_minus_z():
    cam = Camera(eye=(1.0, 2.0, 3.0), target=(1.0, 2.0, -7.0))
    v = view_matrix(cam)
    assert np.allclose(v @ [1, 2, 3, 1], [0, 0, 0, 1])
    assert np.allclose(v @ [1, 2, -7, 1], [0, 0, -10, 1])
    assert np.allclose(v @ [1, 3, 3, 1], [0, 1, 0, 1])  # +y up


_CAMERAS = """
import hashlib, sys
import numpy as np
sys.path.insert(0, sys.argv[1])
from {package}.geometry.camera import view_projection
from {package}.scene.model import Camera
rng, h = np.random.default_rng(5), hashlib.sha256()
for k in range(400):
    eye, target = (tuple(float(x) for x in rng.normal(size=3) * s) for s in (10.0, 1.0))
    camera = Camera(eye=eye, target=target, fov_y=float(rng.uniform(10, 90)),
                    projection=("perspective", "orthographic")[k % 2])
    h.update(view_projection(camera, 13, 10).tobytes())
print(h.hexdigest())
"""


def _openblas_cores() -> list[str]:
    """OpenBLAS kernels this CPU can run: plain SSE3, and AVX2 with FMA where it has them."""
    try:
        with open("/proc/cpuinfo", encoding="ascii", errors="replace") as f:
            flags = set(next((line for line in f if line.startswith("flags")), "").split())
    except OSError:
        flags = set()
    return ["Prescott"] + (["Haswell"] if {"avx2", "fma"} <= flags else [])


def test_the_camera_matrices_do_not_depend_on_the_blas_kernel():
    """view_projection is summed in plain floats, so the kernel OpenBLAS picks for this CPU
    (OPENBLAS_CORETYPE) cannot change its bits; through `@` and np.linalg.norm, 400 random
    cameras hashed differently with the Haswell and Prescott kernels."""
    import os
    import subprocess
    import sys

    cores = _openblas_cores()
    if len(cores) < 2:
        pytest.skip("this CPU runs one OpenBLAS kernel of the two compared")
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    digests = {subprocess.run([sys.executable, "-c", _CAMERAS.format(package="wgshade"), root], check=True,
                              capture_output=True, text=True, env={**os.environ, "OPENBLAS_CORETYPE": core}
                              ).stdout.strip() for core in cores}
    assert len(digests) == 1, digests


def test_projection_maps_near_to_0_and_far_to_1():
    for cam in (Camera(near=0.5, far=20.0), Camera(projection="orthographic", near=0.5, far=20.0)):
        p = projection_matrix(cam, 1.5)
        for z, expected in ((-0.5, 0.0), (-20.0, 1.0)):
            clip = p @ [0, 0, z, 1]
            assert np.isclose(clip[2] / clip[3], expected)


def test_torus_normals_are_the_closed_form_and_the_gradient():
    from wgshade.geometry.shapes import torus
    from wgshade.reference.analytic import torus_gradient

    v, n, f = torus(1.5, 0.4, 24, 12)
    g = torus_gradient(v, 1.5, 0.4)
    assert np.allclose(n, g / np.linalg.norm(g, axis=1, keepdims=True), atol=1e-12)
    ring = np.linalg.norm(v[:, :2], axis=1)
    assert np.allclose((ring - 1.5) ** 2 + v[:, 2] ** 2, 0.4 ** 2)  # on the surface
    tube_centre = 1.5 * v[:, :2] / ring[:, None]
    centroid = v[f].mean(1)
    centre_of_face = tube_centre[f].mean(1)
    outward = centroid - np.column_stack([centre_of_face, np.zeros(len(f))])
    assert (np.einsum("ij,ij->i", _winding_normals(v, f), outward) > 0).all()


def test_subdivide_splits_each_triangle_in_four_without_cracks():
    from wgshade.geometry.shapes import subdivide

    v, n, f = sphere(8)
    edges = {tuple(sorted(e)) for t in f for e in ((t[0], t[1]), (t[1], t[2]), (t[2], t[0]))}
    v2, n2, f2 = subdivide(v, n, f, 1)
    assert len(f2) == 4 * len(f)
    assert len(v2) == len(v) + len(edges)  # one shared midpoint per edge
    assert np.allclose(np.linalg.norm(n2, axis=1), 1.0)
    # a new vertex is its edge's midpoint; its normal the renormalized mean of the ends'
    for _k, (i, j) in enumerate(sorted(edges)[:20]):
        mid = (v[i] + v[j]) / 2
        hit = np.flatnonzero(np.all(np.isclose(v2, mid), axis=1))
        assert len(hit) == 1
        m = (n[i] + n[j]) / np.linalg.norm(n[i] + n[j])
        assert np.allclose(n2[hit[0]], m)
    v3, _, f3 = subdivide(v, n, f, 2)
    assert len(f3) == 16 * len(f)


SPHERE_UV = dict(x="sin(u) * cos(v)", y="sin(u) * sin(v)", z="cos(u)", u=(0.0, np.pi), v=(0.0, 2 * np.pi))


def _validated(**kw):
    return validate_scene(Scene(objects=[Object(**kw)])).objects[0]


def test_parametric_sphere_normals_are_exact_including_the_poles():
    """m = Pu × Pv = sin u · P: outward, and vanishing at the poles, where the limit is used."""
    from wgshade.geometry.shapes import parametric

    v, n, f = parametric(_validated(shape="parametric", segments=[16, 24], **SPHERE_UV))
    assert np.isfinite(n).all()
    assert np.allclose(n, v / np.linalg.norm(v, axis=1, keepdims=True), atol=1e-6)
    poles = np.abs(np.abs(v[:, 2]) - 1) < 1e-12
    assert poles.sum() == 2 * 25 and np.allclose(n[poles], v[poles], atol=1e-6)


def test_parametric_winding_follows_the_normal_even_for_reversed_ranges():
    from wgshade.geometry.shapes import parametric

    for u in ((0.0, np.pi), (np.pi, 0.0)):
        v, n, f = parametric(_validated(shape="parametric", segments=[8, 12], **{**SPHERE_UV, "u": u}))
        geo = _winding_normals(v, f)
        big = np.linalg.norm(geo, axis=1) > 1e-9
        assert (np.einsum("ij,ij->i", geo[big], n[f[big]].sum(1)) > 0).all()


def test_parametric_torus_normals_are_the_closed_form():
    from wgshade.geometry.shapes import parametric

    obj = _validated(shape="parametric", x="(1 + 0.3 * cos(v)) * cos(u)", y="(1 + 0.3 * cos(v)) * sin(u)",
                     z="0.3 * sin(v)", u=(0.0, 2 * np.pi), v=(0.0, 2 * np.pi), segments=[12, 8])
    v, n, f = parametric(obj)
    uu, vv = np.meshgrid(np.linspace(0, 2 * np.pi, 13), np.linspace(0, 2 * np.pi, 9), indexing="ij")
    closed = np.column_stack([(np.cos(vv) * np.cos(uu)).ravel(), (np.cos(vv) * np.sin(uu)).ravel(), np.sin(vv).ravel()])
    assert np.allclose(n, closed, atol=1e-12)


def test_implicit_sphere_and_torus_normals_are_the_gradient():
    from wgshade.geometry.shapes import implicit

    v, n, f = implicit(_validated(shape="implicit", f="x**2 + y**2 + z**2 - 1",
                                  bounds=[[-1.2, -1.2, -1.2], [1.2, 1.2, 1.2]], resolution=24))
    assert np.allclose(n, v / np.linalg.norm(v, axis=1, keepdims=True), atol=1e-12)  # ∇f ∝ p
    geo = _winding_normals(v, f)
    real = np.linalg.norm(geo, axis=1) > 1e-12  # marching cubes makes zero-area triangles where f = 0 on the grid
    assert real.mean() > 0.9
    assert (np.einsum("ij,ij->i", geo[real], v[f[real]].mean(1)) > 0).all()  # towards increasing f
    R, r = 1.0, 0.3
    v, n, f = implicit(_validated(shape="implicit", f=f"(x**2 + y**2 + z**2 + {R*R - r*r})**2 - {4*R*R}*(x**2 + y**2)",
                                  bounds=[[-1.4, -1.4, -0.4], [1.4, 1.4, 0.4]], resolution=40))
    ring = R * v[:, :2] / np.linalg.norm(v[:, :2], axis=1, keepdims=True)
    closed = v - np.column_stack([ring, np.zeros(len(v))])
    closed /= np.linalg.norm(closed, axis=1, keepdims=True)
    assert np.allclose(n, closed, atol=0.02)  # marching-cubes vertices lie near, not on, the torus
    ring_d = np.linalg.norm(v[:, :2], axis=1) - R
    assert np.abs(np.hypot(ring_d, v[:, 2]) - r).max() < 0.01



def test_implicit_surfaces_raise_no_warning_even_under_numpy_2_5(monkeypatch):
    """Under -W error (every warning an exception) the marching-cubes path is clean, and it
    stays clean when scikit-image warns as it does under NumPy 2.5 ("Setting the shape on a
    NumPy array has been deprecated", 59 times a call on Python 3.13)."""
    import warnings

    import skimage.measure

    from wgshade.geometry.shapes import implicit

    obj = _validated(shape="implicit", f="x**2 + y**2 + z**2 - 1", bounds=[[-1.2] * 3, [1.2] * 3], resolution=16)
    real = skimage.measure.marching_cubes

    def as_under_numpy_2_5(*args, **kwargs):
        for _ in range(59):
            warnings.warn("Setting the shape on a NumPy array has been deprecated in NumPy 2.5.",
                          DeprecationWarning, stacklevel=2)
        return real(*args, **kwargs)

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        v, n, f = implicit(obj)
        monkeypatch.setattr(skimage.measure, "marching_cubes", as_under_numpy_2_5)
        v2, n2, f2 = implicit(obj)
    assert len(f) > 100 and np.array_equal(f, f2) and np.array_equal(v, v2)
    with pytest.warns(DeprecationWarning, match="something else"):  # only that message is silenced
        monkeypatch.setattr(skimage.measure, "marching_cubes", lambda *a, **k: (
            warnings.warn("something else", DeprecationWarning, stacklevel=2), real(*a, **k))[1])
        implicit(obj)

def _exact_icosphere():
    m = trimesh.creation.icosphere(subdivisions=2)
    exact = m.vertices / np.linalg.norm(m.vertices, axis=1, keepdims=True)
    return trimesh.Trimesh(m.vertices, m.faces, vertex_normals=exact, process=False), exact



@pytest.mark.parametrize("ext", ["obj", "ply", "glb"])
def test_mesh_normals_from_the_file_smooth_and_face(tmp_path, ext):
    mesh, exact = _exact_icosphere()
    path = tmp_path / f"ico.{ext}"
    mesh.export(path, include_normals=True) if ext == "obj" else mesh.export(path)
    loaded = load_mesh(str(path))
    assert loaded.has_file_normals
    order = np.argsort(loaded.vertices[:, 0] * 1e6 + loaded.vertices[:, 1] * 1e3 + loaded.vertices[:, 2])
    ref_order = np.argsort(mesh.vertices[:, 0] * 1e6 + mesh.vertices[:, 1] * 1e3 + mesh.vertices[:, 2])
    assert np.allclose(loaded.file_normals[order], exact[ref_order], atol=1e-6)  # the file's, to float32
    # trimesh's smooth normals are angle-weighted: close to, not equal to, the exact sphere normals
    dev = np.abs(loaded.smooth_normals[order] - exact[ref_order]).max()
    assert 1e-4 < dev < 0.02
    face = object_mesh(validate_scene(Scene(objects=[Object(shape="mesh", path=str(path), normals="face")])).objects[0])
    tri = face.positions.astype(np.float64)[face.faces]
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    cross /= np.linalg.norm(cross, axis=1, keepdims=True)
    assert np.allclose(face.normals[face.faces[:, 0]], cross, atol=1e-6)


def test_stl_face_normals_are_the_facets(tmp_path):
    path = tmp_path / "box.stl"
    trimesh.creation.box().export(path)
    obj = validate_scene(Scene(objects=[Object(shape="mesh", path=str(path))])).objects[0]
    assert obj.normals == "smooth"  # an STL has no vertex normals: the default falls back
    face = object_mesh(validate_scene(Scene(objects=[Object(shape="mesh", path=str(path), normals="face")])).objects[0])
    n = face.normals
    assert np.allclose(np.abs(n).max(axis=1), 1.0) and np.allclose(np.abs(n).sum(axis=1), 1.0)  # axis-aligned


def test_parametric_overflow_is_one_error_and_no_numpy_warning():
    """sin(u)·1e308·1e308 overflows: the fault is named before any normal is derived from it
    (NumPy's "invalid value encountered in multiply" came first; under this suite's
    filterwarnings it was the error)."""
    from wgshade.errors import SceneError
    from wgshade.geometry.shapes import parametric

    obj = _validated(shape="parametric", x="sin(u) * 1e308 * 1e308", y="v", z="u", u=(0.0, 1.0), v=(0.0, 1.0))
    with pytest.raises(SceneError, match="is not finite at u = 0.015625, v = 0") as e:
        parametric(obj)
    assert e.value.key == "x"


def test_parametric_infinite_derivative_gets_the_limit_normal_without_warnings():
    """x = sqrt(u) has ∂x/∂u = ∞ at u = 0: the cross product there is inf·0, which is a
    degenerate normal to replace, not a NumPy warning."""
    from wgshade.geometry.shapes import parametric

    v, n, f = parametric(_validated(shape="parametric", x="sqrt(u)", y="v", z="0", u=(0.0, 1.0),
                                    v=(0.0, 1.0), segments=[4, 4]))
    assert np.isfinite(n).all() and np.allclose(np.abs(n[:, 2]), 1.0)


def test_a_mesh_file_is_parsed_once_for_validation_geometry_and_rendering_again(tmp_path, monkeypatch):
    """The cache's decorator sat on torus(), so every new scene parsed its mesh files twice
    (validation, then geometry) and the watcher parsed them again on every edit."""
    import wgshade.geometry.meshes as geometry
    from wgshade.scene.loading import load_scene

    trimesh.creation.icosphere(subdivisions=1).export(tmp_path / "m.obj")
    (tmp_path / "s.toml").write_text('[[object]]\nshape = "mesh"\npath = "m.obj"\n')
    parses = []
    real = trimesh.load_scene
    monkeypatch.setattr(trimesh, "load_scene", lambda *a, **k: parses.append(a) or real(*a, **k))
    geometry._LOADED.clear()
    for _ in range(3):
        s = load_scene(tmp_path / "s.toml")
        object_mesh(s.objects[0])
    assert len(parses) == 1
    (tmp_path / "m.obj").write_text((tmp_path / "m.obj").read_text() + "\n")  # an edit: parsed again
    object_mesh(load_scene(tmp_path / "s.toml").objects[0])
    assert len(parses) == 2
    mesh = geometry.load_mesh(str(tmp_path / "m.obj"))
    with pytest.raises(ValueError):  # shared by every caller: read-only
        mesh.vertices[0, 0] = 1.0


# --- which meshes enclose a solid, and when its back faces are hidden ------------------------

def _obj_mesh(**kw):
    return object_mesh(validate_scene(Scene(objects=[Object(**kw)])).objects[0])


@pytest.mark.parametrize("kw", [dict(shape="sphere", segments=64), dict(shape="sphere", segments=3),
                                dict(shape="torus"), dict(shape="sphere", subdivide=1),
                                dict(shape="sphere", scale=(-1.0, 2.0, 0.5), rotate=(10, 20, 30)),
                                dict(shape="implicit", f="x**2 + y**2 + z**2 - 1", bounds=[[-2] * 3, [2] * 3])],
                         ids=["sphere", "coarse", "torus", "subdivided", "mirrored", "implicit"])
def test_closed_outward_shapes_enclose_a_solid(kw):
    m = _obj_mesh(**kw)
    assert m.solid
    p = m.positions.astype(np.float64)[m.faces]
    assert np.einsum("ij,ij->", p[:, 0], np.cross(p[:, 1], p[:, 2])) > 0  # outward in world space too


@pytest.mark.parametrize("kw", [dict(shape="plane"),
                                dict(shape="implicit", f="1 - x**2 - y**2 - z**2", bounds=[[-2] * 3, [2] * 3]),
                                dict(shape="implicit", f="x**2 + y**2 + z**2 - 1", bounds=[[-0.5, -2, -2], [2] * 3]),
                                dict(shape="parametric", x="cos(u)*sin(v)", y="sin(u)*sin(v)", z="cos(v)",
                                     u=[0, 2 * np.pi], v=[0, np.pi], segments=[16, 8])],
                         ids=["plane", "inward", "cut-by-bounds", "parametric-seams"])
def test_open_inward_or_split_shapes_do_not(kw):
    assert not _obj_mesh(**kw).solid


def test_a_mesh_file_encloses_a_solid_only_when_closed_consistent_and_outward(tmp_path):
    from wgshade.geometry.objects import encloses_solid

    box = trimesh.creation.box()
    v, f = np.asarray(box.vertices), np.asarray(box.faces)
    assert encloses_solid(v, f)
    assert not encloses_solid(v, f[1:])  # a hole
    assert not encloses_solid(v, np.concatenate([f[:1, ::-1], f[1:]]))  # one face the wrong way round
    assert not encloses_solid(v, f[:, ::-1])  # closed, but inside out
    assert not encloses_solid(v, np.concatenate([f, f]))  # every edge in four faces
    assert encloses_solid(v, np.concatenate([f, [[0, 0, 1]]]))  # a degenerate face changes nothing
    path = tmp_path / "box.obj"
    box.export(path)
    assert _obj_mesh(shape="mesh", path=str(path), normals="smooth").solid
    assert _obj_mesh(shape="mesh", path=str(path), normals="face").solid  # the file's triangles, before the split
    stl = tmp_path / "box.stl"  # every triangle its own three vertices: nothing shared to prove it closed
    box.export(stl)
    assert not _obj_mesh(shape="mesh", path=str(stl)).solid


def test_back_faces_are_hidden_only_with_the_whole_solid_beyond_the_near_plane():
    from wgshade.geometry.camera import view_projection
    from wgshade.geometry.objects import back_faces_hidden

    m = _obj_mesh(shape="sphere", segments=16)
    def vp(**kw):
        return view_projection(Camera(**kw), 64, 64)
    assert back_faces_hidden(m, vp(eye=(0, 0, 5)))
    assert back_faces_hidden(m, vp(eye=(0, 0, 5), projection="orthographic"))
    assert not back_faces_hidden(m, vp(eye=(0, 0, 0.5)))  # the eye inside
    assert not back_faces_hidden(m, vp(eye=(0, 0, 1.05), near=0.1))  # the near plane cuts the cap off
    assert back_faces_hidden(m, vp(eye=(0, 0, 1.2), near=0.1))
    assert not back_faces_hidden(m, vp(eye=(0, 0, 5), target=(0, 0, 10)))  # behind the eye
    assert not back_faces_hidden(_obj_mesh(shape="plane"), vp(eye=(0, 0, 5)))


def test_each_connected_part_must_be_outward():
    """A part turned inside out counts against the mesh even where the total volume is positive:
    poking out of the other part, its outside would be a back face seen first."""
    from wgshade.geometry.objects import encloses_solid

    big, small = trimesh.creation.icosphere(subdivisions=2), trimesh.creation.icosphere(subdivisions=1, radius=0.5)
    def union(inner, offset):
        v = np.concatenate([big.vertices, small.vertices + offset])
        f = np.concatenate([big.faces, (small.faces[:, ::-1] if inner else small.faces) + len(big.vertices)])
        return v, f
    assert encloses_solid(*union(False, (0.9, 0, 0)))  # two outward parts, overlapping: still solid
    assert not encloses_solid(*union(True, (0.9, 0, 0)))  # an inside-out part poking out: volume 4.2 − 0.5 > 0
    assert not encloses_solid(*union(True, (0, 0, 0)))  # a hollow ball: seen from outside it could be culled,
    # but parts are judged one by one, so it is drawn whole (the safe side)


def test_a_convex_solid_is_one_closed_part_convex_at_every_edge():
    from wgshade.geometry.objects import convex_solid
    from wgshade.geometry.shapes import torus

    box = trimesh.creation.box()
    v, f = np.asarray(box.vertices), np.asarray(box.faces)
    assert convex_solid(v, f)  # coplanar halves of each face count as convex
    assert convex_solid(*sphere(24)[::2]) and convex_solid(*sphere(3)[::2])
    # small triangles far from the centre: the slack is the vertices' rounding, not the edges'
    assert convex_solid(*sphere(256)[::2])
    ico = trimesh.creation.icosphere(subdivisions=2)
    assert convex_solid(ico.vertices, ico.faces)
    rotated = box.copy().apply_transform(trimesh.transformations.rotation_matrix(0.3, [1, 2, 3]))
    assert convex_solid(rotated.vertices, rotated.faces)
    assert not convex_solid(*torus(1.0, 0.3, 24, 12)[::2])
    assert not convex_solid(v, f[1:])  # open
    assert not convex_solid(v, f[:, ::-1])  # inside out
    two = (np.concatenate([ico.vertices, ico.vertices + (3, 0, 0)]),
           np.concatenate([ico.faces, ico.faces + len(ico.vertices)]))
    assert not convex_solid(*two)  # two convex parts: one can hide the other
    fine = box.subdivide()
    centre = int(np.argmin(np.linalg.norm(fine.vertices - (0.5, 0, 0), axis=1)))
    for push in (-1e-9, 0.1):  # a dent in a face, or a bump on it: concave round its foot
        bent = fine.vertices.copy()
        bent[centre, 0] += push
        assert not convex_solid(bent, fine.faces), push
    assert convex_solid(fine.vertices, fine.faces)


def test_the_built_in_sphere_and_a_scaled_one_are_convex_the_torus_is_not():
    assert _obj_mesh(shape="sphere", segments=16).convex
    assert _obj_mesh(shape="sphere", segments=16, scale=(2.0, 0.5, 1.0), rotate=(10, 20, 30)).convex
    assert _obj_mesh(shape="sphere", segments=16, scale=(-1.0, 1.0, 1.0)).convex  # mirrored: still outward
    assert not _obj_mesh(shape="torus").convex
    assert not _obj_mesh(shape="plane").convex


@pytest.mark.parametrize("segments,subdivide", [(1, 0), (3, 0), (2, 2)])
def test_plane_corners_are_the_squares_corners_in_turn(segments, subdivide):
    from wgshade.geometry.shapes import plane_corners

    m = _obj_mesh(shape="plane", segments=segments, subdivide=subdivide)
    assert m.positions[plane_corners(segments)].tolist() == [[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]]


def test_covers_image_needs_every_pixel_centre_inside_and_nothing_clipped():
    from wgshade.geometry.camera import view_projection
    from wgshade.geometry.objects import covers_image

    square = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], float)
    vp = view_projection(Camera(), 64, 48)  # eye at z = 5, 45° vertical: half-height 2.07 at z = 0
    assert covers_image(3.0 * square, vp, 64, 48)
    assert covers_image(3.0 * square[::-1], vp, 64, 48)  # either winding
    assert not covers_image(2.5 * square, vp, 64, 48)  # half-width 2.76 at 64:48: the sides show
    assert not covers_image(3.0 * square + [0, 0, 4.95], vp, 64, 48)  # in front of the near plane
    assert not covers_image(3.0 * square - [0, 0, 200], vp, 64, 48)  # beyond the far plane
    edge_on = np.array([[-3, 0, -3], [3, 0, -3], [3, 0, 3], [-3, 0, 3]], float)
    assert not covers_image(edge_on, view_projection(Camera(eye=(0, 0, 5)), 64, 48), 64, 48)
    ortho = view_projection(Camera(projection="orthographic", height=2.0), 64, 64)
    assert covers_image(square, ortho, 64, 64)  # exactly the view: the pixel centres are half a pixel in
    assert not covers_image(square * [0.99, 1, 1], ortho, 64, 64)


def test_the_shapes_and_mesh_files_kept_are_bounded_in_bytes(tmp_path, monkeypatch):
    """The loaded mesh files and the object-space shapes are each kept within a byte bound,
    not a count alone: with room for less than one mesh besides the newest, only the newest
    stays (and is not parsed again), and objects made from the files are the same as before."""
    import wgshade.geometry.meshes as geometry
    from wgshade.geometry import objects
    from wgshade.scene.loading import load_scene

    scenes = []
    for i in range(3):
        trimesh.creation.icosphere(subdivisions=3, radius=1.0 + i).export(tmp_path / f"m{i}.ply")
        (tmp_path / f"s{i}.toml").write_text(f'[[object]]\nshape = "mesh"\npath = "m{i}.ply"\n')
        scenes.append(load_scene(tmp_path / f"s{i}.toml"))
    expected = [object_mesh(s.objects[0]) for s in scenes]
    one = geometry._mesh_bytes(geometry.load_mesh(str(tmp_path / "m2.ply")))
    monkeypatch.setattr(geometry, "_LOADED", limits.BoundedCache(8, one // 2, geometry._mesh_bytes))
    monkeypatch.setattr(objects, "_OBJECT_SPACE", limits.BoundedCache(8, one // 2, objects._OBJECT_SPACE._size))
    parses = []
    real = geometry._parse_mesh
    monkeypatch.setattr(geometry, "_parse_mesh", lambda path: parses.append(path) or real(path))
    for s, mesh in zip(scenes, expected, strict=True):
        again = object_mesh(s.objects[0])
        assert np.array_equal(again.positions, mesh.positions) and np.array_equal(again.faces, mesh.faces)
    assert len(parses) == 3 and len(geometry._LOADED) == 1 and len(objects._OBJECT_SPACE) == 1
    object_mesh(scenes[2].objects[0])  # the newest is kept
    assert len(parses) == 3


def test_a_moved_object_keeps_its_shape_in_object_space(monkeypatch):
    """Only the transform differs between the frames of a moving object: its object-space
    triangles are made once and shared read-only; the world-space ones are new each time,
    and the same as made from scratch."""
    from wgshade.geometry import objects

    def torus(t):
        return _validated(shape="torus", segments=(9, 7), translate=(t, 0.0, 0.0), rotate=(0.0, 10.0 * t, 0.0))

    made = []
    real = objects._base_shape
    monkeypatch.setattr(objects, "_base_shape", lambda obj: made.append(obj.shape) or real(obj))
    monkeypatch.setattr(objects, "_OBJECT_SPACE", objects.BoundedCache(8, 1 << 29, lambda hit: 0))
    meshes = [object_mesh(torus(t)) for t in (0.0, 0.5, 1.0)]
    assert made == ["torus"]
    vertices, normals, faces, _ = objects._object_space(torus(0.0))
    assert not (vertices.flags.writeable or normals.flags.writeable or faces.flags.writeable)
    monkeypatch.setattr(objects, "_OBJECT_SPACE", objects.BoundedCache(8, 1 << 29, lambda hit: 0))  # from scratch
    fresh = object_mesh(torus(1.0))
    assert np.array_equal(fresh.positions, meshes[2].positions) and np.array_equal(fresh.normals, meshes[2].normals)
    assert not np.array_equal(meshes[0].positions, meshes[2].positions)
