"""Policies: self-describing ONNX files, observation terms, the two runner tiers.

* :mod:`bar.policy.metadata` — PolicyMetadata, stored under ``bar.policy.v1``;
* :mod:`bar.policy.readers` — bar's key, mjlab's comma-separated keys, JSON-valued keys;
* :mod:`bar.policy.terms` and :mod:`bar.policy.observation` — observation terms (a
  registry: :func:`register_term`, entry-point group ``bar.observation_terms``) and packing;
* :mod:`bar.policy.onnx_model` and :mod:`bar.policy.engine` — the session and one step;
* :mod:`bar.policy.runner` — the out-of-process runner (``bar policy run``) and
  :mod:`bar.policy.piano` its piano subclass.

Heavy imports (onnx, onnxruntime, zenoh) happen in those modules, not here.
"""

from bar.policy.base import ConstantHoldPolicy, Policy
from bar.policy.errors import PolicyError
from bar.policy.metadata import METADATA_KEY, ObservationTermSpec, PolicyMetadata
from bar.policy.terms import Frame, ObservationTerm, TermContext, known_terms, register_term

__all__ = [
    "METADATA_KEY",
    "ConstantHoldPolicy",
    "Frame",
    "ObservationTerm",
    "ObservationTermSpec",
    "Policy",
    "PolicyError",
    "PolicyMetadata",
    "TermContext",
    "known_terms",
    "register_term",
]
