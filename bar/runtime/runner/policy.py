"""``bar/PolicyRunner``: a policy stepped on the robot's joint states, publishing MITCommand.

:class:`PolicyRunner` works on a :class:`~bar.transport.Bus` and knows the robot only
through a :class:`~bar.policy.runner_target.RunnerTarget`. In ``bar policy run`` that bus
is bridged to the stack over Zenoh (another process, possibly another machine); ``bar sim``
can also run it on the stack's own bus when no second process can be started.

**When it steps.** The runner has no clock of its own: it steps on the joint states it
receives, using their stamps (the stack's control clock). It infers on the first joint
state at or after each multiple of ``policy_dt`` (:func:`bar.policy.checks.policy_step`,
the rule ``bar sim``'s lockstep uses too) — so on a 500 Hz stack with a 20 ms
policy it steps on every 10th state — and the MITCommand it publishes carries the stamp of
the state it acted on. The runner therefore follows the stack's time whether the stack
runs on the wall clock (``bar run``) or faster than real time (``bar sim``); what it cannot
do is make a simulation wait for it — see ``bar sim``'s lockstep in docs/policies.md.
Staleness is judged by the RemotePolicyController on the control clock, never here.

**Inactive.** While ``/control_mode`` says the runner's controller is not active, the
runner publishes nothing (its commands would only wait in the controller's buffer, and the
controller never executes a command that arrived before its activation anyway); it steps
as before when it has not heard ``/control_mode`` at all. The joint state of a step it
idled on is kept: when ``/control_mode`` then announces the controller active with a stamp
at or before that state's, the step is taken after all. Zenoh may deliver the two topics
in either order; the stack published the announcement first, so the runner answers the
same steps whatever the order (``bar sim``'s lockstep waits for exactly those).

**A repeated state.** ``bar sim``'s lockstep re-sends the joint state of a step whose
answer is late (a message may have been lost). A state whose stamp is that of the step
last answered gets the cached answer again — the policy never runs twice for one step, so
the answer is the very same command (the RemotePolicyController drops the repeat when it
already has it). A repeated state of a step not taken yet (its first copy was lost) is
just that step.

**Episodes.** The episode clock (phase clock, reference motion, song) starts at the first
step after the runner starts, after the stack's ``/control_mode`` says the runner's
controller became active, and after the joint-state stamps go backwards (the stack
restarted); each start resets last action and history.

**What it refuses.** A policy whose joints are not the controller's, whose metadata
disagrees with the robot, whose ``policy_dt`` is not a whole number of control ticks or is
longer than the controller's ``stale_command_timeout_ms`` (every command would go stale)
does not start. A joint state that lacks one of the controller's joints or holds a
non-finite value is skipped; a non-finite action is not published. In each case the
robot's RemotePolicyController goes to its stale policy — a safe command — and the runner
says so in its log (at most once per second per reason) and in its counters.
"""

from __future__ import annotations

import logging
import math
import threading
import time as _time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bar.msgs import ControlMode, Header, Imu, JointState, MITCommand, Twist
from bar.policy.checks import policy_step, policy_ticks
from bar.policy.command import command_of
from bar.policy.engine import PolicyEngine, load_metadata
from bar.policy.errors import PolicyError
from bar.policy.inputs import build_providers
from bar.policy.onnx_model import OnnxPolicyModel
from bar.policy.runner_spec import PolicyRunnerSpec
from bar.policy.runner_target import RunnerTarget, target_problems
from bar.policy.runners import RunnerInterface
from bar.topics import CONTROLLER_COMMAND, IMU, JOINT_STATES
from bar.transport import Bus, RealtimeBuffer, reliable

log = logging.getLogger(__name__)
REPORT_INTERVAL_S = 1.0


@dataclass
class RunnerStats:
    """What a runner did."""

    steps: int = 0
    published: int = 0
    episodes: int = 0
    idle_steps: int = 0
    """Policy steps skipped because the stack said our controller was inactive."""
    repeats: int = 0
    """Cached answers published again for a repeated joint state (bar sim's resend)."""
    skipped: Counter[str] = field(default_factory=Counter)
    """Joint states not acted on, by reason."""

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return {"steps": self.steps, "published": self.published, "episodes": self.episodes,
                "idle_steps": self.idle_steps, "repeats": self.repeats,
                "skipped": dict(self.skipped)}


def alive_name(controller: str) -> str:
    """The liveliness name of the runner feeding ``controller``."""
    return f"policy_runner/{controller}"


class PolicyRunner(RunnerInterface):
    """Steps one ONNX policy on joint states from ``bus``; publishes MITCommand on ``bus``."""

    def __init__(self, target: RunnerTarget, spec: PolicyRunnerSpec, policy: Path,
                 bus: Bus) -> None:
        self.target = target
        self.spec = spec
        self.bus = bus
        self.path = policy
        self.joints = list(target.joints)
        self.command_topic = target.command_topic
        reading = load_metadata(policy)
        meta = reading.metadata
        assert meta is not None
        self.reading = reading
        self.metadata = meta
        problems = [m for _, m in target_problems(target, policy, reading)]
        if problems:
            raise PolicyError("; ".join(problems))
        providers = build_providers(spec.inputs, target.base_dir, tuple(meta.joint_names),
                                    meta.policy_dt)
        self.providers = providers
        self.engine = PolicyEngine(meta, OnnxPolicyModel(policy), self.joints, providers,
                                   target.controller)
        self.engine.frame.velocity_command[:] = spec.inputs.velocity_command
        if self.engine.needs_base_velocity:
            raise PolicyError(f"{policy.name} observes base_linear_velocity; the out-of-process "
                              "runner has no base state in this version: run it in-process "
                              "(bar/RLPolicyController)")
        self.policy_dt = meta.policy_dt
        self.ticks_per_step = policy_ticks(meta.policy_dt, target.update_rate)
        self.stats = RunnerStats()
        self._lock = threading.Lock()
        self._names: list[str] | None = None
        self._index: NDArray[np.intp] = np.zeros(0, dtype=np.intp)
        self._last_grid: int | None = None
        self._last_stamp = -math.inf
        self._episode_start: float | None = None
        self._active: bool | None = None
        """Whether the stack says our controller is active; None until /control_mode is heard."""
        self._idle: JointState | None = None
        """The joint state of the last step idled on (inactive), until a step is taken."""
        self._answer: MITCommand | None = None
        """The last command published, kept for a repeated state of its step."""
        self._zeros = np.zeros(len(self.joints))
        self._last_report: dict[str, float] = {}
        self.imu: RealtimeBuffer[Imu] = RealtimeBuffer()
        self.velocity_command: RealtimeBuffer[Twist] = RealtimeBuffer()
        self._pub = bus.publisher(self.command_topic, CONTROLLER_COMMAND.qos)
        self._subs = [
            bus.subscribe(target.joint_state_topic, self.on_joint_state, JOINT_STATES.qos),
            bus.subscribe(target.imu_topic, self.imu.write, IMU.qos),
            # Volatile, not CONTROL_MODE.qos: the runner acts on what the stack says from now on.
            bus.subscribe(target.control_mode_topic, self.on_control_mode, reliable(1)),
            bus.subscribe(target.velocity_command_topic, self.velocity_command.write,
                          reliable(1)),
        ]

    # ------------------------------------------------------------------- inputs
    def topics_in(self) -> list[str]:
        """Topics this runner reads (what a bridge must bring in)."""
        return self.target.topics_in()

    def topics_out(self) -> list[str]:
        """Topics this runner publishes."""
        return [self.command_topic]

    def close(self) -> None:
        """Stop receiving."""
        for sub in self._subs:
            sub.close()
        self._subs = []

    def on_control_mode(self, msg: ControlMode) -> None:
        """A new episode when the stack activates this runner's controller."""
        active = msg.active_controller == self.target.controller
        with self._lock:
            if active and self._active is not True:
                self._episode_start = None
            self._active = active
            idle = self._idle
            if active and idle is not None and float(idle.header.stamp) >= \
                    float(msg.header.stamp) and float(idle.header.stamp) >= self._last_stamp:
                self._last_grid = None  # announced before that state: take its step now
                self._on_joint_state(idle)

    def _skip(self, reason: str) -> None:
        self.stats.skipped[reason] += 1
        now = _time.monotonic()
        if now - self._last_report.get(reason, -math.inf) >= REPORT_INTERVAL_S:
            self._last_report[reason] = now
            log.warning("%s (%d so far); the robot keeps its stale policy", reason,
                        self.stats.skipped[reason])

    def on_joint_state(self, msg: JointState) -> None:
        """Step when ``msg`` is the first state at or after the next multiple of policy_dt."""
        with self._lock:
            self._on_joint_state(msg)

    def _on_joint_state(self, msg: JointState) -> None:
        stamp = float(msg.header.stamp)
        if not math.isfinite(stamp):
            self._skip("joint state with a non-finite stamp skipped")
            return
        if stamp < self._last_stamp:
            log.info("joint-state stamps went back from %.3f to %.3f s: the stack restarted; "
                     "new episode", self._last_stamp, stamp)
            self._last_grid = None
            self._episode_start = None
        self._last_stamp = stamp
        grid = policy_step(stamp, self.policy_dt)
        if grid == self._last_grid:
            answer = self._answer
            if answer is not None and answer.header.stamp == stamp and self._active is not False:
                self._pub.publish(answer)  # the state of the step answered, sent again
                self.stats.repeats += 1
            return
        if msg.name != self._names and not self._map_names(msg.name):
            return
        index = self._index
        try:
            q = np.asarray(msg.position, dtype=float)[index]
            dq = np.asarray(msg.velocity, dtype=float)[index]
        except (IndexError, ValueError, TypeError):
            self._skip("joint state whose arrays do not match its names skipped")
            return
        if not (np.isfinite(q).all() and np.isfinite(dq).all()):
            self._skip("joint state holding a non-finite value skipped")
            return
        engine = self.engine
        if engine.needs_imu:
            imu = self.imu.read()
            if imu is None:
                self._skip(f"waiting for {self.target.imu_topic}: the policy reads the IMU")
                return
            engine.frame.orientation[:] = imu.orientation
            engine.frame.angular_velocity[:] = imu.angular_velocity
        self._last_grid = grid
        if self._active is False:
            # Commands for an inactive controller would only wait in its buffer; the episode
            # starts when the stack activates it.
            self.stats.idle_steps += 1
            self._idle = msg
            return
        self._idle = None
        if self._episode_start is None:
            self._episode_start = stamp
            engine.reset()
            self.stats.episodes += 1
            self.on_episode_start(stamp)
        command = self.velocity_command.read()
        if command is not None:
            command_of(command, engine.frame.velocity_command)
        engine.set_state(q, dq)
        t = stamp - self._episode_start
        target = engine.step(t)
        self.stats.steps += 1
        if target is None:
            self._skip("the policy returned a non-finite action; not published")
            return
        answer = MITCommand(
            Header(stamp, self.target.controller), list(self.joints), target.copy(),
            self._zeros.copy(), self._zeros.copy(), engine.target_stiffness.copy(),
            engine.target_damping.copy(),
        )
        self._answer = answer
        self._pub.publish(answer)
        self.stats.published += 1
        self.after_step(stamp, t)

    def _map_names(self, names: list[str]) -> bool:
        position = {n: i for i, n in enumerate(names)}
        missing = [j for j in self.joints if j not in position]
        if missing:
            self._skip(f"joint state without {missing[:3]}{'...' if len(missing) > 3 else ''} "
                       "skipped")
            return False
        self._names = list(names)
        self._index = np.array([position[j] for j in self.joints], dtype=np.intp)
        return True

    # -------------------------------------------------------------- subclasses
    def on_episode_start(self, stamp: float) -> None:
        """Called when an episode starts (subclass hook)."""

    def after_step(self, stamp: float, episode_time: float) -> None:
        """Called after every published step (subclass hook)."""

    def summary(self) -> dict[str, Any]:
        """What the runner did, JSON-ready."""
        return {"policy": str(self.path), "controller": self.target.controller,
                **self.stats.as_dict()}

