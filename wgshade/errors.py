"""The typed error hierarchy: every fault a user can cause is a WgshadeError."""

from __future__ import annotations


class WgshadeError(Exception):
    """Base class of every error wgshade raises on purpose."""


class SceneError(WgshadeError, ValueError):
    """A scene (file or Python object) is invalid.

    Parameters
    ----------
    file : str
        The scene file, or ``"<scene>"`` for a scene built in Python.
    key : str
        Dotted path of the offending key, e.g. ``"light[2].position"``.
    fault : str
        What is wrong with it.
    """

    def __init__(self, fault: str, *, key: str = "", file: str = "<scene>"):
        self.file = file
        self.key = key
        self.fault = fault
        super().__init__(self.line())

    def __reduce__(self):  # pickled whole: a Dask worker's error reaches the client unchanged
        return _rebuild, (type(self), (self.fault,), {"key": self.key, "file": self.file})

    def line(self) -> str:
        where = f"{self.file}: {self.key}" if self.key else self.file
        return f"{where}: {self.fault}"

    def __str__(self) -> str:
        return self.line()

    def within(self, prefix: str = "", file: str | None = None) -> "SceneError":
        """The same fault with the key nested under ``prefix`` and/or a file name."""
        key = ".".join(p for p in (prefix, self.key) if p).replace(".[", "[")
        return SceneError(self.fault, key=key, file=file if file is not None else self.file)


class FileError(SceneError):
    """A fault in a file the scene refers to (an MTL library, an OBJ's line), named at that
    file and line (``file`` is ``PATH:LINE``): nesting it under the scene's keys keeps it so."""

    def within(self, prefix: str = "", file: str | None = None) -> "FileError":
        return self


class UsageError(WgshadeError, ValueError):
    """A command line that cannot run as given (a missing or bad option), not a bad file.

    Parameters
    ----------
    fault : str
        What is wrong.
    option : str
        The option, e.g. ``"--inputs"``.
    command : str
        The subcommand, e.g. ``"stability"``.
    """

    def __init__(self, fault: str, *, option: str = "", command: str = ""):
        self.fault, self.option, self.command = fault, option, command
        super().__init__(self.line())

    def __reduce__(self):
        return _rebuild, (type(self), (self.fault,), {"option": self.option, "command": self.command})

    def line(self) -> str:
        where = " ".join(w for w in (self.command, self.option) if w)
        return f"{where}: {self.fault}" if where else self.fault

    def __str__(self) -> str:
        return self.line()


class Terminated(BaseException):
    """SIGTERM, raised where the process was, so that what it was writing is cleaned up as
    after Ctrl-C (a BaseException, as KeyboardInterrupt is: no ``except Exception`` takes it)."""


class DeviceError(WgshadeError):
    """No usable adapter or device (e.g. lavapipe is not installed)."""


class ShaderError(WgshadeError):
    """WGSL failed to compile; ``path``, ``line`` and ``col`` locate it where known."""

    def __init__(self, message: str, *, path: str = "", line: int = 0, col: int = 0, raw: str = ""):
        self.path, self.line, self.col, self.raw = path, line, col, raw
        super().__init__(message)

    def __reduce__(self):
        return _rebuild, (type(self), self.args, {"path": self.path, "line": self.line, "col": self.col,
                                                  "raw": self.raw})


def _rebuild(cls, args: tuple, kwargs: dict) -> WgshadeError:
    return cls(*args, **kwargs)
