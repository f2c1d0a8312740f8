"""Make rclpy importable and choose the middleware before ROS 2 starts.

The ROS 2 wheels (``ros-jazzy-*``) put their shared libraries in ``<venv>/lib`` and
``site-packages/ros_*.libs``. Their ``ros_wheels_bootstrapper`` adds those directories to
``LD_LIBRARY_PATH`` by re-executing the interpreter once at start-up (a ``.pth`` hook), so
a normal ``python``/``bar`` in the venv already has them. The dynamic linker reads
``LD_LIBRARY_PATH`` only when a process starts, so if the hook did not run (``python -S``
or ``-I``, or a guard variable inherited from another environment) bar cannot fix it in
process: it says which directories are missing instead.

What bar sets itself, before ``rclpy.init()`` reads them (only where the user has not):

* ``RMW_IMPLEMENTATION=rmw_fastrtps_cpp`` — the middleware the extra installs;
* ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` when ``ros2.localhost_only`` (the default),
  so nothing is discovered or sent beyond this machine;
* ``ROS_DOMAIN_ID`` from ``ros2.domain_id`` when given.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Any

from bar.errors import BarError

RMW = "rmw_fastrtps_cpp"
INSTALL_HINT = "pip install 'bar[ros2]'"


class Ros2Unavailable(BarError):
    """rclpy or a message package cannot be imported here (with what to do about it)."""


def library_dirs(prefix: str | None = None) -> list[str]:
    """The directories the ROS 2 wheels' shared libraries are in, for this interpreter."""
    prefix = prefix or sys.prefix
    site = Path(prefix) / "lib" / f"python{sys.version_info.major}.{sys.version_info.minor}"
    dirs = [str(Path(prefix) / "lib")]
    dirs += sorted(str(p) for p in (site / "site-packages").glob("ros_*.libs") if p.is_dir())
    return dirs


def ros_environment(localhost_only: bool = True, domain_id: int | None = None,
                    base: dict[str, str] | None = None) -> dict[str, str]:
    """``base`` (default: this process's environment) with what ROS 2 needs added.

    For processes bar starts (a second ROS 2 process in a test, say): their linker reads
    this ``LD_LIBRARY_PATH`` at start.
    """
    env = dict(os.environ if base is None else base)
    have = [p for p in env.get("LD_LIBRARY_PATH", "").split(os.pathsep) if p]
    env["LD_LIBRARY_PATH"] = os.pathsep.join(
        [d for d in library_dirs() if d not in have] + have)
    env.setdefault("RMW_IMPLEMENTATION", RMW)
    if localhost_only:
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    if domain_id is not None:
        env["ROS_DOMAIN_ID"] = str(domain_id)
    return env


def prepare(localhost_only: bool = True, domain_id: int | None = None) -> Any:
    """Set the middleware variables in this process and import rclpy; return the module."""
    os.environ.setdefault("RMW_IMPLEMENTATION", RMW)
    if localhost_only:
        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    if domain_id is not None:
        os.environ["ROS_DOMAIN_ID"] = str(domain_id)
    try:
        import rclpy
    except ModuleNotFoundError:
        raise Ros2Unavailable(f"ROS 2 (rclpy) is not installed here: {INSTALL_HINT}") from None
    except ImportError as exc:
        have = os.environ.get("LD_LIBRARY_PATH", "").split(os.pathsep)
        missing = [d for d in library_dirs() if d not in have]
        raise Ros2Unavailable(
            f"rclpy is installed but its libraries do not load ({_first_line(exc)}); "
            f"LD_LIBRARY_PATH lacks {', '.join(missing) or '(nothing)'}: start python without "
            "-S/-I so ros_wheels_bootstrapper sets it, or export it before starting") from None
    try:
        import diagnostic_msgs.msg  # noqa: F401
        import geometry_msgs.msg  # noqa: F401
        import sensor_msgs.msg  # noqa: F401
        import std_msgs.msg  # noqa: F401
        import std_srvs.srv  # noqa: F401
    except ImportError as exc:
        raise Ros2Unavailable(f"a ROS 2 message package is missing ({_first_line(exc)}): "
                              f"{INSTALL_HINT}") from None
    return rclpy


def _first_line(exc: Exception) -> str:
    return str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
