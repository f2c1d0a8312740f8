"""Policies: the Policy protocol and its implementations."""

from bar.policy.base import ConstantHoldPolicy, Policy

__all__ = ["ConstantHoldPolicy", "Policy"]
