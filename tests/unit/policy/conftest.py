"""Fixtures for the policy tests."""

from .real_policies import holosoma_models

__all__ = ["holosoma_models"]
