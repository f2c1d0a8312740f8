"""A plain rclpy node, run as its own process by the ROS 2 tests: what a ROS 2 user would do.

``python ros_client.py SCENARIO`` prints one JSON object per finding on stdout and exits
0; the test reads them. Scenarios:

* ``operator``: wait for /lite/joint_states, call /bar/mode/damp, wait for /control_mode
  to say damping, press L1+A on /joy (LOAD) and wait for standby.
* ``cmd_vel``: publish geometry_msgs/Twist on /cmd_vel (one with a NaN first) until told
  to stop by stdin closing.
"""

from __future__ import annotations

import json
import sys
import time

import rclpy
from geometry_msgs.msg import Twist
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState, Joy
from std_msgs.msg import String
from std_srvs.srv import Trigger

DEADLINE_S = 90.0


def say(**finding: object) -> None:
    print(json.dumps(finding), flush=True)


def spin_until(node: rclpy.node.Node, done, timeout: float = DEADLINE_S) -> bool:  # type: ignore[no-untyped-def]
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if done():
            return True
        rclpy.spin_once(node, timeout_sec=0.05)
    return bool(done())


def operator(node: rclpy.node.Node) -> None:
    states: list[JointState] = []
    modes: list[dict[str, object]] = []
    node.create_subscription(JointState, "/lite/joint_states", states.append, 10)
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    node.create_subscription(String, "/control_mode", lambda m: modes.append(json.loads(m.data)),
                             latched)
    if not spin_until(node, lambda: bool(states) and bool(modes)):
        say(error=f"no joint states ({len(states)}) or modes ({len(modes)})")
        return
    js = states[-1]
    say(joint_states=list(js.name), positions=len(js.position), stamp=js.header.stamp.sec,
        mode=modes[-1])
    client = node.create_client(Trigger, "/bar/mode/damp")
    if not client.wait_for_service(timeout_sec=DEADLINE_S):
        say(error="no /bar/mode/damp service")
        return
    future = client.call_async(Trigger.Request())
    spin_until(node, future.done)
    reply = future.result()
    say(damp={"success": reply.success, "message": reply.message})
    again = client.call_async(Trigger.Request())  # a second DAMP in damping is refused
    spin_until(node, again.done)
    say(damp_again={"success": again.result().success, "message": again.result().message})
    spin_until(node, lambda: modes[-1].get("mode") == "damping")
    say(mode_after_damp=modes[-1])
    joy = node.create_publisher(Joy, "/joy", 10)

    def press(buttons: list[int], seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            msg = Joy()
            msg.axes = [0.0] * 8
            msg.buttons = buttons
            joy.publish(msg)
            rclpy.spin_once(node, timeout_sec=0.05)

    neutral = [0] * 11
    l1_a = [1, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0]
    press(neutral, 0.5)
    press(l1_a, 0.4)
    end = time.monotonic() + DEADLINE_S
    while time.monotonic() < end and modes[-1].get("mode") != "standby":
        press(neutral, 0.1)
    say(mode_after_joy=modes[-1])


def cmd_vel(node: rclpy.node.Node) -> None:
    pub = node.create_publisher(Twist, "/cmd_vel", 10)
    bad = Twist()
    bad.linear.x = float("nan")
    good = Twist()
    good.linear.x, good.linear.y, good.angular.z = 0.5, -0.1, 0.3
    end = time.monotonic() + DEADLINE_S
    say(publishing=True)
    while time.monotonic() < end:
        pub.publish(bad)
        pub.publish(good)
        rclpy.spin_once(node, timeout_sec=0.1)


def main() -> int:
    rclpy.init()
    node = rclpy.create_node("bar_test_client")
    try:
        {"operator": operator, "cmd_vel": cmd_vel}[sys.argv[1]](node)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
