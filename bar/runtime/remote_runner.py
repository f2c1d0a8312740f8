"""A policy runner beside a simulated stack: a second process over Zenoh, or a fallback.

``bar sim`` uses :func:`start_remote_runner` when its session goes through START_REMOTE:

* **process** (the default): open the stack's Zenoh bridge (``transport:``), start
  ``bar policy run CONFIG --connect <the bridge's endpoint>`` as a second process and keep
  simulation and runner in lockstep. The process starts **in the background**
  (``background=True``): the session begins at once, and the lockstep stands still at the
  first policy step it needs the runner for until the runner's liveliness token is there
  (:class:`ProcessStart`; a process that exits first, or no token within ``wait_s`` of
  that moment, is an error ending the run with the robot soft). With
  ``background=False`` (``bar sim --runner-start upfront``) the token is waited for here,
  before the session, as it used to be. The lockstep
  (:class:`~bar.runtime.lockstep.RemoteLockstep`; a late answer makes the bridge resend
  the runner's inputs — IMU, ``/control_mode``, velocity command, joint state — and an
  answer later than
  ``wait_s`` is an error, :attr:`RemoteRunner.error`, that bar sim ends the run on).
  At the end the runner gets SIGTERM (SIGKILL after 5 s). The runner is never left
  behind: it is started with
  ``BAR_PARENT_PID`` (:func:`bar.cli.stops.die_with_parent`), so it gets SIGTERM as soon as
  bar sim is gone, even killed with SIGKILL. ``cancelled`` (bar sim: a signal came) ends
  the wait for the runner to come up within 0.1 s.
* **fallback**: if the second process cannot start — the endpoint is in use, another
  runner is already connected, the process cannot be spawned, or (``background=False``
  only) it exits or does not come up within ``start_timeout`` — the reason is said plainly
  and the
  same :class:`~bar.runtime.runner.PolicyRunner` runs *inside* bar sim on the stack's bus
  (its callbacks run in the control thread, so it is deterministic too). The run still
  goes through START_REMOTE and the RemotePolicyController with its staleness rules; only
  the process boundary is missing, and the summary says so.
* **none**: nothing publishes commands; in ``remote`` the controller applies its stale
  policy (the robot goes soft), which is what it is for.
"""

from __future__ import annotations

import logging
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from bar.errors import BarError
from bar.msgs import ControlMode, SafetyStatus, StandbyState, Twist
from bar.runtime.lockstep import (
    WAIT_S,
    ChangeGate,
    PolicyStepGate,
    RemoteLockstep,
    RunnerStart,
    content_of,
)
from bar.runtime.loop import ControlLoop
from bar.topics import SAFETY_STATUS, STANDBY_STATE

log = logging.getLogger(__name__)
START_TIMEOUT_S = 30.0
STOP_TIMEOUT_S = 5.0
MODES = ("process", "inprocess", "none")
CANCELLED = "cancelled: a stop was requested while the runner was starting"


@dataclass
class RemoteRunner:
    """The runner bar sim started, and how to stop it."""

    mode: str
    note: str = ""
    controller: str = "remote_policy_controller"
    endpoint: str = ""
    process: subprocess.Popen[bytes] | None = None
    bridge: Any = None
    runner: Any = None
    lockstep: RemoteLockstep | None = None
    log_path: Path | None = None
    loop: ControlLoop | None = None
    exit_code: int | None = None
    start: ProcessStart | None = None
    """The process's start (when it came up), for a runner process."""
    _tmp: Any = field(default=None, repr=False)

    def close(self) -> None:
        """Stop the runner process, the lockstep and the bridge (idempotent)."""
        if self.start is not None:
            self.start.close()
        if self.loop is not None and self.lockstep is not None:
            if self.lockstep in self.loop.after_write:
                self.loop.after_write.remove(self.lockstep)
            self.lockstep.close()
        if self.process is not None and self.exit_code is None:
            self.exit_code = _stop(self.process)
        if self.runner is not None:
            self.runner.close()
        if self.bridge is not None:
            self.bridge.close()
            self.bridge = None

    @property
    def error(self) -> str:
        """Why the run must end (the runner did not answer within the bound), or ''."""
        return self.lockstep.error if self.lockstep is not None else ""

    def runner_log(self) -> str:
        """What the runner process printed (stdout and stderr)."""
        if self.log_path is None or not self.log_path.is_file():
            return ""
        return self.log_path.read_text(errors="replace")

    def summary(self, loop: ControlLoop) -> dict[str, Any]:
        """How it ran and what the RemotePolicyController saw."""
        out: dict[str, Any] = {"mode": self.mode, "note": self.note}
        if self.process is not None:
            out["pid"] = self.process.pid
            out["endpoint"] = self.endpoint
            out["exit_code"] = self.exit_code
        if self.start is not None:
            out["came_up_after_s"] = self.start.up_after_s  # spawn → liveliness token
            out["started_in_background"] = self.start.background
        try:
            ctrl = loop.stack.manager.controller(self.controller)
        except KeyError:
            return out
        out["commands_accepted"] = getattr(ctrl, "accepted", 0)
        out["commands_rejected"] = getattr(ctrl, "rejected", 0)
        out["stale_events"] = getattr(ctrl, "stale_events", 0)
        out["commands_while_inactive"] = getattr(ctrl, "while_inactive", 0)
        out["repeats_dropped"] = getattr(ctrl, "repeats", 0)
        if self.lockstep is not None:
            out["lockstep"] = self.lockstep.stats.as_dict()
        if self.runner is not None:
            out["runner"] = self.runner.summary()
        return out


class ProcessStart:
    """A runner process's start: when its liveliness token came (a :class:`RunnerStart`).

    A daemon thread watches for the token from the spawn on, so ``up_after_s`` (spawn →
    token, wall seconds) is known whether or not anything waited for it.
    """

    def __init__(self, process: subprocess.Popen[bytes], bridge: Any, name: str,
                 log_path: Path, background: bool) -> None:
        self.process = process
        self.bridge = bridge
        self.name = name
        self.log_path = log_path
        self.background = background
        self.up_after_s: float | None = None
        self._t0 = time.perf_counter()
        self._up = threading.Event()
        self._closed = threading.Event()
        self._watch = threading.Thread(target=self._watch_token, name="bar-runner-start",
                                       daemon=True)
        self._watch.start()

    def _watch_token(self) -> None:
        while not self._closed.is_set():
            if self.bridge.wait_alive(self.name, 0.05):
                self.up_after_s = time.perf_counter() - self._t0
                self._up.set()
                return
            if self.process.poll() is not None:
                return

    def wait_up(self, timeout: float) -> bool:
        """Wait up to ``timeout`` s for the token; whether it has ever been seen."""
        if self._up.is_set():
            return True
        if timeout <= 0:
            return False
        return self._up.wait(timeout)

    def failure(self) -> str:
        """Why it will not come up any more (the process exited; its last lines), or ''."""
        if self._up.is_set():
            return ""
        code = self.process.poll()
        if code is None:
            return ""
        self._up.wait(0.1)  # a token seen just before it exited still counts as up
        if self._up.is_set():
            return ""
        text = self.log_path.read_text(errors="replace") if self.log_path.is_file() else ""
        return f"bar policy run exited with status {code} before it came up: {_tail(text)}"

    def started_s_ago(self) -> float:
        """Wall seconds since the spawn."""
        return time.perf_counter() - self._t0

    def close(self) -> None:
        """Stop watching."""
        self._closed.set()


def _stop(process: subprocess.Popen[bytes]) -> int:
    if process.poll() is None:
        process.send_signal(signal.SIGTERM)
        try:
            return process.wait(timeout=STOP_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            process.kill()
    return process.wait()


def _tail(text: str, lines: int = 6) -> str:
    kept = [line for line in text.strip().splitlines() if line.strip()][-lines:]
    return " | ".join(kept)


def start_remote_runner(loop: ControlLoop, config: str | Path, mode: str = "process",
                        start_timeout: float = START_TIMEOUT_S,
                        cancelled: Callable[[], bool] | None = None,
                        wait_s: float = WAIT_S, background: bool = True) -> RemoteRunner:
    """Start the runner ``mode`` asks for, falling back as the module docstring says.

    ``wait_s`` bounds the lockstep's wait for one answer, and (``background``) for a
    runner process that has not come up when it is first needed (wall seconds; longer is
    an error). Without ``background``, the process's token is waited for here, up to
    ``start_timeout``; when ``cancelled`` answers True meanwhile, the process is stopped
    and the answer is mode ``none`` with the note "cancelled".
    """
    from bar.config.policy_runner import resolve_policy, runner_target
    from bar.policy.engine import load_metadata
    from bar.policy.runner_spec import PolicyRunnerSpec
    from bar.runtime.runner import make_runner
    from bar.transport.zenoh_bridge import TransportError, ZenohBridge

    if mode not in MODES:
        raise BarError(f"runner mode {mode!r}; use one of {', '.join(MODES)}")
    stack = loop.stack
    loaded = stack.loaded
    spec = loaded.config.policy_runner or PolicyRunnerSpec()
    if mode == "none":
        return RemoteRunner("none", "no policy runner (--runner none)", spec.controller)
    try:
        policy = resolve_policy(loaded, spec, None)
        meta = load_metadata(policy).metadata
        assert meta is not None
        target = runner_target(loaded, spec)
    except BarError as exc:
        return RemoteRunner("none", f"no policy runner: {exc}", spec.controller)
    reason = ""
    bridge = None
    inputs = (target.imu_topic, target.control_mode_topic, target.velocity_command_topic,
              target.joint_state_topic)
    if mode == "process":
        transport = loaded.config.transport
        bridge = ZenohBridge.for_stack(stack.bus, transport)
        try:
            bridge.open()
        except TransportError as exc:
            bridge = None
            reason = str(exc)
        if bridge is not None:
            started = _start_process(loop, bridge, config, transport.peer_endpoints(),
                                     spec.controller, meta.policy_dt, start_timeout,
                                     cancelled or (lambda: False), wait_s, inputs,
                                     background)
            if isinstance(started, RemoteRunner):
                return started
            if started == CANCELLED:
                bridge.close()
                return RemoteRunner("none", CANCELLED, spec.controller)
            reason = started
    try:
        runner = make_runner(loaded, stack.bus)
    except BarError as exc:
        if bridge is not None:
            bridge.close()
        return RemoteRunner("none", f"no policy runner: {exc}", spec.controller)
    note = "in-process on the stack's bus"
    if reason:
        note = (f"the runner could not start as a second process ({reason}); it runs inside "
                "bar sim on the in-process bus instead")
        log.warning("%s", note)
    return RemoteRunner("inprocess", note, spec.controller, bridge=bridge, runner=runner,
                        loop=loop)


def _start_process(loop: ControlLoop, bridge: Any, config: str | Path, endpoints: list[str],
                   controller: str, policy_dt: float, start_timeout: float,
                   cancelled: Callable[[], bool], wait_s: float,
                   inputs: tuple[str, ...], background: bool) -> RemoteRunner | str:
    from bar.runtime.runner import alive_name

    name = alive_name(controller)
    bridge.watch_alive(name)
    if bridge.is_alive(name):
        return (f"another runner for {controller} is already connected to "
                f"{', '.join(endpoints)}")
    tmp = tempfile.TemporaryDirectory(prefix="bar-runner-")
    log_path = Path(tmp.name) / "runner.log"
    command = [sys.executable, "-m", "bar.cli.main", "policy", "run", str(config)]
    for endpoint in endpoints:
        command += ["--connect", endpoint]
    env = dict(os.environ, PYTHONUNBUFFERED="1", BAR_PARENT_PID=str(os.getpid()))
    with open(log_path, "wb") as out:
        try:
            process = subprocess.Popen(command, stdout=out, stderr=subprocess.STDOUT, env=env,
                                       stdin=subprocess.DEVNULL)
        except OSError as exc:
            tmp.cleanup()
            return f"{command[0]} could not be started: {exc}"
    start = ProcessStart(process, bridge, name, log_path, background)
    deadline = time.monotonic() + start_timeout
    while not background and not start.wait_up(0.1):
        if cancelled():
            start.close()
            _stop(process)
            tmp.cleanup()
            return CANCELLED
        if process.poll() is not None or time.monotonic() > deadline:
            start.close()
            code = _stop(process)
            text = log_path.read_text(errors="replace")
            tmp.cleanup()
            if code is not None and time.monotonic() <= deadline:
                return f"bar policy run exited with status {code}: {_tail(text)}"
            return f"bar policy run did not come up within {start_timeout:g} s: {_tail(text)}"
    lockstep = lockstep_over(loop, bridge, controller, policy_dt, inputs,
                             lambda: bridge.is_alive(name), wait_s, cancelled,
                             start if background else None)
    runner = RemoteRunner("process", f"second process over Zenoh at {', '.join(endpoints)}",
                          controller, ", ".join(endpoints), process, bridge, None, lockstep,
                          log_path, loop, start=start)
    runner._tmp = tmp
    return runner


def lockstep_over(loop: ControlLoop, bridge: Any, controller: str, policy_dt: float,
                  inputs: tuple[str, ...], alive: Callable[[], bool], wait_s: float = WAIT_S,
                  cancelled: Callable[[], bool] | None = None,
                  starting: RunnerStart | None = None) -> RemoteLockstep:
    """A :class:`RemoteLockstep` on ``loop`` with a runner across ``bridge``, wired up.

    ``inputs``: the runner's topics in the order the stack publishes them in a tick — IMU
    (in the read), ``/control_mode`` and the velocity command (the mode manager's tick),
    the joint state (the broadcaster), IMU first and joint state last; a late answer has
    the bridge resend them. The joint state and the IMU get a :class:`PolicyStepGate`;
    ``/control_mode`` and the velocity command a :class:`ChangeGate` open while the runner
    may step, and ``/safety_status`` and the standby state, which the runner does not
    read, one that only lets changes and heartbeats out (docs/policies.md, "Timing").
    ``starting``: a runner that may not have come up yet (the lockstep waits for it when
    first needed).
    """
    lockstep = RemoteLockstep(loop.stack, controller, policy_dt, alive, wait_s=wait_s,
                              cancelled=cancelled, resend=lambda: bridge.resend(inputs),
                              starting=starting)
    loop.after_write.append(lockstep)
    # Only the states it steps on, while it may step. The IMU goes out in the read, before a
    # switch in the same tick can engage the runner: a joint state let through brings the
    # IMU of its tick along if that was held back.
    imu_topic, joint_state_topic = inputs[0], inputs[-1]
    imu_gate = PolicyStepGate(policy_dt, lambda: lockstep.engaged)

    def imu_along(state: Any) -> None:
        held = imu_gate.take_held(float(state.header.stamp))
        if held is not None:
            bridge.send_now(imu_topic, held)

    bridge.gate(imu_topic, imu_gate)
    bridge.gate(joint_state_topic, PolicyStepGate(policy_dt, lambda: lockstep.engaged,
                                                  imu_along))
    # The runner reads the newest /control_mode and velocity command at each step: a
    # change at once, and one per step while it may step (a lost put is made good at the
    # next step); the 50 Hz repeats in between and outside its steps are the same content.
    runner_reads: tuple[tuple[str, type], ...] = ((inputs[1], ControlMode), (inputs[2], Twist))
    for topic, kind in runner_reads:
        bridge.gate(topic, ChangeGate(policy_dt, content_of(kind), lambda: lockstep.engaged))
    nobody_steps_on: tuple[tuple[str, type], ...] = (
        (SAFETY_STATUS.name, SafetyStatus), (STANDBY_STATE.name, StandbyState))
    for topic, kind in nobody_steps_on:
        bridge.gate(topic, ChangeGate(policy_dt, content_of(kind), lambda: False))
    return lockstep
