"""What every controller's parameter model shares, checked over all built-in types."""

from __future__ import annotations

import pytest
from pydantic import ValidationError

from bar.controllers import BUILTIN_CONTROLLERS, ControllerParams, default_registry

SEED_TYPES = [
    "bar/ZeroTorqueController",
    "bar/DampingController",
    "bar/StandbyController",
    "bar/RLPolicyController",
    "bar/RemotePolicyController",
    "bar/JointStateBroadcaster",
]


@pytest.mark.parametrize("type_name", SEED_TYPES)
def test_default_registry_resolves_every_seed_type_name(type_name: str) -> None:
    assert default_registry().resolve(type_name) is BUILTIN_CONTROLLERS[type_name]


@pytest.mark.parametrize("type_name", SEED_TYPES)
def test_every_params_model_forbids_extra_keys_and_refuses_nan_and_inf(type_name: str) -> None:
    params = BUILTIN_CONTROLLERS[type_name].Params
    assert issubclass(params, ControllerParams)
    assert params.model_config.get("extra") == "forbid"
    assert params.model_config.get("allow_inf_nan") is False


@pytest.mark.parametrize(
    "type_name", [t for t in SEED_TYPES if t != "bar/JointStateBroadcaster"]
)
def test_every_mode_controller_requires_joints(type_name: str) -> None:
    params = BUILTIN_CONTROLLERS[type_name].Params
    assert params.model_fields["joints"].is_required()
    with pytest.raises(ValidationError, match="joints"):
        params.model_validate({})
