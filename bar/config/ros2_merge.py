"""Stage 2 of a load: the ROS 2 parameter file a robot file names, merged into it.

``controller_manager.ros2_parameters: FILE`` names a ROS 2 parameter file of controllers
(:mod:`bar.config.ros2_params` reads its layout); its section replaces the robot file's
``controllers``, with every position grafted so a later problem points into the ROS file.
A ROS 2 parameter file given on its own is imported the same way
(:func:`import_ros2_file`), without a robot.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from bar.config.check_registry import CM_PATH, Checker
from bar.config.ros2_params import ROS_KEY, import_ros2_parameters, node_name
from bar.errors import ConfigError
from bar.files.yaml_source import KeyPath, Positions, load_yaml


@dataclass
class Merged:
    """What merging a ROS 2 parameter file into the robot file left to check."""

    controllers_known: bool = True
    """False when the ROS file could not be read: checks of the controller set are skipped."""
    unchecked: set[str] = field(default_factory=set)
    """Controllers whose parameter section in the ROS file is malformed."""


def _ros2_path(path: Path, relative: str) -> tuple[Path, str]:
    """The ROS file named in ``path`` (relative to it), and how to name it in messages."""
    ros_path = path.parent / relative
    shown = os.path.normpath(ros_path)
    if Path(shown).resolve() != ros_path.resolve():  # a symbolic link on the way
        shown = str(ros_path.resolve())
    return ros_path, shown


def merge_ros2_parameters(path: Path, data: dict[str, Any], checker: Checker) -> Merged:
    """Replace ``data``'s controllers by those of the ROS 2 file it names, if it names one."""
    cm = data.get("controller_manager")
    if not isinstance(cm, dict) or not isinstance(cm.get("ros2_parameters"), str):
        return Merged()
    where: KeyPath = (*CM_PATH, "ros2_parameters")
    if not cm["ros2_parameters"].strip():
        checker.add(where, "is empty; give the path of a ROS 2 parameter file")
        return Merged(controllers_known=False)
    if cm.get("controllers"):
        checker.add(
            (*CM_PATH, "controllers"),
            "give controllers either here or in ros2_parameters, not both",
        )
    ros_path, shown = _ros2_path(path, cm["ros2_parameters"])
    try:
        ros_data, ros_positions = load_yaml(ros_path, name=shown)
    except ConfigError as exc:
        for p in exc.problems:
            if p.location is None:  # could not be opened: say so where it is named
                checker.add(where, p.message)
            else:  # a problem inside the ROS file points into it
                checker.problems.append(p)
        return Merged(controllers_known=False)
    imported = import_ros2_parameters(ros_data, ros_positions, checker.positions, CM_PATH)
    checker.problems += imported.problems
    if not imported.section:
        return Merged(controllers_known=False)
    merged = {k: v for k, v in cm.items() if k != "ros2_parameters"}
    merged.update(imported.section)
    data["controller_manager"] = merged
    return Merged(unchecked=imported.unchecked)


def import_ros2_file(data: Any, positions: Positions,
                     checker: Checker) -> tuple[dict[str, Any] | None, set[str]]:
    """A ROS 2 parameter file on its own as bar's ``controller_manager`` section.

    Returns (the section, or None when it has none; the controllers left unchecked). The
    checker's positions become the section's (grafted from the file), so later problems
    point into it.
    """
    out = Positions(positions.file)
    imported = import_ros2_parameters(data, positions, out, CM_PATH)
    checker.problems += imported.problems
    if not imported.section:
        return None, imported.unchecked
    cm_key = next((k for k in data if node_name(k) == "controller_manager"), None)
    if cm_key is not None:  # the manager itself, for its problems
        out.graft(positions, (cm_key, ROS_KEY), CM_PATH)
    checker.positions = out
    return imported.section, imported.unchecked
