"""The pixel inspector: one pixel's GPU value, its reference, its budget, and the reference's
terms and vectors that make it up (``wgshade.inspect``, ``wgshade inspect``)."""

from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np

from ..errors import SceneError
from ..gpu.renderer import Renderer
from ..reference.budget import raster_budget
from ..reference.raster import raster_reference
from ..reference.terms import pixel_terms, pixel_vectors
from ..scene.loading import load_scene
from ..scene.model import Scene
from ..scene.validate import validate_scene


@dataclass
class Inspection:
    """What one pixel holds.

    Attributes
    ----------
    row, col : int
        The pixel; row 0 is the top.
    gpu : (4,) float32
        The GPU's linear RGBA.
    reference : (4,) float64
        The raster reference's.
    budget : (4,) float64
        The derived error bound of each channel (0 for alpha, which must be equal); for the
        background, the clear colour's rounding to float32.
    ratio : float
        max |gpu − reference| / budget over RGB (0 where the budget allows nothing and nothing
        differs); ≤ 1 is within the budget.
    dont_care : bool
        Within the rasterization margin of an edge or a depth tie: not compared.
    covered : bool
        A surface covers the pixel's centre (in the reference).
    obj, tri : int
        The object's index and its triangle's, −1 for the background.
    terms : dict of str to (3,) float64
        Emission plus global ambient, and each light's ambient, diffuse and specular: they
        add up to the reference's RGB. The background's colour alone where nothing is drawn.
    vectors : dict
        :func:`wgshade.reference.terms.pixel_vectors`: P, n, v and each light's l, n·l, r·v
        or n·h, attenuation and spot factor; empty for the background.
    """

    row: int
    col: int
    gpu: np.ndarray
    reference: np.ndarray
    budget: np.ndarray
    ratio: float
    dont_care: bool
    covered: bool
    obj: int
    tri: int
    terms: dict = field(default_factory=dict)
    vectors: dict = field(default_factory=dict)

    def lines(self) -> list[str]:
        """The inspection as lines of text, as ``wgshade inspect`` prints it."""
        def rgb(v) -> str:
            return "(" + ", ".join(f"{x:.7g}" for x in v) + ")"

        what = f"object {self.obj}, triangle {self.tri}" if self.covered else "background"
        out = [f"pixel (row {self.row}, col {self.col}): {what}" + (" (don't care)" if self.dont_care else ""),
               f"  GPU {rgb(self.gpu)}", f"  reference {rgb(self.reference)}", f"  budget {rgb(self.budget[:3])}",
               f"  error / budget {self.ratio:.3g}"]
        out += [f"  {name}: {rgb(v)}" for name, v in self.terms.items()]
        if self.vectors:
            out.append(f"  P {rgb(self.vectors['position'])}, n {rgb(self.vectors['normal'])}, "
                       f"v {rgb(self.vectors['to_viewer'])}")
            for i, light in enumerate(self.vectors["lights"]):
                shine = f"r·v {light['r_dot_v']:.7g}" if "r_dot_v" in light else f"n·h {light['n_dot_h']:.7g}"
                out.append(f"  light[{i}] ({light['type']}): l {rgb(light['to_light'])}, n·l {light['n_dot_l']:.7g}, "
                           f"{shine}, attenuation {light['attenuation']:.7g}, spot {light['spot']:.7g}")
        return out


def inspect(scene: Scene | str | os.PathLike, row: int, col: int, *, renderer: Renderer | None = None,
            shaders: str | os.PathLike | None = None) -> Inspection:
    """Look into one pixel of ``scene``: the GPU's value, the reference's, the budget, and the
    reference's terms and vectors there.

    Parameters
    ----------
    scene : Scene, or str or os.PathLike
        A scene, or a TOML scene file.
    row, col : int
        The pixel, row 0 at the top.
    renderer : Renderer, optional
        The device to render on (default: a new one, with ``shaders``).
    shaders : str or os.PathLike, optional
        A folder of WGSL files to render with instead of the built-in ones.

    Returns
    -------
    Inspection

    Raises
    ------
    SceneError
        An invalid scene, or a pixel outside the image (at ``row`` or ``col``).
    """
    s = validate_scene(load_scene(scene) if isinstance(scene, (str, os.PathLike)) else scene)
    w, h = s.render.width, s.render.height
    for name, value, size in (("row", row, h), ("col", col, w)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not 0 <= value < size:
            raise SceneError(f"must be an integer in [0, {size}), got {value!r}", key=name, file=s.source)
    renderer = renderer or Renderer(shader_dir=shaders)
    gpu = np.array(renderer.render(s)[row, col])
    res = raster_reference(s)
    ref = res.image[row, col]
    f = res.fragments
    if f.covered[row, col]:
        budget = np.append(raster_budget(s, res.meshes, f)[row, col], 0.0)
    else:  # the background: the clear colour, rounded once to float32 (verify.compare)
        budget = np.append(2.0 ** -24 * np.abs(ref[:3]), 0.0)
    err = np.abs(gpu[:3].astype(np.float64) - ref[:3])
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = float(np.max(np.where(err == 0.0, 0.0, err / budget[:3])))
    covered = bool(f.covered[row, col])
    if covered:
        terms = dict(pixel_terms(s, res, row, col))
        vectors = pixel_vectors(s, res, row, col)
    else:
        terms, vectors = {"background": np.asarray(s.render.background, dtype=np.float64)}, {}
    return Inspection(int(row), int(col), gpu, ref, budget, ratio, bool(f.dont_care[row, col]), covered,
                      int(f.obj[row, col]), int(f.tri[row, col]), terms, vectors)
