"""The robot file, loaded in a straight line (:mod:`bar.config.load`).

read (:mod:`bar.files`) → import ROS 2 parameters (:mod:`~bar.config.ros2_merge`, reading
:mod:`~bar.config.ros2_params`) → schema (:mod:`~bar.config.robot`,
:mod:`~bar.config.schema`) → cross-checks (registered in :mod:`~bar.config.checks` with
:func:`~bar.config.check_registry.check`) → build (:mod:`~bar.config.build`, producing
:class:`~bar.config.loaded.LoadedConfig`).
"""

from bar.config.load import check_file, load_config
from bar.config.loaded import LoadedConfig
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
