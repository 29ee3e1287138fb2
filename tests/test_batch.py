"""`wgshade batch` in this process: one row per scene whatever happens to it, images
bit-identical to single renders, and the exit code the worst row asks for."""

from __future__ import annotations

import csv
import os
import subprocess
import sys

import numpy as np
import pytest
from helpers import run_cli

from wgshade.scene.loading import load_scene
from wgshade.verify.batch import COLUMNS, exit_code, run_batch

SCENE = """
[render]
width = 40
height = 40
[[light]]
type = "point"
position = [1.5, 2.0, {z}]
[[object]]
shape = "sphere"
shading = "{shading}"
"""


def write_scenes(folder, count: int = 3) -> list[str]:
    """``count`` small scenes, Phong and Gouraud in turn (two specializations)."""
    paths = []
    for i in range(count):
        p = folder / f"s{i}.toml"
        p.write_text(SCENE.format(z=3.0 + i, shading="gouraud" if i % 2 else "phong"))
        paths.append(str(p))
    return paths


def read_csv(path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def test_batch_writes_every_scene_bit_identical_to_a_single_render(shared_device, tmp_path):
    paths = write_scenes(tmp_path)
    rows = run_batch(paths, str(tmp_path / "out"), fmt="npy", progress=lambda *a: None)
    assert [r.status for r in rows] == ["rendered"] * 3
    for p in paths:
        got = np.load(tmp_path / "out" / f"{os.path.basename(p)[:-5]}.npy")
        assert np.array_equal(got, shared_device.render(load_scene(p)))
    table = read_csv(tmp_path / "out" / "batch.csv")
    assert tuple(table[0]) == COLUMNS and [t["scene"] for t in table] == paths
    assert all(t["max_error_over_budget"] == "" and t["error"] == "" for t in table)


def test_bad_scenes_are_rows_and_the_rest_still_run(shared_device, tmp_path):
    paths = write_scenes(tmp_path, 2)
    bad = tmp_path / "bad.toml"
    bad.write_text("[render]\nwidth = -3\n")
    mesh = tmp_path / "mesh.toml"
    mesh.write_text('[[object]]\nshape = "mesh"\npath = "nowhere.obj"\n')
    empty = tmp_path / "empty.toml"  # valid as written: its fault shows only when the surface is made
    empty.write_text(SCENE.format(z=3.0, shading="phong").replace(
        'shape = "sphere"', 'shape = "implicit"\nf = "x*x + y*y + z*z + 1"\nbounds = [[-1, -1, -1], [1, 1, 1]]'))
    r = run_cli("batch", paths[0], bad, tmp_path / "missing.toml", mesh, empty, paths[1], "-o", tmp_path / "out",
                "--check")
    assert r.returncode == 2
    table = read_csv(tmp_path / "out" / "batch.csv")
    assert [t["status"] for t in table] == ["pass", "bad-input", "bad-input", "bad-input", "bad-input", "pass"]
    assert "render.width" in table[1]["error"] and str(bad) in table[1]["error"]
    assert "missing.toml" in table[2]["error"] and "nowhere.obj" in table[3]["error"]
    assert "object[0].f: has no zero inside bounds" in table[4]["error"]
    assert all(float(t["max_error_over_budget"]) <= 1.0 and t["pixels_over_budget"] == "0"
               for t in (table[0], table[5]))
    lines = r.stderr.strip().splitlines()[-4:]  # after the progress bar: one line per bad scene
    assert all(line.startswith("wgshade batch: ") for line in lines) and "Traceback" not in r.stderr
    assert sorted(os.listdir(tmp_path / "out")) == ["batch.csv", "s0.png", "s1.png"]


def test_a_failing_check_exits_1_with_its_figures(shared_device, tmp_path):
    """A deliberately wrong diffuse term (0.2 % too bright) is over budget: the row says by how
    much and on how many pixels."""
    shaders = tmp_path / "wgsl"
    assert run_cli("shaders", "--export", shaders).returncode == 0
    lighting = shaders / "lighting.wgsl"
    lighting.write_text(lighting.read_text().replace("return c.diffuse * lambert(n, l);",
                                                     "return c.diffuse * lambert(n, l) * 1.002;"))
    paths = write_scenes(tmp_path, 1)
    r = run_cli("batch", *paths, "-o", tmp_path / "out", "--check", "--shaders", shaders)
    assert r.returncode == 1
    (row,) = read_csv(tmp_path / "out" / "batch.csv")
    # 0.2 % of a diffuse term of order 0.1 against budgets near 1e-5 · (1 + |ref|): a hundredfold
    # over, on every pixel the light reaches (most of the lit half of the sphere we see)
    assert row["status"] == "fail" and float(row["max_error_over_budget"]) > 100.0
    covered = int((shared_device.render(load_scene(paths[0]))[..., 3] == 1).sum())
    assert int(row["pixels_over_budget"]) > covered / 2


def test_exit_codes_take_the_worst_row():
    from wgshade.verify.batch import Row

    assert exit_code([Row("a", "pass"), Row("b", "rendered")]) == 0
    assert exit_code([Row("a", "pass"), Row("b", "fail")]) == 1
    assert exit_code([Row("a", "fail"), Row("b", "error")]) == 3
    assert exit_code([Row("a", "error"), Row("b", "bad-input"), Row("c", "fail")]) == 2


@pytest.mark.parametrize("args, fault", [
    (["--format", "tiff"], "--format: must be one of png, npy, exr"),
    (["--workers", "0"], "--workers: must be at least 1"),
    (["--workers", "2", "--scheduler", "tcp://127.0.0.1:1"], "not both"),
    (["--scheduler", "nowhere"], "not a scheduler address"),
])
def test_bad_command_lines_exit_2_with_one_line(tmp_path, args, fault):
    paths = write_scenes(tmp_path, 1)
    r = run_cli("batch", *paths, "-o", tmp_path / "out", *args)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and fault in r.stderr, r.stderr
    assert not (tmp_path / "out").exists()


def test_two_scenes_of_one_name_would_overwrite_each_other(tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    for d in "ab":
        (tmp_path / d / "x.toml").write_text(SCENE.format(z=3.0, shading="phong"))
    r = run_cli("batch", tmp_path / "a" / "x.toml", tmp_path / "b" / "x.toml", "-o", tmp_path / "out")
    assert r.returncode == 2 and "would both write x.png" in r.stderr


def test_without_workers_or_scheduler_nothing_of_dask_is_imported(tmp_path):
    paths = write_scenes(tmp_path, 2)
    frames = tmp_path / "orbit.toml"
    frames.write_text(SCENE.format(z=3.0, shading="phong")
                      + '[animation]\nframes = 2\n[[animation.path]]\nkey = "camera.eye"\norbit = 90\n')
    code = f"""
import sys
from wgshade.cli import main
assert main(["batch", *{paths!r}, "-o", {str(tmp_path / 'out')!r}, "--check"]) == 0
assert main(["render", {str(frames)!r}, "--frames", "-o", {str(tmp_path / 'f.npy')!r}]) == 0
loaded = sorted(m for m in sys.modules if m.split(".")[0] in ("dask", "distributed"))
assert not loaded, loaded
"""
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr


def test_exr_rows_record_where_they_were_made(shared_device, tmp_path):
    import OpenEXR

    paths = write_scenes(tmp_path, 1)
    assert run_cli("batch", *paths, "-o", tmp_path / "out", "--format", "exr").returncode == 0
    with OpenEXR.File(str(tmp_path / "out" / "s0.exr")) as f:
        header, pixels = dict(f.header()), f.channels()["RGBA"].pixels.copy()  # the file's are freed on close
    assert np.array_equal(pixels, shared_device.render(load_scene(paths[0])))
    assert header["wgshade:scene"] == paths[0]
    assert header["wgshade:specialization"].startswith("phong") and header["wgshade:adapter"]


@pytest.mark.parametrize("args, fault", [
    (["stability", "--workers", "0"], "stability --workers: must be at least 1"),
    (["sweep", "-o", "OUT", "--workers", "2", "--scheduler", "tcp://127.0.0.1:1"], "sweep --scheduler: give"),
    (["render", "SCENE", "-o", "OUT.png", "--workers", "2"], "render --workers: is for a frame sequence"),
])
def test_the_cluster_options_of_the_other_commands_fail_in_one_line(tmp_path, args, fault):
    scene = write_scenes(tmp_path, 1)[0]
    args = [a.replace("SCENE", scene).replace("OUT", str(tmp_path / "o")) for a in args]
    r = run_cli(*args)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and fault in r.stderr, r.stderr


def test_workers_without_dask_installed_name_the_extra(tmp_path):
    paths = write_scenes(tmp_path, 1)
    code = f"""
import sys
sys.modules["distributed"] = None  # as if the [dask] extra were not installed
from wgshade.cli import main
sys.exit(main(["batch", {paths[0]!r}, "-o", {str(tmp_path / 'out')!r}, "--workers", "2"]))
"""
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    assert "batch --workers: needs Dask distributed" in r.stderr and "pip install 'wgshade[dask]'" in r.stderr
