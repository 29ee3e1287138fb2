"""The command line: render, reference, check, the demo, --print-wgsl, shaders, python -m."""

from __future__ import annotations

import os
import subprocess
import sys

import imageio.v3 as iio
import numpy as np
import pytest
from helpers import run_cli

import wgshade

SCENE = """
[render]
width = 48
height = 40
[[light]]
type = "point"
position = [1, 2, 3]
[[object]]
shape = "sphere"
segments = 16
[object.material]
specular = [1, 1, 1]
shininess = 20
"""


@pytest.fixture(autouse=True)
def _in_process(shared_device):
    """The commands below run in-process on the session's device (a new interpreter and
    device cost ~2 s each); test_python_dash_m and test_console_script run the real entry points."""


run = run_cli


def test_python_dash_m(renderer, tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(SCENE)
    r = subprocess.run([sys.executable, "-m", "wgshade", "render", str(path), "-o", str(tmp_path / "a.npy")],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert np.array_equal(np.load(tmp_path / "a.npy"), renderer.render(wgshade.load_scene(path)))


def test_console_script():
    script = os.path.join(os.path.dirname(sys.executable), "wgshade")
    r = subprocess.run([script, "--help"], capture_output=True, text=True)
    assert r.returncode == 0 and "render" in r.stdout and "watch" in r.stdout


def test_render_npy_png_and_reference(renderer, tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(SCENE)
    assert run("render", str(path), "-o", str(tmp_path / "a.npy")).returncode == 0
    assert run("render", str(path), "-o", str(tmp_path / "a.png")).returncode == 0
    assert run("reference", str(path), "-o", str(tmp_path / "r.npy")).returncode == 0
    assert run("reference", str(path), "-o", str(tmp_path / "an.npy"), "--mode", "analytic").returncode == 0
    a = np.load(tmp_path / "a.npy")
    assert a.dtype == np.float32 and a.shape == (40, 48, 4)
    assert np.array_equal(a, renderer.render(wgshade.load_scene(path)))
    png = iio.imread(tmp_path / "a.png")
    assert png.dtype == np.uint8 and png.shape == (40, 48, 3)
    from wgshade.output import srgb_encode
    assert np.array_equal(png, srgb_encode(a[..., :3]))
    r = np.load(tmp_path / "r.npy")
    assert r.dtype == np.float64 and r.shape == (40, 48, 4)
    assert not list(tmp_path.glob(".wgshade-*"))  # no temporary files left behind
    umask = os.umask(0)
    os.umask(umask)
    assert (tmp_path / "a.png").stat().st_mode & 0o777 == 0o666 & ~umask  # not mkstemp's 0600


def test_srgb_encoding_points():
    from wgshade.output import srgb_encode
    assert srgb_encode(np.array([0.0, 1.0, 2.0, -1.0, 0.0031308, 0.5])).tolist() == [0, 255, 255, 0, 10, 188]


def test_check_passes_and_prints_figures(renderer, tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(SCENE)
    r = run("check", str(path))
    assert r.returncode == 0, r.stdout + r.stderr
    assert "adapter:" in r.stdout and "max abs" in r.stdout and "reference" in r.stdout and "PASS" in r.stdout


def test_demo_renders(tmp_path):
    assert run("render", "-o", str(tmp_path / "demo.png")).returncode == 0
    assert iio.imread(tmp_path / "demo.png").shape == (256, 768, 3)


def test_print_wgsl(renderer, tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(SCENE)
    r = run("render", str(path), "--print-wgsl")
    assert r.returncode == 0
    assert "@fragment" in r.stdout and "fn point_light" in r.stdout and "spot_factor" not in r.stdout


def test_png_matches_reference_through_quantization(renderer, tmp_path):
    from wgshade.reference.budget import raster_budget
    from wgshade.reference.raster import raster_reference
    from wgshade.verify.compare import png_outside_budget

    path = tmp_path / "s.toml"
    path.write_text(SCENE)
    assert run("render", str(path), "-o", str(tmp_path / "a.png")).returncode == 0
    png = iio.imread(tmp_path / "a.png")
    s = wgshade.load_scene(path)
    res = raster_reference(s)
    budget = raster_budget(s, res.meshes, res.fragments)
    assert png_outside_budget(png, res.image, budget, res.fragments.dont_care) == 0
    # and it is not vacuous: one LSB off is caught
    assert png_outside_budget(np.clip(png.astype(int) + 1, 0, 255).astype(np.uint8), res.image, budget,
                              res.fragments.dont_care) > 0


def test_image_larger_than_memory_from_the_command_line(renderer, tmp_path, monkeypatch):
    monkeypatch.setattr("wgshade.limits.available_memory", lambda: 10 ** 9)
    path = tmp_path / "big.toml"
    path.write_text(SCENE.replace("width = 48", "width = 65536").replace("height = 40", "height = 65536"))
    out = tmp_path / "o.png"
    r = run("render", str(path), "-o", str(out))
    assert r.returncode == 2 and not out.exists()
    assert r.stderr == (f"wgshade: {path}: render.width: 65536 × 65536 needs its float32 image: about 68.7 GB, "
                        "more than the 1 GB of memory available\n")


def test_a_wgpu_error_that_escapes_is_one_line_and_exit_3(renderer, tmp_path, monkeypatch):
    """Faults of the input are exit 2; a wgpu error that nothing turned into one (a driver out
    of memory, say) is exit 3, one line, no traceback, nothing written."""
    import wgpu

    def fail(self, *args, **kwargs):
        raise wgpu.GPUOutOfMemoryError("Not enough memory left.\nCaused by:\n  Allocation failed")

    monkeypatch.setattr(type(renderer.frames), "submit", fail)  # every frame, float or 8-bit, is submitted there
    path = tmp_path / "s.toml"
    path.write_text(SCENE)
    out = tmp_path / "o.png"
    r = run("render", str(path), "-o", str(out))
    assert r.returncode == 3 and not out.exists()
    assert r.stderr == ("wgshade: wgpu error (GPUOutOfMemoryError): Allocation failed "
                        "(Not enough memory left.)\n")


def test_shapes_example_renders_and_checks(renderer, tmp_path):
    """docs/shapes.toml (torus, parametric, implicit) from the command line."""
    example = os.path.join(os.path.dirname(__file__), "..", "docs", "shapes.toml")
    r = run("check", example)
    assert r.returncode == 0 and "PASS" in r.stdout, r.stdout + r.stderr
    assert run("render", example, "-o", str(tmp_path / "s.png")).returncode == 0


def test_shaders_export_and_use(renderer, tmp_path):
    """`shaders --export DIR` writes the built-in WGSL; `--shaders DIR` renders with it; a break
    in it is reported as PATH:LINE:COL: error: MESSAGE with the source line, exit 2."""
    path = tmp_path / "s.toml"
    path.write_text(SCENE)
    shaders = tmp_path / "wgsl"
    r = run("shaders", "--export", str(shaders))
    assert r.returncode == 0 and len(list(shaders.glob("*.wgsl"))) == 5
    assert run("render", str(path), "-o", str(tmp_path / "a.npy")).returncode == 0
    assert run("render", str(path), "-o", str(tmp_path / "b.npy"), "--shaders", str(shaders)).returncode == 0
    assert np.array_equal(np.load(tmp_path / "a.npy"), np.load(tmp_path / "b.npy"))
    lights = (shaders / "lights.wgsl").read_text().splitlines()
    k = next(i for i, l in enumerate(lights) if "let l = safe_normalize(to_light);" in l)
    lights[k] = lights[k].replace("safe_normalize", "safe_normalise")
    (shaders / "lights.wgsl").write_text("\n".join(lights) + "\n")
    out = tmp_path / "c.png"
    r = run("render", str(path), "-o", str(out), "--shaders", str(shaders))
    assert r.returncode == 2 and not out.exists() and "Traceback" not in r.stderr
    first = r.stderr.splitlines()[0]
    assert first.startswith(f"wgshade: {shaders / 'lights.wgsl'}:{k + 1}:") and ": error: " in first
    assert "safe_normalise" in r.stderr  # the offending source line follows
    (shaders / "fragment_lit.wgsl").unlink()
    r = run("render", str(path), "-o", str(out), "--shaders", str(shaders))
    assert r.returncode == 2 and "fragment_lit.wgsl" in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_version():
    import wgpu

    r = subprocess.run([sys.executable, "-m", "wgshade", "--version"], capture_output=True, text=True)
    assert r.returncode == 0
    assert r.stdout == f"wgshade {wgshade.__version__} (wgpu-py {wgpu.__version__}, wgpu-native " \
                       f"{wgpu.backends.wgpu_native.__version__})\n"
    assert wgshade.__version__ == "0.1.0"


@pytest.mark.parametrize("args, line", [
    (["stability", "--inputs", "0"], "wgshade: stability --inputs: must be at least 1, got 0"),
    (["shaders"], "wgshade: shaders --export: needs --export DIR"),
    (["render"], "wgshade: render -o: needs -o OUT (.npy or .png) or --print-wgsl"),
    (["render", "--frames", "--print-wgsl"], "wgshade: render -o: --frames needs -o OUT (.png, .gif, .mp4 or .npy)"),
])
def test_usage_errors_are_one_line_naming_the_command_and_option(args, line):
    r = run(*args)
    assert r.returncode == 2 and r.stderr == line + "\n"


def test_check_json_has_the_figures_and_the_fingerprint(tmp_path):
    import json

    path = tmp_path / "s.toml"
    path.write_text(SCENE)
    r = run("check", path, "--json")
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    assert data["ok"] is True and data["over_budget"] == 0 and data["compared"] > 500
    assert data["fingerprint"]["backend"] == "Vulkan" and data["fingerprint"]["wgshade"] == wgshade.__version__


def test_doctor_gives_a_verdict(renderer):
    r = run("doctor")
    assert r.returncode == 0, r.stdout + r.stderr
    lines = r.stdout.splitlines()
    assert lines[0].startswith("wgshade ") and any(l.startswith("CPU: ") for l in lines)
    assert any(l.startswith("adapter: ") and "Vulkan" in l for l in lines)
    assert any(l.startswith("Vulkan ICD files: ") for l in lines)
    assert lines[-1].startswith("verdict: OK")


def test_doctor_without_an_adapter_says_how_to_fix_it():
    env = dict(os.environ, WGPUPY_WGPU_ADAPTER_NAME="no-such-adapter")
    r = subprocess.run([sys.executable, "-m", "wgshade", "doctor"], capture_output=True, text=True, env=env, timeout=120)
    assert r.returncode == 1, r.stdout + r.stderr
    assert "verdict: FAIL" in r.stdout and "fix: sudo apt-get install -y mesa-vulkan-drivers libvulkan1" in r.stdout
