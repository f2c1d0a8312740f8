"""The policy package's error: a policy that cannot be used, said in words."""

from __future__ import annotations

from bar.errors import BarError


class PolicyError(BarError):
    """A policy file, its metadata or its inputs cannot be used as they are."""
