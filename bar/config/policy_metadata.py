"""Metadata from a file beside the policy: bar's YAML, unitree's deploy.yaml, exporters' keys.

``bar policy attach`` and ``bar init --policy … --policy-metadata META`` both turn such a
file into :class:`~bar.policy.metadata.PolicyMetadata`; this is the one place that does it.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

from bar.errors import BarError, ConfigError
from bar.policy.metadata import PolicyMetadata


@dataclass
class Converted:
    """Metadata read from a file, the format it was in, and what the reader noted."""

    metadata: PolicyMetadata
    kind: str
    notes: list[str] = field(default_factory=list)


def metadata_from_file(path: Path, source: Path, joints: list[str] | None) -> Converted:
    """PolicyMetadata from META (bar's YAML, unitree deploy.yaml, holosoma/mjlab keys).

    ``source`` is the ONNX file (exporters' keys in META are merged over the keys it
    holds); ``joints`` the robot's joint names in its order (a deploy.yaml indexes them).
    Raises :class:`~bar.errors.BarError` saying what is wrong and where.
    """
    from pydantic import ValidationError

    from bar.files.pydantic_errors import validation_problems
    from bar.files.yaml_source import load_yaml
    from bar.policy.deploy_yaml import read_deploy_yaml
    from bar.policy.readers import MetadataReading, read_onnx_props, read_props

    if not path.is_file():
        raise BarError(f"{path} does not exist")
    data, positions = load_yaml(path)  # JSON is YAML too
    if not isinstance(data, dict):
        raise BarError(f"{path}: expected a mapping at the top")
    reading: MetadataReading
    if "joint_ids_map" in data:
        if joints is None:
            raise BarError(f"{path} is a unitree deploy.yaml: its joint_ids_map indexes the "
                           "robot's joints; give the robot file with --config ROBOT.yaml")
        reading = read_deploy_yaml(path, joints)
    elif "default_joint_position" in data:
        try:
            return Converted(PolicyMetadata.model_validate(data), "bar")
        except ValidationError as exc:
            raise ConfigError(validation_problems(exc, data, positions, (),
                                                  PolicyMetadata)) from None
    else:
        # Other exporters' keys, written into a file: on top of what the ONNX file holds.
        try:
            props = read_onnx_props(source)
        except Exception as exc:
            raise BarError(f"{source} is not a readable ONNX file: {exc}") from None
        for key, value in data.items():
            if isinstance(value, list) and "joint_names" in data and key != "dof_names":
                value = ",".join(str(v) for v in value)  # mjlab writes CSV
            props[str(key)] = value if isinstance(value, str) else json.dumps(value)
        reading = read_props(props)
    if not reading.ok or reading.metadata is None:
        raise BarError(f"{path} ({reading.source or 'unrecognised'}): "
                       + "; ".join(reading.problems))
    return Converted(reading.metadata, reading.source, list(reading.notes))

