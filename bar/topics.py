"""Every topic and service name the stack uses, with its message type and QoS: one home.

A node publishes and subscribes with the names here (``bus.publisher(CONTROL_MODE.name,
CONTROL_MODE.qos)``), so a name or its QoS is changed in one place. The QoS is what the
topic's publishers offer; a subscriber asks for the same, except where it says why not (a
volatile reader of a latched topic wants what comes next, not the last message).

Three kinds of names:

* :class:`Topic` — one fixed topic (``/control_mode``);
* :class:`ControllerTopic` — a topic every controller of a kind has under its own name
  (``/<controller>/command``); a controller writes it ``~/command``
  (:meth:`bar.control.ControllerContext.topic`);
* service names: the mode manager's triggers, ``/bar/mode/<intent>``.

Several defaults elsewhere are topic names a robot file may change (a broadcaster's
``topic``, a policy's ``imu_topic``); their defaults are the names here.

The message type is named, not imported, so this module stays at the bottom of the import
graph: most are :mod:`bar.msgs` classes, ``BaseState`` is
:class:`bar.policy.base_state.BaseState`. The Zenoh bridge's topic → type table (what an
incoming sample is checked against) is :data:`TOPICS` restricted to the types the codec
carries (:data:`bar.transport.topics.KNOWN_TOPIC_TYPES`).
"""

from __future__ import annotations

from dataclasses import dataclass

from bar.qos import QoS, latched, reliable


@dataclass(frozen=True, slots=True)
class Topic:
    """A topic: its name, the name of its message type, and the QoS its publishers offer."""

    name: str
    type: str
    qos: QoS


@dataclass(frozen=True, slots=True)
class ControllerTopic:
    """A topic each controller of a kind has under its own name: ``/<controller>/<leaf>``."""

    leaf: str
    type: str
    qos: QoS

    @property
    def private(self) -> str:
        """The name as the controller itself writes it (``~/command``)."""
        return f"~/{self.leaf}"

    def of(self, controller: str) -> Topic:
        """The topic of controller ``controller``."""
        return Topic(f"/{controller}/{self.leaf}", self.type, self.qos)


# ------------------------------------------------------------------- the stack's topics
JOINT_STATES = Topic("/lite/joint_states", "JointState", reliable(10))
"""Measured joint states (the broadcaster's default ``topic``), every control tick."""
ROS_JOINT_STATES = Topic("/joint_states", "JointState", reliable(10))
"""ROS 2's usual joint-state topic, for a broadcaster configured to publish there."""
JOINT_COMMANDS = Topic("/lite/joint_commands", "MITCommand", reliable(10))
"""The commands handed to the hardware; a recording's name (the recorder reads the loop)."""
IMU = Topic("/imu/data", "Imu", reliable(1))
"""The base IMU, every control tick (the loop publishes it; a policy reads the newest)."""
JOY = Topic("/joy", "Joy", reliable(10))
"""Gamepad samples, read by the mode manager."""
CONTROL_MODE = Topic("/control_mode", "ControlMode", latched())
"""The mode manager's telemetry at its tick rate, and the loop's report when the mode
manager failed. Latched, so a late reader (a recorder, a bridge) gets the newest one."""
SAFETY_STATUS = Topic("/safety_status", "SafetyStatus", latched())
"""The safety monitor's verdict; it gates the ``safety_ok`` guard."""
DIAGNOSTICS = Topic("/diagnostics", "DiagnosticArray", reliable(10))
"""``bar run``'s loop and hardware status once a second, and the transport's beside it."""
SIM_BASE_STATE = Topic("/sim/base_state", "BaseState", reliable(1))
"""A simulated floating base's state, every tick, for policies that observe it."""
PIANO_KEY_STATES = Topic("/piano/key_states", "JointState", reliable(10))
"""The piano's key depressions (the piano runner's default ``key_state_topic``)."""
PIANO_GOAL = Topic("/piano/goal", "JointState", reliable(10))
"""The song's goal keys at the policy rate (a simulated piano session; recorded, plotted)."""
CMD_VEL = Topic("/cmd_vel", "Twist", reliable(1))
"""Base-velocity requests (gamepad sticks, ``bar mode cmd_vel``, scripts, ROS 2's Twist)."""
VELOCITY_COMMAND = Topic("/velocity_command", "Twist", reliable(1))
"""The velocity command policies read: requests clamped and gated by the mode manager."""

# ----------------------------------------------------------- recordings' own channels
TF = Topic("/tf", "TFMessage", reliable(10))
"""tf2_msgs/TFMessage: each moving body's pose in its parent (recordings and the live view)."""
TF_STATIC = Topic("/tf_static", "TFMessage", latched())
"""tf2_msgs/TFMessage: the bodies that never move relative to their parents, once."""
SCENE = Topic("/robot_scene", "SceneUpdate", latched())
"""foxglove.SceneUpdate: every geom of the model, each in its body's frame (Foxglove's 3D)."""
RECORDING_ONLY: tuple[Topic, ...] = (JOINT_COMMANDS, TF, TF_STATIC, SCENE)
"""Names recordings and the live view write that are no bus topic."""

# ------------------------------------------------------------ per-controller topics
CONTROLLER_COMMAND = ControllerTopic("command", "MITCommand", reliable(4))
"""Where a bar/RemotePolicyController reads the MIT commands it executes."""
CONTROLLER_STATE = ControllerTopic("state", "StandbyState", latched())
"""A bar/StandbyController's progress; latched so a late mode manager sees is_finished."""
REMOTE_POLICY_COMMAND = CONTROLLER_COMMAND.of("remote_policy_controller")
"""The command topic of the robot files' usual remote policy controller."""
STANDBY_STATE = CONTROLLER_STATE.of("standby_controller")
"""The state topic of the usual standby controller (the mode manager's default)."""

# ------------------------------------------------------------------------- services
MODE_TRIGGER_PREFIX = "/bar/mode/"
"""The mode manager advertises one trigger service per intent under this prefix."""
CONTROLLER_MANAGER_NAMESPACE = "/controller_manager"
"""The controller manager's node name (the mode manager's ``controller_manager``)."""


def mode_trigger(intent: str) -> str:
    """The service that fires ``intent`` (``/bar/mode/damp``)."""
    return MODE_TRIGGER_PREFIX + intent


# ----------------------------------------------------------------------- the tables
TOPICS: tuple[Topic, ...] = (
    JOINT_STATES, ROS_JOINT_STATES, IMU, JOY, CONTROL_MODE, SAFETY_STATUS, DIAGNOSTICS,
    SIM_BASE_STATE, PIANO_KEY_STATES, PIANO_GOAL, CMD_VEL, VELOCITY_COMMAND,
    REMOTE_POLICY_COMMAND, STANDBY_STATE,
)
"""Every fixed topic on the bus (not :data:`JOINT_COMMANDS`, a recording's name only)."""

STACK_PUBLISHES: tuple[str, ...] = (
    JOINT_STATES.name, IMU.name, CONTROL_MODE.name, SAFETY_STATUS.name, STANDBY_STATE.name,
    VELOCITY_COMMAND.name,
)
"""Topics the stack sends to Zenoh by default (``transport.publish``)."""
STACK_SUBSCRIBES: tuple[str, ...] = (REMOTE_POLICY_COMMAND.name, JOY.name, CMD_VEL.name)
"""Topics the stack takes from Zenoh by default (``transport.subscribe``)."""
