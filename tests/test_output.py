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


# --- faults of the disk and the folder: one line, exit 2, nothing partial -----------------------

class _FullDisk:
    """``open`` for the writer whose files take ``room`` bytes in all, then fail as a full disk."""

    def __init__(self, room: int):
        self.room, self.real = room, open

    def __call__(self, path, mode="r", **kwargs):
        f = self.real(path, mode, **kwargs)
        outer = self

        class Full:
            def write(self, data):
                n = memoryview(data).nbytes if not isinstance(data, str) else len(data)
                if n > outer.room:
                    import errno

                    raise OSError(errno.ENOSPC, "No space left on device")
                outer.room -= n
                return f.write(data)

            def __getattr__(self, name):
                return getattr(f, name)

            def __enter__(self):
                return self

            def __exit__(self, *exc):
                f.close()

        return Full()


def _leftovers(folder) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.startswith(".wgshade-"))


@pytest.mark.parametrize("output", ["out.npy", "out.png"])
def test_a_full_disk_is_one_line_and_exit_2_and_the_old_file_stays(tmp_path, monkeypatch, output):
    import wgshade.writer

    scene = tmp_path / "s.toml"
    scene.write_text(SCENE)
    out = tmp_path / output
    out.write_bytes(b"the user's previous render")
    monkeypatch.setattr(wgshade.writer, "open", _FullDisk(100), raising=False)
    r = run_cli("render", scene, "-o", out)
    assert r.returncode == 2 and r.stdout == ""
    assert r.stderr == f"wgshade: {out}: cannot write: No space left on device\n"
    assert out.read_bytes() == b"the user's previous render" and _leftovers(tmp_path) == []


@pytest.mark.parametrize("output", ["f.png", "f.npy"])
def test_a_frame_sequence_on_a_full_disk_says_how_many_frames_it_wrote(tmp_path, monkeypatch, output):
    """Numbered PNGs: the frames before the fault are there, whole; one .npy: nothing is."""
    import wgshade.writer

    scene = tmp_path / "s.toml"
    scene.write_text(SCENE + "\n[animation]\nframes = 5\n[[animation.path]]\nkey = \"camera.eye\"\norbit = 90\n")
    frame = run_cli("render", scene, "-o", tmp_path / "one.png")
    assert frame.returncode == 0
    room = 2 * (tmp_path / "one.png").stat().st_size + 10 if output.endswith(".png") else 100
    monkeypatch.setattr(wgshade.writer, "open", _FullDisk(room), raising=False)
    r = run_cli("render", scene, "--frames", "-o", tmp_path / output)
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    if output.endswith(".png"):
        assert r.stderr == f"wgshade: {tmp_path / 'f_0002.png'}: cannot write: No space left on device " \
                           "(2 of 5 frames written)\n"
        assert sorted(p.name for p in tmp_path.glob("f_*.png")) == ["f_0000.png", "f_0001.png"]
    else:
        assert r.stderr == f"wgshade: {tmp_path / 'f.npy'}: cannot write: No space left on device " \
                           "(0 of 5 frames written)\n"
        assert not (tmp_path / "f.npy").exists()
    assert _leftovers(tmp_path) == []


def test_a_folder_that_cannot_hold_files_is_one_line_and_exit_2(tmp_path):
    """/proc is a folder that the process may write to by its permissions and that takes no
    new file: the fault shows when the file is made."""
    scene = tmp_path / "s.toml"
    scene.write_text(SCENE)
    for args in (("render", scene, "-o", "/proc/x.png"), ("reference", scene, "-o", "/proc/x.npy")):
        r = run_cli(*args)
        assert r.returncode == 2 and r.stderr.count("\n") == 1 and "Traceback" not in r.stderr, r.stderr
        assert r.stderr.startswith(f"wgshade: /proc/x.{args[-1][-3:]}: cannot write: "), r.stderr


def test_a_real_full_disk_when_a_small_tmpfs_can_be_mounted(tmp_path):
    """The same fault from the kernel, where this machine lets the suite mount a 16 KiB tmpfs (the image is 30 KB)."""
    import shutil
    import subprocess

    folder = tmp_path / "small"
    folder.mkdir()
    if shutil.which("mount") is None or subprocess.run(["mount", "-t", "tmpfs", "-o", "size=16k", "tmpfs", str(folder)],
                                                       capture_output=True).returncode != 0:
        pytest.skip("mounting a tmpfs needs root and a kernel that allows it")
    try:
        scene = tmp_path / "s.toml"
        scene.write_text(SCENE)
        for name in ("x.npy", "x.png"):
            (folder / name).write_bytes(b"old")
        r = run_cli("render", scene, "-o", folder / "x.npy")
        assert r.returncode == 2 and r.stderr == f"wgshade: {folder / 'x.npy'}: cannot write: No space left on device\n"
        assert (folder / "x.npy").read_bytes() == b"old" and _leftovers(folder) == []
    finally:
        subprocess.run(["umount", str(folder)], check=False)
