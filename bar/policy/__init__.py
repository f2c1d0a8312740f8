"""Policies: self-describing ONNX files, observation terms, the two runner tiers.

* :mod:`bar.policy.metadata` — PolicyMetadata, stored under ``bar.policy.v1``;
* :mod:`bar.policy.readers` — bar's key, mjlab's comma-separated keys, JSON-valued keys;
* :mod:`bar.policy.terms` and :mod:`bar.policy.observation` — observation terms (a
  registry: :func:`register_term`, entry-point group ``bar.observation_terms``) and packing;
* :mod:`bar.policy.onnx_model` and :mod:`bar.policy.engine` — the session and one step;
* :mod:`bar.policy.runner_spec`, :mod:`bar.policy.runner_target` and
  :mod:`bar.policy.runners` — what the out-of-process runner is given (its section of the
  robot file, the target it drives) and the registry of runner types; the runners
  themselves are an application, in :mod:`bar.runtime.runner`.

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
