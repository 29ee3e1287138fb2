"""`wgshade stability`: stiff and extreme cases, each against a bound from its conditioning.

Two kinds of case:

* render cases: a small scene rendered on the GPU and compared with the float64 raster
  reference, pixel by pixel, within the derived budget (docs/error-budget.md). The budget
  is the bound the issue asks for: it grows with the case's conditioning (the error of
  x^f with f, of 1/(a0 + a1·d + a2·d²) near its pole, of l = L − P with |L| and |P|, and
  so on). Every pixel must also be finite.
* function cases: wgshade's WGSL lighting functions evaluated element-wise by the compute
  harness on large arrays of sampled and adversarial inputs, against the reference
  functions, within the per-function bounds the budget assumes.

A case passes when nothing is NaN or Inf, no compared value exceeds its bound and (render
cases) no pixel's coverage differs.
"""

from __future__ import annotations

import csv
import io
import os
import re
import tempfile
import time
from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..distributed import LocalRunner, Task
from ..gpu.harness import evaluate_wgsl
from ..reference import lighting as ref
from ..reference.analytic import analytic_reference
from ..reference.budget import DOT_ERR, EPS, NORMALIZE_ERR, ROUND, pow_rel_err, raster_budget, specular_rel_err
from ..reference.raster import raster_reference
from ..scene.model import Camera, Light, Lighting, Material, Object, RenderSettings, Scene
from ..scene.validate import validate_scene
from ..writer import atomic_open
from .compare import compare_images

SIZE = 48  # render cases are small: the reference's cost, not the GPU's, sets the catalogue's time
ORTHO = Camera(eye=(0.0, 0.0, 5.0), projection="orthographic", height=2.0)


@dataclass
class Result:
    """One case's figures."""

    name: str
    kind: str  # "render" | "function"
    what: str
    compared: int  # pixel channels or function values
    max_abs: float
    max_ratio: float  # max |err| / bound: ≤ 1 passes
    nan: int
    inf: int
    passed: bool
    note: str = ""
    seconds: float = 0.0

    @property
    def verdict(self) -> str:
        return "PASS" if self.passed else "FAIL"


def _scene(objects, lights, *, camera: Camera = ORTHO, lighting: Lighting | None = None, size: int = SIZE) -> Scene:
    return Scene(render=RenderSettings(width=size, height=size), camera=camera, lighting=lighting or Lighting(),
                 lights=list(lights), objects=list(objects))


def _shiny(f: float, **kw) -> Material:
    return Material(specular=(1.0, 1.0, 1.0), shininess=f, **kw)


def _sphere(f: float, **kw) -> Object:
    return Object(shape="sphere", shading="phong", segments=24, material=_shiny(f), **kw)


PERSPECTIVE = Camera(eye=(0.0, 0.0, 4.0))
POINT = Light(type="point", position=(2.0, 2.0, 3.0))


def _offset_scene(o) -> Scene:
    o = np.asarray(o, dtype=np.float64)
    return _scene([_sphere(30, translate=tuple(o))], [Light(type="point", position=tuple(o + [2, 2, 3]))],
                  camera=Camera(eye=tuple(o + [0, 0, 4]), target=tuple(o)))


def _cancelling_mesh(tmp: str) -> Scene:
    path = os.path.join(tmp, "degenerate.obj")
    with open(path, "w") as f:  # a triangle whose vertex normals cancel across it, and a zero-area one
        f.write("v -1 -1 0\nv 1 -1 0\nv 0 1 0\nv 2 2 0\nv 2 2 0\nv 3 3 0\n"
                "vn 1 0 0.001\nvn -1 0 0.001\nvn 0 0 1\nvn 0 0 1\nvn 0 0 1\nvn 0 0 1\n"
                "f 1//1 2//2 3//3\nf 4//4 5//5 6//6\n")
    return _scene([Object(shape="mesh", path=path, normals="file", shading="phong", material=_shiny(8))],
                  [Light(type="point", position=(0.2, 0.1, 3.0))], lighting=Lighting(two_sided=True))


# name -> (what is stiff about it, scene builder taking a scratch folder)
RENDER_CASES: dict[str, tuple[str, Callable[[str], Scene]]] = {
    "shininess 0": ("x^0 = 1 for every x, 0^0 included (r·v ≤ 0 off the centre)", lambda t: _scene(
        [Object(shape="plane", shading="phong", material=_shiny(0.0))], [Light(type="point", position=(0.0, 0.0, 0.02))])),
    "shininess 128": ("the goal's largest shininess, on a sphere", lambda t: _scene([_sphere(128)], [POINT],
                                                                                     camera=PERSPECTIVE)),
    "shininess 10^3": ("x^f's error grows like f·|log x|", lambda t: _scene([_sphere(1e3)], [POINT], camera=PERSPECTIVE)),
    "shininess 10^5": ("a highlight a pixel wide; x^f at its worst conditioning", lambda t: _scene(
        [_sphere(1e5)], [POINT], camera=PERSPECTIVE)),
    "n·l = 0 exactly": ("light in the plane of the surface: diffuse 0, specular gated off", lambda t: _scene(
        [Object(shape="plane", shading="phong", material=_shiny(16))], [Light(type="directional", direction=(1, 0, 0))])),
    "n·l = 1 and r·v = 1 exactly": ("mirror set-up, infinite viewer: x^f at x = 1, f = 10^4", lambda t: _scene(
        [Object(shape="plane", shading="phong", material=_shiny(1e4))], [Light(type="directional", direction=(0, 0, -1))],
        lighting=Lighting(viewer="infinite"))),
    "r·v near 1, f = 10^4": ("light at the eye: r·v → 1 at the highlight", lambda t: _scene(
        [_sphere(1e4)], [Light(type="point", position=(0.0, 0.0, 4.0))], camera=PERSPECTIVE)),
    "grazing viewer": ("a plane seen 0.6° above its surface", lambda t: _scene(
        [Object(shape="plane", shading="phong", scale=(4.0, 4.0, 1.0), segments=8, material=_shiny(20))],
        [Light(type="point", position=(0.0, 1.0, 0.5))],
        camera=Camera(eye=(0.0, -5.0, 0.05), target=(0.0, 0.0, 0.0), up=(0.0, 0.0, 1.0)))),
    "light behind the surface": ("n·l < 0: only the base colour", lambda t: _scene(
        [Object(shape="plane", shading="phong", material=_shiny(16))], [Light(type="point", position=(0.2, 0.1, -1.0))])),
    "back faces, two-sided": ("seen and lit from behind: lit with −n", lambda t: _scene(
        [Object(shape="plane", shading="gouraud", segments=4, material=_shiny(16))],
        [Light(type="point", position=(0.2, 0.1, -1.0))], lighting=Lighting(two_sided=True),
        camera=Camera(eye=(0.0, 0.0, -5.0), projection="orthographic", height=2.0))),
    "back faces, one-sided": ("seen from behind without two-sided lighting: lit with n as it is", lambda t: _scene(
        [Object(shape="plane", shading="phong", material=_shiny(16))], [Light(type="point", position=(0.2, 0.1, -1.0))],
        camera=Camera(eye=(0.0, 0.0, -5.0), projection="orthographic", height=2.0))),
    "spot exponent 10^4": ("(cos ψ)^p with p = 10^4: a spot a few pixels wide", lambda t: _scene(
        [Object(shape="plane", shading="phong", material=Material())],
        [Light(type="spot", position=(0.0, 0.0, 1.0), direction=(0, 0, -1), cutoff=90.0, exponent=1e4)])),
    "spot cone edge": ("ψ at the cutoff: pixels on both sides of the cone's edge", lambda t: _scene(
        [Object(shape="plane", shading="phong", material=Material())],
        [Light(type="spot", position=(0.0, 0.0, 1.0), direction=(0.1, 0, -1), cutoff=30.0, exponent=2.0)])),
    "a0 = 0, light 10^-4 above": ("1/d² near its pole: values up to 10^8", lambda t: _scene(
        [Object(shape="plane", shading="phong", material=_shiny(8))],
        [Light(type="point", position=(0.01, 0.01, 1e-4), attenuation=(0.0, 0.0, 1.0))])),
    "a0 = 0, light on a vertex": ("d = 0 exactly: the ATT_MIN clamp and a zero l", lambda t: _scene(
        [Object(shape="plane", shading="gouraud", segments=2, material=_shiny(8))],
        [Light(type="point", position=(0.0, 0.0, 0.0), attenuation=(0.0, 1.0, 0.0))])),
    "scene offset 10^6": ("camera, light and sphere 10^6 out: render space", lambda t: _offset_scene((1e6, -1e6, 1e6))),
    "light 10^6 away": ("l = L − P with |L| = 10^6 (attenuation keeps it bright)", lambda t: _scene(
        [_sphere(30)], [Light(type="point", position=(6e5, 6e5, 5e5), attenuation=(0.0, 0.0, 1e-12))],
        camera=PERSPECTIVE)),
    "scale 10^-4": ("a sphere of radius 10^-4 and a camera to match", lambda t: _scene(
        [_sphere(30, scale=1e-4)], [Light(type="point", position=(2e-4, 2e-4, 3e-4))],
        camera=Camera(eye=(0.0, 0.0, 4e-4), near=1e-5, far=1e-2))),
    "scale 10^4": ("a sphere of radius 10^4 and a camera to match", lambda t: _scene(
        [_sphere(30, scale=1e4)], [Light(type="point", position=(2e4, 2e4, 3e4))],
        camera=Camera(eye=(0.0, 0.0, 4e4), near=1e3, far=1e6))),
    "non-uniform scale 1000:1": ("an ellipsoid 1000:1: normals through M^-T, renormalized", lambda t: _scene(
        [_sphere(30, scale=(1.0, 1.0, 1e-3), rotate=(60.0, 0.0, 0.0))], [POINT], camera=PERSPECTIVE)),
    "degenerate triangles": ("zero-area triangle and vertex normals that cancel", _cancelling_mesh),
    "huge intensities": ("colours of 10^8 (the largest allowed): no overflow", lambda t: _scene(
        [_sphere(64)], [Light(type="point", position=(2, 2, 3), diffuse=(1e8,) * 3, specular=(1e8,) * 3,
                              ambient=(1e8,) * 3)], camera=PERSPECTIVE)),
    "tiny intensities": ("colours of 10^-30: float32's normal range", lambda t: _scene(
        [_sphere(16)], [Light(type="point", position=(2, 2, 3), diffuse=(1e-30,) * 3, specular=(1e-30,) * 3)],
        camera=PERSPECTIVE)),
    "subnormal intensities": ("colours of 10^-39: lavapipe flushes them to 0", lambda t: _scene(
        [Object(shape="sphere", segments=24, shading="gouraud", material=Material(ambient=(0, 0, 0)))],
        [Light(type="point", position=(2, 2, 3), diffuse=(1e-39,) * 3)], camera=PERSPECTIVE)),
}


def render_case(renderer, name: str, tmp: str) -> Result:
    what, build = RENDER_CASES[name]
    t0 = time.perf_counter()
    s = validate_scene(build(tmp))
    gpu = renderer.render(s)
    res = raster_reference(s)
    budget = raster_budget(s, res.meshes, res.fragments)
    c = compare_images(gpu, res.image, budget, res.fragments.dont_care)
    nan, inf = int(np.isnan(gpu).sum()), int(np.isinf(gpu).sum())
    passed = c.ok and nan == 0 and inf == 0 and c.compared > 0
    note = f"coverage mismatches {c.coverage_mismatches}" if c.coverage_mismatches else ""
    if name == "scene offset 10^6":  # render space must make it as accurate as at the origin

        far = _exact_error(gpu, analytic_reference(s))
        near_scene = validate_scene(_offset_scene((0.0, 0.0, 0.0)))
        near = _exact_error(renderer.render(near_scene), analytic_reference(near_scene))
        passed &= far <= near * (1 + 1e-3) + 1e-6
        note = f"vs exact surface: {far:.3g} here, {near:.3g} at the origin"
    return Result(name, "render", what, 3 * c.compared, c.max_abs, c.max_budget_ratio, nan, inf, passed, note,
                  time.perf_counter() - t0)


def _exact_error(img: np.ndarray, exact: np.ndarray) -> float:
    both = (img[..., 3] == 1.0) & (exact[..., 3] == 1.0)
    return float(np.abs(img[..., :3][both].astype(np.float64) - exact[..., :3][both]).max())


# --- function cases: the compute harness ----------------------------------------------------

def _f32(a) -> np.ndarray:
    return np.asarray(a, dtype=np.float32).astype(np.float64)


def _units(rng, n: int) -> np.ndarray:
    v = rng.normal(size=(n, 3))
    return _f32(v / np.linalg.norm(v, axis=1, keepdims=True))


def _tally(name, what, got, want, bound, extra_ok=True, note="", dont_care=None) -> Result:
    """``dont_care``: values where either of two results is right (e.g. on the spot cone's
    edge); they must be finite but are left out of the error figures."""
    got = np.asarray(got, dtype=np.float64)
    nan, inf = int(np.isnan(got).sum()), int(np.isinf(got).sum())
    if dont_care is not None:
        got, want, bound = got[~dont_care], want[~dont_care], bound[~dont_care]
    err = np.abs(got - want)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(bound > 0, err / bound, np.where(err > 0, np.inf, 0.0))
    fin = np.isfinite(err)
    worst = float(np.max(ratio[fin])) if fin.any() else float("inf")
    passed = nan == 0 and inf == 0 and bool((err <= bound).all()) and extra_ok
    return Result(name, "function", what, int(err.size), float(err[fin].max()) if fin.any() else float("inf"),
                  worst, nan, inf, passed, note)


def _pow_bases(n: int, rng) -> np.ndarray:
    """(n,) bases of x^f: uniform on [0, 1], within 10^-7.5 … 10^-1 below 1, 10^-38 … 1, and x ≤ 0."""
    k = n // 3
    return _f32(np.concatenate([rng.uniform(0, 1, k), 1 - np.logspace(-7.5, -1, k), np.logspace(-38, 0, n - 2 * k - 5),
                                [0.0, 1.0, 0.5, -0.5, -1e-30]]))


def _power_case(renderer, n: int, rng, name: str, shininesses: tuple, rel) -> tuple:
    """WGSL function ``name``(x, f) against its reference on :func:`_pow_bases` for each f,
    with its relative bound ``rel``(x, f): (got, want, bound), concatenated. x^0 is exactly 1,
    negative x and 0^0 included."""
    x = _pow_bases(n, rng)
    gots, bounds, wants = [], [], []
    for f in shininesses:
        gots.append(evaluate_wgsl(renderer, name, x, np.full_like(x, f)).astype(np.float64))
        wants.append(getattr(ref, name)(x, f))
        bounds.append(np.zeros_like(x) if f == 0.0 else
                      np.where(x > 0, wants[-1] * rel(np.maximum(x, 1e-300), f) + 2.0 ** -126, 0.0))
    return np.concatenate(gots), np.concatenate(wants), np.concatenate(bounds)


def fn_pow(renderer, n: int, rng) -> Result:
    return _tally("pow_guarded(x, f), f = 0 … 10^5", "x^f near x = 1 and near 0, x ≤ 0; 6 shininesses",
                  *_power_case(renderer, n, rng, "pow_guarded", (0.0, 1.0, 128.0, 1e3, 1e4, 1e5), pow_rel_err))


def fn_specular_power(renderer, n: int, rng) -> Result:
    return _tally("specular_power(x, f), whole f = 1 … 255 and others",
                  "x^f by squaring within γ(f − 1); f = 31.5 and 256 through pow",
                  *_power_case(renderer, n, rng, "specular_power", (1.0, 2.0, 5.0, 32.0, 128.0, 255.0, 31.5, 256.0),
                               specular_rel_err))


def fn_normalize(renderer, n: int, rng) -> Result:
    v = _f32(np.concatenate([rng.normal(size=(n - 6, 3)) * np.logspace(-18, 18, n - 6)[:, None], np.zeros((4, 3)),
                             [[1e-20, 0, 0], [0, 3e-38, 0]]]))
    got = evaluate_wgsl(renderer, "safe_normalize", v).astype(np.float64)
    want = ref.safe_normalize(v)
    length = np.linalg.norm(v, axis=1)
    # below |v| = 1e-14 (|v|² under LEN2_MIN and subnormal products) only finiteness and
    # a result no longer than 1 are promised
    bound = np.where(length[:, None] > 1e-14, NORMALIZE_ERR, 1.0 + np.abs(want))
    zero_ok = bool((got[n - 6:n - 2] == 0).all()) and bool((np.linalg.norm(got, axis=1) <= 1 + 4 * NORMALIZE_ERR).all())
    return _tally("safe_normalize(v), |v| = 0, 10^-18 … 10^18", "normalize without x/0: (nearly) 0 at 0, never NaN",
                  got, want, bound, zero_ok)


def fn_attenuation(renderer, n: int, rng) -> Result:
    a = np.abs(rng.normal(size=(n, 3))) * np.logspace(-6, 6, n)[:, None]
    a[: n // 4, 0] = 0.0  # a0 = 0
    a[: n // 100] = [1e-30, 0.0, 0.0]
    d = np.concatenate([np.zeros(n // 100), np.logspace(-8, 6, n - n // 100)])
    a, d = _f32(a), _f32(d)
    got = evaluate_wgsl(renderer, "attenuation", a, d).astype(np.float64)
    want = ref.attenuation(a.T, d)
    den = a[:, 0] + a[:, 1] * d + a[:, 2] * d * d
    # the denominator's float32 terms can flush or overflow at the extremes; the bound covers
    # the 3 roundings and the division where every term is a normal float32
    terms = a[:, 1:] * np.c_[d, d * d]
    normal = (den > 2.0 ** -126) & (den < 1e37) & ((terms == 0) | (terms > 2.0 ** -126)).all(axis=1)
    bound = np.where(normal, want * (2.5 * EPS + 6 * ROUND), np.abs(want) + 1.0 / ref.ATT_MIN)
    return _tally("attenuation(a, d), a0 = 0, d = 0 … 10^6", "1/(a0 + a1·d + a2·d²) at its pole: the ATT_MIN clamp",
                  got, want, bound)


def fn_spot(renderer, n: int, rng) -> Result:
    l, axis = _units(rng, n), _units(rng, n)
    # half of them within 1e-6 of the cone's edge
    cos_cut = float(np.float32(np.cos(np.radians(40.0))))
    h = n // 2
    ortho = np.cross(axis[:h], _units(rng, h))
    ortho /= np.linalg.norm(ortho, axis=1, keepdims=True)
    psi = np.arccos(cos_cut) + rng.uniform(-1e-6, 1e-6, h)
    l[:h] = _f32(-(np.cos(psi)[:, None] * axis[:h] + np.sin(psi)[:, None] * ortho))
    results = []
    for p in (0.0, 8.0, 1e4):
        got = evaluate_wgsl(renderer, "spot_factor", l, axis, np.full(n, cos_cut), np.full(n, p)).astype(np.float64)
        want = ref.spot_factor(l, axis, cos_cut, p)
        cos_psi = np.einsum("ij,ij->i", -l, axis)
        edge = np.abs(cos_psi - cos_cut) <= 2 * DOT_ERR  # either side of the edge is right
        rel = pow_rel_err(np.maximum(cos_psi, 1e-30), p) + p * DOT_ERR / np.maximum(cos_psi, 1e-30) if p else 0.0
        bound = want * rel + 2.0 ** -126
        in_range = bool(((got >= 0) & (got <= 1)).all())
        results.append((got, want, bound, edge, in_range))
    got, want, bound, edge = (np.concatenate(x) for x in list(zip(*results, strict=False))[:4])
    return _tally("spot_factor(l, ŝ, cos ψ0, p), ψ at ψ0 ± 10^-6", "the cone's edge and p = 0, 8, 10^4",
                  got, want, bound, all(r[4] for r in results), dont_care=edge,
                  note=f"{int(edge.sum())} values on the edge (within 2 dot-product errors): either side is right")


def fn_lambert_reflect(renderer, n: int, rng) -> Result:
    nn = _units(rng, n)
    third = n // 3
    side = np.cross(nn[:third], _units(rng, third))
    l = _units(rng, n)
    l[:third] = _f32(side / np.linalg.norm(side, axis=1, keepdims=True))  # n·l = 0 (to rounding)
    l[third:2 * third] = _f32(nn[third:2 * third] + 1e-7 * rng.normal(size=(third, 3)))  # n·l near 1
    l[third:2 * third] /= np.linalg.norm(l[third:2 * third], axis=1, keepdims=True)
    l = _f32(l)
    got_l = evaluate_wgsl(renderer, "lambert", nn, l).astype(np.float64)
    got_r = evaluate_wgsl(renderer, "reflect_dir", nn, l).astype(np.float64)
    got = np.concatenate([got_l, got_r.ravel()])
    want = np.concatenate([ref.lambert(nn, l), ref.reflect_dir(nn, l).ravel()])
    bound = np.concatenate([np.full(n, DOT_ERR), np.full(3 * n, 2 * DOT_ERR + 3 * EPS)])
    return _tally("lambert(n, l), reflect_dir(n, l)", "n·l = 0 and n·l → 1 exactly", got, want, bound)


FUNCTION_CASES = (fn_pow, fn_specular_power, fn_normalize, fn_attenuation, fn_spot, fn_lambert_reflect)


# A function case of more inputs runs in batches of at most this many, each drawing its random
# inputs afresh (the fixed grids and special values repeat), so 10^8 inputs fit in memory.
FUNCTION_BATCH = 1 << 20


def merge_results(parts: list[Result]) -> Result:
    """One case's figures over several batches: counts add up, maxima are maxima, and it
    passes when every batch does. A note's leading count (values on the edge) adds up too."""
    first = parts[0]
    if len(parts) == 1:
        return first
    note = first.note
    counts = [re.match(r"(\d+) ", p.note) for p in parts]
    if note and all(counts):
        note = f"{sum(int(m.group(1)) for m in counts)}{note[counts[0].end(1):]}"
    return Result(first.name, first.kind, first.what, sum(p.compared for p in parts),
                  max(p.max_abs for p in parts), max(p.max_ratio for p in parts), sum(p.nan for p in parts),
                  sum(p.inf for p in parts), all(p.passed for p in parts), note, sum(p.seconds for p in parts))


def batch_sizes(inputs: int) -> list[int]:
    """``inputs`` split into near-equal batches of at most :data:`FUNCTION_BATCH`."""
    batches = -(-inputs // FUNCTION_BATCH)
    return [inputs // batches + (i < inputs % batches) for i in range(batches)]


def render_task(renderer, name: str) -> Result:
    """One render case, its files in a folder of its own (a task may run on another host)."""
    with tempfile.TemporaryDirectory(prefix="wgshade-stability-") as tmp:
        return render_case(renderer, name, tmp)


def function_batch(renderer, case: int, batch: int, n: int, seed: int) -> Result:
    """Batch ``batch`` of function case ``case``: ``n`` values drawn from a generator of its
    own, seeded by (seed, case, batch), so any runner in any order draws the same values."""
    t0 = time.perf_counter()
    r = FUNCTION_CASES[case](renderer, n, np.random.default_rng([seed, case, batch]))
    r.seconds = time.perf_counter() - t0
    return r


def function_case(renderer, fn, inputs: int, seed: int = 1) -> Result:
    """Run one function case on ``inputs`` values, in batches (:func:`batch_sizes`)."""
    case = FUNCTION_CASES.index(fn)
    return merge_results([function_batch(renderer, case, b, n, seed) for b, n in enumerate(batch_sizes(inputs))])


def run_catalogue(renderer=None, *, inputs: int = 10 ** 6, seed: int = 1, progress=None, runner=None) -> list[Result]:
    """Every render case, then every function case with ``inputs`` values each (in batches
    of at most :data:`FUNCTION_BATCH`), on ``runner`` (default: this process, on
    ``renderer``); the results are the same on any runner."""
    runner = runner or LocalRunner(renderer=renderer)
    tasks = [Task(render_task, (name,)) for name in RENDER_CASES]
    parts = [[i] for i in range(len(tasks))]  # the tasks that make each result
    for case in range(len(FUNCTION_CASES)):
        first = len(tasks)
        tasks += [Task(function_batch, (case, b, n, seed), group=case) for b, n in enumerate(batch_sizes(inputs))]
        parts.append(list(range(first, len(tasks))))
    got: dict[int, Result] = {}
    out = []
    for i, r in runner.imap(tasks, ordered=True):
        got[i] = r
        while len(out) < len(parts) and all(j in got for j in parts[len(out)]):
            merged = merge_results([got.pop(j) for j in parts[len(out)]])
            out.append(merged)
            if progress:
                progress(merged)
    return out


def format_row(r: Result) -> str:
    """One Markdown table row (``|`` inside a cell escaped)."""
    def cell(text: str) -> str:
        return text.replace("|", "\\|")

    return (f"| {cell(r.name)} | {r.kind} | {cell(r.what)} | {r.compared} | {r.max_abs:.3g} | {r.max_ratio:.3g} | "
            f"{r.nan} | {r.inf} | {r.verdict} | {cell(r.note)} |")


HEADER = ("| case | kind | what is stiff | values compared | max abs error | max error / bound | NaN | Inf | "
          "verdict | note |\n|---|---|---|---|---|---|---|---|---|---|")


def write_outputs(results: list[Result], folder: str) -> list[str]:
    """DIR/stability.csv and DIR/stability.md, each written atomically."""


    os.makedirs(folder, exist_ok=True)
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(["case", "kind", "what", "compared", "max_abs", "max_error_over_bound", "nan", "inf", "verdict",
                "note", "seconds"])
    for r in results:
        w.writerow([r.name, r.kind, r.what, r.compared, f"{r.max_abs:.6g}", f"{r.max_ratio:.6g}", r.nan, r.inf,
                    r.verdict, r.note, f"{r.seconds:.3f}"])
    paths = [os.path.join(folder, "stability.csv"), os.path.join(folder, "stability.md")]
    with atomic_open(paths[0], "w", newline="") as f:
        f.write(buf.getvalue())
    with atomic_open(paths[1], "w", encoding="utf-8") as f:
        f.write(HEADER + "\n" + "\n".join(format_row(r) for r in results) + "\n")
    return paths
