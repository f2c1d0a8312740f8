"""bar on a ROS 2 graph: the stack's topics and trigger services in standard ROS 2 types.

Optional: needs ``pip install 'bar[ros2]'`` (rclpy and the message packages as wheels).
Nothing here is imported by the core unless ``--ros2`` or ``ros2.enabled`` asks for it. The
robot file's ``ros2:`` section is :class:`bar.config.ros2_spec.Ros2Spec` (config sits below
this package, which runs beside the stack).
"""
