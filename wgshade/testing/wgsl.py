"""WGSL functions tested against a float64 reference under a stated bound: the user-facing
``wgsl_function`` (this process's renderer by default) and :func:`assert_wgsl_close`."""

from __future__ import annotations

from typing import Callable

import numpy as np

from ..gpu.compute import WgslFunction
from ..gpu.compute import wgsl_function as _compile
from .asserts import renderer_for


def wgsl_function(source_or_path, name: str, *, renderer=None, constants: dict | None = None) -> WgslFunction:
    """A callable that evaluates the WGSL function ``name`` element-wise on NumPy arrays
    (:func:`wgshade.gpu.compute.wgsl_function`), on this process's renderer by default.

    Parameters
    ----------
    source_or_path : str or os.PathLike
        A ``.wgsl`` file, or WGSL text. The whole source is compiled, so the helper functions,
        constants and structs the function uses come with it; its own entry points and
        bindings stay (the harness binds group 3).
    name : str
        The function: its arguments and return type may be f32, i32, u32, bool or vec2/3/4
        of them.
    constants : dict, optional
        Values for the source's ``override`` constants.

    Raises
    ------
    ShaderError
        No such function, an unsupported type, or WGSL that does not compile: at the file and
        line.
    """
    return _compile(source_or_path, name, renderer=renderer or renderer_for(None), constants=constants)


def ulp32(x: np.ndarray) -> np.ndarray:
    """The spacing of float32 at |x| (the smallest normal's spacing below it).

    Parameters
    ----------
    x : array_like
        Any shape.

    Returns
    -------
    ndarray of float64, the shape of ``x``
    """
    a = np.abs(np.asarray(x, dtype=np.float64)).astype(np.float32)
    a = np.maximum(a, np.finfo(np.float32).tiny)
    return (np.nextafter(a, np.float32(np.inf)) - a).astype(np.float64)


def assert_wgsl_close(fn: Callable, reference: Callable, inputs, *, ulp: float | None = None,
                      rtol: float | None = None, atol: float | None = None) -> None:
    """Assert ``fn(*inputs)`` (a :func:`wgsl_function`) matches ``reference(*inputs)`` (float64
    NumPy) within ``ulp`` units in the last place of float32, and/or ``atol + rtol·|ref|``.

    The inputs are rounded to float32 first, for both: the bound is then the function's own.
    A value passes when it is within ``ulp`` ULP or within ``atol + rtol·|ref|`` (the absolute
    part covers results near 0, where a ULP is tiny); NaN and Inf must agree exactly.

    Parameters
    ----------
    fn : callable
        The WGSL function, from :func:`wgsl_function`.
    reference : callable
        The same formula in float64 NumPy, vectorized: vec3 arguments as (N, 3), f32 as (N,).
    inputs : tuple of ndarray
        The arguments, one array per parameter.
    ulp, rtol, atol : float, optional
        The tolerance; at least one.

    Raises
    ------
    AssertionError
        With the count of failing values, the worst input, both outputs and the error in ULP.
    """
    if ulp is None and rtol is None and atol is None:
        raise ValueError("give a bound: ulp=, rtol= and/or atol=")
    inputs = tuple(inputs) if isinstance(inputs, (tuple, list)) else (inputs,)
    rounded = tuple(np.asarray(a).astype(np.float32) if np.asarray(a).dtype.kind == "f" else np.asarray(a)
                    for a in inputs)
    got = np.asarray(fn(*rounded))
    want = np.asarray(reference(*(a.astype(np.float64) if a.dtype.kind == "f" else a for a in rounded)),
                      dtype=np.float64)
    if want.shape != got.shape:
        raise AssertionError(f"the reference returns shape {want.shape}, the WGSL function {got.shape}")
    g = got.astype(np.float64)
    err = np.abs(g - want)
    in_ulp = err / ulp32(want)
    ok = np.zeros(err.shape, bool)
    if ulp is not None:
        ok |= in_ulp <= ulp
    if rtol is not None or atol is not None:
        ok |= err <= (atol or 0.0) + (rtol or 0.0) * np.abs(want)
    same_special = (np.isnan(g) & np.isnan(want)) | (np.isinf(g) & (g == want))
    ok = (ok & np.isfinite(g) & np.isfinite(want)) | same_special
    if ok.all():
        return
    score = np.where(ok, -1.0, np.nan_to_num(in_ulp, nan=np.inf, posinf=np.inf))
    flat = int(np.argmax(score.reshape(score.shape[0], -1).max(axis=1))) if score.ndim > 1 else int(np.argmax(score))
    shown = ", ".join(f"{np.asarray(a)[flat] if np.asarray(a).ndim else a!r}" for a in rounded)
    bounds = ", ".join(f"{k} {v:g}" for k, v in (("ulp", ulp), ("rtol", rtol), ("atol", atol)) if v is not None)
    raise AssertionError(
        f"{int((~ok).sum())} of {ok.size} values miss the bound ({bounds})\n"
        f"worst input [{flat}]: ({shown})\n  WGSL      {got[flat]!r}\n  reference {want[flat]!r}\n"
        f"  error {np.max(err[flat]):.3g} = {np.max(in_ulp[flat]):.3g} ULP of float32")
