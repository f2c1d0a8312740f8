"""The stack on a ROS 2 graph: one rclpy node beside the control loop, in its own thread.

========================  ======  ===================================  ====================
topic / service           way     ROS 2 type                           bar side (bus)
========================  ======  ===================================  ====================
/lite/joint_states        out     sensor_msgs/JointState               the broadcaster's
/imu/data                 out     sensor_msgs/Imu                      the loop's IMU
/control_mode             out     std_msgs/String (ControlMode JSON)   the mode manager's
/diagnostics              out     diagnostic_msgs/DiagnosticArray      /diagnostics + safety
/joy                      in      sensor_msgs/Joy                      /joy → mode manager
/cmd_vel                  in      geometry_msgs/Twist                  /cmd_vel (bar Twist)
/bar/mode/<intent>        srv     std_srvs/Trigger                     the trigger services
========================  ======  ===================================  ====================

The control loop never waits on ROS 2. Outbound, the bus callbacks run in the control
thread and only store the message (an attribute assignment or a bounded ``deque.append``);
the node's timers, in the executor's threads, convert and publish: joint states and IMU at
most at ``ros2.publish_rate_hz`` (the newest one each time), every ControlMode (up to a
backlog of :data:`MODE_BACKLOG`), diagnostics once a second. Inbound, ROS 2 callbacks
publish on the bus from the executor's thread, as the Zenoh bridge does from Zenoh's; the
mode manager's /joy subscription is queued and read at its tick. A Trigger call waits, in
an executor thread of its own, for the control loop to answer the intent, so a slow answer
never holds back the topics.
"""

from __future__ import annotations

import logging
import threading
import time
from collections import Counter, deque
from typing import TYPE_CHECKING, Any

from bar import topics
from bar.config.ros2_spec import Ros2Spec
from bar.modes.spec import Intent
from bar.msgs import ControlMode, Imu, JointState, SafetyStatus
from bar.ros2 import convert
from bar.ros2.convert import DiagnosticArray
from bar.ros2.env import prepare
from bar.topics import mode_trigger
from bar.transport import Subscription, reliable

if TYPE_CHECKING:
    from bar.runtime.stack import Stack

log = logging.getLogger(__name__)
JOINT_STATES = topics.JOINT_STATES.name
IMU = topics.IMU.name
CONTROL_MODE = topics.CONTROL_MODE.name
SAFETY = topics.SAFETY_STATUS.name
JOY = topics.JOY.name
CMD_VEL = topics.CMD_VEL.name
DIAGNOSTICS_TOPIC = topics.DIAGNOSTICS.name
MODE_BACKLOG = 256
DIAGNOSTICS_PERIOD_S = 1.0


class Ros2Bridge:
    """The stack's ROS 2 node. ``open()`` it beside a running loop, ``close()`` it after."""

    def __init__(self, stack: Stack, spec: Ros2Spec | None = None) -> None:
        self.stack = stack
        self.spec = spec or Ros2Spec()
        self.sent: Counter[str] = Counter()
        self.received: Counter[str] = Counter()
        self.rejected: Counter[str] = Counter()
        self.epoch_ns = 0
        """Wall time (ns since 1970) at which the stack's clock read 0: ROS stamps are on it."""
        self._subs: list[Subscription[Any]] = []
        self._joint_state: JointState | None = None
        self._imu: Imu | None = None
        self._safety: SafetyStatus | None = None
        self._diagnostics: DiagnosticArray | None = None
        self._modes: deque[ControlMode] = deque(maxlen=MODE_BACKLOG)
        self._last_mode: ControlMode | None = None
        self._sent_js: JointState | None = None
        self._sent_imu: Imu | None = None
        self._context: Any = None
        self._node: Any = None
        self._executor: Any = None
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()

    # ---------------------------------------------------------------- lifecycle
    def open(self) -> Ros2Bridge:
        """Start the node and its executor thread; raise Ros2Unavailable without ROS 2."""
        rclpy = prepare(self.spec.localhost_only, self.spec.domain_id)
        from diagnostic_msgs.msg import DiagnosticArray as RosDiagnosticArray
        from geometry_msgs.msg import Twist
        from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
        from rclpy.executors import MultiThreadedExecutor
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from rclpy.signals import SignalHandlerOptions
        from sensor_msgs.msg import Imu as RosImu
        from sensor_msgs.msg import JointState as RosJointState
        from sensor_msgs.msg import Joy
        from std_msgs.msg import String
        from std_srvs.srv import Trigger

        stack = self.stack
        self.epoch_ns = time.time_ns() - round(stack.clock.now() * 1e9)
        self._context = rclpy.Context()
        # bar handles Ctrl-C and SIGTERM itself; rclpy must not take the signals over.
        rclpy.init(context=self._context, signal_handler_options=SignalHandlerOptions.NO)
        node = self._node = rclpy.create_node(
            self.spec.node_name, namespace=self.spec.namespace or None, context=self._context)
        topics = MutuallyExclusiveCallbackGroup()
        services = MutuallyExclusiveCallbackGroup()
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self._pub_js = node.create_publisher(RosJointState, JOINT_STATES, 10)
        self._pub_imu = node.create_publisher(RosImu, IMU, 10)
        self._pub_mode = node.create_publisher(String, CONTROL_MODE, latched)
        self._pub_diag = node.create_publisher(RosDiagnosticArray, DIAGNOSTICS_TOPIC, 10)
        self._types = {"JointState": RosJointState, "Imu": RosImu, "String": String,
                       "DiagnosticArray": RosDiagnosticArray}
        from diagnostic_msgs.msg import DiagnosticStatus, KeyValue

        self._types |= {"DiagnosticStatus": DiagnosticStatus, "KeyValue": KeyValue}
        joy_pub = stack.bus.publisher(JOY, reliable())
        cmd_pub = stack.bus.publisher(CMD_VEL, reliable())
        node.create_subscription(Joy, JOY, self._inbound_joy(joy_pub.publish), 10,
                                 callback_group=topics)
        node.create_subscription(Twist, CMD_VEL, self._inbound_twist(cmd_pub.publish), 10,
                                 callback_group=topics)
        for intent in Intent:
            name = mode_trigger(intent.value)
            node.create_service(Trigger, name, self._trigger(name), callback_group=services)
        node.create_timer(1.0 / self.spec.publish_rate_hz, self._publish_state,
                          callback_group=topics)
        node.create_timer(DIAGNOSTICS_PERIOD_S, self._publish_diagnostics,
                          callback_group=topics)
        bus = stack.bus
        self._subs = [
            bus.subscribe(JOINT_STATES, self._keep("_joint_state"), reliable(1)),
            bus.subscribe(IMU, self._keep("_imu"), reliable(1)),
            bus.subscribe(SAFETY, self._keep("_safety"), reliable(1)),
            bus.subscribe(DIAGNOSTICS_TOPIC, self._keep("_diagnostics"), reliable(1)),
            bus.subscribe(CONTROL_MODE, self._modes.append, reliable(1)),
        ]
        self._executor = MultiThreadedExecutor(num_threads=2, context=self._context)
        self._executor.add_node(node)
        self._thread = threading.Thread(target=self._spin, name="bar-ros2", daemon=True)
        self._thread.start()
        return self

    def close(self) -> None:
        """Stop the executor, destroy the node, shut the context down (idempotent)."""
        for sub in self._subs:
            sub.close()
        self._subs = []
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
            self._thread = None
        if self._executor is not None:
            self._executor.shutdown(timeout_sec=2.0)
            self._executor = None
        if self._node is not None:
            self._node.destroy_node()
            self._node = None
        if self._context is not None:
            try:
                self._context.try_shutdown()
            except Exception:  # a context already shut down by an interpreter exit
                log.debug("rclpy context shutdown raised", exc_info=True)
            self._context = None

    def __enter__(self) -> Ros2Bridge:
        return self.open()

    def __exit__(self, *_exc: object) -> None:
        self.close()

    def _spin(self) -> None:
        while not self._stop.is_set() and self._context.ok():
            try:
                self._executor.spin_once(timeout_sec=0.05)
            except Exception:  # one bad callback must not end the node
                log.exception("a ROS 2 callback raised")

    # ------------------------------------------------------------ control thread
    def _keep(self, attribute: str) -> Any:
        def keep(message: Any) -> None:
            setattr(self, attribute, message)  # one store: the loop never waits here

        return keep

    # ----------------------------------------------------------- executor threads
    def _publish_state(self) -> None:
        js, imu = self._joint_state, self._imu
        if js is not None and js is not self._sent_js:
            self._sent_js = js
            self._pub_js.publish(convert.joint_state(self._types["JointState"], js, self.epoch_ns))
            self.sent[JOINT_STATES] += 1
        if imu is not None and imu is not self._sent_imu:
            self._sent_imu = imu
            self._pub_imu.publish(convert.imu(self._types["Imu"], imu, self.epoch_ns))
            self.sent[IMU] += 1
        while self._modes:
            mode = self._modes.popleft()
            if (self._last_mode is not None and mode.state == self._last_mode.state
                    and mode.active_controller == self._last_mode.active_controller
                    and mode.last_refusal_reason == self._last_mode.last_refusal_reason
                    and self._modes):
                continue  # an unchanged mode with a newer one queued: send only the newer
            self._last_mode = mode
            self._pub_mode.publish(convert.control_mode(self._types["String"], mode))
            self.sent[CONTROL_MODE] += 1

    def _publish_diagnostics(self) -> None:
        from bar.msgs import Header

        statuses = list(self._diagnostics.status) if self._diagnostics is not None else []
        if self._safety is not None:
            statuses.append(convert.safety_diagnostic(self._safety))
        if not statuses:
            return
        t = self.stack.clock.now()
        array = DiagnosticArray(Header(t), statuses)
        self._pub_diag.publish(convert.diagnostics(
            self._types["DiagnosticArray"], self._types["DiagnosticStatus"],
            self._types["KeyValue"], array, self.epoch_ns, self.stack.loaded.robot.name))
        self.sent[DIAGNOSTICS_TOPIC] += 1

    def _inbound_joy(self, publish: Any) -> Any:
        def deliver(msg: Any) -> None:
            self.received[JOY] += 1
            publish(convert.joy_from_ros(msg, self.stack.clock.now()))

        return deliver

    def _inbound_twist(self, publish: Any) -> Any:
        def deliver(msg: Any) -> None:
            twist = convert.twist_from_ros(msg, self.stack.clock.now())
            if twist is None:
                self.rejected[CMD_VEL] += 1
                if self.rejected[CMD_VEL] == 1:
                    log.warning("dropped a /cmd_vel with a non-finite value")
                return
            self.received[CMD_VEL] += 1
            publish(twist)

        return deliver

    def _trigger(self, name: str) -> Any:
        def serve(_request: Any, response: Any) -> Any:
            try:
                result = self.stack.bus.call(name)
                response.success, response.message = bool(result.success), str(result.message)
            except Exception as exc:  # a refusal is an answer, never an exception to ROS 2
                response.success, response.message = False, f"{name} failed: {exc}"
            self.received[name] += 1
            return response

        return serve


def start_ros2(stack: Stack, requested: bool) -> Ros2Bridge | None:
    """The bridge if ``--ros2`` or the robot file's ``ros2.enabled`` asks for it, opened."""
    spec: Ros2Spec = getattr(stack.loaded.config, "ros2", None) or Ros2Spec()
    if not (requested or spec.enabled):
        return None
    return Ros2Bridge(stack, spec).open()
