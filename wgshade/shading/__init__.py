"""Shading: what a scene needs (its features and pipeline keys), the one declaration of every
uniform struct, and the WGSL composed from ``wgsl/`` with only those features."""

from .compose import compose, read_sources
from .features import Features, PipelineKey, pipeline_keys, scene_features

__all__ = ["Features", "PipelineKey", "compose", "pipeline_keys", "read_sources", "scene_features"]
