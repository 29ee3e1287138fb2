"""Outputs the graphics world reads: OpenEXR with provenance, 16-bit PNG, their sequences,
and the errors when they cannot be written."""

from __future__ import annotations

import sys

import numpy as np
import png
import pytest
from helpers import run_cli
from test_cli import SCENE

from wgshade.output import srgb_encode


@pytest.fixture(autouse=True)
def _in_process(shared_device):
    """On the session's device."""


def _exr(path):
    import OpenEXR

    with OpenEXR.File(str(path)) as f:
        return f.channels()["RGBA"].pixels.copy(), dict(f.header())


def test_an_exr_holds_exactly_the_npy_floats_and_its_provenance(tmp_path):
    scene = tmp_path / "s.toml"
    scene.write_text(SCENE)
    assert run_cli("render", scene, "-o", tmp_path / "a.npy").returncode == 0
    assert run_cli("render", scene, "-o", tmp_path / "a.exr").returncode == 0
    pixels, header = _exr(tmp_path / "a.exr")
    floats = np.load(tmp_path / "a.npy")
    assert pixels.dtype == np.float32 and pixels.tobytes() == floats.tobytes()
    import hashlib

    assert header["wgshade:scene_sha256"] == hashlib.sha256(scene.read_bytes()).hexdigest()
    assert header["wgshade:version"].startswith("wgshade ") and "wgpu-py" in header["wgshade:version"]
    assert header["wgshade:adapter"] and header["wgshade:driver"]
    assert header["wgshade:specialization"].startswith("phong ") and "shininess 20" in header["wgshade:specialization"]
    assert np.allclose(header["chromaticities"], (0.64, 0.33, 0.30, 0.60, 0.15, 0.06, 0.3127, 0.3290))
    assert str(header["compression"]).endswith("ZIP_COMPRESSION")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.exr", "a.npy", "s.toml"]  # no temporary left


def test_the_reference_as_exr_is_its_float64_rounded_once(tmp_path):
    scene = tmp_path / "s.toml"
    scene.write_text(SCENE)
    assert run_cli("reference", scene, "-o", tmp_path / "r.npy").returncode == 0
    assert run_cli("reference", scene, "-o", tmp_path / "r.exr").returncode == 0
    pixels, header = _exr(tmp_path / "r.exr")
    assert np.array_equal(pixels, np.load(tmp_path / "r.npy").astype(np.float32))
    assert ".npy keeps float64" in header["wgshade:note"] and header["wgshade:mode"] == "raster"


def test_a_16_bit_png_holds_the_rounded_srgb_values(tmp_path):
    scene = tmp_path / "s.toml"
    scene.write_text(SCENE.replace("specular = [1, 1, 1]", "specular = [3, 3, 3]"))  # some values clamp
    assert run_cli("render", scene, "-o", tmp_path / "a.npy").returncode == 0
    assert run_cli("render", scene, "-o", tmp_path / "a.png", "--depth", "16").returncode == 0
    width, height, rows, info = png.Reader(filename=str(tmp_path / "a.png")).read()
    assert info["bitdepth"] == 16 and not info["greyscale"] and not info["alpha"]
    stored = np.array([list(r) for r in rows], np.uint16).reshape(height, width, 3)
    linear = np.load(tmp_path / "a.npy")[..., :3].astype(np.float64)
    c = np.clip(linear, 0.0, 1.0)
    want = np.round(np.where(c <= 0.0031308, 12.92 * c, 1.055 * c ** (1 / 2.4) - 0.055) * 65535)
    assert np.array_equal(stored, want.astype(np.uint16))
    assert (stored % 257 != 0).any()  # more than 8 bits' worth
    assert (stored == 65535).any()
    assert np.array_equal(srgb_encode(linear, bits=16), stored)


def test_an_exr_sequence(tmp_path):
    scene = tmp_path / "s.toml"
    scene.write_text(SCENE + '[animation]\nframes = 3\n[[animation.path]]\nkey = "camera.eye"\norbit = 90\n')
    r = run_cli("render", scene, "--frames", "-o", tmp_path / "f.exr")
    assert r.returncode == 0, r.stderr
    names = sorted(p.name for p in tmp_path.glob("f_*.exr"))
    assert names == ["f_0000.exr", "f_0001.exr", "f_0002.exr"]
    first, _ = _exr(tmp_path / "f_0000.exr")
    last, _ = _exr(tmp_path / "f_0002.exr")
    assert first.shape == (40, 48, 4) and not np.array_equal(first, last)


def test_without_openexr_an_exr_is_exit_2_naming_the_extra(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "OpenEXR", None)  # as if not installed
    scene = tmp_path / "s.toml"
    scene.write_text(SCENE)
    r = run_cli("render", scene, "-o", tmp_path / "a.exr")
    assert r.returncode == 2 and not (tmp_path / "a.exr").exists()
    assert r.stderr == f"wgshade: {tmp_path / 'a.exr'}: -o: EXR output needs the OpenEXR package: " \
                       "pip install 'wgshade[exr]'\n"


def test_depth_applies_to_png_only(tmp_path):
    r = run_cli("render", "-o", tmp_path / "a.npy", "--depth", "16")
    assert r.returncode == 2 and "--depth 16 is for PNG output" in r.stderr
    r = run_cli("render", "-o", tmp_path / "a.png", "--depth", "12")
    assert r.returncode == 2 and "--depth" in r.stderr


def test_an_npy_sequence_is_written_frame_by_frame_as_np_save_would(tmp_path, monkeypatch):
    """The frames go to the file as they come (none held), and the file is byte for byte what
    np.save writes of them stacked; a count that does not match leaves nothing behind."""
    from wgshade.output import write_sequence

    rng = np.random.default_rng(3)
    frames = [rng.normal(size=(5, 7, 4)).astype(np.float32) for _ in range(3)]
    out = tmp_path / "f.npy"
    monkeypatch.setattr(np, "stack", None)  # nothing stacks the frames
    write_sequence(str(out), iter(frames), 3, fps=12)
    monkeypatch.undo()
    with open(tmp_path / "saved.npy", "wb") as f:
        np.save(f, np.stack(frames))
    assert out.read_bytes() == (tmp_path / "saved.npy").read_bytes()
    wrong = [(2, frames), (4, frames), (3, [*frames[:2], frames[2][:4]])]  # too many, too few, another shape
    for count, given in wrong:
        with pytest.raises(ValueError, match="frame"):
            write_sequence(str(tmp_path / "c.npy"), iter(given), count, fps=12)
        assert sorted(p.name for p in tmp_path.iterdir()) == ["f.npy", "saved.npy"]


def test_a_gif_that_would_not_fit_in_memory_is_exit_2_before_rendering(tmp_path, monkeypatch):
    """A GIF or an MP4 holds its 8-bit frames until the last: too many for the memory is a
    fault of the scene's frame count, named before anything renders; an .npy streams and
    is not refused."""
    import importlib.util

    monkeypatch.setattr("wgshade.limits.available_memory", lambda: 10 ** 6)
    scene = tmp_path / "s.toml"
    scene.write_text(SCENE + '[animation]\nframes = 200\n[[animation.path]]\nkey = "camera.eye"\norbit = 90\n')
    for ext in ("gif", "mp4") if importlib.util.find_spec("imageio_ffmpeg") else ("gif",):  # mp4: the [video] extra
        r = run_cli("render", scene, "--frames", "-o", tmp_path / f"a.{ext}")
        assert r.returncode == 2 and not list(tmp_path.glob("a.*"))
        assert r.stderr == (f"wgshade: {scene}: animation.frames: 200 frames of 48 × 40 in one {ext.upper()}: "
                            "about 0.0023 GB, more than the 0.001 GB of memory available\n")
    r = run_cli("render", scene, "--frames", "3", "-o", tmp_path / "a.npy")
    assert r.returncode == 0, r.stderr
    assert np.load(tmp_path / "a.npy").shape == (3, 40, 48, 4)
