"""wgshade.testing's WGSL function tests: signatures, broadcasting, types, chunking, bounds
in ULP, and clear errors for what cannot run."""

from __future__ import annotations

import numpy as np
import pytest

from wgshade.errors import ShaderError
from wgshade.testing import assert_wgsl_close, inputs, ulp32, wgsl_function

WRAP = """
const WRAP: f32 = 0.5;

// a helper the function needs: taken from the same source
fn saturate(x: f32) -> f32 {
    return clamp(x, 0.0, 1.0);
}

// wrapped diffuse: max((n·l + w) / (1 + w), 0)
fn wrap_diffuse(n: vec3<f32>, l: vec3<f32>) -> f32 {
    return saturate((dot(n, l) + WRAP) / (1.0 + WRAP));
}

fn scaled(v: vec3<f32>, k: f32) -> vec3<f32> {
    return v * k;
}

fn count_up(i: i32, u: u32, b: bool) -> vec2<i32> {
    return vec2<i32>(i + 1, select(0, i32(u), b));
}
"""


def wrap_reference(n, l):
    return np.clip((np.einsum("...i,...i->...", n, l) + 0.5) / 1.5, 0.0, 1.0)


def test_a_users_function_against_its_float64_reference(wgshade_renderer, tmp_path):
    path = tmp_path / "wrap.wgsl"
    path.write_text(WRAP)
    fn = wgsl_function(path, "wrap_diffuse")
    assert "wrap_diffuse(n: vec3<f32>, l: vec3<f32>) -> f32" in repr(fn) and str(path) in repr(fn)
    n, l = inputs.nearly_opposite(5000, angle=0.5, rng=1)
    assert_wgsl_close(fn, wrap_reference, (n, l), ulp=4, atol=1e-7)
    a, b = inputs.nearly_parallel(5000, rng=2)
    assert_wgsl_close(fn, wrap_reference, (a, b), ulp=4, atol=1e-7)


def test_a_wrong_reference_is_caught_with_the_worst_input(wgshade_renderer):
    fn = wgsl_function(WRAP, "wrap_diffuse")
    n = inputs.unit_vectors(1000, rng=3)
    with pytest.raises(AssertionError) as e:
        assert_wgsl_close(fn, lambda n, l: np.clip(np.einsum("...i,...i->...", n, l), 0, 1), (n, n[::-1]), ulp=4)
    text = str(e.value)
    assert "values miss the bound (ulp 4)" in text and "worst input [" in text
    assert "WGSL" in text and "reference" in text and "ULP of float32" in text


def test_arrays_broadcast_and_types_round_trip(wgshade_renderer):
    scaled = wgsl_function(WRAP, "scaled")
    v = np.arange(12, dtype=np.float32).reshape(4, 3)
    out = scaled(v, np.float32(2.0))  # a scalar broadcasts over (4,)
    assert out.dtype == np.float32 and out.shape == (4, 3) and np.array_equal(out, 2 * v)
    grid = scaled(v[None, :, :], np.array([[1.0], [3.0]], np.float32))  # (1, 4) with (2, 1)
    assert grid.shape == (2, 4, 3) and np.array_equal(grid[1], 3 * v)
    count = wgsl_function(WRAP, "count_up")
    got = count(np.array([1, -5, 7], np.int32), np.array([9, 9, 9], np.uint32), np.array([True, False, True]))
    assert got.dtype == np.int32 and got.tolist() == [[2, 9], [-4, 0], [8, 9]]


def test_inputs_over_the_devices_buffer_limit_run_in_chunks(wgshade_renderer):
    n = int(wgshade_renderer.device.limits["max-storage-buffer-binding-size"]) // 16 + 5
    scaled = wgsl_function(WRAP, "scaled")
    x = np.zeros((n, 3), np.float32)
    x[:, 0] = np.arange(n, dtype=np.float32)
    out = scaled(x, np.float32(1.0))
    assert out.shape == (n, 3) and np.array_equal(out[:, 0], x[:, 0])


@pytest.mark.parametrize("name, line, fault", [
    ("nope", 1, "no function 'nope' here (its functions: count_up, saturate, scaled, wrap_diffuse)"),
])
def test_a_missing_function_is_a_shader_error_at_the_file(tmp_path, name, line, fault, wgshade_renderer):
    path = tmp_path / "wrap.wgsl"
    path.write_text(WRAP)
    with pytest.raises(ShaderError) as e:
        wgsl_function(path, name)
    assert str(e.value) == f"{path}:{line}:1: error: {fault}" and e.value.line == line


def test_an_unsupported_type_is_a_shader_error_at_its_line(tmp_path, wgshade_renderer):
    path = tmp_path / "m.wgsl"
    path.write_text("\nfn turn(m: mat3x3<f32>, v: vec3<f32>) -> vec3<f32> {\n    return m * v;\n}\n")
    with pytest.raises(ShaderError, match=rf"^{path}:2:1: error: turn's argument m has type mat3x3<f32>"):
        wgsl_function(path, "turn")


def test_wgsl_that_does_not_compile_is_reported_at_the_users_line(tmp_path, wgshade_renderer):
    path = tmp_path / "bad.wgsl"
    path.write_text("fn f(x: f32) -> f32 {\n    return x +;\n}\n")
    with pytest.raises(ShaderError) as e:
        wgsl_function(path, "f")
    assert str(e.value).startswith(f"{path}:2:") and e.value.line == 2


def test_bad_arrays_are_value_errors_naming_the_argument(wgshade_renderer):
    fn = wgsl_function(WRAP, "wrap_diffuse")
    with pytest.raises(ValueError, match=r"argument l \(vec3<f32>\): expected an array of shape \(\.\.\., 3\)"):
        fn(np.zeros((4, 3)), np.zeros((4, 2)))
    with pytest.raises(ValueError, match=r"argument n \(vec3<f32>\): expected numbers or booleans, got dtype"):
        fn(np.array([["a", "b", "c"]]), np.zeros((1, 3)))
    with pytest.raises(ValueError, match="do not broadcast"):
        fn(np.zeros((4, 3)), np.zeros((5, 3)))
    with pytest.raises(TypeError, match="takes 2 arguments"):
        fn(np.zeros((4, 3)))
    count = wgsl_function(WRAP, "count_up")
    with pytest.raises(ValueError, match=r"argument i \(i32\): expected integers"):
        count(np.array([0.5]), np.array([1], np.uint32), np.array([True]))


def test_the_input_generators_are_float32_values():
    special = inputs.special_floats()
    assert 0.0 in special and np.signbit(special[special == 0]).any()
    assert (np.abs(special) == np.finfo(np.float32).smallest_subnormal).any() and np.finfo(np.float32).max in special
    for arr in (special, inputs.near_one(100, rng=1), inputs.unit_vectors(50, rng=1), *inputs.nearly_parallel(20, rng=1)):
        assert np.array_equal(arr, arr.astype(np.float32).astype(np.float64))
    a, b = inputs.nearly_opposite(20, angle=1e-3, rng=1)
    assert (np.einsum("ij,ij->i", a, b) < -0.999).all()
    assert np.allclose(np.linalg.norm(inputs.unit_vectors(50, rng=1), axis=1), 1.0, atol=1e-6)
    assert ulp32(1.0) == 2.0 ** -23 and ulp32(0.0) == ulp32(np.finfo(np.float32).tiny)
