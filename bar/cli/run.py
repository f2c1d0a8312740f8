"""``bar run CONFIG``: the stack on the robot, on the wall clock.

Validates the robot file, starts the hardware (entering motor mode on every motor, or
refusing and naming the silent ones), asks for real-time scheduling and a CPU, and runs
the control loop at its rate with a :class:`~bar.runtime.pacer.Pacer`. Input comes from
``--script`` (timed intents, joy presses, faults), ``--keyboard`` (terminal keys) and
``--gamepad DEV`` (a Linux joystick), and from the trigger services. Every transition,
refusal, safety change and script action is printed as it happens; at exit (quit,
``--duration``, Ctrl-C, SIGTERM, or an error) the motors leave motor mode and the loop's
jitter and overrun report is printed, with the hardware's counters. Output that cannot be
written is dropped and counted, never a reason to stop.
"""

from __future__ import annotations

import argparse
import logging
import signal
import sys
from collections.abc import Callable
from typing import Any

from bar.cli.args import positive_seconds
from bar.cli.console import Console, console_for, log_to
from bar.cli.outputs import check_output
from bar.cli.stops import STOPS, exit_code, signal_name
from bar.controllers import StandbyController
from bar.errors import BarError
from bar.hardware import SimulatedHardware
from bar.hardware.base import HasCounters, HasExitReport
from bar.input import GamepadPublisher, KeyboardIntents
from bar.input.keyboard import help_line
from bar.introspect.server import IntrospectionServer
from bar.record import McapRecorder
from bar.record.live import LiveServer
from bar.ros2.bridge import start_ros2
from bar.runtime import ControlLoop, WallClock, build_stack
from bar.runtime.pacer import Pacer, RealtimeReport, request_realtime
from bar.runtime.run_summary import RunRecorder, finish_session, shift_script, start_lines
from bar.runtime.script import ScriptRunner, parse_script
from bar.runtime.stack import Stack, make_hardware
from bar.runtime.wall import WallClockRun, WallRunResult, freeze_heap
from bar.validation import load_validated


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Register the subcommand."""
    p = sub.add_parser("run", help="run the stack on the robot, on the wall clock")
    p.add_argument("config", help="robot file (hardware type mit_can)")
    p.add_argument("--duration", type=positive_seconds, metavar="S",
                   help="stop after S seconds (default: until quit or Ctrl-C)")
    p.add_argument("--script", metavar="SCRIPT",
                   help='timed actions from the start, e.g. "1.0:damp,2.0:load,6.5:start_remote"')
    p.add_argument("--keyboard", action="store_true",
                   help=f"terminal keys as intents ({help_line()})")
    p.add_argument("--gamepad", metavar="DEV",
                   help="Linux joystick to publish on /joy: /dev/input/eventN or auto")
    p.add_argument("--no-realtime", action="store_true",
                   help="do not ask for SCHED_FIFO, a CPU or locked memory")
    p.add_argument("--priority", type=int, default=80, help="SCHED_FIFO priority (default 80)")
    p.add_argument("--no-transport", action="store_true",
                   help="do not open the Zenoh bridge (bar mode, remote policy runners)")
    p.add_argument("--record", metavar="FILE.mcap",
                   help="record to MCAP: ROS 2 types and /tf (bar[ros2]), bar's JSON for the "
                        "rest (docs/ros2.md)")
    p.add_argument("--live", action="store_true",
                   help="serve the run to Foxglove on ws://127.0.0.1:8765 (needs bar[live])")
    p.add_argument("--live-port", type=int, default=8765, metavar="PORT",
                   help="the Foxglove server's port (default 8765)")
    p.add_argument("--ros2", action="store_true",
                   help="put the stack on the ROS 2 graph (needs bar[ros2]; docs/ros2.md)")
    p.add_argument("--cpu", type=int, help="CPU to pin the loop to (default: the last one)")
    p.add_argument("--summary", metavar="FILE.json",
                   help="write what the session did as JSON (transitions, rate, jitter, "
                   "faults, per-bus frame counters, host tuning)")
    p.set_defaults(run=run)


class _Printer:
    """After each tick: print what changed (transitions, refusals, safety, script, standby)."""

    def __init__(self, stack: Stack, script: ScriptRunner | None,
                 say: Callable[[str], None]) -> None:
        self.stack = stack
        self.script = script
        self.say = say
        self._transitions = 0
        self._refusals = 0
        self._results = 0
        self._status = stack.safety.status
        controllers = [stack.manager.controller(c.name) for c in stack.manager.list_controllers()]
        self.standby = next((c for c in controllers if isinstance(c, StandbyController)), None)
        self._finished = False

    def __call__(self, t: float) -> None:
        mm = self.stack.mode_manager
        if self.script is not None and len(self.script.results) != self._results:
            for r in self.script.results[self._results:]:
                if r.event.action != "intent":  # intents show as transitions or refusals
                    self.say(f"{r.t:8.3f} s  script {r.event}: {r.message}")
            self._results = len(self.script.results)
        if len(mm.transitions) != self._transitions:
            for rec in mm.transitions[self._transitions:]:
                self.say(f"{rec.t:8.3f} s  {rec.source} → {rec.target}  ({rec.event}, "
                         f"{rec.cause})")
            self._transitions = len(mm.transitions)
        if len(mm.refusals) != self._refusals:
            for when, intent, reason in mm.refusals[self._refusals:]:
                self.say(f"{when:8.3f} s  {intent} refused: {reason}")
            self._refusals = len(mm.refusals)
        status = self.stack.safety.status
        if status is not self._status and status.ok != self._status.ok:
            if status.ok:
                self.say(f"{t:8.3f} s  safety ok")
            else:
                self.say(f"{t:8.3f} s  safety fault: {status.message}")
                # Each motor's own fault is printed once by RunRecorder, when it begins.
        self._status = status
        sb = self.standby
        if sb is not None:
            finished = sb.lifecycle_state.value == "active" and sb.is_finished
            if finished and not self._finished:
                q = self.stack.hardware.state.position
                error = float(abs(q - sb.poses[-1]).max())
                self.say(f"{t:8.3f} s  standby finished; max pose error {error:.4f} rad")
            self._finished = finished


_OUT: Console | None = None


def _say(line: str) -> None:
    """A line for the user: through the run's Console (never blocks, never raises)."""
    if _OUT is not None:
        _OUT.say(line)
    else:
        print(line, flush=True)


def _open_bridge(stack: Stack) -> Any:
    """The stack's topics and trigger services on Zenoh; the robot runs without it if not."""
    from bar.transport.zenoh_bridge import TransportError, ZenohBridge

    spec = stack.loaded.config.transport
    bridge = ZenohBridge.for_stack(stack.bus, spec)
    try:
        bridge.open()
    except TransportError as exc:
        if "already in use" in str(exc) or str(exc).startswith("transport:"):
            # Another stack holds the port (or credentials are missing): running on without
            # the bridge would leave bar mode driving that other robot.
            text = str(exc) if str(exc).startswith("transport:") else f"transport: {exc}"
            raise BarError(f"{text} (or run with --no-transport)") from None
        _say(f"transport: not opened ({exc}); bar mode and remote runners cannot reach this run")
        return None
    _say(f"transport: Zenoh on {', '.join(spec.listen) or 'default'} (bar mode INTENT reaches "
         "this run)")
    return bridge


def run(args: argparse.Namespace) -> int:
    """Run until quit, --duration or a signal; 0 on a clean end, 128 + N on signal N.

    Everything the run prints goes through a :class:`~bar.cli.console.Console`, so a
    closed, full or blocked stdout or stderr never stops or slows the loop. From before the
    motors enter motor mode until they have left it, signals are cooperative
    (:mod:`bar.cli.stops`): the loop ends at the next tick, and a second signal is deferred
    until the motors are out of motor mode; it then skips the report.
    """
    global _OUT
    out, err = console_for(sys.stdout), console_for(sys.stderr)
    _OUT = out
    try:
        with log_to(err):
            return _run(args, err)
    finally:
        _OUT = None
        out.close()
        trouble = out.trouble("bar run: stdout")
        if trouble:
            err.say(trouble)
        err.close()


def _run(args: argparse.Namespace, err: Console) -> int:
    if args.summary:  # before any motor moves, as bar sim does (docs/cli.md)
        check_output(args.summary, "summary")
    if args.record:
        check_output(args.record, "recording")
    script = parse_script(args.script) if args.script else []
    report = load_validated(args.config)
    loaded = report.loaded
    hardware = make_hardware(loaded)
    if isinstance(hardware, SimulatedHardware):
        raise BarError(
            f"bar run drives hardware on the wall clock, and {args.config} has hardware type "
            f"{loaded.config.hardware.type}, a simulation: use bar sim (bar sim --realtime to "
            "pace it), or hardware type mit_can (interface: virtual for simulated motors)"
        )
    stack = build_stack(loaded, hardware=hardware, clock=WallClock(), chart=report.chart)
    loop = ControlLoop(stack)
    runner = ScriptRunner(script, stack) if script else None
    if runner is not None:
        loop.before_update.append(runner)
    gamepad = GamepadPublisher(stack.bus, args.gamepad, on_event=_say) if args.gamepad else None
    if gamepad is not None:
        gamepad.check()  # evdev missing or no such device: an error before any motor moves
    keyboard = KeyboardIntents(stack.bus, say=_say) if args.keyboard else None
    if keyboard is not None:
        keyboard.check()
    _say(_banner(stack, args.config))
    result: WallRunResult | None = None
    realtime: RealtimeReport | None = None
    if not args.no_realtime:  # before any motor is enabled: mlockall alone takes a while
        realtime = request_realtime(args.priority, args.cpu)
        for line in realtime.lines():
            _say(line)
    if not args.verbose:  # each motor fault is printed below; the log would repeat it
        logging.getLogger("bar.hardware.mit.driver").setLevel(logging.ERROR)
    bridge = None if args.no_transport else _open_bridge(stack)
    introspection = (IntrospectionServer(loop, bridge.session, bridge.prefix).open()
                     if bridge is not None else None)
    ros2 = live = recording = None
    with STOPS.cooperative(note=err.note, shielding="the motors have left motor mode"):
        try:
            ros2 = start_ros2(stack, args.ros2)
            if args.live:
                live = LiveServer(loop, port=args.live_port).open()
                _say(f"live: Foxglove on {live.url}")
            if ros2 is not None:
                _say(f"ros2: node {ros2.spec.node_name} on the ROS 2 graph (docs/ros2.md)")
            if args.record:  # a writer process: the loop only copies numbers to its ring
                recording = McapRecorder(args.record, loop, writer="process")
                for note in recording.notes:
                    _say(f"record: note: {note}")
            freeze_heap()  # the long full collection happens before any motor is enabled
            loop.start()
            if runner is not None:  # script times count from here, as --duration does
                runner.events = shift_script(runner.events, stack.clock.now())
            _say(f"{stack.clock.now():8.3f} s  start in {stack.mode_manager.state}: "
                 f"{', '.join(stack.manager.active_controllers())}")
            if keyboard is not None:
                keyboard.start()
                _say(f"keys: {help_line()}")
            if gamepad is not None:
                gamepad.start()
            for line in start_lines(stack):
                _say(line)
            printer = _Printer(stack, runner, _say)
            recorder = RunRecorder(stack, _say)
            pacer = Pacer(loop.period)

            def after_tick(t: float) -> None:
                printer(t)
                recorder(t)

            result = WallClockRun(loop, pacer, args.duration, after_tick=after_tick,
                                  interrupt=STOPS.reason).run()
        finally:
            if STOPS.requested():
                err.say(f"bar run: {signal_name(STOPS.received[0])}: stopping; the motors "
                        "leave motor mode")
            _shutdown(loop, keyboard, gamepad)
            for line in _motor_report(stack):  # said before a deferred signal may end it
                _say(line)
            if recording is not None:
                recording.close()
            if live is not None:
                live.close()
            if ros2 is not None:
                ros2.close()
            if introspection is not None:
                introspection.close()
            if bridge is not None:
                bridge.close()
    STOPS.act_on_second()  # the motors are out of motor mode: a second signal ends it here
    assert result is not None
    for line in _report(stack, result):
        _say(line)
    forced = exit_code(STOPS.first) if STOPS.first is not None else (
        130 if result.reason == "interrupted" else None)
    if recording is not None:
        if recording.error:
            _say(f"bar run: error: {recording.error}")
        else:
            dropped = f", {recording.dropped} dropped: the writer fell behind" \
                if recording.dropped else ""
            _say(f"recording: {args.record} ({recording.messages} messages{dropped})")
    code = finish_session(stack, result, recorder, runner, realtime, args.summary, _say,
                          forced)
    return 1 if code == 0 and recording is not None and recording.error else code


def _banner(stack: Stack, config: str) -> str:
    hw = stack.hardware
    spec = stack.loaded.config.hardware
    where: str = spec.type
    sim = getattr(hw, "sim", None)
    buses = getattr(spec, "buses", None)
    if callable(buses):
        where += f" ({len(buses())} buses, {len(hw.joint_names)} motors"
        where += ", simulated motors on virtual buses)" if sim is not None else ")"
    return (f"bar run: {stack.loaded.robot.name} ({config}) on {where} at "
            f"{stack.update_rate:g} Hz")


def _shutdown(loop: ControlLoop, keyboard: KeyboardIntents | None,
              gamepad: GamepadPublisher | None) -> None:
    """Stop inputs, then the loop and the hardware, whatever fails on the way."""
    for device in (keyboard, gamepad):
        if device is not None:
            try:
                device.stop()
            except Exception as exc:  # the motors matter more
                _say(f"bar run: stopping {type(device).__name__}: {exc}")
    try:
        loop.stop()
    except Exception as exc:
        _say(f"bar run: stopping the loop: {type(exc).__name__}: {exc}")
    finally:
        try:
            loop.stack.hardware.stop()  # idempotent: makes sure motor mode is exited
        except KeyboardInterrupt:  # the driver deferred a Ctrl-C until every motor was told
            STOPS.received.append(signal.SIGINT)


def _motor_report(stack: Stack) -> list[str]:
    lines: list[str] = []
    if isinstance(stack.hardware, HasExitReport) and stack.hardware.exit_report:
        lines.append(stack.hardware.exit_report)
    sim = getattr(stack.hardware, "sim", None)
    if sim is not None:
        lines.append(f"simulated motors still in motor mode: {len(sim.enabled())}")
    return lines


def _report(stack: Stack, result: WallRunResult | None) -> list[str]:
    lines: list[str] = []
    if result is None:
        return lines
    lines.append(f"ended: {result.reason} at {stack.clock.now():.3f} s in "
                 f"{stack.mode_manager.state}")
    lines += result.stats.lines()
    if isinstance(stack.hardware, HasCounters):
        lines.append("CAN: " + ", ".join(f"{k.replace('_', ' ')} {v}"
                                         for k, v in stack.hardware.counters.as_dict().items()))
    return lines
