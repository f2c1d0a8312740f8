"""The robot file: schema, YAML loading with locations, ROS 2 import, cross-checks."""

from bar.config.load import LoadedConfig, check_file, load_config
from bar.config.robot import (
    ControllerManagerSpec,
    ControllerSpec,
    JointSpec,
    RobotConfig,
    RobotSpec,
)
from bar.files.yaml_source import Positions, format_path, load_yaml, parse_yaml

__all__ = [
    "ControllerManagerSpec",
    "ControllerSpec",
    "JointSpec",
    "LoadedConfig",
    "Positions",
    "RobotConfig",
    "RobotSpec",
    "check_file",
    "format_path",
    "load_config",
    "load_yaml",
    "parse_yaml",
]
