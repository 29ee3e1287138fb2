"""Assertions for users' own tests: a render against the float64 reference within the
derived budget, with a message that points at the pixel, the term and the artifacts."""

from __future__ import annotations

import json
import os
import re
import tempfile
from pathlib import Path

import numpy as np

from ..gpu.device import fingerprint
from ..gpu.renderer import Renderer
from ..output import png8, write_image
from ..reference import reference as analytic_or_raster
from ..reference.budget import raster_budget
from ..reference.raster import raster_reference
from ..reference.terms import pixel_terms
from ..scene.loading import load_scene
from ..scene.model import Scene
from ..scene.validate import validate_scene
from ..verify.compare import compare_images, heatmap, pixel_verdicts
from ..writer import atomic_open

# Where artifact folders go: the plugin sets it from --wgshade-artifacts or pytest's basetemp.
ARTIFACT_ROOT: Path | None = None
_RENDERERS: dict[str | None, Renderer] = {}  # one device per process (and per shader folder)


def renderer_for(shaders: str | os.PathLike | None = None) -> Renderer:
    """This process's renderer for a shader folder (None: the built-in WGSL), made once."""
    key = None if shaders is None else os.path.abspath(shaders)
    if key not in _RENDERERS:
        _RENDERERS[key] = Renderer(shader_dir=key)
    return _RENDERERS[key]


def artifact_folder() -> Path:
    """A folder for the current test's artifacts: ROOT/<test id>, made empty."""
    root = ARTIFACT_ROOT or Path(tempfile.gettempdir()) / "wgshade-artifacts"
    test = os.environ.get("PYTEST_CURRENT_TEST", "outside-pytest").rsplit(" ", 1)[0]
    folder = root / re.sub(r"[^\w.-]+", "_", test).strip("_")[:150]
    folder.mkdir(parents=True, exist_ok=True)
    for old in folder.iterdir():
        if old.is_file():
            old.unlink()
    return folder


def _scene(scene) -> Scene:
    return validate_scene(load_scene(scene) if isinstance(scene, (str, os.PathLike)) else scene)


def _fmt(v) -> str:
    return "(" + ", ".join(f"{x:.6g}" for x in np.asarray(v, dtype=np.float64)) + ")"


def assert_matches_reference(scene, *, renderer: Renderer | None = None, shaders: str | os.PathLike | None = None,
                             mode: str = "raster", rmse: float | None = None, max_abs: float | None = None) -> None:
    """Render ``scene`` and assert it matches the float64 reference.

    Parameters
    ----------
    scene : str, os.PathLike or wgshade.Scene
        A TOML scene file or a scene built in Python.
    renderer : wgshade.Renderer, optional
        Default: this process's (the ``wgshade_renderer`` fixture's) for ``shaders``.
    shaders : str or os.PathLike, optional
        A folder of WGSL laid out like ``wgshade shaders --export``.
    mode : {"raster", "analytic"}
        "raster": every compared pixel within the derived error budget (docs/error-budget.md)
        and no coverage mismatch. "analytic": against the exact surfaces (planes, spheres),
        within the tessellation tolerances ``rmse`` and ``max_abs`` (at least one is needed).

    Raises
    ------
    AssertionError
        With the pixels over budget, the worst pixel (row, col, channel) and its GPU value,
        reference value and budget, the reference's terms there, max err/budget and the
        artifact folder (render PNG and float32, reference, error/budget heatmap).
    """
    s = _scene(scene)
    r = renderer or renderer_for(shaders)
    if renderer is not None and shaders is not None:
        raise ValueError("give renderer or shaders, not both")
    image = r.render(s)
    if mode == "analytic":
        _analytic(s, image, rmse, max_abs)
        return
    if mode != "raster":
        raise ValueError(f"mode must be 'raster' or 'analytic', got {mode!r}")
    res = raster_reference(s)
    budget = raster_budget(s, res.meshes, res.fragments)
    dont_care = res.fragments.dont_care
    c = compare_images(image, res.image, budget, dont_care)
    if c.over_budget == 0 and c.coverage_mismatches == 0:
        return
    ratio_px, bad_px = pixel_verdicts(image, res.image, budget, dont_care)
    folder = _artifacts(image, res.image, heatmap=heatmap(ratio_px, bad_px, dont_care))
    lines = [f"{c.over_budget} pixel channels over budget and {c.coverage_mismatches} coverage mismatches "
             f"of {c.compared} compared pixels (max err/budget {c.max_budget_ratio:.3g})",
             f"scene {s.source}, shaders {r.shader_dir}"]
    care = ~dont_care & (res.image[..., 3] == 1.0) & (image[..., 3] == 1.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(care[..., None], np.abs(image[..., :3] - res.image[..., :3]) / budget, 0.0)
    ratio = np.nan_to_num(ratio, nan=np.inf)
    if care.any() and ratio.max() > 1.0:
        row, col, ch = np.unravel_index(int(np.argmax(ratio)), ratio.shape)
        lines.append(f"worst pixel (row {row}, col {col}) channel {'RGB'[ch]}: GPU {image[row, col, ch]:.7g}, "
                     f"reference {res.image[row, col, ch]:.7g}, budget {budget[row, col, ch]:.3g} "
                     f"({ratio[row, col, ch]:.3g}× the budget)")
        lines.append(f"reference terms at (row {row}, col {col}), RGB:")
        lines.extend(f"  {name}: {_fmt(v)}" for name, v in pixel_terms(s, res, row, col))
    else:
        bad = np.argwhere(~dont_care & (image[..., 3] != res.image[..., 3]))
        if len(bad):
            row, col = bad[0]
            lines.append(f"first coverage mismatch (row {row}, col {col}): GPU alpha {image[row, col, 3]:g}, "
                         f"reference {res.image[row, col, 3]:g}")
    lines.append(f"artifacts: {folder}")
    raise AssertionError("\n".join(lines))


def _analytic(s: Scene, image: np.ndarray, rmse: float | None, max_abs: float | None) -> None:
    if rmse is None and max_abs is None:
        raise ValueError("mode='analytic' compares with the exact surfaces: give rmse= and/or max_abs=")
    exact = analytic_or_raster(s, mode="analytic")
    both = (exact[..., 3] == 1.0) & (image[..., 3] == 1.0)
    err = np.abs(image[..., :3].astype(np.float64) - exact[..., :3])[both]
    got_rmse = float(np.sqrt(np.mean(err ** 2))) if err.size else 0.0
    got_max = float(err.max()) if err.size else 0.0
    faults = []
    if rmse is not None and got_rmse > rmse:
        faults.append(f"rmse {got_rmse:.3g} > {rmse:.3g}")
    if max_abs is not None and got_max > max_abs:
        faults.append(f"max abs {got_max:.3g} > {max_abs:.3g}")
    if faults:
        folder = _artifacts(image, exact)
        raise AssertionError(f"against the exact surfaces, {both.sum()} pixels: {', '.join(faults)}\n"
                             f"artifacts: {folder}")


def _artifacts(image: np.ndarray, ref: np.ndarray, ref_name: str = "reference", **extra: np.ndarray) -> Path:
    """render.png and render.npy (float32), ``ref_name``.npy (its own dtype) and .png, and each
    ``extra`` uint8 RGB picture as NAME.png: the current test's artifact folder."""
    folder = artifact_folder()
    write_image(str(folder / "render.png"), image)
    write_image(str(folder / "render.npy"), image)
    write_image(str(folder / f"{ref_name}.npy"), ref, dtype=ref.dtype)
    write_image(str(folder / f"{ref_name}.png"), ref)
    for name, rgb in extra.items():
        with atomic_open(str(folder / f"{name}.png"), "wb") as f:
            f.write(png8(rgb))
    return folder


# --- goldens, for what has no analytic answer ----------------------------------------------------

UPDATE_GOLDENS = False  # --wgshade-update
CURRENT_TEST: Path | None = None  # the running test's file (the plugin sets it)
# what must match for two renders to be comparable bit for bit (fingerprint's keys)
_SAME_MACHINE = ("adapter", "backend", "driver", "vector_width", "cpu_vendor", "cpu_model",
                 "LP_NATIVE_VECTOR_WIDTH", "GALLIUM_OVERRIDE_CPU_CAPS")


def golden_path(name: str) -> Path:
    """``<test folder>/<test module>/<name>.npy``: next to the test file, in a folder named after
    the test module (the metadata beside it as ``<name>.json``).

    Parameters
    ----------
    name : str
        Letters, digits, ``.``, ``-`` and ``_``.

    Returns
    -------
    pathlib.Path
    """
    if not re.fullmatch(r"[\w.-]+", name):
        raise ValueError(f"a golden's name is letters, digits, '.', '-' and '_', got {name!r}")
    test = CURRENT_TEST
    if test is None:
        raise RuntimeError("assert_matches_golden runs inside a pytest test (with the wgshade plugin)")
    return test.parent / test.stem / f"{name}.npy"


def _write_golden(path: Path, image: np.ndarray, made: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_open(str(path), "wb") as f:
        np.save(f, np.ascontiguousarray(image, dtype=np.float32))
    with atomic_open(str(path.with_suffix(".json")), "w", encoding="utf-8") as f:
        json.dump(made, f, indent=2, sort_keys=True)
        f.write("\n")


def assert_matches_golden(scene, name: str, *, atol: float, rtol: float, max_bad_fraction: float = 0.0,
                          renderer: Renderer | None = None, shaders: str | os.PathLike | None = None) -> None:
    """Render ``scene`` and compare it with a stored float32 golden image.

    A pixel is bad when any channel misses ``|GPU − golden| ≤ atol + rtol·|golden|``; the
    test fails when more than ``max_bad_fraction`` of the pixels are bad. Goldens live next to
    the test file (:func:`golden_path`) with a JSON record of how they were made (adapter,
    driver and Mesa version, CPU, llvmpipe's vector width, wgshade and wgpu versions). A missing
    golden is written and the test fails, saying so; ``--wgshade-update`` rewrites goldens.

    Parameters
    ----------
    scene : str, os.PathLike or Scene
        A TOML file or a scene.
    name : str
        The golden's name (:func:`golden_path`).
    atol, rtol : float
        The tolerance of each channel.
    max_bad_fraction : float, optional
        The share of pixels allowed over it.
    renderer : Renderer, optional
        Default: the plugin's session renderer, or a new one.
    shaders : str or os.PathLike, optional
        A folder of WGSL files to render with instead of the built-in ones.

    Raises
    ------
    AssertionError
        Over the tolerance (the message says whether the golden came from another driver or
        CPU than this run), or a golden just written.
    """
    if renderer is not None and shaders is not None:
        raise ValueError("give renderer or shaders, not both")
    if atol < 0 or rtol < 0 or not 0 <= max_bad_fraction <= 1:
        raise ValueError("atol and rtol must be ≥ 0 and max_bad_fraction in [0, 1]")
    r = renderer or renderer_for(shaders)
    image = r.render(_scene(scene))
    made = fingerprint(r.adapter)
    path = golden_path(name)
    if UPDATE_GOLDENS:
        _write_golden(path, image, made)
        return
    if not path.exists():
        _write_golden(path, image, made)
        raise AssertionError(f"golden {path} did not exist: written from this run (check it in, then run again)")
    golden = np.load(path)
    then = json.loads(path.with_suffix(".json").read_text(encoding="utf-8")) if path.with_suffix(".json").exists() else {}
    differs = [k for k in _SAME_MACHINE if then.get(k) != made.get(k)]
    origin = ("the golden was made on this driver and CPU" if not differs else
              "the golden came from another driver or CPU than this run: " +
              "; ".join(f"{k} {then.get(k, '?')!r} there, {made.get(k)!r} here" for k in differs))
    if golden.shape != image.shape:
        raise AssertionError(f"golden {path} is {golden.shape}, the render {image.shape}; {origin}")
    err = np.abs(image.astype(np.float64) - golden)
    tol = atol + rtol * np.abs(golden.astype(np.float64))
    bad_px = (err > tol).any(axis=2)
    fraction = float(bad_px.mean())
    if fraction <= max_bad_fraction:
        return
    folder = _artifacts(image, golden, "golden")
    row, col, ch = np.unravel_index(int(np.argmax(err / np.maximum(tol, 1e-300))), err.shape)
    raise AssertionError(
        f"{int(bad_px.sum())} of {bad_px.size} pixels ({fraction:.3%}) differ from golden {path} by more than "
        f"atol {atol:g} + rtol {rtol:g}·|golden| (allowed {max_bad_fraction:.3%})\n"
        f"worst pixel (row {row}, col {col}) channel {'RGBA'[ch]}: GPU {image[row, col, ch]:.7g}, "
        f"golden {golden[row, col, ch]:.7g}\n{origin}\nartifacts: {folder}")


__all__ = ["assert_matches_golden", "assert_matches_reference", "golden_path", "pixel_terms", "renderer_for"]
