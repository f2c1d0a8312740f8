"""Reading a policy file's metadata: the ONNX file's own, else a ``deploy.yaml`` beside it.

The dispatch over the formats of the ONNX ``metadata_props`` is :mod:`bar.policy.readers`;
unitree's ``deploy.yaml`` is :mod:`bar.policy.deploy_yaml`. This module puts the two
together for one file on disk, so neither reader imports the other.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from bar.policy.deploy_yaml import SOURCE, deploy_yaml_beside, read_deploy_yaml
from bar.policy.readers import MetadataReading, read_onnx_props, read_props


def read_metadata(path: str | Path, robot_joints: Sequence[str] | None = None) -> MetadataReading:
    """Read and check the metadata of the ONNX file at ``path``.

    A file with no metadata of its own may have unitree's ``deploy.yaml`` beside it; that
    file names joints by index into the robot's joints, so it is read only when
    ``robot_joints`` (the robot file's joint order) is given.
    """
    props = read_onnx_props(path)
    reading = read_props(props)
    if reading.source:
        return reading
    deploy = deploy_yaml_beside(Path(path))
    if deploy is None:
        return reading
    if robot_joints is None:
        beside = MetadataReading(None, SOURCE, problems=[
            f"{deploy} (unitree deploy.yaml) is beside the policy; its joint_ids_map indexes "
            "the robot's joints, so it needs the robot file: `bar policy inspect FILE "
            f"--config ROBOT.yaml`, or convert it once: `bar policy attach FILE --metadata "
            f"{deploy} --config ROBOT.yaml -o OUT.onnx`"])
    else:
        beside = read_deploy_yaml(deploy, robot_joints)
    beside.props = props
    return beside
