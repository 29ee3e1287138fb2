"""Cameras from intrinsics and view matrices: points land where K says, in either convention,
and a camera so made renders within the reference's budget."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import L, M, O, assert_matches_reference, scene

import wgshade

SIZE = (320, 240)


def _ball(camera, centre, radius=0.12, size=SIZE) -> wgshade.ValidScene:
    return wgshade.validate_scene(wgshade.Scene(
        render=wgshade.RenderSettings(width=size[0], height=size[1]), camera=camera,
        objects=[wgshade.Object(shape="sphere", segments=48, scale=radius, translate=tuple(centre), shading="flat",
                                material=M(ambient=(1, 1, 1), diffuse=(0, 0, 0)))],
        lighting=wgshade.Lighting(global_ambient=(1, 1, 1)), lights=[L(position=(0, 0, 0), diffuse=(0, 0, 0))]))


def _centroid(image) -> tuple[float, float]:
    rows, cols = np.nonzero(image[..., 3] > 0)
    return float(cols.mean()), float(rows.mean())


OPENCV_VIEW = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, -1.0, 0.0, 0.0], [0.0, 0.0, -1.0, 4.0], [0, 0, 0, 1.0]])


@pytest.mark.parametrize("principal", [(159.5, 119.5), (100.25, 140.0), (210.0, 60.5)])
@pytest.mark.parametrize("point", [(0.0, 0.0, 0.0), (0.35, -0.2, 0.3), (-0.5, 0.4, -0.6)])
def test_a_point_lands_where_k_says_within_a_tenth_of_a_pixel(renderer, principal, point):
    """OpenCV's convention: the camera 4 in front of the origin looking at it (y down, z
    forward in its frame); a small ball's coverage centroid against K·(x/z, y/z, 1)."""
    fx, fy = 300.0, 280.0
    K = np.array([[fx, 0.0, principal[0]], [0.0, fy, principal[1]], [0.0, 0.0, 1.0]])
    image = renderer.render(_ball(wgshade.Camera.from_intrinsics(K, *SIZE, view=OPENCV_VIEW), point))
    x, y, z, _ = OPENCV_VIEW @ np.array([*point, 1.0])
    u, v = fx * x / z + principal[0], fy * y / z + principal[1]
    cu, cv = _centroid(image)
    assert abs(cu - u) <= 0.1 and abs(cv - v) <= 0.1, ((cu, cv), (u, v))


def test_the_opengl_convention_counts_from_the_corner_and_looks_down_minus_z(renderer):
    """The same camera as OpenGL (pyrender) states it: view flipped into its frame, cx, cy half
    a pixel more: the same pixels."""
    K = np.array([[300.0, 0.0, 100.25], [0.0, 280.0, 140.0], [0.0, 0.0, 1.0]])
    flip = np.diag([1.0, -1.0, -1.0, 1.0])
    gl_k = K + np.array([[0, 0, 0.5], [0, 0, 0.5], [0, 0, 0]])
    cv = renderer.render(_ball(wgshade.Camera.from_intrinsics(K, *SIZE, view=OPENCV_VIEW), (0.3, 0.2, 0.1)))
    gl = renderer.render(_ball(wgshade.Camera.from_intrinsics(gl_k, *SIZE, view=flip @ OPENCV_VIEW,
                                                              convention="opengl"), (0.3, 0.2, 0.1)))
    assert np.abs(np.array(_centroid(cv)) - _centroid(gl)).max() < 1e-3


def test_intrinsics_equal_to_a_field_of_view_give_that_cameras_projection():
    from wgshade.geometry.camera import view_projection

    w, h = 200, 100
    plain = wgshade.validate_scene(scene([O()], [L(position=(1, 1, 3))])).camera
    import dataclasses

    t = 1.0 / np.tan(np.radians(plain.fov_y) / 2.0)
    intr = wgshade.validate_scene(wgshade.Scene(camera=dataclasses.replace(
        wgshade.Camera(), fx=t * h / 2, fy=t * h / 2, cx=(w - 1) / 2, cy=(h - 1) / 2))).camera
    np.testing.assert_allclose(view_projection(intr, w, h), view_projection(plain, w, h), rtol=1e-12, atol=1e-12)


def test_a_view_matrix_places_the_camera_as_eye_target_and_up_would(renderer):
    eye, target = np.array([1.0, 2.0, 4.0]), np.array([0.0, 0.0, 0.0])
    by_eye = wgshade.validate_scene(scene([O(material=M(specular=(1, 1, 1), shininess=20))], [L(position=(2, 2, 3))],
                                          camera=wgshade.Camera(eye=tuple(eye), target=tuple(target)), size=64))
    from wgshade.geometry.camera import view_matrix

    view = view_matrix(by_eye.camera)  # OpenGL's frame
    by_view = wgshade.validate_scene(scene(by_eye.objects, by_eye.lights, size=64,
                                           camera=wgshade.Camera(view=view.tolist(), convention="opengl")))
    np.testing.assert_allclose(by_view.camera.eye, eye, atol=1e-12)
    np.testing.assert_allclose(view_matrix(by_view.camera), view, atol=1e-12)
    assert np.abs(renderer.render(by_view) - renderer.render(by_eye)).max() < 1e-4


def test_an_intrinsic_camera_renders_within_the_reference_budget(renderer):
    K = np.array([[120.0, 0.0, 40.0], [0.0, 110.0, 52.5], [0.0, 0.0, 1.0]])
    cam = wgshade.Camera.from_intrinsics(K, 96, 80, view=OPENCV_VIEW)
    s = wgshade.validate_scene(wgshade.Scene(render=wgshade.RenderSettings(width=96, height=80), camera=cam,
                                             objects=[O(shape="torus", rotate=(60, 0, 0),
                                                        material=M(specular=(1, 1, 1), shininess=16))],
                                             lights=[L(position=(1.0, 2.0, 3.0))]))
    assert_matches_reference(renderer, s)
    assert (renderer.render(s)[..., 3] > 0).sum() > 500
    ref = wgshade.reference(s, mode="analytic")  # the exact surface is seen through the same K
    assert ref.shape == (80, 96, 4)


@pytest.mark.parametrize("camera, fault", [
    (wgshade.Camera(fx=100.0, fy=100.0, cx=10.0, cy=10.0, fov_y=30.0),
     "camera.fov_y: and fx are both given: the intrinsics set the field of view (give one of fov_y, fx)"),
    (wgshade.Camera(fx=100.0, fy=100.0, cx=10.0), "camera.cy: fx, fy, cx and cy go together: cy not given"),
    (wgshade.Camera(fx=-1.0, fy=100.0, cx=10.0, cy=10.0), "camera.fx: "),
    (wgshade.Camera(fx=100.0, fy=100.0, cx=10.0, cy=10.0, projection="orthographic"),
     "camera.projection: fx, fy, cx and cy are a perspective camera's"),
    (wgshade.Camera(view=np.eye(4).tolist(), eye=(1.0, 2.0, 3.0)),
     "camera.view: and eye are both given: view places the camera (give one of view, eye)"),
    (wgshade.Camera(view=(np.eye(4) * 2).tolist()), "camera.view: its last row must be [0, 0, 0, 1]"),
    (wgshade.Camera(view=np.diag([2.0, 1.0, 1.0, 1.0]).tolist()), "camera.view: is not a rigid transform"),
    (wgshade.Camera(view=np.diag([-1.0, 1.0, 1.0, 1.0]).tolist()), "camera.view: is not a rigid transform"),
    (wgshade.Camera(view=[[1, 0], [0, 1]]), "camera.view: expected a 4 × 4 matrix of finite numbers, got shape (2, 2)"),
    (wgshade.Camera(convention="vulkan"), "camera.convention: "),
])
def test_contradictory_or_bad_camera_keys_are_one_line(camera, fault):
    with pytest.raises(wgshade.SceneError) as e:
        wgshade.validate_scene(wgshade.Scene(camera=camera))
    assert str(e.value).startswith(f"<scene>: {fault}"), str(e.value)


def test_a_scene_file_naming_fov_y_and_fx_fails_naming_both(tmp_path):
    from wgshade.scene.loading import loads_scene

    with pytest.raises(wgshade.SceneError, match=r"camera\.fov_y: and fx are both given"):
        loads_scene("[camera]\nfov_y = 45\nfx = 100\nfy = 100\ncx = 10\ncy = 10\n", path=tmp_path / "s.toml")
    s = loads_scene("[camera]\nfx = 100\nfy = 100\ncx = 10\ncy = 10\nview = [[1, 0, 0, 0], [0, -1, 0, 0], "
                    "[0, 0, -1, 4], [0, 0, 0, 1]]\n", path=tmp_path / "s.toml")
    assert s.camera.fx == 100.0 and s.camera.eye == (0.0, 0.0, 4.0)


def test_k_that_is_not_an_intrinsic_matrix_is_refused():
    with pytest.raises(wgshade.SceneError, match="K must be"):
        wgshade.Camera.from_intrinsics(np.eye(3) * 2, 64, 64)
    with pytest.raises(wgshade.SceneError, match="outside the 64 × 64 image"):
        wgshade.Camera.from_intrinsics([[100, 0, 90], [0, 100, 30], [0, 0, 1]], 64, 64)
