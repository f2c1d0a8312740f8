"""ROS 2 message definitions (``ros2msg`` schema text) of the channels bar records.

The standard definitions of ROS 2 Jazzy (comments and constants left out), each followed
by its dependencies in the ``====…`` / ``MSG: pkg/Type`` form MCAP's ros2msg profile and
Foxglove expect. mcap-ros2-support serialises from them (CDR), and
:mod:`bar.record.cdr_fast`'s encoders follow the same layouts.
"""

from __future__ import annotations

_SEP = "=" * 80 + "\n"

TIME = "int32 sec\nuint32 nanosec\n"
HEADER = "builtin_interfaces/Time stamp\nstring frame_id\n"
VECTOR3 = "float64 x\nfloat64 y\nfloat64 z\n"
QUATERNION = "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n"
TRANSFORM = "Vector3 translation\nQuaternion rotation\n"
TRANSFORM_STAMPED = "std_msgs/Header header\nstring child_frame_id\nTransform transform\n"


def _deps(*parts: tuple[str, str]) -> str:
    return "".join(f"{_SEP}MSG: {name}\n{text}" for name, text in parts)


MSGDEFS: dict[str, str] = {
    "sensor_msgs/msg/JointState": (
        "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\n"
        "float64[] effort\n"
        + _deps(("std_msgs/Header", HEADER), ("builtin_interfaces/Time", TIME))),
    "sensor_msgs/msg/Imu": (
        "std_msgs/Header header\ngeometry_msgs/Quaternion orientation\n"
        "float64[9] orientation_covariance\ngeometry_msgs/Vector3 angular_velocity\n"
        "float64[9] angular_velocity_covariance\ngeometry_msgs/Vector3 linear_acceleration\n"
        "float64[9] linear_acceleration_covariance\n"
        + _deps(("std_msgs/Header", HEADER), ("builtin_interfaces/Time", TIME),
                ("geometry_msgs/Quaternion", QUATERNION), ("geometry_msgs/Vector3", VECTOR3))),
    "std_msgs/msg/String": "string data\n",
    "sensor_msgs/msg/Joy": (
        "std_msgs/Header header\nfloat32[] axes\nint32[] buttons\n"
        + _deps(("std_msgs/Header", HEADER), ("builtin_interfaces/Time", TIME))),
    "geometry_msgs/msg/Twist": (
        "Vector3 linear\nVector3 angular\n" + _deps(("geometry_msgs/Vector3", VECTOR3))),
    "diagnostic_msgs/msg/DiagnosticArray": (
        "std_msgs/Header header\nDiagnosticStatus[] status\n"
        + _deps(("std_msgs/Header", HEADER), ("builtin_interfaces/Time", TIME),
                ("diagnostic_msgs/DiagnosticStatus",
                 "byte level\nstring name\nstring message\nstring hardware_id\n"
                 "KeyValue[] values\n"),
                ("diagnostic_msgs/KeyValue", "string key\nstring value\n"))),
    "tf2_msgs/msg/TFMessage": (
        "geometry_msgs/TransformStamped[] transforms\n"
        + _deps(("geometry_msgs/TransformStamped", TRANSFORM_STAMPED),
                ("std_msgs/Header", HEADER), ("builtin_interfaces/Time", TIME),
                ("geometry_msgs/Transform", TRANSFORM), ("geometry_msgs/Vector3", VECTOR3),
                ("geometry_msgs/Quaternion", QUATERNION))),
}
