"""Verification: the GPU against the reference within the derived budget, error against run
time (the sweep), and the stability catalogue of stiff and extreme cases."""

from .compare import Comparison, check

__all__ = ["Comparison", "check"]
