"""The compute harness: wgshade's own WGSL lighting functions, compiled into a compute shader and
evaluated element-wise on arrays, to compare with the NumPy reference functions one by one.

Only the functions named in FUNCTIONS can be called; their WGSL comes from wgsl/lighting.wgsl
exactly as the render pipelines compose it (every feature on).
"""

from __future__ import annotations

import numpy as np

from ..shading.compose import preprocess, read_sources
from ..shading.features import Features, light_colours_struct, surface_struct
from .compute import WgslFunction, signature

# the functions that can be called (their types come from their WGSL signatures)
FUNCTIONS = ("pow_guarded", "specular_power", "lambert", "safe_normalize", "reflect_dir", "attenuation", "spot_factor")
_ALL = Features(point=True, directional=True, spot=True, attenuation=True, ambient=True, specular=True,
                model="phong", viewer="local", two_sided=True, counts=(1, 1, 1))


def _source(sources: dict[str, str]) -> str:
    """lighting.wgsl as the render pipelines compose it with every feature on, and its structs."""
    lines = preprocess(sources["lighting.wgsl"], _ALL.names(), {}, "lighting.wgsl")
    return "\n".join([light_colours_struct(_ALL).wgsl(), surface_struct(_ALL).wgsl(), *(t for t, _ in lines)])


def evaluate_wgsl(renderer, name: str, *args: np.ndarray, max_elements: int | None = None) -> np.ndarray:
    """Evaluate WGSL function ``name`` element-wise on the GPU (:mod:`wgshade.gpu.compute`).

    Parameters
    ----------
    renderer : wgshade.Renderer
        Its device and shader sources are used.
    *args : (N,) for f32 arguments, (N, 3) for vec3<f32>
        Rounded to float32 on upload.
    max_elements : int, optional
        Elements per dispatch (default :func:`compute.chunk_elements`); longer inputs run in chunks.

    Returns
    -------
    (N,) or (N, 3) float32, as the function's result type.
    """
    if name not in FUNCTIONS:
        raise ValueError(f"the harness calls {', '.join(FUNCTIONS)}, not {name}")
    source = _source(renderer.sources if renderer is not None else read_sources())
    arity = len(signature(source, name, "lighting.wgsl")[0])
    if len(args) != arity:
        raise TypeError(f"{name} takes {arity} arguments")
    fn = WgslFunction(source, name, "lighting.wgsl", renderer, {"SHININESS": 1.0})
    return fn(*args, max_elements=max_elements)
