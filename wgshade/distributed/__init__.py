"""Where the tasks of a batch, a frame sequence, a sweep or a stability catalogue run.

:class:`LocalRunner` runs them in this process on one :class:`~wgshade.Renderer` (the default,
which imports nothing of Dask); :func:`dask_runner` runs them on a Dask distributed cluster,
with one long-lived Renderer per worker (``pip install 'wgshade[dask]'``).
"""

from __future__ import annotations

from .frames import render_frames
from .local import LocalRunner, Task, runner_for

__all__ = ["LocalRunner", "Task", "render_frames", "runner_for"]
