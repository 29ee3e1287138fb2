"""The one writer: every file wgshade writes goes through here, whole or not at all.

Data goes to a temporary file in the target's folder, renamed over the target once it is
complete, so a reader sees the old file or the new one. A fault of the disk or the folder
(full, read-only, not a real folder such as ``/proc``) is an :class:`OutputError` naming the
path and the fault, and leaves no temporary file behind: the command line prints it as one
line and exits 2, as for a bad input.
"""

from __future__ import annotations

import contextlib
import os
import tempfile

from .errors import WgshadeError


class OutputError(WgshadeError, OSError):
    """A file could not be written.

    Parameters
    ----------
    path : str
        The file asked for.
    fault : str
        What the system said, e.g. ``"No space left on device"``.
    """

    def __init__(self, path: str, fault: str):
        self.path, self.fault = path, fault
        super().__init__(f"{path}: cannot write: {fault}")

    def __reduce__(self):
        return type(self), (self.path, self.fault)

    def __str__(self) -> str:
        return f"{self.path}: cannot write: {self.fault}"


def fault_of(e: OSError) -> str:
    """What an OSError says, without its errno prefix and file name."""
    return e.strerror or str(e) or type(e).__name__


def _usual_permissions(path: str) -> None:
    """mkstemp makes 0600 files; give the ones open() would (0666 less the umask)."""
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(path, 0o666 & ~umask)


@contextlib.contextmanager
def atomic_path(path: str):
    """A temporary path beside ``path``, for a library that writes to a path (OpenEXR,
    ffmpeg): renamed over ``path`` when the block completes, removed when it fails.

    Raises
    ------
    OutputError
        Where the folder or the disk refuses (an OSError inside the block included).
    """
    folder = os.path.dirname(os.path.abspath(path))
    try:
        fd, tmp = tempfile.mkstemp(prefix=".wgshade-", suffix=os.path.splitext(path)[1], dir=folder)
        os.close(fd)
    except OSError as e:
        raise OutputError(path, fault_of(e)) from None
    try:
        yield tmp
        _usual_permissions(tmp)
        os.replace(tmp, path)
    except OSError as e:
        raise OutputError(path, fault_of(e)) from None
    finally:
        with contextlib.suppress(OSError):
            if os.path.exists(tmp):
                os.unlink(tmp)


class atomic_open:
    """``open()`` for writing that leaves either the old file or the complete new one.

    Raises
    ------
    OutputError
        Where the folder or the disk refuses, when the file is made, written (an OSError in
        the ``with`` block), flushed or renamed.
    """

    def __init__(self, path: str, mode: str = "w", **kwargs):
        self.path, self.mode, self.kwargs = os.fspath(path), mode, kwargs

    def __enter__(self):
        self._paths = atomic_path(self.path)
        self.tmp = self._paths.__enter__()
        try:
            self.file = open(self.tmp, self.mode, **self.kwargs)  # noqa: SIM115 (closed in __exit__)
        except OSError as e:
            self._paths.__exit__(type(e), e, e.__traceback__)
            raise OutputError(self.path, fault_of(e)) from None
        return self.file

    def __exit__(self, kind, value, tb):
        try:
            self.file.close()
        except OSError as e:  # a full disk shows when the last buffer is flushed
            if kind is None:
                kind, value, tb = type(e), e, e.__traceback__
        if kind is not None and issubclass(kind, OSError) and not isinstance(value, OutputError):
            self._paths.__exit__(kind, value, tb)
            raise OutputError(self.path, fault_of(value)) from None
        if kind is None:
            self._paths.__exit__(None, None, None)
        else:
            self._paths.__exit__(kind, value, tb)
        return False
