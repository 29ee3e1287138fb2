"""`wgshade watch`: re-render on every save, with the error against the reference.

The watcher watches folders, not files (editors save by writing a temporary file
and renaming it over the original), filters for the inputs, and renders in a
worker process that holds the one long-lived device: a shader that crashes the
native layer ends the worker, which is restarted, and the watcher keeps running.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import sys
import threading
import time
from typing import Callable

from ..errors import DeviceError, SceneError
from ..output import check_output_path
from ..shading.compose import SHADER_FILES
from .reload import Outcome, referenced_files, take_snapshot, what_changed, worker_main
from .serve import LiveServer, LiveState

DEBOUNCE_MS = 300  # the longest a burst of saves is gathered into one render
STEP_MS = 30  # quiet time that ends a burst
POLL_MS = 500  # with no event for this long, the inputs are checked anyway


def _signal_name(code: int | None) -> str:
    if code is not None and code < 0:
        try:
            return signal.Signals(-code).name
        except ValueError:
            pass
    return f"exit code {code}"


class _Worker:
    """A render worker process and the pipe to it."""

    def __init__(self, target: Callable, out: str, heatmap: str | None):
        ctx = multiprocessing.get_context("spawn")  # no inherited wgpu state
        self.conn, child = ctx.Pipe()
        self.process = ctx.Process(target=target, args=(child, out, heatmap), name="wgshade-render", daemon=True)
        self.process.start()
        child.close()
        try:
            kind, text = self.conn.recv()
        except EOFError:
            self.process.join(5)
            raise DeviceError(f"the render worker ended on start ({_signal_name(self.process.exitcode)})") from None
        if kind == "fatal":
            self.close()
            raise DeviceError(text)
        self.adapter = text

    def run(self, job) -> Outcome | None:
        """The job's outcome, or None when the worker died doing it."""
        try:
            self.conn.send(job)
            kind, outcome = self.conn.recv()
            return outcome
        except (EOFError, BrokenPipeError, ConnectionResetError):
            self.process.join(5)
            return None

    def close(self) -> None:
        try:
            self.conn.send(None)
        except (BrokenPipeError, OSError):
            pass
        self.process.join(3)
        if self.process.is_alive():
            self.process.kill()
            self.process.join(3)
        self.conn.close()


class Watcher:
    """Watch a scene, the files it references and a shader folder; re-render on change.

    Parameters
    ----------
    scene : str
        The TOML scene file.
    out : str
        The image to replace atomically after each good render (.png or .npy).
    shader_dir : str, optional
        A folder of WGSL files (``wgshade shaders --export``) to use and watch.
    heatmap : str, optional
        Also write the error / budget heatmap there (PNG).
    serve : int, optional
        Serve the live page on 127.0.0.1 at this port (0: any free port).
    echo : callable, optional
        ``echo(text, error)`` prints a status line or an error (default: stdout/stderr).
    worker : callable, optional
        The worker process's main function (default :func:`wgshade.reload.worker_main`).
    """

    def __init__(self, scene: str, out: str, *, shader_dir: str | None = None, heatmap: str | None = None,
                 serve: int | None = None, echo: Callable[[str, bool], None] | None = None,
                 worker: Callable = worker_main, debounce_ms: int = DEBOUNCE_MS, step_ms: int = STEP_MS):
        self.scene = os.path.abspath(scene)
        self.out = os.path.abspath(out)
        self.shader_dir = os.path.abspath(shader_dir) if shader_dir is not None else None
        self.heatmap = os.path.abspath(heatmap) if heatmap else None
        self.echo = echo or _print
        self.debounce_ms, self.step_ms = debounce_ms, step_ms
        self._target = worker
        self._worker: _Worker | None = None
        self._digests: dict[str, str] | None = None
        self._files: list[str] = []
        self.restarts = 0
        self.refreshes = 0  # refresh() calls completed, changed inputs or not
        self._refreshed = threading.Condition()
        self.last: Outcome | None = None
        self.live = self.server = None
        if serve is not None:

            self.live = LiveState()
            self.server = LiveServer(self.live, serve)

    # --- the worker -------------------------------------------------------------------------

    def start(self) -> None:
        """Start the render worker (creates the device)."""
        if self._worker is None:
            self._worker = _Worker(self._target, self.out, self.heatmap)

    def _run(self, job) -> Outcome:
        for _attempt in (1, 2):
            self.start()
            outcome = self._worker.run(job)
            if outcome is not None:
                return outcome
            code = self._worker.process.exitcode
            self._worker.close()
            self._worker = None
            self.restarts += 1
            self.echo(f"the render worker died ({_signal_name(code)}); restarting it", True)
        return Outcome(False, f"{self.scene}: error: the render worker crashed twice on this input "
                              f"({_signal_name(code)}); the last good image stays")

    # --- one refresh ------------------------------------------------------------------------

    def refresh(self) -> Outcome | None:
        """Snapshot the inputs and, if any content changed, render; None when nothing did."""
        try:
            return self._refresh()
        finally:
            with self._refreshed:
                self.refreshes += 1
                self._refreshed.notify_all()

    def wait_refreshes(self, count: int, timeout: float) -> bool:
        """Wait until ``count`` refreshes have completed in all (False on timeout): once two
        more than were done at some moment have, the inputs as they were then have been seen."""
        with self._refreshed:
            return self._refreshed.wait_for(lambda: self.refreshes >= count, timeout)

    def _refresh(self) -> Outcome | None:
        snap = take_snapshot(self.scene, self.shader_dir)
        if snap.scene is not None:
            self._files = referenced_files(self.scene, snap.scene)
        digests = snap.digests()
        if digests == self._digests:
            return None  # a touch, or a save of the same text: no recompile
        changed = what_changed(self._digests, digests)
        self._digests = digests
        outcome = self._run((snap, changed))
        self._report(outcome)
        return outcome

    def _report(self, outcome: Outcome) -> None:
        self.last = outcome
        self.echo(outcome.line, not outcome.ok)
        if self.live is not None:
            if outcome.ok:
                self.live.update(status=outcome.line, error="", png=outcome.png, heatmap=outcome.heatmap)
            else:
                self.live.update(error=outcome.line)

    # --- watching ---------------------------------------------------------------------------

    def watched(self) -> tuple[list[str], set[str]]:
        """The folders to watch and the files in them that count."""
        files = {os.path.realpath(p) for p in [self.scene, *self._files]}
        if self.shader_dir is not None:
            files |= {os.path.realpath(os.path.join(self.shader_dir, n)) for n in SHADER_FILES}
        folders = sorted({os.path.dirname(p) for p in files if os.path.isdir(os.path.dirname(p))})
        return folders, files

    def run(self, stop: threading.Event | None = None) -> None:
        """Render, then re-render on every change until ``stop`` is set (or Ctrl-C)."""
        import watchfiles  # noqa: PLC0415 (heavy: imported where first needed)

        self.start()
        self.refresh()
        while stop is None or not stop.is_set():
            folders, files = self.watched()
            # yield_on_timeout: a quiet spell also refreshes (which costs a read and a hash when
            # nothing changed), so a save between the first render and the watch's start, or
            # one the OS failed to report, still shows within POLL_MS
            for _changes in watchfiles.watch(*folders, watch_filter=lambda _c, p, files=files: os.path.realpath(p) in files,
                                             debounce=self.debounce_ms, step=self.step_ms, stop_event=stop,
                                             rust_timeout=POLL_MS, yield_on_timeout=True, raise_interrupt=True):
                self.refresh()
                if self.watched() != (folders, files):
                    break  # the scene now references files elsewhere: watch again
            else:
                return  # stopped

    def close(self) -> None:
        """Stop the worker and the server."""
        if self._worker is not None:
            self._worker.close()
            self._worker = None
        if self.server is not None:
            self.server.close()
            self.server = None


def _print(text: str, error: bool) -> None:
    stamp = time.strftime("%H:%M:%S")
    print(f"{stamp} {text}", file=sys.stderr if error else sys.stdout, flush=True)


def check_args(scene: str, out: str, shader_dir: str | None) -> None:
    """Usage faults that end ``wgshade watch`` at once (exit 2)."""

    if not os.path.isfile(scene):
        raise SceneError("no such scene file", file=scene)
    check_output_path(out)
    if shader_dir is not None:
        if not os.path.isdir(shader_dir):
            raise SceneError(f"{shader_dir} is not a folder (make one with: wgshade shaders --export DIR)",
                             key="--shaders", file=shader_dir)
        missing = [n for n in SHADER_FILES if not os.path.isfile(os.path.join(shader_dir, n))]
        if missing:
            raise SceneError(f"missing {', '.join(missing)} (wgshade shaders --export DIR writes them)",
                             key="--shaders", file=shader_dir)

