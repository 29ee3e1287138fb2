"""wgshade.testing, as a user's project has it: the plugin's fixture and options, and
assert_matches_reference's verdicts, messages and artifacts (through pytest's pytester)."""

from __future__ import annotations

import re

import numpy as np
import pytest
import trimesh  # noqa: F401  (before pytester's in-process runs, which unload what they import: numpy.fft cannot load twice)
from helpers import L, M, O, scene

import wgshade
from wgshade.reference.raster import raster_reference
from wgshade.shading.compose import read_sources
from wgshade.testing import assert_matches_reference, pixel_terms

SCENE = """
[render]
width = 48
height = 48
[[light]]
type = "point"
position = [2, 2, 3]
[[light]]
type = "directional"
direction = [-1, -0.5, -1]
diffuse = [0.2, 0.3, 0.5]
[[object]]
shape = "sphere"
segments = 16
shading = "phong"
[object.material]
specular = [1, 1, 1]
shininess = 20
"""

USER_TEST = """
from wgshade.testing import assert_matches_reference

def test_sphere(wgshade_renderer):
    assert_matches_reference("scene.toml"{shaders})
"""


def _project(pytester, *, shaders: str = "", broken: bool = False):
    pytester.makefile(".toml", scene=SCENE)
    if broken:
        folder = pytester.path / "my_wgsl"
        folder.mkdir()
        for name, text in read_sources().items():
            if name == "lighting.wgsl":
                assert "return c.diffuse * lambert(n, l);" in text
                text = text.replace("return c.diffuse * lambert(n, l);", "return 0.99 * c.diffuse * lambert(n, l);")
            (folder / name).write_text(text)
        shaders = ', shaders="my_wgsl"'
    pytester.makepyfile(test_user=USER_TEST.format(shaders=shaders))


def test_a_users_passing_test_passes(pytester):
    _project(pytester)
    pytester.runpytest("-q").assert_outcomes(passed=1)


def test_a_lighting_bug_fails_at_the_pixel_and_the_term_with_artifacts(pytester, tmp_path):
    """A diffuse term 1 % too dark: the message names the worst pixel with its values and
    budget, lists the reference's terms there, and the artifacts are written."""
    _project(pytester, broken=True)
    artifacts = tmp_path / "art"
    result = pytester.runpytest("-q", f"--wgshade-artifacts={artifacts}")
    result.assert_outcomes(failed=1)
    text = result.stdout.str()
    for needed in ("pixel channels over budget", "worst pixel (row ", "GPU ", "reference ", "budget ",
                   "reference terms at (row ", "emission + global ambient: (", "light[0] (point) ambient: (",
                   "light[0] (point) diffuse: (", "light[0] (point) specular: (", "light[1] (directional) diffuse: (",
                   "max err/budget", f"artifacts: {artifacts}", "scene scene.toml, shaders ",
                   str(pytester.path / "my_wgsl")):
        assert needed in text, needed
    folder = next(p for p in artifacts.iterdir() if p.is_dir())
    assert folder.name.startswith("test_user.py_test_sphere")
    assert sorted(p.name for p in folder.iterdir()) == ["heatmap.png", "reference.npy", "reference.png", "render.npy",
                                                        "render.png"]
    render, ref = np.load(folder / "render.npy"), np.load(folder / "reference.npy")
    assert render.dtype == np.float32 and ref.dtype == np.float64
    m = re.search(r"worst pixel \(row (\d+), col (\d+)\) channel ([RGB]): GPU ([\d.e+-]+), reference ([\d.e+-]+)", text)
    row, col, ch = int(m.group(1)), int(m.group(2)), "RGB".index(m.group(3))
    assert float(m.group(4)) == pytest.approx(render[row, col, ch], rel=1e-6)  # the pixel the artifacts hold
    assert float(m.group(5)) == pytest.approx(ref[row, col, ch], rel=1e-6)
    assert render[row, col, ch] < ref[row, col, ch]  # the diffuse term made 1 % too dark


def test_artifacts_default_to_pytests_basetemp(pytester):
    _project(pytester, broken=True)
    result = pytester.runpytest("-q", f"--basetemp={pytester.path / 'bt'}")
    result.assert_outcomes(failed=1)
    assert f"artifacts: {pytester.path / 'bt' / 'wgshade-artifacts'}" in result.stdout.str()


def test_the_plugin_can_be_disabled(pytester):
    _project(pytester)
    result = pytester.runpytest("-q", "-p", "no:wgshade")
    result.assert_outcomes(errors=1)
    assert "fixture 'wgshade_renderer' not found" in result.stdout.str()


@pytest.mark.parametrize("ci, outcome", [("true", "failed"), ("", "skipped")])
def test_without_an_adapter_ci_fails_and_elsewhere_it_skips(pytester, ci, outcome, monkeypatch):
    _project(pytester)
    monkeypatch.setenv("CI", ci)
    monkeypatch.setenv("WGPUPY_WGPU_ADAPTER_NAME", "no-such-adapter")
    result = pytester.runpytest_subprocess("-q", "-p", "no:cacheprovider")
    if outcome == "failed":
        result.assert_outcomes(errors=1)
        assert "CI=true but no WebGPU adapter" in result.stdout.str()
    else:
        result.assert_outcomes(skipped=1)


@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
def test_the_terms_at_a_pixel_add_up_to_the_reference(shading):
    """Each shading mode is linear in the lighting: the terms listed at a pixel sum to the
    reference's colour there, a two-sided back face included."""
    lights = [L(type="point", position=(2.0, 2.0, 3.0), ambient=(0.05, 0.04, 0.03), attenuation=(1.0, 0.1, 0.0)),
              L(type="spot", position=(0.0, 0.0, 4.0), direction=(0.0, 0.0, -1.0), cutoff=40.0, exponent=3.0,
                specular=(0.5, 0.5, 0.5))]
    mat = M(emission=(0.01, 0.02, 0.0), ambient=(0.3, 0.2, 0.1), specular=(1.0, 1.0, 1.0), shininess=12.0)
    s = wgshade.validate_scene(scene([O(shape="sphere", segments=12, shading=shading, material=mat, rotate=(30, 0, 0))],
                                     lights, size=40, lighting=wgshade.Lighting(global_ambient=(0.1, 0.1, 0.2),
                                                                                two_sided=True)))
    res = raster_reference(s)
    rows, cols = np.nonzero(res.fragments.covered)
    for row, col in list(zip(rows, cols, strict=True))[::97]:
        terms = pixel_terms(s, res, row, col)
        assert [name for name, _ in terms][:4] == ["emission + global ambient", "light[0] (point) ambient",
                                                   "light[0] (point) diffuse", "light[0] (point) specular"]
        assert np.allclose(sum(v for _, v in terms), res.image[row, col, :3], rtol=1e-12, atol=1e-15)


def test_the_analytic_mode_takes_tessellation_tolerances(wgshade_renderer):
    s = scene([O(shape="sphere", segments=48, shading="phong")], [L(type="point", position=(2.0, 2.0, 3.0))], size=48)
    assert_matches_reference(s, mode="analytic", rmse=0.01, max_abs=0.2)
    with pytest.raises(AssertionError, match=r"against the exact surfaces, \d+ pixels: rmse .* > 1e-06"):
        assert_matches_reference(s, mode="analytic", rmse=1e-6)
    with pytest.raises(ValueError, match="rmse= and/or max_abs="):
        assert_matches_reference(s, mode="analytic")


def test_a_scene_file_and_the_renderer_argument(wgshade_renderer, tmp_path):
    (tmp_path / "s.toml").write_text(SCENE)
    assert_matches_reference(tmp_path / "s.toml", renderer=wgshade_renderer)
    assert_matches_reference(str(tmp_path / "s.toml"))  # this process's renderer: the fixture's
    with pytest.raises(wgshade.SceneError):
        assert_matches_reference(tmp_path / "missing.toml")


def test_a_coverage_mismatch_is_reported(wgshade_renderer, monkeypatch):
    s = scene([O(shape="plane", shading="flat")], [L(type="point", position=(0.0, 0.0, 2.0))], size=24)
    real = type(wgshade_renderer).render

    def shifted(self, sc):  # the GPU image one column off: covered pixels where the reference has none
        img = real(self, sc)
        return np.roll(img, 3, axis=1)

    monkeypatch.setattr(type(wgshade_renderer), "render", shifted)
    with pytest.raises(AssertionError, match=r"[1-9]\d* coverage mismatches(.|\n)*first coverage mismatch \(row"):
        assert_matches_reference(s)


GOLDEN_TEST = """
from wgshade.testing import assert_matches_golden

def test_torus(wgshade_renderer):
    assert_matches_golden("scene.toml", "torus", atol={atol}, rtol=0.0)
"""


def _golden_project(pytester, atol="1e-6"):
    pytester.makefile(".toml", scene=SCENE.replace('shape = "sphere"\nsegments = 16', 'shape = "torus"'))
    pytester.makepyfile(test_gold=GOLDEN_TEST.format(atol=atol))
    return pytester.path / "test_gold" / "torus.npy"


def test_a_missing_golden_is_written_and_the_test_fails(pytester):
    golden = _golden_project(pytester)
    result = pytester.runpytest("-q")
    result.assert_outcomes(failed=1)
    assert f"golden {golden} did not exist: written from this run" in result.stdout.str()
    assert golden.exists() and np.load(golden).dtype == np.float32
    made = __import__("json").loads(golden.with_suffix(".json").read_text())
    for key in ("adapter", "driver", "vector_width", "cpu_vendor", "wgshade", "wgpu_py", "wgpu_native"):
        assert made[key], key
    pytester.runpytest("-q").assert_outcomes(passed=1)  # the second run compares with it


def test_a_golden_mismatch_names_the_pixel_and_where_the_golden_came_from(pytester):
    golden = _golden_project(pytester)
    pytester.runpytest("-q")
    image = np.load(golden)
    image[10, 20, 1] += 0.5
    np.save(golden, image)
    made = golden.with_suffix(".json")
    record = __import__("json").loads(made.read_text())
    record["vector_width"], record["driver"] = "128", "Mesa 25.0.7 (LLVM 19.1.7)"
    made.write_text(__import__("json").dumps(record))
    result = pytester.runpytest("-q")
    result.assert_outcomes(failed=1)
    text = result.stdout.str()
    assert "1 of 2304 pixels (0.043%) differ from golden" in text
    assert "worst pixel (row 10, col 20) channel G" in text
    assert "the golden came from another driver or CPU than this run: driver 'Mesa 25.0.7 (LLVM 19.1.7)' there" in text
    assert "vector_width '128' there" in text


def test_wgshade_update_rewrites_goldens(pytester):
    golden = _golden_project(pytester)
    pytester.runpytest("-q")
    np.save(golden, np.zeros_like(np.load(golden)))
    pytester.runpytest("-q").assert_outcomes(failed=1)
    pytester.runpytest("-q", "--wgshade-update").assert_outcomes(passed=1)
    assert np.load(golden).any()
    pytester.runpytest("-q").assert_outcomes(passed=1)


def test_a_golden_tolerance_admits_a_share_of_pixels(wgshade_renderer, tmp_path, monkeypatch):
    from wgshade.testing import asserts

    monkeypatch.setattr(asserts, "CURRENT_TEST", tmp_path / "test_x.py")
    s = scene([O(shape="sphere", segments=16)], [L(type="point", position=(2.0, 2.0, 3.0))], size=20)
    with pytest.raises(AssertionError, match="did not exist"):
        asserts.assert_matches_golden(s, "ball", atol=0.0, rtol=0.0)
    path = tmp_path / "test_x" / "ball.npy"
    image = np.load(path)
    image[0, :4, 0] += 1.0  # 4 of 400 pixels off
    np.save(path, image)
    asserts.assert_matches_golden(s, "ball", atol=0.0, rtol=0.0, max_bad_fraction=0.01)
    with pytest.raises(AssertionError, match=r"4 of 400 pixels \(1.000%\)"):
        asserts.assert_matches_golden(s, "ball", atol=0.0, rtol=0.0, max_bad_fraction=0.005)
    asserts.assert_matches_golden(s, "ball", atol=1.0, rtol=0.0)
    with pytest.raises(ValueError, match="golden's name"):
        asserts.assert_matches_golden(s, "../escape", atol=0.0, rtol=0.0)


def test_under_xdist_each_worker_has_its_own_device(pytester, monkeypatch):
    """pytest -n auto: the fixture is per process, so each worker holds one device of its own
    (auto made two workers here, whatever the machine's cores)."""
    monkeypatch.setenv("PYTEST_XDIST_AUTO_NUM_WORKERS", "2")
    pytester.makefile(".toml", scene=SCENE)
    pytester.makepyfile(test_par="""
import os
import pytest
from wgshade.testing import assert_matches_reference

@pytest.mark.parametrize("i", range(4))
def test_scene(wgshade_renderer, i, tmp_path_factory):
    assert_matches_reference("scene.toml", renderer=wgshade_renderer)
    (tmp_path_factory.getbasetemp().parent / f"pid-{os.getpid()}-{i}").write_text(str(id(wgshade_renderer.device)))
""")
    result = pytester.runpytest_subprocess("-q", "-n", "auto", "-p", "no:cacheprovider",
                                           f"--basetemp={pytester.path / 'bt'}")
    result.assert_outcomes(passed=4)
    marks = list((pytester.path / "bt").glob("pid-*"))
    assert len(marks) == 4 and len({m.name.split("-")[1] for m in marks}) == 2  # two worker processes
