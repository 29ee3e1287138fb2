"""Where lavapipe runs: the 128-bit llvmpipe path, the environment wgshade settles before
Vulkan loads, and a crashing render process that leaves the user's files as they were."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import wgshade
from wgshade.gpu.device import cpu_flags, ensure_environment

# Both aborted every time at LP_NATIVE_VECTOR_WIDTH=128 on an AVX-512 host without the guard
# (Gouraud plane of 18 triangles; Phong sphere); 24-segment spheres alone happened not to.
MESHES = """
[render]
width = 64
height = 64
[[light]]
type = "point"
position = [2, 2, 3]
[[object]]
shape = "plane"
segments = 3
shading = "gouraud"
[[object]]
shape = "sphere"
segments = 12
shading = "phong"
scale = 0.5
translate = [0, 0, 0.5]
[object.material]
specular = [1, 1, 1]
shininess = 20
"""


def _python(code: str, env_extra: dict, *, drop=(), cwd=None) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k not in drop}
    env.update(env_extra)
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True,
                          env=env, cwd=cwd, timeout=120)


def test_meshes_render_and_check_on_the_128_bit_path(renderer, tmp_path):
    """Gouraud and Phong meshes aborted the process here (heap corruption in llvmpipe at
    LP_NATIVE_VECTOR_WIDTH=128 with AVX code); now they render and match the reference."""
    path = tmp_path / "m.toml"
    path.write_text(MESHES)
    r = _python(f"""
        import wgshade
        renderer = wgshade.Renderer()
        print(renderer.adapter_description)
        print(wgshade.check(wgshade.load_scene({str(path)!r}), renderer).summary())
        """, {"LP_NATIVE_VECTOR_WIDTH": "128"})
    assert r.returncode == 0 and r.stderr == "", r.stderr[-2000:]  # wgpu's f16 warning is benign here
    assert "128 bits" in r.stdout, r.stdout
    assert "over budget 0" in r.stdout and "coverage mismatches 0" in r.stdout, r.stdout


def test_the_128_bit_guard_leaves_out_avx_code_only_where_it_is_needed(monkeypatch):
    monkeypatch.setenv("XDG_RUNTIME_DIR", "/")
    monkeypatch.setenv("GALLIUM_OVERRIDE_CPU_CAPS", "")  # records the value to restore: ensure_environment sets it
    monkeypatch.setenv("LP_NATIVE_VECTOR_WIDTH", "128")
    for flags in ({"avx", "avx2", "avx512f"}, {"avx", "avx2"}, {"avx"}):
        monkeypatch.setattr("wgshade.gpu.device.cpu_flags", lambda flags=flags: frozenset(flags))
        monkeypatch.delenv("GALLIUM_OVERRIDE_CPU_CAPS", raising=False)
        assert ensure_environment() == {"GALLIUM_OVERRIDE_CPU_CAPS": "sse4.1"}, flags
        assert os.environ["GALLIUM_OVERRIDE_CPU_CAPS"] == "sse4.1"
    monkeypatch.setenv("GALLIUM_OVERRIDE_CPU_CAPS", "avx")  # the user's own choice stays
    assert ensure_environment() == {} and os.environ["GALLIUM_OVERRIDE_CPU_CAPS"] == "avx"
    monkeypatch.delenv("GALLIUM_OVERRIDE_CPU_CAPS")
    monkeypatch.setenv("LP_NATIVE_VECTOR_WIDTH", "256")
    assert ensure_environment() == {}
    monkeypatch.setenv("LP_NATIVE_VECTOR_WIDTH", "128")
    monkeypatch.setattr("wgshade.gpu.device.cpu_flags", lambda: frozenset({"sse4_1", "sse4_2"}))  # its own path already
    assert ensure_environment() == {}


def test_cpu_flags_are_read_from_the_system():
    flags = cpu_flags()
    assert isinstance(flags, frozenset)
    if sys.platform == "linux" and os.path.exists("/proc/cpuinfo") and os.uname().machine == "x86_64":
        assert "sse2" in flags


def test_no_mesa_noise_without_xdg_runtime_dir(renderer, tmp_path):
    """Outside tools/dev.sh nothing sets XDG_RUNTIME_DIR: Mesa printed an error line per
    Vulkan instance. wgshade sets a private folder first, so stderr stays empty."""
    r = subprocess.run([sys.executable, "-m", "wgshade", "render", "-o", str(tmp_path / "demo.png")],
                       capture_output=True, text=True, env={k: v for k, v in os.environ.items()
                                                            if k != "XDG_RUNTIME_DIR"}, timeout=120)
    assert r.returncode == 0 and r.stderr == "", r.stderr
    assert (tmp_path / "demo.png").exists()


def test_a_runtime_dir_that_is_not_a_folder_is_replaced(monkeypatch, tmp_path):
    monkeypatch.setenv("XDG_RUNTIME_DIR", str(tmp_path / "missing"))
    monkeypatch.setattr("tempfile.tempdir", str(tmp_path))
    changed = ensure_environment()
    folder = changed["XDG_RUNTIME_DIR"]
    assert os.path.isdir(folder) and os.stat(folder).st_mode & 0o777 == 0o700
    assert os.environ["XDG_RUNTIME_DIR"] == folder
    assert ensure_environment().get("XDG_RUNTIME_DIR") is None  # a folder that exists is kept


@pytest.mark.parametrize("output", ["out.png", "out.npy"])
def test_a_render_process_that_aborts_leaves_the_old_output(renderer, tmp_path, output):
    """A crash in the driver kills the process outright (SIGABRT, as the heap corruption did):
    the output the user had is untouched and no temporary file is left behind."""
    out = tmp_path / output
    out.write_bytes(b"the user's previous render")
    r = _python(f"""
        import os, sys
        import wgshade.gpu.frames
        wgshade.gpu.frames.FrameDrawer.submit = lambda self, *a, **k: os.abort()
        from wgshade.cli import main
        sys.exit(main(["render", "-o", {str(out)!r}]))
        """, {})
    assert r.returncode == -6, (r.returncode, r.stderr[-500:])
    assert out.read_bytes() == b"the user's previous render"
    assert sorted(p.name for p in tmp_path.iterdir()) == [output]


def test_small_spheres_have_triangles(renderer):
    """segments 3-5 gave trimesh's UV sphere no triangles (and the GPU path a traceback)."""
    from wgshade.geometry.shapes import sphere

    for segments in range(3, 9):
        v, n, f = sphere(segments)
        assert len(f) >= 2 * segments, segments
        assert np.allclose(np.linalg.norm(v, axis=1), 1.0)
    s = wgshade.Scene(render=wgshade.RenderSettings(width=24, height=24),
                      lights=[wgshade.Light(type="point", position=(2.0, 2.0, 3.0))],
                      objects=[wgshade.Object(shape="sphere", segments=4, shading="phong")])
    assert renderer.render(s)[..., 3].any()
