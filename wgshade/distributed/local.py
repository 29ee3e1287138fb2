"""The in-process runner every command uses unless told ``--workers``/``--scheduler``."""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from typing import Any

from ..errors import UsageError
from ..gpu.renderer import Renderer
from .tasks import Task


class LocalRunner:
    """Runs tasks one after another in this process, on one renderer made when first needed.

    Parameters
    ----------
    shader_dir : str, optional
        WGSL files to use instead of the built-in ones.
    renderer : Renderer, optional
        An existing renderer to run on (then ``shader_dir`` is not used).
    """

    workers = 1

    def __init__(self, *, shader_dir: str | None = None, renderer: Renderer | None = None):
        self.shader_dir = shader_dir
        self._renderer = renderer

    @property
    def renderer(self) -> Renderer:
        if self._renderer is None:
            self._renderer = Renderer(shader_dir=self.shader_dir)
        return self._renderer

    @property
    def where(self) -> str:
        return f"this process ({self.renderer.adapter_description})"

    def imap(self, tasks: Iterable[Task], *, ordered: bool = True,
             keep_lost: bool = False) -> Iterator[tuple[int, Any]]:
        """``(index, result)`` of every task, as each completes (here, always in order; no
        task is lost in this process, so ``keep_lost`` changes nothing)."""
        for i, t in enumerate(tasks):
            yield i, t.fn(self.renderer, *t.args)

    def close(self) -> None:
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def runner_for(*, workers: int | None = None, scheduler: str | None = None, shader_dir: str | None = None,
               command: str = ""):
    """The runner a command line asks for: a local Dask cluster of ``workers`` processes, the
    cluster at ``scheduler``, or (neither) this process, with no Dask import."""
    if workers is not None and scheduler is not None:
        raise UsageError("give --workers or --scheduler, not both", option="--scheduler", command=command)
    if workers is None and scheduler is None:
        return LocalRunner(shader_dir=shader_dir)
    if workers is not None and workers < 1:
        raise UsageError(f"must be at least 1, got {workers}", option="--workers", command=command)
    try:
        from .cluster import DaskRunner  # noqa: PLC0415 (Dask only when a cluster is asked for)
    except ImportError as e:
        option = "--workers" if workers is not None else "--scheduler"
        raise UsageError(f"needs Dask distributed ({e.name} is missing): pip install 'wgshade[dask]'",
                         option=option, command=command) from None
    return DaskRunner(workers=workers, scheduler=scheduler, shader_dir=shader_dir, command=command)
