"""Frame sequences: the [animation] table, its frames, rendering them, and writing them."""

from __future__ import annotations

import math
import os

import imageio.v3 as iio
import numpy as np
import pytest
from helpers import ANIMATED, assert_matches_reference, run_cli

import wgshade
from wgshade.errors import SceneError
from wgshade.scene.animation import frame_scenes
from wgshade.scene.loading import loads_scene

SCENE = ANIMATED


def _load(text=SCENE, path="/x/anim.toml"):
    return loads_scene(text.encode(), path=path)


def test_paths_move_their_keys():
    frames = frame_scenes(_load())
    assert len(frames) == 6
    assert frames[0].lights[0].position == (2.0, 2.0, 3.0) and frames[-1].lights[0].position == (-2.0, 2.0, 3.0)
    assert frames[3].lights[0].position == pytest.approx((-0.4, 2.0, 3.0))
    for i, f in enumerate(frames):  # about +y through the origin, i/6 of a turn
        a = math.radians(60.0 * i)
        assert f.camera.eye == pytest.approx((4 * math.sin(a), 1.0, 4 * math.cos(a)), abs=1e-12)
        assert f.animation is None and f.camera.target == (0.0, 0.0, 0.0)
    assert len(frame_scenes(_load(), 3)) == 3


def test_object_transforms_and_a_single_frame():
    s = _load(SCENE.replace('key = "light[0].position"', 'key = "object[0].scale"')
              .replace("from = [2, 2, 3]", "from = [1, 1, 1]").replace("to = [-2, 2, 3]", "to = [2, 1, 1]"))
    frames = frame_scenes(s, 1)
    assert frames[0].objects[0].scale == (1.0, 1.0, 1.0) and frames[0].camera.eye == pytest.approx((0.0, 1.0, 4.0))


@pytest.mark.parametrize("old, new, key, fault", [
    ('key = "camera.eye"', 'key = "camera.fov_y"', "animation.path[0].key", "camera paths move eye"),
    ('key = "camera.eye"', 'key = "lamp.eye"', "animation.path[0].key", "got 'lamp.eye'"),
    ('key = "light[0].position"', 'key = "light[3].position"', "animation.path[1].key", "has 1 light"),
    ('key = "light[0].position"', 'key = "light[0].cutoff"', "animation.path[1].key", "light paths move"),
    ("orbit = 360", "orbit = 360\nfrom = [1, 2, 3]", "animation.path[0]", "either from and to, or orbit"),
    ("to = [-2, 2, 3]", "", "animation.path[1].to", "needs both"),
    ("frames = 6", "frames = 0", "animation.frames", "must be"),
    ("fps = 12", "fps = -1", "animation.fps", "must be"),
    ("fps = 12", "speed = 2", "animation.speed", "unknown key"),
    ("orbit = 360", "orbit = 360\naxis = [0, 0, 0]", "animation.path[0].axis", "zero vector"),
    ("from = [2, 2, 3]", "from = [2, 2]", "animation.path[1].from", "3 numbers"),
])
def test_bad_animations_name_the_key(old, new, key, fault):
    with pytest.raises(SceneError) as e:
        _load(SCENE.replace(old, new))
    assert e.value.key == key and fault in e.value.fault and e.value.file == "/x/anim.toml"


def test_a_frame_that_is_not_a_valid_scene_is_named():
    text = SCENE.replace('key = "light[0].position"', 'key = "camera.eye"\n') \
        .replace("from = [2, 2, 3]", "from = [0, 0, 4]").replace("to = [-2, 2, 3]", "to = [0, 0, 0]")
    text = text.replace('key = "camera.eye"\norbit = 360', 'key = "light[0].diffuse"\nfrom = [1, 1, 1]\nto = [0, 0, 0]')
    with pytest.raises(SceneError) as e:
        frame_scenes(_load(text))
    assert e.value.key == "animation" and e.value.fault.startswith("frame 5: camera.target: ")
    with pytest.raises(SceneError) as e:  # a point light has no direction to move
        frame_scenes(_load(SCENE.replace('key = "light[0].position"', 'key = "light[0].direction"')))
    assert e.value.key == "animation" and e.value.file == "/x/anim.toml"
    assert e.value.fault == "frame 0: light[0].direction: the light has no direction to move"
    with pytest.raises(SceneError, match="no \\[animation\\]"):
        frame_scenes(_load(SCENE[: SCENE.index("[animation]")]))
    with pytest.raises(SceneError, match="--frames"):
        frame_scenes(_load(), 0)


def test_frames_reuse_the_first_frames_pipelines_and_match_the_reference(renderer):
    s = _load()
    images = renderer.render_frames(s)
    first = next(images)
    before = dict(renderer.stats)
    rest = list(images)
    assert len(rest) == 5 and renderer.stats["pipelines"] == before["pipelines"]
    assert renderer.stats["shader_modules"] == before["shader_modules"]
    frames = frame_scenes(s)
    for f, image in zip(frames, [first, *rest], strict=False):
        assert np.array_equal(image, renderer.render(f))
    assert not np.array_equal(first, rest[2])
    assert_matches_reference(renderer, frames[2])


MOVING = SCENE.replace("segments = 16", "segments = 16\nshading = \"phong\"") + """[[animation.path]]
key = "object[0].translate"
from = [0, 0, 0]
to = [0.3, -0.2, 0.1]
"""


def test_pipelined_frames_are_bit_identical_to_single_renders(renderer, monkeypatch):
    """render_frames draws frame k+1 while frame k is read back (two readback buffers): with
    the camera, a light and the object moving (new uniforms, vertices and interpolation set-up
    every frame), each frame equals a render of it alone; the tiled path (one frame at a
    time) too, and a caller that stops early leaves the renderer usable."""
    s = _load(MOVING)
    frames = frame_scenes(s)
    alone = []
    for f in frames:
        renderer._last_frame = None  # nothing carried over from the frame before
        alone.append(renderer.render(f))
    assert all(not np.array_equal(alone[0], a) for a in alone[1:])
    before = renderer.stats["frames"]
    assert all(np.array_equal(a, b) for a, b in zip(alone, renderer.render_frames(s), strict=True))
    assert renderer.stats["frames"] - before == len(frames)
    images = renderer.render_frames(s)
    next(images)
    images.close()  # a caller that stops after the first: nothing left mapped
    assert np.array_equal(renderer.render(frames[3]), alone[3])
    monkeypatch.setattr(renderer, "tile", 16)  # 40 × 32 in 16² tiles
    assert all(np.array_equal(a, b) for a, b in zip(alone, renderer.render_frames(s), strict=True))


def test_command_line_writes_npy_gif_and_numbered_pngs(shared_device, tmp_path):
    path = tmp_path / "anim.toml"
    path.write_text(SCENE)
    expected = list(shared_device.render_frames(wgshade.load_scene(path)))
    r = run_cli("render", str(path), "--frames", "-o", str(tmp_path / "a.npy"))
    assert r.returncode == 0 and "6 frames" in r.stdout and "0 after the first frame" in r.stdout
    assert np.array_equal(np.load(tmp_path / "a.npy"), np.stack(expected))
    assert run_cli("render", str(path), "--frames", "-o", str(tmp_path / "a.gif")).returncode == 0
    gif = iio.imread(tmp_path / "a.gif", index=None)
    assert gif.shape[0] == 6 and gif.shape[1:3] == (32, 40)
    assert run_cli("render", str(path), "--frames", "3", "-o", str(tmp_path / "f.png")).returncode == 0
    assert sorted(p.name for p in tmp_path.glob("f_*.png")) == ["f_0000.png", "f_0001.png", "f_0002.png"]
    from wgshade.output import srgb_encode
    assert np.array_equal(iio.imread(tmp_path / "f_0001.png"),
                          srgb_encode(shared_device.render(frame_scenes(wgshade.load_scene(path), 3)[1])[..., :3]))
    assert not list(tmp_path.glob(".wgshade-*"))


@pytest.mark.parametrize("case, fault", [
    ("jpg", "a frame sequence goes to"),
    ("no animation", "no [animation]"),
    ("bad frame", "frame 5: camera.target"),
    ("mp4 without ffmpeg", "pip install 'wgshade[video]'"),
])
def test_command_line_faults_exit_2_and_write_nothing(shared_device, tmp_path, monkeypatch, case, fault):
    import sys

    text, out = SCENE, tmp_path / "a.gif"
    if case == "jpg":
        out = tmp_path / "a.jpg"
    elif case == "no animation":
        text = SCENE[: SCENE.index("[animation]")]
    elif case == "bad frame":
        text = SCENE.replace('key = "camera.eye"\norbit = 360', 'key = "camera.eye"\nfrom = [0, 0, 4]\nto = [0, 0, 0]')
        out = tmp_path / "f.png"
    else:
        monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)  # as if not installed
        out = tmp_path / "a.mp4"
    (tmp_path / "anim.toml").write_text(text)
    r = run_cli("render", tmp_path / "anim.toml", "--frames", "-o", out)
    assert r.returncode == 2 and fault in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["anim.toml"]


def test_mp4_when_imageio_ffmpeg_is_installed(shared_device, tmp_path):
    pytest.importorskip("imageio_ffmpeg", reason="the optional [video] extra")
    (tmp_path / "anim.toml").write_text(SCENE)
    assert run_cli("render", str(tmp_path / "anim.toml"), "--frames", "-o", str(tmp_path / "a.mp4")).returncode == 0
    assert iio.imread(tmp_path / "a.mp4", plugin="FFMPEG", index=None).shape[:1] == (6,)
    assert os.stat(tmp_path / "a.mp4").st_mode & 0o777 != 0o600
