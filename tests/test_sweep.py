"""`wgshade sweep`: error against run time over shading modes and tessellations."""

from __future__ import annotations

import csv
import subprocess
import sys

import pytest

import wgshade
from wgshade.verify.sweep import COLUMNS, Row, default_cases, pareto, run_sweep, write_outputs


def _small_cases():
    cases = default_cases()
    for s in cases.values():
        s.render.width = s.render.height = 48
    return cases


def test_sweep_rows_errors_and_outputs(renderer, tmp_path):
    rows = run_sweep(_small_cases(), renderer=renderer, repeat=1, ladder=(8, 32), subdivide=(1,),
                     progress=lambda *a: None)
    assert len(rows) == 2 * (3 * 2 + 3 * 1)
    by = {(r.case, r.shading, r.segments, r.subdivide): r for r in rows}
    for case in ("sphere", "torus"):
        # finer tessellation, smaller error against the exact surface; Phong beats flat
        assert by[case, "phong", 32, 0].rmse < by[case, "phong", 8, 0].rmse / 3
        assert by[case, "phong", 32, 0].rmse < by[case, "flat", 32, 0].rmse
        assert by[case, "phong", 32, 0].triangles > by[case, "phong", 8, 0].triangles
    assert by["sphere", "gouraud", 8, 1].rmse < by["sphere", "gouraud", 8, 0].rmse  # subdivision helps Gouraud
    paths = write_outputs(rows, str(tmp_path / "out"))
    names = sorted(p.rsplit("/", 1)[1] for p in paths)
    assert names[:2] == ["sweep.csv", "sweep.md"]
    with open(tmp_path / "out" / "sweep.csv") as f:
        table = list(csv.DictReader(f))
    assert tuple(table[0]) == COLUMNS and len(table) == len(rows)
    assert {"shading", "segments", "triangles", "time_ms", "rmse", "max_abs"} <= set(table[0])
    import importlib.util

    if importlib.util.find_spec("matplotlib") is None:
        pytest.skip("matplotlib (the plot extra) is not installed")
    assert (tmp_path / "out" / "sweep.png").stat().st_size > 10_000


def test_pareto_front():
    def row(t, e, case="a"):
        return Row(case, "phong", 8, 0, 10, t, e, e, e)

    rows = [row(1, 1.0), row(2, 0.5), row(3, 0.7), row(4, 0.1), row(1, 0.2, case="b")]
    assert pareto(rows) == {0, 1, 3, 4}


def test_sweep_rejects_a_scene_without_an_analytic_reference(tmp_path):
    path = tmp_path / "p.toml"
    path.write_text('[[object]]\nshape = "parametric"\nx = "u"\ny = "v"\nz = "0"\nu = [0, 1]\nv = [0, 1]\n')
    r = subprocess.run([sys.executable, "-m", "wgshade", "sweep", str(path), "-o", str(tmp_path / "out")],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "object[0].shape" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    r = subprocess.run([sys.executable, "-m", "wgshade", "sweep", "-o", str(tmp_path / "no" / "out")],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "does not exist" in r.stderr
    assert not (tmp_path / "out").exists()


def test_sweep_cases_are_valid_scenes():
    for s in default_cases().values():
        wgshade.validate_scene(s)
