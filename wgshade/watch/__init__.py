"""Hot reload: one reload cycle in the worker process, the watcher that drives it, and the live
page."""

from .watcher import Watcher

__all__ = ["Watcher"]
