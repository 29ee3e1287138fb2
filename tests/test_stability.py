"""The stability catalogue: every stiff case passes within its bound, on the GPU, and a
defect in a guard makes the catalogue fail."""

from __future__ import annotations

import csv
import shutil

import pytest
from helpers import run_cli

from wgshade.shading.compose import builtin_shader_dir
from wgshade.verify.stability import FUNCTION_CASES, RENDER_CASES, run_catalogue

INPUTS = 20000  # per function case here; `wgshade stability` runs 10^6


@pytest.fixture(scope="module")
def results(renderer):
    return {r.name: r for r in run_catalogue(renderer, inputs=INPUTS)}


def test_the_catalogue_covers_the_issues_list():
    assert len(RENDER_CASES) + len(FUNCTION_CASES) >= 16
    names = " ".join(RENDER_CASES)
    for needed in ("shininess 0", "shininess 10^5", "n·l = 0", "r·v", "spot exponent", "cone edge", "a0 = 0",
                   "10^6", "scale 10^-4", "scale 10^4", "1000:1", "grazing", "behind", "back faces",
                   "degenerate", "huge", "tiny", "subnormal"):
        assert needed in names, needed


@pytest.mark.parametrize("name", list(RENDER_CASES))
def test_render_case(results, name):
    r = results[name]
    assert r.nan == 0 and r.inf == 0, r
    assert r.compared > 0 and r.max_ratio <= 1.0, r
    assert r.passed, r


@pytest.mark.parametrize("name", [f.__name__ for f in FUNCTION_CASES])
def test_function_case(results, name):
    r = next(r for r in results.values() if r.kind == "function" and r.name.startswith(
        {"fn_pow": "pow_guarded", "fn_specular_power": "specular_power", "fn_normalize": "safe_normalize",
         "fn_attenuation": "attenuation", "fn_spot": "spot_factor", "fn_lambert_reflect": "lambert"}[name]))
    assert r.compared >= INPUTS and r.nan == 0 and r.inf == 0 and r.passed, r


def _broken(renderer, old: str, new: str):
    sources = dict(renderer.sources)
    assert old in sources["lighting.wgsl"]
    sources["lighting.wgsl"] = sources["lighting.wgsl"].replace(old, new)
    return sources


def test_a_missing_pow_guard_fails_the_catalogue_from_the_command_line(tmp_path):
    """pow(0, 0) is 0 on lavapipe: without the f = 0 branch, 0^0 = 1 is lost where r·v <= 0."""
    shaders = tmp_path / "wgsl"
    shutil.copytree(builtin_shader_dir(), shaders)
    lighting = shaders / "lighting.wgsl"
    old = "    if (f == 0.0) {\n        return 1.0;\n    }\n"
    assert old in lighting.read_text()
    lighting.write_text(lighting.read_text().replace(old, ""))
    r = run_cli("stability", "--inputs", "2000", "--shaders", shaders, "-o", tmp_path / "out")
    out = r.stdout
    assert r.returncode == 1
    rows = {row["case"]: row for row in csv.DictReader(open(tmp_path / "out" / "stability.csv"))}
    fails = ["shininess 0", "pow_guarded(x, f), f = 0 … 10^5"]
    assert [name for name, row in rows.items() if row["verdict"] == "FAIL"] == fails
    assert out.splitlines()[-1] == f"{len(rows)} cases: {len(fails)} FAILED: {', '.join(fails)}"
    assert (tmp_path / "out" / "stability.md").read_text().count("| FAIL |") == len(fails)


def test_a_missing_normalize_clamp_fails_the_catalogue(renderer):
    """normalize(0) = 0/0; lavapipe's max() happens to swallow the NaN in a render, the harness sees it."""
    builtin = dict(renderer.sources)
    renderer.set_sources(_broken(renderer, "inverseSqrt(max(dot(x, x), LEN2_MIN))", "inverseSqrt(dot(x, x))"))
    try:
        failed = [r.name for r in run_catalogue(renderer, inputs=2000) if not r.passed]
    finally:
        renderer.set_sources(builtin)
    assert failed == ["safe_normalize(v), |v| = 0, 10^-18 … 10^18"]


def test_a_whole_shininess_through_pow_fails_the_squarings_bound(renderer):
    """specular_power raises a whole f below 256 by squaring, within γ(f − 1) (budget.whole_rel_err);
    lavapipe's pow errs by about twice that near x = 1, so it fails the same case."""
    from wgshade.verify import stability

    builtin = dict(renderer.sources)
    head = "fn pow_whole(x: f32, e: u32) -> f32 {\n"
    renderer.set_sources(_broken(renderer, head, head + "    return pow(x, f32(e));\n"))
    try:
        broken = stability.function_case(renderer, stability.fn_specular_power, INPUTS, seed=3)
    finally:
        renderer.set_sources(builtin)
    assert not broken.passed and broken.max_ratio > 1.5, broken
    assert stability.function_case(renderer, stability.fn_specular_power, INPUTS, seed=3).passed


def test_bad_arguments_exit_2(tmp_path, capsys):
    from wgshade.cli import main

    assert main(["stability", "--inputs", "0"]) == 2
    assert main(["stability", "-o", str(tmp_path / "no" / "such")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and "--inputs" in err[0] and "-o" in err[1]


@pytest.mark.parametrize("fn", FUNCTION_CASES, ids=lambda f: f.__name__)
def test_function_cases_run_in_batches_over_every_input(renderer, monkeypatch, fn):
    """Inputs beyond FUNCTION_BATCH run in near-equal batches (10^8 in bounded memory):
    every input is compared once and the figures combine."""
    from wgshade.verify import stability

    single = stability.function_case(renderer, fn, 9000, seed=5)
    monkeypatch.setattr(stability, "FUNCTION_BATCH", 4000)
    batched = stability.function_case(renderer, fn, 9000, seed=5)

    def values(r):  # the spot case leaves its edge values (counted in the note) out of compared
        return r.compared + (int(r.note.split()[0]) if r.note[:1].isdigit() else 0)

    assert values(batched) == values(single)  # the same count of values (3 batches of 3000)
    assert batched.passed and batched.nan == batched.inf == 0
    assert batched.name == single.name and batched.max_ratio <= 1.0


def test_a_failing_batch_fails_the_case():
    from wgshade.verify.stability import Result, merge_results

    ok = Result("c", "function", "w", 10, 1e-7, 0.5, 0, 0, True, "3 values on the edge")
    bad = Result("c", "function", "w", 10, 1e-3, 7.0, 1, 0, False, "4 values on the edge")
    m = merge_results([ok, bad, ok])
    assert (m.compared, m.max_abs, m.max_ratio, m.nan, m.passed) == (30, 1e-3, 7.0, 1, False)
    assert m.note == "10 values on the edge"
